"""Controller node: the law chosen by parameter on state + estimate, publishes u.

Acts on state k the moment it arrives: when the observer's estimate of k has not come, it
completes the observer's step itself, from the observer's estimate of the last sample it
answered (its z, d̂_f and raw d̂), its own f, b and u of that sample, and x_k, with the
observer's parameters as the observer last published them on ``config`` (Eqs. 13-15, the
same code: docs/theory.md §6).  The estimate travels beside the state, so a sample costs two
messages in sequence, not three.  What the law tracks (a reference of the ``reference*``
parameters, setpoints from the ``reference`` topic) is
:class:`~nftsmc_controller.tracking.Tracking`'s, and while it tracks one the node publishes
``reference_state`` (r to r'''' and the level) with each answer.  Which estimate a state is
answered with, when it waits, and the realtime fallback when the observer falls silent (its
last estimate held, then none) are :class:`~nftsmc_controller.pairing.EstimatePairing`'s
rules; this node wires it to the topics.  Publishes ``controller_state`` (stamped: u, u̇, s,
σ, w, flags) and, while something reads it, ``command`` (std_msgs/Float64 u).

Realtime: a state that arrives more than ``max_state_age`` periods later than the
quickest of the run is skipped (SampleClock.late): after an outage a reliable link
re-sends what it held, and a command for a state that old would act on the past.
Faults are counted and reported on ``/diagnostics`` once a second; a fallback entered or
left is logged once.
"""

from nftsmc_core.controller import Controller
from nftsmc_ros import documents, interface, qos
from nftsmc_ros.diagnostics import LATE_LIMIT, OK, WARN
from nftsmc_ros.node_main import run_node
from nftsmc_ros.sampled_node import SampledNode

from .pairing import COMPLETED, HELD, WITHOUT, EstimatePairing, FallbackNotice
from .tracking import Tracking
from .twin import ObserverTwin

FLAGS = {HELD: interface.FLAG_HELD_ESTIMATE, WITHOUT: interface.FLAG_NO_ESTIMATE}
FALLBACKS = {HELD: 'holding its last estimate', WITHOUT: 'running without the estimate'}


class ControllerNode(SampledNode):
    COUNTS = ('dropped', 'late', 'mismatched', 'completed', 'held_estimate', 'no_estimate',
              'fallbacks')
    SLIPS = ('dropped', 'late', 'mismatched')      # normal in realtime while it answers

    def __init__(self, **node_options):
        super().__init__('controller', Controller, **node_options)

    def configure_loop(self):
        super().configure_loop()
        self.pairing = EstimatePairing(self.clock, self.stats.count)
        self.pairing.configure(self.params.values)
        self.tracking = Tracking(self.params.values)
        self.params.on_change(self.pairing.configure, self.tracking.configure)
        self.twin = ObserverTwin(self.core.plant, self.params.values['model'])
        self.notice = FallbackNotice(self.clock, self.stats.count, self.get_logger())
        self.reference_pub = self.create_publisher(interface.TwistStamped,
                                                   interface.REFERENCE_STATE, self.publisher_qos)
        self.create_subscription(interface.Float64, interface.REFERENCE, self.on_setpoint, 10)
        self.controller_state_pub = self.counted_publisher(
            interface.TwistStamped, interface.CONTROLLER_STATE, self.publisher_qos).publisher
        # bare ``command``: only while something reads it (the loop takes controller_state)
        self.command_readers = self.counted_publisher(interface.Float64, interface.COMMAND,
                                                      self.publisher_qos)
        self.command_pub = self.command_readers.publisher
        self.create_subscription(interface.Vector3Stamped, interface.STATE,
                                 self.when_active(self.on_state), self.qos, raw=True)
        self.create_subscription(interface.TwistStamped, interface.ESTIMATE,
                                 self.when_active(self.on_estimate), self.qos, raw=True)
        self.create_subscription(interface.String, interface.CONFIG, self.on_config,
                                 qos.CONFIG_READER_QOS)
        self.create_subscription(interface.String, interface.LIFECYCLE, self.on_lifecycle,
                                 qos.CONFIG_READER_QOS)

    def activate_loop(self):
        super().activate_loop()
        self.pairing.restart()       # as a controller started now

    def deactivate_loop(self):
        self.get_logger().info('inactive: answering no state (the plant applies its safe '
                               'command)')

    def on_lifecycle(self, msg):
        """An observer that is not active estimates nothing: the fallback starts at once."""
        document = documents.read_lifecycle(msg.data, default={})
        if document.get('node') == 'observer':
            self.pairing.observer_lifecycle(document['state'] == 'active')

    def restamp(self, old_ns, new_ns):
        self.pairing.restamp(old_ns, new_ns)

    def take_state(self, stamp, x):
        self.answer(self.pairing.state(stamp, x))

    def on_estimate(self, data):
        message = self.receive(data, interface.read_estimate)
        if message is not None:
            self.answer(self.pairing.estimate(*message))

    def start_new_run(self, floor_ns=None, keep=None):
        """Clear the law's integrator and the old run's samples; the new run's estimate
        stamped ``keep`` (its first sample, if it came before the state) stays."""
        super().start_new_run(floor_ns)
        self.core.reset()
        self.pairing.reset(floor_ns, keep)
        self.tracking.restart()

    def on_setpoint(self, msg):
        """A setpoint for x1 from the ``reference`` topic: applied from the next sample."""
        if not self.tracking.take(msg.data, self.params.values['input_limit']):
            self.stats.count('refused')

    def on_config(self, msg):
        line = self.twin.read_config(msg.data)
        if line is not None:
            self.get_logger().warning(line)
        self.pairing.observer_configured(self.twin.ready)

    def answer(self, answer):
        """Run the law on the pairing's :class:`~nftsmc_controller.pairing.Answer` and
        publish (None: the pairing waits)."""
        if answer is None:
            return
        stamp, x, estimate, source = answer
        t, dt = self.clock.advance(stamp)
        if source == COMPLETED:      # (the law stepped on the last sample: its f, b are known)
            estimate = self.twin.complete(estimate, *self.core.sample_model, self.core.u, t,
                                          x, dt)
            self.pairing.completed_here(stamp, *estimate)
            self.stats.count('completed')
        d_hat_f, d_hat_f_dot = (0.0, 0.0) if estimate is None else estimate[:2]
        reference = self.tracking.at(t)
        control = self.core.step(t, x, d_hat_f, d_hat_f_dot, dt, reference)
        outputs = [(self.controller_state_pub, interface.encode(  # first: the plant waits
            interface.CONTROLLER_STATE, stamp,
            interface.controller_state_values(control, FLAGS.get(source, 0))))]
        if self.command_readers.count:
            outputs.append((self.command_pub, interface.encode_command(control.u)))
        if reference is not None:
            outputs.append((self.reference_pub, interface.encode(
                interface.REFERENCE_STATE, stamp, (*reference, self.tracking.level))))
        self.emit(stamp, outputs)
        if source in FLAGS:
            self.stats.count('held_estimate' if source == HELD else 'no_estimate')
        self.notice.update(self.pairing, stamp, self.params.values['estimate_hold'])

    def assess(self, figures):
        if self.pairing.fallback is not None:
            return WARN, f'observer silent: {FALLBACKS[self.pairing.fallback]}'
        skipped = figures['dropped'] + figures['late']
        if skipped > LATE_LIMIT * max(figures['samples'] + skipped, 1):
            return WARN, f'{skipped} states skipped or overtaken in the last second'
        return OK, 'answering every state'

    def diagnostic_extra(self):
        return {'fallback': self.pairing.fallback or ''}


def main(args=None):
    return run_node(ControllerNode, args)
