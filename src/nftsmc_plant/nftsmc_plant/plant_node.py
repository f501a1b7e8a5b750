"""Plant simulator node: integrates the model (RK4 substeps, ZOH input), publishes the state.

Publishes ``state`` (x at each sample), ``disturbance`` (the true lumped d, for judging
the estimate; in realtime only while something reads it), ``plant_status`` (latched JSON:
running, safe and why, ended) and, in lockstep, ``/clock``.

How it steps is :mod:`nftsmc_plant.stepping`'s, chosen once from ``mode``: in realtime
on its timer, u applied the moment a command arrives and held, with a watchdog that
applies ``safe_command`` when commands stop; in lockstep on the command of each sample.
A run of ``duration`` ends by completing :attr:`PlantNode.run_done` (see node_main).  A
set of ``x0`` while it runs starts a new run from it (:meth:`PlantNode.new_run`).

A managed node (nftsmc_ros.managed): a run starts once observer and controller are active
and the loop is closed; deactivated, the plant pauses its run (no states) and activated
resumes it; a controller that is deactivated gets the safe command from the next sample
(realtime; docs/nodes.md).
"""
from rclpy.clock import Clock, ClockType

from nftsmc_core.plants import load_plant
from nftsmc_ros import documents, interface, qos
from nftsmc_ros.diagnostics import Diagnostics, LoopStats
from nftsmc_ros.loss import InjectedLoss
from nftsmc_ros.managed import ManagedNode
from nftsmc_ros.node_main import run_node

from .links import Peers, StartGate, links_of, missing_links
from .outputs import SampleOutputs
from .run import PlantRun
from .stepping import LockstepStepping, RealtimeStepping

WAIT_LOG = 5.0      # s between the lines that name what the loop still lacks at start


class PlantNode(ManagedNode):
    """The model's outputs and the run's end; the run (x at model time t, u held, its
    phase) is ``self.run``'s (:class:`~nftsmc_plant.run.PlantRun`), moved by
    ``self.stepping``, realtime or lockstep."""

    def __init__(self, **node_options):
        super().__init__('plant', **node_options)

    def configure_loop(self):
        p = self.params.values
        self.params.on_set(self._on_set)      # x0 set: a new run
        self.qos = qos.node_qos(p)
        self.loss = InjectedLoss.following(self.params)
        self.model = load_plant(p['model'])
        self.rate_hz = p['rate_hz']
        self.period = 1.0 / self.rate_hz
        self.run = PlantRun(self.model, p['x0'], round(1e9 / self.rate_hz))
        self.unanswered_before = 0  # the node's unanswered count when this run started
        self.publisher_qos = qos.node_qos(p, publisher=True)
        self.outputs = SampleOutputs(self, self.model, self.publisher_qos, p['mode'] == 'lockstep')
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)   # never sim time
        self.gate = StartGate(WAIT_LOG)
        self.peers = Peers()
        self.create_subscription(interface.String, interface.LIFECYCLE, self.on_lifecycle,
                                 qos.CONFIG_READER_QOS)
        stepping = LockstepStepping if p['mode'] == 'lockstep' else RealtimeStepping
        self.stats = LoopStats(self.rate_hz, stepping.COUNTS)
        self.stepping = stepping(self)
        self.diagnostics = Diagnostics(self, self.stats, self.stepping.assess,
                                       self.stepping.FAULTS, self.stepping.diagnostic_extra)
        self.status_pub = self.create_publisher(interface.String, interface.PLANT_STATUS,
                                                qos.CONFIG_QOS)
        self.publish_status('running', reason=documents.STARTED)
        self.get_logger().info(f'{self.model.name}, {p["mode"]}, {self.rate_hz:g} Hz, '
                               f'{p["substeps"]} RK4 substeps')

    def activate_loop(self):
        self.stepping.activate()

    def deactivate_loop(self):
        self.stepping.pause()

    def on_lifecycle(self, msg):
        """The lifecycle of observer and controller: the run starts when both are active; a
        controller that leaves ``active`` stopped on purpose (RealtimeStepping.stopped)."""
        if self.peers.update(documents.read_lifecycle(msg.data, default={})):
            self.stepping.controller_stopped()

    def _on_set(self, parameters):
        for parameter in parameters:
            if parameter.name == 'x0':
                self.new_run(parameter.value)

    def new_run(self, x0):
        """Start a new run from ``x0`` (``x0`` was set, to a new value or the same):
        state, model time and held u start again under a new run id; the stepping says
        so, as at a run's start, so observer and controller re-initialise.  A user retries
        a gain on the same transient this way."""
        self.run.restart(x0)
        self.unanswered_before = self.stats.total('unanswered')
        self.get_logger().info(f'x0 = {list(self.run.x)}: new run {self.run.id}')
        self.stats.restart()
        self.stepping.restart()

    @property
    def refused(self):
        """Commands refused so far (realtime, stamped: too old, foreign or garbage)."""
        return self.stepping.commands.refused

    def loop_connected(self):
        """True once the run may start (:func:`~nftsmc_plant.links.missing_links`); while
        it waits it names what is missing, every WAIT_LOG seconds."""
        if self.gate.started:
            return True
        started, line = self.gate.check(missing_links(links_of(self)),
                                        self.steady.now().nanoseconds)
        if started:
            self.outputs.disturbance_readers.sync()   # its matched events may not be taken
            self.get_logger().info(f'{self.outputs.state.get_subscription_count()} state '
                                   'subscribers, loop closed: run starts')
        elif line is not None:
            self.get_logger().warning(line)
        return started

    def publish_sample(self, stamp_ns):
        """The run's outputs of the sample stamped ``stamp_ns``, counted."""
        self.outputs.publish(self.run, stamp_ns)
        self.run.published_sample(stamp_ns)
        self.stats.sample(stamp_ns)

    def publish_status(self, state, **fields):
        """plant_status, with the run id in every one: a node that joins late learns the
        run it follows from the latched last one."""
        self.status_pub.publish(interface.status_message(state, run=self.run.id, **fields))

    def publish_event(self, event):
        """A :class:`~nftsmc_plant.run.PlantRun` event, (state, fields), if any."""
        if event is not None:
            self.publish_status(event[0], **event[1])

    def end_run(self, **fields):
        """The run of ``duration`` is done: say so on plant_status (with ``fields``, the
        states it published, by which a bag tells what its recorder lost, and those not
        answered before the next, whichever /diagnostics a lagging recorder missed), exit 0."""
        self.publish_event(self.run.end(
            unanswered=self.stats.total('unanswered') - self.unanswered_before, **fields))
        self.run_done.set_result(0)

    def drain(self, executor, limit=1.0):
        """Before the node goes, its readers acknowledge the last samples (a lagging
        recorder would miss the run's last states); ``limit`` s in all, so a stopped node
        goes in time.  Not configured (never, or cleaned up), it has no publishers."""
        if self.params.loaded:
            outputs = self.outputs
            self.wait_acked((outputs.state, outputs.disturbance, self.status_pub), limit)


def main(args=None):
    return run_node(PlantNode, args)
