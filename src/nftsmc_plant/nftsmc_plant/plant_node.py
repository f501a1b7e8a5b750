"""Plant simulator node: integrates the model (RK4 substeps, ZOH input), publishes the state.

Publishes ``state`` (x at each sample), ``disturbance`` (the true lumped d, for judging
the estimate), ``plant_status`` (latched JSON: running, safe and why, ended) and, in
lockstep, ``/clock``.

Command input, realtime: by default (``command_source: stamped``) u is taken from the
controller's ``controller_state``, whose stamp is the plant's own time of the state it answers,
so a command for a state more than ``command_max_age`` periods old (re-sent by a reliable
link after an outage), from the future or of a foreign frame is refused; with
``command_source: bare`` from ``command`` (std_msgs/Float64), whose age cannot be known.
u is applied the moment it arrives and held (ZOH).  Watchdog: no valid command for
``command_timeout`` samples and the plant applies ``safe_command`` (zero or hold) until
commands return.  In lockstep the plant waits for the controller_state of sample k before
stepping.
"""
import json
import math
import uuid

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage

from nftsmc_core.plants import load_plant
from nftsmc_core.sim import rk4_zoh
from nftsmc_ros import interface as io
from nftsmc_ros.loss import InjectedLoss
from nftsmc_ros.node_main import run_node
from nftsmc_ros.parameters import LiveParameters, SafeParameterService
from nftsmc_ros.sampling import decoded
from nftsmc_ros.timing import PlantTiming

RESEND_AFTER = 0.5   # s of steady time without the awaited command before re-sending a sample


class PlantNode(Node):
    def __init__(self, **node_options):
        super().__init__('plant', start_parameter_services=False, **node_options)
        self.parameter_service = SafeParameterService(self)
        self.exit_status = None    # set when the run of `duration` is done (see node_main)
        self.params = LiveParameters(self, 'plant')
        p = self.params.values
        self.qos = io.node_qos(p)
        self.loss = InjectedLoss.following(self.params)
        self.model = load_plant(p['model'])
        self.rate_hz = p['rate_hz']
        self.period = 1.0 / self.rate_hz
        self.lockstep = p['mode'] == 'lockstep'
        self.x = tuple(float(v) for v in self.model.x0)
        self.u = 0.0
        self.k = 0                 # lockstep sample index
        self.t = 0.0               # model time of self.x
        self.start_ns = None       # realtime: the ROS time of t = 0
        self.run_id = uuid.uuid4().hex[:12]
        publisher_qos = io.node_qos(p, publisher=True)
        self.state_pub = self.create_publisher(io.Vector3Stamped, io.STATE, publisher_qos)
        self.disturbance_pub = self.create_publisher(io.Vector3Stamped, io.DISTURBANCE,
                                                     publisher_qos)
        # serialized both ways (io.encode, io.decode): no message objects per sample
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)   # never sim time
        if self.lockstep:
            self.clock_pub = self.create_publisher(ClockMessage, '/clock', self.qos)
            self.create_subscription(io.TwistStamped, io.CONTROLLER_STATE,
                                     self.on_lockstep_command, self.qos, raw=True)
            self.last_sent = None
            self.create_timer(0.01, self.lockstep_watchdog, clock=self.steady)
        else:
            if p['command_source'] == 'stamped':
                self.create_subscription(io.TwistStamped, io.CONTROLLER_STATE,
                                         self.on_stamped_command, self.qos, raw=True)
            else:
                self.create_subscription(io.Float64, io.COMMAND, self.on_command, self.qos,
                                         raw=True)
            self.create_timer(self.period, self.on_tick)
        self.timing = None
        if not self.lockstep and p['timing_stats']:
            self.timing = PlantTiming(self.rate_hz)
            if p['command_source'] == 'bare':
                self.create_subscription(io.TwistStamped, io.CONTROLLER_STATE,
                                         self.on_controller_state, self.qos, raw=True)
        self.refused = 0              # stamped commands refused: too old, foreign or garbage
        self.refusals_logged = {}     # kind of refusal -> when it was last logged
        self.started = False
        self.last_command_ns = None   # realtime: ROS time of the last valid command (the
        #                               watchdog is armed by the first one)
        self.unanswered = 0           # states published since the last valid command
        self.safe = False
        self.timeouts = 0
        self.status_pub = self.create_publisher(io.String, io.PLANT_STATUS, io.CONFIG_QOS)
        self.publish_status('running', reason='started')
        self.get_logger().info(f'{self.model.name}, {p["mode"]}, {self.rate_hz:g} Hz, '
                               f'{p["substeps"]} RK4 substeps')

    # --- realtime ---------------------------------------------------------------
    def advance_to(self, t):
        """Integrate with the held u up to model time t (substeps scaled to the span)."""
        span = t - self.t
        if span > 0.0:
            # a nominal span is one period up to the rounding of t = ns / 1e9: the allowance
            # keeps its ceiling at `substeps`, not one more
            substeps = max(1, math.ceil(self.params.values['substeps'] * span * self.rate_hz
                                        - 1e-6))
            self.x = rk4_zoh(self.model, self.t, self.x, self.u, span, substeps)
            self.t = t

    def model_time(self):
        now = self.get_clock().now().nanoseconds
        if self.start_ns is None:             # the run's first sample, stamped ``now``
            self.start_ns = now
            # a restart that no gap in the stamps shows is told by this (observer, controller)
            self.publish_status('running', reason='run starts', first_stamp=now)
        return now, (now - self.start_ns) / 1e9

    def loop_connected(self):
        """True once the run may start: enough subscribers on ``state``."""
        if not self.started:
            wanted = self.params.values['wait_for_subscribers']
            self.started = self.count_subscribers(io.STATE) >= wanted
            if self.started:
                self.get_logger().info(f'{self.count_subscribers(io.STATE)} state subscribers: '
                                       'run starts')
        return self.started

    def on_tick(self):
        if self.exit_status is not None or not self.loop_connected():
            return
        now, t = self.model_time()
        self.advance_to(t)
        safe = self.watch_commands(now, t)
        self.publish_sample(now)
        if safe is not None:
            # after the sample: the interval up to it ran on the old u, which the observer
            # integrates on this sample, and on the safe u from the next
            self.publish_status('safe', **safe)
        duration = self.params.values['duration']
        if duration and t >= duration:
            self.get_logger().info(f'realtime run of {duration:g} s done')
            summary = None
            if self.timing is not None:
                summary = self.timing.summary()
                self.get_logger().info(f'timing at the plant: {json.dumps(summary)}')
            self.publish_status('ended', t=t, timing=summary, dropped_commands=self.loss.dropped,
                                refused_commands=self.refused)
            self.exit_status = 0

    def on_controller_state(self, data):
        message = decoded(self, data, 'controller_state')
        if message is not None:
            self.timing.answered_at(message[0], self.get_clock().now().nanoseconds)

    def on_stamped_command(self, data):
        """u of the controller's controller_state, if it answers one of this plant's recent
        states.

        The stamp is the plant's own time of the state the command answers, so its age
        needs no common clock: a command for a state more than ``command_max_age`` periods
        old (re-sent after an outage), from the future or of a foreign frame is refused.
        """
        if self.exit_status is not None or self.loss.drop():
            return
        now = self.get_clock().now().nanoseconds
        try:
            stamp, frame_id, values = io.decode(data)
        except ValueError as exc:
            stamp, frame_id, values = now, None, ()
            garbled = str(exc)
        if self.timing is not None and frame_id is not None:
            self.timing.answered_at(stamp, now)
        age = (now - stamp) * self.rate_hz / 1e9
        limit = self.params.values['command_max_age']
        kind = reason = None
        if frame_id is None or len(values) != 6:
            kind, reason = 'garbled', 'that is no controller_state' + (
                f' ({garbled})' if frame_id is None else '')
        elif frame_id != io.FRAME_ID:
            kind, reason = 'frame', f'of frame {frame_id!r}'
        elif self.start_ns is None or stamp < self.start_ns:
            kind, reason = 'before', 'for a state from before this run'
        elif age < 0.0:
            kind, reason = 'future', f'stamped {-age:.0f} periods in the future'
        elif limit and age > limit:
            kind, reason = 'old', f'for a state {age:.0f} periods old (command_max_age = {limit:g})'
        if reason is not None:
            self.refused += 1
            last = self.refusals_logged.get(kind)
            if last is None or now - last >= 1e9:       # each kind at most once a second
                self.refusals_logged[kind] = now
                self.get_logger().warning(f'refusing a command {reason}; holding u = '
                                          f'{self.u:g} ({self.refused} refused so far)')
            return
        self.apply_command(values[0])

    def on_command(self, data):
        if self.exit_status is not None or self.loss.drop():
            return
        u = decoded(self, data, 'command', io.decode_command)
        if u is not None:
            self.apply_command(u)

    def apply_command(self, u):
        """Apply a command from now on (ZOH), unless it is NaN/Inf; a valid one feeds the
        watchdog and lifts the safe command."""
        if not math.isfinite(u):
            self.get_logger().warning(f'ignoring non-finite command {u}; holding '
                                      f'u = {self.u:g}', throttle_duration_sec=1.0)
            return
        if self.start_ns is not None:
            now, t = self.model_time()
            self.advance_to(t)                      # the old u acted until now
            self.last_command_ns = now
            self.unanswered = 0
            if self.safe:
                self.safe = False
                self.get_logger().info(f'commands are back at t = {t:.3f} s: safe command '
                                       'lifted', throttle_duration_sec=1.0)
                self.publish_status('running', reason='commands back', t=t,
                                    timeouts=self.timeouts)
        self.u = self.actuator(u)

    def watch_commands(self, now, t):
        """Apply the safe command once no valid command came for ``command_timeout``
        samples; returns the fields of the ``safe`` status to publish then, else None."""
        p = self.params.values
        if self.last_command_ns is None:
            return None                              # armed by the first command
        # counted in samples the plant sent, not in wall time: a stall of the plant's own
        # process is not the controller's silence
        silent = (now - self.last_command_ns) / 1e9
        if self.safe or not p['command_timeout'] or self.unanswered < p['command_timeout']:
            return None
        self.safe = True
        self.timeouts += 1
        if p['safe_command'] == 'zero':
            self.u = 0.0
        self.get_logger().warning(
            f'no command for {silent * 1e3:.1f} ms (command_timeout = '
            f'{p["command_timeout"]:g} periods) at t = {t:.3f} s: applying the safe command '
            f'{p["safe_command"]} (u = {self.u:g})', throttle_duration_sec=1.0)
        return dict(reason='no command', silent_ms=silent * 1e3, t=t,
                    safe_command=p['safe_command'], u=self.u, timeouts=self.timeouts)

    def drain(self, executor, limit=1.0):
        """Before the node goes, let every reliable reader acknowledge the last samples: a
        writer that goes first takes them along, and a recorder that lagged then missed
        the run's last state (once, on a slow host: 10000 of 10001 lockstep states)."""
        deadline = self.steady.now().nanoseconds + limit * 1e9   # in all: a stopped node
        for publisher in (self.state_pub, self.disturbance_pub, self.status_pub):  # goes in time
            left = (deadline - self.steady.now().nanoseconds) / 1e9
            if left <= 0 or not publisher.wait_for_all_acked(Duration(seconds=left)):
                return

    def publish_status(self, state, **fields):
        """plant_status, with the run id in every one: a node that joins late learns the
        run it follows from the latched last one."""
        self.status_pub.publish(io.status_message(state, run=self.run_id, **fields))

    def actuator(self, u):
        """The actuator's range: a command beyond ±u_limit is applied clipped."""
        limit = self.params.values['u_limit']
        return min(max(u, -limit), limit)

    # --- lockstep ---------------------------------------------------------------
    def sample_ns(self, k):
        return round(k * 1e9 / self.rate_hz)

    def lockstep_watchdog(self):
        """Send sample k once someone listens; re-send it if its command does not come."""
        now = self.steady.now().nanoseconds
        if self.last_sent is None:
            if not self.loop_connected():
                return
        elif now - self.last_sent < RESEND_AFTER * 1e9:
            return
        self.last_sent = now
        self.publish_lockstep_sample()

    def publish_lockstep_sample(self):
        ns = self.sample_ns(self.k)
        clock = ClockMessage()
        clock.clock.sec, clock.clock.nanosec = divmod(ns, 1_000_000_000)
        self.clock_pub.publish(clock)
        self.publish_sample(ns)

    def on_lockstep_command(self, data):
        message = decoded(self, data, 'controller_state')
        if message is None:
            return
        stamp, _, values = message
        if self.exit_status is not None or self.last_sent is None \
                or stamp != self.sample_ns(self.k) or len(values) != 6:
            return                              # not the command of the awaited sample
        controller_state = io.read_controller_state(values)
        if controller_state is None:
            self.get_logger().warning('ignoring non-finite command', throttle_duration_sec=1.0)
            return
        self.u = self.actuator(controller_state.u)
        duration = self.params.values['duration']
        if duration and self.k * self.period >= duration - 0.5 * self.period:
            self.get_logger().info(f'lockstep run of {duration:g} s done ({self.k} steps)')
            self.publish_status('ended', t=self.t)
            self.exit_status = 0
            return
        p = self.params.values
        self.x = rk4_zoh(self.model, self.k * self.period, self.x, self.u, self.period,
                         p['substeps'])
        self.k += 1
        self.t = self.k * self.period
        self.last_sent = self.steady.now().nanoseconds
        self.publish_lockstep_sample()

    # --- both -------------------------------------------------------------------
    def publish_sample(self, ns):
        self.unanswered += 1
        self.state_pub.publish(io.encode(io.STATE, ns, self.x))
        if self.timing is not None:
            self.timing.published(ns)
        d = self.model.d(self.t, self.x, self.u)
        self.disturbance_pub.publish(io.encode(io.DISTURBANCE, ns, (d, self.u, self.t)))


def main(args=None):
    return run_node(PlantNode, args)
