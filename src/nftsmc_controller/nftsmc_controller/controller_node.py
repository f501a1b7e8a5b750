"""Controller node: the law chosen by parameter on state + estimate, publishes u.

Acts on state k the moment it arrives: when the observer's estimate of k has not come, it
completes the observer's step itself, from the observer's estimate of the last sample it
answered (its z, d̂_f and raw d̂), its own f, b and u of that sample, and x_k, with the
observer's parameters as the observer last published them on ``config`` (Eqs. 13-15, the
same code: docs/theory.md §6).  The estimate travels beside the state, so a sample costs two
messages in sequence, not three.  Which estimate a state is answered with, when it waits,
and the realtime fallback when the observer falls silent (its last estimate held, then
none) are :class:`nftsmc_ros.sampling.EstimatePairing`'s rules; this node wires it to the
topics.  Publishes ``controller_state`` (stamped: u, u̇, s, σ, w, flags) and, while
something reads it, ``command`` (std_msgs/Float64 u).

Realtime: a state that arrives more than ``max_state_age`` periods later than the
quickest of the run is skipped (SampleClock.late): after an outage a reliable link
re-sends what it held, and a command for a state that old would act on the past.
Faults are counted and reported on ``/diagnostics`` once a second; a fallback entered or
left is logged once.
"""
from rclpy.event_handler import PublisherEventCallbacks

from nftsmc_core import params as schema
from nftsmc_core.controller import Controller
from nftsmc_core.observer import TSMObserver
from nftsmc_ros import interface as io
from nftsmc_ros.diagnostics import LATE_LIMIT, OK, WARN
from nftsmc_ros.node_main import run_node
from nftsmc_ros.sampled_node import SampledNode
from nftsmc_ros.sampling import (COMPLETED, HELD, REPEAT, RESTART, WITHOUT, EstimatePairing,
                                 admit_state)

FLAGS = {HELD: io.FLAG_HELD_ESTIMATE, WITHOUT: io.FLAG_NO_ESTIMATE}


class ControllerNode(SampledNode):
    COUNTS = ('dropped', 'late', 'mismatched', 'completed', 'held_estimate', 'no_estimate',
              'fallbacks')
    FAULTS = ('dropped', 'late', 'mismatched')

    def __init__(self, **node_options):
        super().__init__('controller', Controller, **node_options)
        self.pairing = EstimatePairing(self.clock, self.stats.count)
        self._configure_pairing(self.params.values)
        self.last_output = None      # (stamp, controller_state, u) for re-sent samples
        self.late = 0                # state samples skipped as too late (max_state_age)
        self.observer = None         # a TSMObserver on the observer's parameters, once known
        self.controller_state_pub = self.create_publisher(
            io.TwistStamped, io.CONTROLLER_STATE, self.publisher_qos)
        # bare ``command``: only while something reads it (the loop takes controller_state)
        self.command_readers = 0
        self.command_pub = self.create_publisher(
            io.Float64, io.COMMAND, self.publisher_qos, event_callbacks=PublisherEventCallbacks(
                matched=self._on_command_matched))
        self.create_subscription(io.Vector3Stamped, io.STATE, self.on_state, self.qos, raw=True)
        self.create_subscription(io.TwistStamped, io.ESTIMATE, self.on_estimate, self.qos,
                                 raw=True)
        self.create_subscription(io.String, io.CONFIG, self.on_config, io.CONFIG_READER_QOS)
        self.params.on_change(self._configure_pairing)
        self.fallback = None         # the pairing's fallback as last logged
        self.fallback_seen = None    # ... and as last counted
        self.fallback_logged = None  # stamp of the last line about it

    @property
    def mismatched(self):
        return self.pairing.mismatched

    @property
    def completed(self):
        return self.pairing.completed

    def _on_command_matched(self, status):
        self.command_readers = status.current_count

    def _configure_pairing(self, values):
        pairing = self.pairing
        pairing.estimate_timeout, pairing.estimate_hold = (values['estimate_timeout'],
                                                           values['estimate_hold'])
        pairing.limit, pairing.use_observer = values['input_limit'], values['use_observer']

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
                if self.command_readers:
                    self.command_pub.publish(io.encode_command(self.last_output[2]))
            return
        # late first: a sample re-sent after a long outage must not start a new run
        if not self.clock.lockstep and self.clock.max_age and \
                self.clock.late(ns, self.get_clock().now().nanoseconds):
            self.late += 1
            self.stats.count('late')
            return
        if kind == RESTART:
            self.get_logger().info(f'new plant run ({self.clock.restart_reason()}): '
                                   'controller reset')
            self.start_new_run(keep=ns)
        source = self.pairing.state(ns, x)
        if source is not None:
            self.answer(source)

    def on_estimate(self, data):
        message = self.receive(data, io.read_estimate)
        if message is None:
            return
        ns, frame_id, estimate = message
        if estimate is None or frame_id != io.FRAME_ID:
            self.stats.count('refused')      # non-finite, beyond ±input_limit or foreign
            return
        source = self.pairing.estimate(ns, estimate)
        if source is not None:
            self.answer(source)

    def start_new_run(self, floor_ns=None, keep=None):
        """Clear the law's integrator and the old run's samples; the new run's estimate
        stamped ``keep`` (its first sample, if it came before the state) stays."""
        super().start_new_run(floor_ns)
        self.core.reset()
        self.pairing.reset(floor_ns, keep)
        self.last_output = None

    def on_config(self, msg):
        try:
            node, values, _ = io.read_config(msg.data)
            if node != 'observer':
                return
            values = schema.validate(values, node='observer')
        except ValueError as exc:
            # (an observer of another version, say): its estimates are waited for
            self.get_logger().warning(f'ignoring a config message: {exc}')
            self.observer = None
        else:
            if values['model'] != self.params.values['model']:
                self.get_logger().warning(f"the observer runs model {values['model']!r}: "
                                          'waiting for its estimate of each sample')
                self.observer = None
            elif self.observer is None:
                self.observer = TSMObserver(self.core.plant, schema.observer_params(values))
            else:
                self.observer.params = schema.observer_params(values)
        self.pairing.completable = self.observer is not None

    def answer(self, source):
        """Run the law on the waiting state with the estimate ``source`` says; publish."""
        ns, x, estimate = self.pairing.take(source)
        t, dt = self.clock.advance(ns)
        if source == COMPLETED:      # (the law stepped on the last sample: its f, b are known)
            f, b = self.core.sample_model
            self.observer.resume(estimate.z, estimate.d_hat_f, estimate.d_hat, f, b, self.core.u)
            completed = self.observer.estimate(t, x, dt)
            d_hat_f, d_hat_f_dot = float(completed.d_hat_f), float(completed.d_hat_f_dot)
            self.pairing.completed = (ns, (d_hat_f, d_hat_f_dot))
            self.stats.count('completed')
        elif estimate is not None:
            d_hat_f, d_hat_f_dot = estimate.d_hat_f, estimate.d_hat_f_dot
        else:
            d_hat_f = d_hat_f_dot = 0.0
        control = self.core.step(t, x, d_hat_f, d_hat_f_dot, dt)
        flags = ((io.FLAG_SATURATED if control.saturated else 0)
                 | (io.FLAG_HELD if control.held else 0) | FLAGS.get(source, 0))
        controller_state = io.encode(io.CONTROLLER_STATE, ns,
                                     io.controller_state_values(control, flags))
        self.controller_state_pub.publish(controller_state)
        if self.command_readers:
            self.command_pub.publish(io.encode_command(control.u))
        self.last_output = (ns, controller_state, control.u)
        self.stats.sample(ns)
        if source in FLAGS:
            self.stats.count('held_estimate' if source == HELD else 'no_estimate')
        if self.params.pending:          # the first sample computed with a change
            self.params.applied(ns)
        if self.pairing.fallback != self.fallback or self.pairing.fallback != self.fallback_seen:
            self._log_fallback(ns)

    def _log_fallback(self, ns):
        """Count each change of the observer fallback (None, HELD, WITHOUT) on /diagnostics
        (``fallbacks``) and log the mode it is in, at most once a second of stamps: an
        observer that lags around estimate_timeout flaps in and out."""
        mode = self.pairing.fallback
        if mode != self.fallback_seen:
            self.fallback_seen = mode
            self.stats.count('fallbacks')
        if mode == self.fallback or (self.fallback_logged is not None
                                     and ns - self.fallback_logged < 1_000_000_000):
            return                   # told already, or within the second: told within it
        self.fallback_logged = ns
        log = self.get_logger()
        newest = self.pairing.newest
        age = (ns - newest[0]) * 1e-9 / self.clock.period if newest else float('nan')
        if mode is None:
            log.info('estimates are back: the law uses the observer again')
        elif mode == HELD:
            log.warning(f'no estimate for {age:.0f} periods: the observer is silent; holding '
                        f'its last estimate (estimate_hold = '
                        f'{self.params.values["estimate_hold"]:g} periods)')
        else:
            log.warning(f'no estimate for {age:.0f} periods: running without the estimate '
                        '(d̂ = 0) until it is back')
        self.fallback = mode

    def assess(self, figures):
        if self.pairing.fallback is not None:
            return WARN, f'observer silent: {self.pairing.fallback} estimate'
        skipped = figures['dropped'] + figures['late']
        if skipped > LATE_LIMIT * max(figures['samples'] + skipped, 1):
            return WARN, f'{skipped} states skipped or overtaken in the last second'
        return OK, 'answering every state'

    def diagnostic_extra(self):
        return {'fallback': self.pairing.fallback or ''}


def main(args=None):
    return run_node(ControllerNode, args)
