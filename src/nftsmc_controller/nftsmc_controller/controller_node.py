"""Controller node: the law chosen by parameter on state + estimate, publishes u.

Acts on state k the moment it arrives: it completes the observer's step itself, from
the observer's estimate of the last sample it answered (its z, d̂_f and raw d̂), its own
f, b and u of that sample, and x_k, with the observer's parameters as the observer last
published them on ``config`` (Eqs. 13-15, the same code: docs/theory.md §6).  That is
the estimate the observer publishes for k, without waiting for it: the estimate travels
beside the state, so a sample costs two messages in sequence, not three.  When the
observer's own estimate of k comes, a completed one that differs is logged and counted
(``mismatched``).  It waits for the estimate of k itself on a run's first sample, when
the observer has estimated a state between that it did not answer, while z or d̂ of the
estimate it would complete from is not finite within ±input_limit, and until the
observer's parameters are known.  Older unpaired samples are dropped (realtime acts on
the freshest inputs).  Publishes ``controller_state`` (stamped: u, u̇, s, σ, w, flags)
and then ``command`` (std_msgs/Float64 u).

Realtime fallback when the observer falls silent: once the newest estimate is
``estimate_timeout`` periods older than the state, the law stops waiting and runs
on that estimate (flag 8) for ``estimate_hold`` more periods, then with d̂ ≡ 0
(flag 4), each change logged; the first estimate that pairs again ends it.
Lockstep always waits (no timing).

Realtime: a state that arrives more than ``max_state_age`` periods later than the
quickest of the run is skipped (SampleClock.late): after an outage a reliable link
re-sends what it held, and a command for a state that old would act on the past.
"""
from nftsmc_core import params as schema
from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_ros import interface as io
from nftsmc_ros.node_main import run_node
from nftsmc_ros.sampled_node import SampledNode
from nftsmc_ros.sampling import REPEAT, RESTART, admit_state

RECEIVED, COMPLETED = 'received', 'completed'   # how the estimate of a sample is had


class ControllerNode(SampledNode):
    def __init__(self, **node_options):
        super().__init__('controller', Controller, **node_options)
        self.state = None            # (stamp, x) of the newest state not yet used
        self.estimates = {}          # stamp -> Estimate, only stamps >= the last answered
        self.last_output = None      # (stamp, controller_state, command) for re-sent samples
        self.newest_estimate = None  # (stamp, Estimate) of the newest estimate received;
        #                              None until the first (the fallback is armed by it)
        self.fallback = None         # None, 'held' or 'none' (realtime, observer silent)
        self.dropped = 0             # state samples in a row overtaken while waiting
        self.late = 0                # state samples skipped as too late (max_state_age)
        # serialized both ways (io.encode, io.decode): no message objects per sample
        self.controller_state_pub = self.create_publisher(
            io.TwistStamped, io.CONTROLLER_STATE, self.publisher_qos)
        self.command_pub = self.create_publisher(io.Float64, io.COMMAND, self.publisher_qos)
        self.create_subscription(io.Vector3Stamped, io.STATE, self.on_state, self.qos, raw=True)
        self.create_subscription(io.TwistStamped, io.ESTIMATE, self.on_estimate, self.qos,
                                 raw=True)
        # the observer's parameters, to complete its step (every node publishes on config)
        self.next_estimate = None    # a TSMObserver with them, once known
        self.completed = None        # (stamp, (d̂_f, d̂_f')) of the last completed here
        self.mismatched = 0          # completed estimates that were not the observer's
        self.create_subscription(io.String, io.CONFIG, self.on_config, io.CONFIG_READER_QOS)

    def on_state(self, data):
        if self.loss.drop():
            return
        sample = admit_state(self, self.clock, data)
        if sample is None:
            return                                   # the command stays as it was
        ns, x, kind = sample
        if kind == REPEAT:
            if self.last_output and self.last_output[0] == ns:
                self.controller_state_pub.publish(self.last_output[1])
                self.command_pub.publish(self.last_output[2])
            return
        # late first: a sample re-sent after a long outage must not start a new run
        if self.clock.late(ns, self.get_clock().now().nanoseconds):
            self.late += 1
            self.get_logger().warning(
                f'skipping a state sample {self.clock.max_age:g}+ periods late '
                f'({self.late} so far): no command answers the past', throttle_duration_sec=1.0)
            return
        if kind == RESTART:
            self.get_logger().info(f'new plant run ({self.clock.restart_reason()}): '
                                   'controller reset', throttle_duration_sec=1.0)
            self.start_new_run(keep=ns)
        if self.state is not None and ns < self.state[0]:
            return                                   # overtaken by a newer sample
        if self.state is not None:
            self.dropped += 1                        # it waited for its estimate in vain
        self.state = (ns, x)
        oldest = ns if self.clock.last_ns is None else self.clock.last_ns
        self.estimates = {s: e for s, e in self.estimates.items() if s >= oldest}
        self.try_compute()

    def on_estimate(self, data):
        message = self.receive(data, 'estimate', io.read_estimate)
        if message is None:
            return
        ns, frame_id, estimate = message
        if estimate is not None and frame_id != io.FRAME_ID:
            self.get_logger().warning(f'ignoring an estimate of frame {frame_id!r}',
                                      throttle_duration_sec=1.0)
            return
        if estimate is None:
            self.get_logger().warning('ignoring a non-finite estimate (or beyond ±input_limit)',
                                      throttle_duration_sec=1.0)
            return
        if self.newest_estimate is None or ns > self.newest_estimate[0]:
            self.newest_estimate = (ns, estimate)    # the observer is alive
        self.check_completed(ns, estimate)
        if self.clock.last_ns is not None and ns <= self.clock.last_ns:
            if ns < self.clock.last_ns:
                return              # older than any sample still to answer
            self.dropped = 0        # the observer answered the sample just used: it keeps
        self.estimates[ns] = estimate   # up within a period, wait for it again from the next
        self.try_compute()

    def start_new_run(self, floor_ns=None, keep=None):
        """Clear the law's integrator and the old run's samples; the new run's estimate
        stamped ``keep`` (its first sample, if it came before the state) stays."""
        super().start_new_run(floor_ns)
        self.core.reset()
        self.state = None                        # a sample of the old run waits no more
        if floor_ns is not None:                 # every estimate of the new run so far
            self.estimates = {s: e for s, e in self.estimates.items() if s >= floor_ns}
        else:
            self.estimates = {keep: self.estimates[keep]} if keep in self.estimates else {}
        self.last_output = None
        if self.newest_estimate is not None:     # the observer was seen: stay armed,
            self.newest_estimate = (keep or floor_ns or 0, None)  # nothing of this run to hold
        self.dropped = 0

    def on_config(self, msg):
        try:
            node, values, _ = io.read_config(msg.data)
            if node != 'observer':
                return
            values = schema.validate(values, node='observer')
        except ValueError as exc:
            # (an observer of another version, say): its estimates are waited for
            self.get_logger().warning(f'ignoring a config message: {exc}',
                                      throttle_duration_sec=1.0)
            self.next_estimate = None
            return
        if values['model'] != self.params.values['model']:
            self.get_logger().warning(f"the observer runs model {values['model']!r}: waiting "
                                      'for its estimate of each sample',
                                      throttle_duration_sec=1.0)
            self.next_estimate = None
        elif self.next_estimate is None:
            self.next_estimate = TSMObserver(self.core.plant, schema.observer_params(values))
        else:
            self.next_estimate.params = schema.observer_params(values)

    def estimate_source(self, ns):
        """How the observer's estimate for the state stamped ``ns`` is had: RECEIVED (its
        estimate of ``ns`` came first), COMPLETED (its step completed here from its
        estimate of the last sample answered: see the module docstring) or None (wait)."""
        if ns in self.estimates:
            return RECEIVED
        previous = self.clock.last_ns
        if self.next_estimate is None or previous not in self.estimates or \
                self.core.sample_model is None:
            return None
        before = self.estimates[previous]
        if not io.finite(before.z, before.d_hat, limit=self.params.values['input_limit']):
            return None
        # the observer estimated a state between that this controller did not answer (it
        # lacks that sample's f, u): its estimate of ns is on its way
        if any(previous < stamp < ns for stamp in self.estimates):
            return None
        return COMPLETED

    def observer_estimate(self, source, ns, previous, t, x, dt):
        """(d̂_f, d̂_f') for the state stamped ``ns``; ``previous``: the last sample answered."""
        if source == RECEIVED:
            estimate = self.estimates[ns]
            return estimate.d_hat_f, estimate.d_hat_f_dot
        before = self.estimates[previous]
        f, b = self.core.sample_model
        self.next_estimate.resume(before.z, before.d_hat_f, before.d_hat, f, b, self.core.u)
        estimate = self.next_estimate.estimate(t, x, dt)
        self.completed = (ns, (float(estimate.d_hat_f), float(estimate.d_hat_f_dot)))
        return self.completed[1]

    def check_completed(self, ns, estimate):
        """Count an estimate completed here that differs from the observer's own: its
        inputs were not the observer's (a lost or late command, a state it did not answer,
        a change in flight)."""
        if self.completed is None or self.completed[0] != ns:
            return
        own = (estimate.d_hat_f, estimate.d_hat_f_dot)
        if any(abs(a - b) > 1e-9 * (1.0 + abs(b)) for a, b in zip(self.completed[1], own)):
            self.mismatched += 1
            self.get_logger().warning(
                'an estimate completed here differed from the observer\'s '
                f'({self.mismatched} so far)', throttle_duration_sec=1.0)

    def try_compute(self):
        if self.state is None:
            return
        ns, x = self.state
        p = self.params.values
        use_observer = p['use_observer']
        found = self.estimate_source(ns) if use_observer else None
        held = None
        source = 0 if use_observer else io.FLAG_NO_ESTIMATE
        if found is not None:
            self._fall_back(None)
            self.dropped = 0
        elif use_observer:
            newest = self.newest_estimate
            age = None if newest is None else (ns - newest[0]) * 1e-9 / self.clock.period
            # wait for this sample's estimate, unless the newest one is too old or the
            # observer lags so that estimate_timeout samples in a row went unanswered
            if self.clock.lockstep or age is None or (
                    age <= p['estimate_timeout'] and self.dropped < p['estimate_timeout']):
                return
            # (a negative age is an estimate stamped after this state: not one to hold)
            if newest[1] is not None and 0 <= age <= p['estimate_timeout'] + p['estimate_hold']:
                held, source = newest[1], io.FLAG_HELD_ESTIMATE
                self._fall_back('held', age)
            else:
                source = io.FLAG_NO_ESTIMATE
                self._fall_back('none', age)
        self.state = None      # (``dropped`` stays: a lagging observer is not waited for
        previous = self.clock.last_ns    # again until it answers within a period)
        t, dt = self.clock.advance(ns)
        if found is not None:
            d_hat_f, d_hat_f_dot = self.observer_estimate(found, ns, previous, t, x, dt)
        else:
            d_hat_f, d_hat_f_dot = (held.d_hat_f, held.d_hat_f_dot) if held else (0.0, 0.0)
        control = self.core.step(t, x, d_hat_f, d_hat_f_dot, dt)
        flags = ((io.FLAG_SATURATED if control.saturated else 0)
                 | (io.FLAG_HELD if control.held else 0) | source)
        controller_state = io.encode(io.CONTROLLER_STATE, ns,
                                     io.controller_state_values(control, flags))
        command = io.encode_command(control.u)
        self.last_output = (ns, controller_state, command)
        self.controller_state_pub.publish(controller_state)
        self.command_pub.publish(command)
        if self.params.pending:          # the first sample computed with a change
            self.params.applied(ns)


    def _fall_back(self, mode, age=None):
        """Log each change of the observer fallback (None, 'held', 'none')."""
        if mode == self.fallback:
            return
        log = self.get_logger()
        if mode is None:
            log.info('estimates are back: the law uses the observer again',
                     throttle_duration_sec=1.0)
        elif mode == 'held':
            log.warning(f'no estimate for {age:.0f} periods: the observer is silent; holding '
                        f'its last estimate (estimate_hold = '
                        f'{self.params.values["estimate_hold"]:g} periods)',
                        throttle_duration_sec=1.0)
        else:
            log.warning(f'no estimate for {age:.0f} periods: running without the estimate '
                        '(d̂ = 0) until it is back', throttle_duration_sec=1.0)
        self.fallback = mode


def main(args=None):
    return run_node(ControllerNode, args)
