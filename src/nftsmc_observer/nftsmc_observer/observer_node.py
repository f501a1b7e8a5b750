"""TSM disturbance observer node: Eqs. 13-15 on each state sample.

Subscribes to ``state`` and to the command u that Eq. 14 integrates; publishes
``estimate`` with the stamp of the state sample it was computed from.  u_k is read
from the controller's stamped ``controller_state``: in lockstep the observer waits,
for sample k, until the command of sample k-1 is known, so it reproduces the offline
simulator exactly; in realtime it takes the command of sample k-1 if it came, else
the latest u (while the plant says it applies its safe command, that u), and the
measured interval between stamps.  With ``command_source: bare`` (realtime, a
controller that publishes only ``command``) it takes the latest ``command``.  Faults are
counted and reported on ``/diagnostics`` once a second.
"""
import math

from nftsmc_core.observer import TSMObserver
from nftsmc_ros import interface
from nftsmc_ros.diagnostics import LATE_LIMIT, OK, WARN
from nftsmc_ros.node_main import run_node
from nftsmc_ros.sampled_node import SampledNode, decoded

from .pairing import CommandPairing


class ObserverNode(SampledNode):
    COUNTS = ('command_missing',)

    def __init__(self, **node_options):
        super().__init__('observer', TSMObserver, **node_options)

    def configure_loop(self):
        super().configure_loop()
        self.pairing = CommandPairing(self.clock)
        # serialized both ways (interface.encode, interface.decode): no message objects per sample
        self.pub = self.counted_publisher(interface.TwistStamped, interface.ESTIMATE,
                                          self.publisher_qos).publisher
        self.create_subscription(interface.Vector3Stamped, interface.STATE,
                                 self.when_active(self.on_state), self.qos, raw=True)
        if self.clock.lockstep or self.params.values['command_source'] == 'stamped':
            # the command of each sample, identified by its stamp
            self.create_subscription(interface.TwistStamped, interface.CONTROLLER_STATE,
                                     self.when_active(self.on_controller_state), self.qos,
                                     raw=True)
        else:                     # the latest command is all a bare one tells
            self.create_subscription(interface.Float64, interface.COMMAND, self.on_command,
                                     self.qos, raw=True)
        # ... unless the plant says it applies its safe command instead: on_plant_status

    def take_state(self, stamp_ns, x):
        self.pairing.state(stamp_ns, x)
        self.estimate_ready()

    def estimate_ready(self):
        while (sample := self.pairing.next_ready()) is not None:
            self.process(*sample)

    def on_command(self, data):
        if self.loss.drop():
            return
        u = decoded(self, data, interface.decode_command)
        if u is None:
            return
        if interface.read_command(u, self.params.values['input_limit']) is not None:
            self.pairing.latest(u)
        else:
            self.stats.count('refused')     # non-finite or beyond ±input_limit

    def on_plant_status(self, status):
        """While the plant is safe, Eq. 14 integrates the u it applies, not the dead
        controller's last command (d̂ would be off by b·u_last when a controller returns)."""
        u = status.get('u')
        if status['state'] == 'safe' and isinstance(u, (int, float)) and math.isfinite(u):
            self.pairing.latest(float(u))
            self.get_logger().info(f'the plant applies its safe command: integrating u = {u:g}')

    def on_controller_state(self, data):
        message = self.receive(data, interface.read_controller_state)
        if message is None:
            return
        stamp_ns, answer = message
        if self.pairing.command(stamp_ns, answer.u):
            self.estimate_ready()

    def process(self, stamp_ns, x):
        if self.clock.last_ns is not None:
            u, missing = self.pairing.integrated_u()
            if missing:
                self.stats.count('command_missing')
            self.core.update(u)
        t, dt = self.clock.advance(stamp_ns)
        estimate = self.core.estimate(t, x, dt)
        self.emit(stamp_ns, ((self.pub, interface.encode(
            interface.ESTIMATE, stamp_ns, interface.estimate_values(estimate, self.core.z))),))

    def restamp(self, old_ns, new_ns):
        self.pairing.restamp(old_ns, new_ns)

    def start_new_run(self, floor_ns=None, keep=None):
        super().start_new_run(floor_ns)
        self.core.reset()           # z(0) = x3(0) of the new run's first sample
        self.pairing.reset(floor_ns)

    def assess(self, figures):
        missing = figures['command_missing']
        if missing > LATE_LIMIT * max(figures['samples'], 1):
            return WARN, f'{missing} samples integrated on the command held before (the ' \
                'controller\'s was not there in time)'
        return OK, 'estimating every state'


def main(args=None):
    return run_node(ObserverNode, args)
