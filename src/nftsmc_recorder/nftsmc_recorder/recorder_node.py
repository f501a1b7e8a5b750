"""The recorder node: the loop's topics into a rosbag2 bag, like ``ros2 bag record``.

    ros2 run nftsmc_recorder recorder_node [-o BAG] [--ros-args -p flush_period:=0.25]

Subscribes to each recorded topic once a publisher of it shows in the graph, with
the QoS its publishers offer (reliable / transient-local only if all of them are,
as rosbag2 adapts), raw: messages are kept as the serialized CDR that arrived,
never decoded.  The realtime loop's streams (state, disturbance, estimate, controller_state,
command: one message a sample, volatile) are taken best-effort unless ``reliability`` says
reliable: a recorder that lags or stops then loses what it
missed instead of having the loop's writers resend it, a burst that costs the loop its
rate when the recorder catches up (docs/reliability.md); the analysis of a run says what
the bag lacks.  The subscription callback only appends to a queue; a writer
thread empties it into the bag and makes the bag durable every ``flush_period``
seconds (:mod:`nftsmc_recorder.bag`).  A slow disk therefore shows as a backlog
(counted, logged, and in the bag's custom_data), never in the loop's timing; past
``max_backlog`` queued messages new ones are dropped and counted.  SIGINT/SIGTERM
write what is queued and close the bag with complete metadata.
"""
import argparse
import collections
import datetime
import importlib
import os
import sys
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.utilities import remove_ros_args
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)

from nftsmc_ros import interface
from nftsmc_ros.node_main import nanoseconds_reader, run_node
from nftsmc_ros.parameters import SafeParameterService
from nftsmc_ros.topics import TOPICS

from .bag import BagError, BagWriter, default_bag_name

__all__ = ['Recorder', 'RECORDED_TOPICS', 'main']

# The loop's topics (with what the controller tracked and the setpoints it was sent), the
# plant's status, the nodes' lifecycle (latched, and rcl's own transition events), /clock
# (lockstep), /parameter_events (tuning) and the nodes' /diagnostics.
# Not /command: its u is the controller_state's, stamped (add it to `topics` for a
# controller that publishes only /command, command_source: bare).
RECORDED_TOPICS = tuple('/' + t for t in (
    interface.STATE, interface.DISTURBANCE, interface.ESTIMATE, interface.CONTROLLER_STATE,
    interface.REFERENCE_STATE, interface.REFERENCE, interface.CONFIG, interface.PLANT_STATUS,
    interface.LIFECYCLE)) + tuple(
    f'/{node}/transition_event' for node in ('observer', 'controller', 'plant')) + (
    '/clock', '/parameter_events', '/diagnostics')
SUBSCRIPTION_DEPTH = 1000     # per topic, in DDS, while the callback is busy
RELIABILITY = ('best_effort', 'reliable')
# the loop's streams, one message a sample (the contract's loop-QoS topics): what a lagging
# recorder would have the loop resend
STREAMS = tuple(topic.name for topic in TOPICS if topic.qos == 'loop')


class Recorder(Node):
    def __init__(self, output=None):
        super().__init__('nftsmc_recorder', start_parameter_services=False)
        self.parameter_service = SafeParameterService(self)
        self.run_done = Future()   # completed with 1 if the bag cannot be written (node_main)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        output = self.declare_parameter('output', output or '', ParameterDescriptor(
            description="bag folder to create ('' = rosbag2_<date>-<time> in the current "
                        'directory)', read_only=True)).value
        self.flush_period = self.declare_parameter('flush_period', 0.25, ParameterDescriptor(
            description='s between flushes to disk: the most a crash can lose',
            read_only=True)).value
        self.max_backlog = self.declare_parameter('max_backlog', 1_000_000, ParameterDescriptor(
            description='messages queued for the disk before new ones are dropped',
            read_only=True)).value
        self.niceness = self.declare_parameter('niceness', 10, ParameterDescriptor(
            description='process priority: above 0 yields the CPU to the loop nodes (its '
                        'queue absorbs the delay)', read_only=True)).value
        self.reliability = self.declare_parameter('reliability', 'best_effort', ParameterDescriptor(
            description="how the loop's streams are taken: 'best_effort' (a lagging recorder "
                        "loses samples, never costs the loop a resend) or 'reliable' (the "
                        "loop's writers resend what it missed); other topics, and lockstep's "
                        "latched streams, as offered",
            read_only=True)).value
        topics = self.declare_parameter('topics', list(RECORDED_TOPICS), ParameterDescriptor(
            description='topics to record', read_only=True)).value
        if not self.flush_period > 0 or self.max_backlog < 1:
            raise ValueError('flush_period must be > 0 and max_backlog >= 1')
        if self.reliability not in RELIABILITY:
            raise ValueError(f"reliability must be one of {', '.join(RELIABILITY)}, "
                             f'not {self.reliability!r}')
        path = output or default_bag_name(datetime.datetime.now())
        try:
            self.bag = BagWriter(path)
        except BagError as exc:
            raise ValueError(str(exc)) from None
        self.wanted = list(topics)
        self.subscriptions_by_topic = {}
        # (topic, received_ns, data) of a message, or (topic, type, qos, hash) of a new topic
        self.queue = collections.deque()
        self.received = self.written = self.dropped = self.peak_backlog = 0
        self.peak_backlog_age = 0.0    # s the oldest queued message waited for the disk
        self._stopping = threading.Event()
        self.failure = None
        self._writer = threading.Thread(target=self._write_loop, name='bag-writer', daemon=True)
        self._writer.start()
        self.create_timer(0.1, self.discover)
        self.discover()
        self.get_logger().info(f'recording to {os.path.abspath(path)}')

    # --- callback thread: subscribe and queue, nothing else ------------------------
    def discover(self):
        for topic in self.wanted:
            if topic in self.subscriptions_by_topic:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if publishers:
                self._subscribe(topic, publishers)

    def _subscribe(self, topic, publishers):
        msgtype = publishers[0].topic_type
        try:
            kind = message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f'not recording {topic}: type {msgtype} not importable')
            self.subscriptions_by_topic[topic] = None
            return
        offered = [info.qos_profile for info in publishers]
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered) and (
            self.reliability == 'reliable' or latched or topic.rsplit('/', 1)[-1] not in STREAMS)
        qos = QoSProfile(
            depth=SUBSCRIPTION_DEPTH, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        type_hash = str(publishers[0].topic_type_hash)
        self.queue.append((topic, msgtype, [rosbags_qos(q) for q in offered],
                           type_hash if type_hash.startswith('RIHS01_') else None))
        queue, limit, now_ns = self.queue, self.max_backlog, nanoseconds_reader(self.get_clock())

        def keep(data, _topic=topic):
            self.received += 1
            if len(queue) >= limit:
                self.dropped += 1
            else:
                queue.append((_topic, now_ns(), data))
        # No message_lost event callback: under a flood, EventsExecutor hung in that event's
        # take_data (measured with rclpy 7.1.6), so middleware losses are not counted here.
        self.subscriptions_by_topic[topic] = self.create_subscription(kind, topic, keep, qos,
                                                                      raw=True)

    # --- writer thread ---------------------------------------------------------------
    def _write_loop(self):
        try:
            self._drain_until_stopped()
        except Exception as exc:      # disk full, file gone, ...: end the node, say why
            self.failure = exc
            self.get_logger().error(f'cannot write the bag: {exc}')
            self.run_done.set_result(1)

    def _drain_until_stopped(self):
        next_flush = self._steady_s() + self.flush_period
        warned_at = 0
        while True:
            stopping = self._stopping.is_set()
            oldest = None
            while self.queue:
                # measured at each message: a writer that never catches up stays in here
                self.peak_backlog = max(self.peak_backlog, len(self.queue))
                item = self.queue.popleft()
                if len(item) == 4:
                    self.bag.add_topic(*item)
                else:
                    oldest = item[1] if oldest is None else oldest
                    self.bag.write(*item)
                    self.written += 1
            if oldest is not None:        # how long the oldest of this batch waited
                self.peak_backlog_age = max(self.peak_backlog_age,
                                            (self.get_clock().now().nanoseconds - oldest) / 1e9)
            if self._steady_s() >= next_flush or stopping:
                self.bag.flush()
                next_flush = self._steady_s() + self.flush_period
                if self.peak_backlog > max(warned_at * 2, 10_000) or (
                        self.peak_backlog_age > 1.0 and not warned_at):
                    warned_at = max(self.peak_backlog, 1)
                    self.get_logger().warning(
                        f'disk is slow: backlog peaked at {self.peak_backlog} messages, '
                        f'{self.peak_backlog_age:.2f} s old (a crash now loses that much)')
            if stopping:
                return
            time.sleep(0.005)

    def drain(self, executor, quiet=0.2, limit=2.0):
        """Take the messages DDS still holds for us: dispatch until ``quiet`` s pass
        without one (at most ``limit`` s), so a stop right after the loop's last
        sample still records it."""
        deadline = self._steady_s() + limit
        last, quiet_since = self.received, self._steady_s()
        while self._steady_s() < deadline and self._steady_s() - quiet_since < quiet:
            executor.spin_once(timeout_sec=0.02)
            if self.received != last:
                last, quiet_since = self.received, self._steady_s()

    def _steady_s(self):
        """Seconds on the steady clock: the writer's flush cadence and the drain's wait are
        the disk's and the process's deadlines, never sim time."""
        return self.steady.now().nanoseconds / 1e9

    def close_bag(self):
        """Write everything queued, close the bag with complete metadata, say so."""
        if self._stopping.is_set():
            return
        for subscription in self.subscriptions_by_topic.values():
            if subscription is not None:
                self.destroy_subscription(subscription)
        self._stopping.set()
        self._writer.join()
        if self.failure is not None:
            return
        stats = {'nftsmc.recorder.received': self.received, 'nftsmc.recorder.written':
                 self.written, 'nftsmc.recorder.dropped': self.dropped,
                 'nftsmc.recorder.peak_backlog': self.peak_backlog,
                 'nftsmc.recorder.peak_backlog_age_s': f'{self.peak_backlog_age:.3f}',
                 'nftsmc.recorder.reliability': self.reliability}
        self.bag.close(stats)
        self.get_logger().info(f'bag closed: {self.bag.path} ({self.written} messages, '
                               f'{self.dropped} dropped, peak backlog {self.peak_backlog})')

    def destroy_node(self):
        self.close_bag()
        super().destroy_node()


def message_class(msgtype):
    """The Python class of 'pkg/msg/Name' (what rosidl_runtime_py.get_message does)."""
    package, middle, name = msgtype.split('/')
    if middle != 'msg':
        raise ValueError(msgtype)
    return getattr(importlib.import_module(f'{package}.msg'), name)


def rosbags_qos(profile):
    """A rclpy QoSProfile as rosbags' Qos (the same enum values as rmw's)."""
    def duration(d):
        return QosTime(*divmod(d.nanoseconds, 1_000_000_000))
    return Qos(QosHistory(int(profile.history)), profile.depth,
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               duration(profile.deadline), duration(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), duration(profile.liveliness_lease_duration),
               profile.avoid_ros_namespace_conventions)


def main(args=None):
    parser = argparse.ArgumentParser(prog='recorder_node', description=__doc__.splitlines()[0])
    parser.add_argument('-o', '--output', help='bag folder to create (default: '
                        'rosbag2_<date>-<time> here)')
    options = parser.parse_args(remove_ros_args(sys.argv if args is None else args)[1:])

    def recorder():
        return Recorder(options.output)
    return run_node(recorder, args=args)


if __name__ == '__main__':
    sys.exit(main())
