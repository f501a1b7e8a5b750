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
from nftsmc_ros.sampled_node import SampledNode
from nftsmc_ros.sampling import decoded

_KEEP = 1000   # commands kept by stamp until their state is processed (1 s at 1 kHz)
# periods a command may come before its state; one stamped further ahead is for no state
# this run will have soon (a foreign writer): by then the controller has stopped waiting
# for this observer (estimate_timeout + estimate_hold periods, 60 by default)
AHEAD = 100


class ObserverNode(SampledNode):
    COUNTS = ('command_missing',)

    def __init__(self, **node_options):
        super().__init__('observer', TSMObserver, **node_options)

    def configure_loop(self):
        super().configure_loop()
        self.commands = {}          # stamp -> u_k from controller_state
        self.latest_u = 0.0
        self.waiting = []           # lockstep: (stamp, x) in order, until the previous
        #                             sample's command is known
        # serialized both ways (interface.encode, interface.decode): no message objects per sample
        self.pub = self.counted_publisher(interface.TwistStamped, interface.ESTIMATE,
                                          self.publisher_qos).publisher
        self.create_subscription(interface.Vector3Stamped, interface.STATE, self.on_state,
                                 self.qos, raw=True)
        if self.clock.lockstep or self.params.values['command_source'] == 'stamped':
            # the command of each sample, identified by its stamp
            self.create_subscription(interface.TwistStamped, interface.CONTROLLER_STATE,
                                     self.on_controller_state, self.qos, raw=True)
        else:                     # the latest command is all a bare one tells
            self.create_subscription(interface.Float64, interface.COMMAND, self.on_command,
                                     self.qos, raw=True)
        # ... unless the plant says it applies its safe command instead: on_plant_status

    def take_state(self, stamp_ns, x):
        if self.clock.lockstep:
            if self.waiting and stamp_ns <= self.waiting[-1][0]:
                return                   # re-sent while it waits already
            self.waiting.append((stamp_ns, x))
            self.process_waiting()
        else:
            self.process(stamp_ns, x)

    def process_waiting(self):
        """Lockstep: process the waiting samples, in order, while the command of the sample
        before each is known."""
        while self.waiting and (self.clock.last_ns is None or
                                self.clock.last_ns in self.commands):
            self.process(*self.waiting.pop(0))

    def on_command(self, data):
        if self.loss.drop():
            return
        u = decoded(self, data, interface.decode_command)
        if u is None:
            return
        if interface.read_command(u, self.params.values['input_limit']) is not None:
            self.latest_u = u
        else:
            self.stats.count('refused')     # non-finite or beyond ±input_limit

    def on_plant_status(self, status):
        """While the plant is safe, Eq. 14 integrates the u it applies, not the dead
        controller's last command (d̂ would be off by b·u_last when a controller returns)."""
        u = status.get('u')
        if status['state'] == 'safe' and isinstance(u, (int, float)) and math.isfinite(u):
            self.latest_u = float(u)
            self.get_logger().info(f'the plant applies its safe command: integrating u = {u:g}')

    def on_controller_state(self, data):
        message = self.receive(data, interface.read_controller_state)
        if message is None:
            return
        stamp_ns, answer = message
        newest = self.clock.last_ns
        if newest is not None and (stamp_ns < newest or
                                   stamp_ns > newest + AHEAD * self.clock.period * 1e9):
            return      # for a sample integrated already, or for none this run will have
        # the first answer to a sample counts: the controller re-sends the same one.  It may
        # come before its state does (this node lags): it waits here until that is processed
        self.commands.setdefault(stamp_ns, answer.u)
        if len(self.commands) > _KEEP:
            self.commands.pop(next(iter(self.commands)))
        if self.waiting and stamp_ns == self.clock.last_ns:
            self.process_waiting()

    def process(self, stamp_ns, x):
        previous = self.clock.last_ns
        if previous is not None:
            # the command of the sample before; if it was lost, the plant held the one
            # before it (ZOH), and so does Eq. 14 here
            u = self.commands.pop(previous, None)
            if u is None:
                self.stats.count('command_missing')
            else:
                self.latest_u = u
            self.core.update(self.latest_u)
        t, dt = self.clock.advance(stamp_ns)
        estimate = self.core.estimate(t, x, dt)
        data = interface.encode(interface.ESTIMATE, stamp_ns,
                                interface.estimate_values(estimate, self.core.z))
        self.last_output = (stamp_ns, ((self.pub, data),))
        self.pub.publish(data)
        self.stats.sample(stamp_ns)
        if self.params.pending:          # the first sample estimated with a change
            self.params.applied(stamp_ns)

    def restamp(self, old_ns, new_ns):
        if old_ns in self.commands:
            self.commands[new_ns] = self.commands.pop(old_ns)

    def start_new_run(self, floor_ns=None, keep=None):
        super().start_new_run(floor_ns)
        self.core.reset()           # z(0) = x3(0) of the new run's first sample
        # commands of the new run that came before its states stay
        self.commands = {s: u for s, u in self.commands.items()
                         if floor_ns is not None and s >= floor_ns}
        self.latest_u = 0.0
        self.waiting = []

    def assess(self, figures):
        missing = figures['command_missing']
        if missing > LATE_LIMIT * max(figures['samples'], 1):
            return WARN, f'{missing} samples integrated on the command held before (the ' \
                'controller\'s was not there in time)'
        return OK, 'estimating every state'


def main(args=None):
    return run_node(ObserverNode, args)
