"""A monitor: an rclpy node in the calling process that keeps the loop's stamped topics."""
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from nftsmc_analysis.alignment import decode_records
from nftsmc_ros import interface, qos

__all__ = ['Monitor']


class Monitor(Node):
    """Keeps every serialized message of the loop's stamped topics with its arrival time.

    Raw subscriptions: a callback only appends bytes, so watching costs the loop
    little CPU; :meth:`records` decodes after the run.  With ``clock`` it keeps the
    ``/clock`` messages too (``self.clock``): a lockstep plant counts it as a reader of
    the loop that must read ``/clock`` (PlantNode.missing_links).
    """

    def __init__(self, mode, context=None, topics=tuple(interface.FIELDS), reliability='reliable',
                 clock=False):
        super().__init__('nftsmc_monitor', context=context)
        # a reader that falls behind a burst must not drop samples: its own depth, in
        # lockstep too (the loop's readers keep 100 there, 0.1 s of a busy test process or
        # main job)
        profile = qos.loop_qos(mode, reliability=reliability)
        profile.depth = 10000
        self.raw = {topic: [] for topic in interface.FIELDS}
        for topic in topics:
            kind, store = interface.FIELDS[topic][0], self.raw[topic]
            self.create_subscription(
                kind, topic, lambda data, store=store: store.append((time.time_ns(), data)),
                profile, raw=True)
        self.clock = []
        if clock:
            self.create_subscription(Clock, '/clock', self.clock.append, profile, raw=True)

    def count(self, topic):
        return len(self.raw[topic])

    def records(self):
        """{topic: [(stamp_ns, received_ns, values), ...]} decoded from the raw messages."""
        return decode_records({topic: list(items) for topic, items in self.raw.items()})
