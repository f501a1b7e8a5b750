"""Base of the observer and controller nodes: what both do with a stream of state samples."""
from nftsmc_core.plants import load_plant

from . import documents, interface, qos
from .diagnostics import Diagnostics, LoopStats
from .loss import InjectedLoss
from .managed import ManagedNode
from .sampling import REPEAT, RESTART, STALE, SampleClock

__all__ = ['SampledNode', 'admit_state', 'decoded']


def decoded(node, data, decode=interface.decode):
    """``decode(data)`` of a raw message, or None if it is garbled.

    A garbled message is counted ``garbled`` in the node's stats (what it is is not logged
    here: this runs per message).

    Parameters
    ----------
    node : SampledNode
        The node (its ``stats``).
    data : bytes
        The raw message.
    decode : callable, optional
        ``decode(data)``, raising ValueError for a garbled message;
        :func:`~nftsmc_ros.interface.decode` by default.

    Returns
    -------
    object or None
        What ``decode`` returned, or None.
    """
    try:
        return decode(data)
    except ValueError:
        node.stats.count('garbled')
        return None


def admit_state(node, clock, data):
    """The gate of a state sample into the observer or the controller.

    Parameters
    ----------
    node : SampledNode
        The node: its ``input_limit`` parameter and its ``stats``.
    clock : SampleClock
        The node's clock, which classifies the stamp.
    data : bytes
        The serialized state, a raw subscription's bytes.

    Returns
    -------
    tuple or None
        (stamp, x, kind) with kind NEW, REPEAT or RESTART, or None for a message that
        is not a state (counted ``garbled``), has non-finite values or values beyond
        ±``input_limit`` or a foreign frame (``refused``), or a stale stamp (``stale``).
    """
    message = decoded(node, data)
    if message is None:
        return None
    stamp_ns, frame_id, values = message
    x = interface.read_state(values, node.params.values['input_limit'])
    if x is None or frame_id != interface.FRAME_ID:
        node.stats.count('refused')
        return None
    kind = clock.classify(stamp_ns)
    if kind == STALE:
        node.stats.count('stale')
        return None
    return stamp_ns, x, kind



class SampledNode(ManagedNode):
    """Schema parameters, loop QoS, nominal model, sample clock, injected loss and the core.

    A managed node (:class:`~nftsmc_ros.managed.ManagedNode`): ``configure`` makes what
    follows; while inactive it takes no state; each ``activate`` starts it as a restarted
    node would, with a fresh core and clock (the controller: a clean integrator).

    ``stats`` counts the samples it handles and the faults of its inputs (``garbled``,
    ``refused``: non-finite, beyond ±input_limit or of a foreign frame, ``stale``, and the
    subclass's ``COUNTS``: the controller's ``late``), reported on ``/diagnostics`` once a
    second with the level and message of the subclass's ``assess``
    (nftsmc_ros.diagnostics).

    :meth:`on_state` is the state topic's callback: a sample is admitted
    (:func:`admit_state`), a re-sent one answered again with what the
    node published for it (``last_output``: the stamp and (publisher, message) pairs), one
    that starts a new plant run starts one here, and the rest is the subclass's
    :meth:`take_state`.

    Parameters
    ----------
    kind : {'observer', 'controller'}
        The node's name and the schema's node kind.
    core_class : callable
        ``core_class(plant, params)`` builds the nftsmc_core object (TSMObserver or
        Controller, the node ``kind`` of the same name) from the node's validated set, of
        which it takes its own part (nftsmc_core.params.Parameters.part).
    **node_options : dict
        Further keyword arguments of ``rclpy.node.Node`` (ManagedNode).

    Attributes
    ----------
    core : TSMObserver or Controller
        The core object; accepted parameter changes reach it, and the clock, from the next
        sample on.
    clock : SampleClock
        The sample clock.
    stats : LoopStats
        The counts above.
    last_output : tuple or None
        (stamp, ((publisher, message), ...)) of the last answer, or None.

    Raises
    ------
    ValueError
        With ``autostart``, if the startup parameters do not validate or the model cannot be
        loaded.
    """

    COUNTS = ()
    FAULTS = ()        # logged whenever counted
    SLIPS = ()         # logged only in a second the node does not call OK

    def __init__(self, kind, core_class, **node_options):
        self.core_class = core_class
        super().__init__(kind, **node_options)

    def configure_loop(self):
        p = self.params.values
        self.qos = qos.node_qos(p)
        self.publisher_qos = qos.node_qos(p, publisher=True)
        self.loss = InjectedLoss.following(self.params)
        self.core = self.core_class(load_plant(p['model']), p)     # its part of the set
        self.clock = SampleClock(p['mode'], p['rate_hz'], p['max_interval'],
                                 p['restart_after'], p.get('max_state_age', 0.0))
        self.params.on_change(self._apply_parameters)
        self.last_output = None    # (stamp, ((publisher, message), ...)) of the last answer
        inputs = ('garbled', 'refused', 'stale')     # what admit_state and receive count
        self.stats = LoopStats(p['rate_hz'], (*inputs, *self.COUNTS))
        self.diagnostics = Diagnostics(self, self.stats, self.assess, (*inputs, *self.FAULTS),
                                       self.diagnostic_extra, slips=self.SLIPS)
        self.plant_run = None      # id of the plant run last announced on plant_status
        if not self.clock.lockstep:     # lockstep: a new run is sample 0 again
            self.create_subscription(interface.String, interface.PLANT_STATUS, self._on_status,
                                     qos.CONFIG_QOS)

    def activate_loop(self):
        self.start_new_run()      # as a node started now: its first state is sample 0

    def _on_status(self, msg):
        status = documents.read_plant_status(msg.data, default=None)
        if status is None:
            return                 # not the plant's
        if status.get('reason') == documents.RUN_STARTS:
            self._run_starts(status.get('run'), status.get('first_stamp'))
        elif status.get('reason') == documents.RESUMED and status.get('run') == self.plant_run:
            self.resume(status.get('first_stamp'))
        elif self.plant_run is None:       # joined late: the latched status names the run
            self.plant_run = status.get('run')
        self.on_plant_status(status)

    def _run_starts(self, run, first_ns):
        """A plant run starts with the sample stamped ``first_ns``: start a new run here
        unless this is the run already followed, or a gap already started it there."""
        if not isinstance(first_ns, int) or isinstance(first_ns, bool) or run == self.plant_run:
            return
        known, self.plant_run = self.plant_run, run
        origin = self.clock.origin_ns
        if known is None or (origin is not None and
                             0 <= origin - first_ns <= self.clock.restart_after * 1e9):
            return                 # the first run seen (latched: maybe joined late), or a
        #                            gap in the stamps already started this run at (or just
        #                            after: its first samples may not have come) its start
        self.get_logger().info(f'new plant run (plant_status: run {run} starts): '
                               f'{self.get_name()} reset')
        self.start_new_run(first_ns)

    def resume(self, first_ns):
        """The plant resumes its run after a pause with the sample stamped ``first_ns``:
        model time and intervals go on as if there had been no pause (SampleClock.resume).

        Parameters
        ----------
        first_ns : int
            The stamp of the first sample after the pause (anything else is ignored).
        """
        if isinstance(first_ns, int) and not isinstance(first_ns, bool):
            moved = self.clock.resume(first_ns)
            if moved is not None:
                self.restamp(*moved)

    def restamp(self, old_ns, new_ns):
        """Hook of :meth:`resume`: what is kept by the stamp of the last sample used,
        ``old_ns``, is now known by ``new_ns``.

        Parameters
        ----------
        old_ns, new_ns : int
            The stamps, in nanoseconds.
        """

    def on_state(self, data):
        """The state topic's callback.

        A message dropped by injected loss, or not admitted, changes nothing; a re-sent sample
        is answered again with ``last_output``, if that is its; in realtime a sample later than
        ``max_state_age`` periods is counted ``late`` and skipped; one of a new plant run starts
        one here (:meth:`start_new_run`); the rest goes to :meth:`take_state`.

        Parameters
        ----------
        data : bytes
            The serialized state message (a raw subscription's bytes).
        """
        if self.loss.drop():
            return
        sample = admit_state(self, self.clock, data)
        if sample is None:
            return                                   # the outputs stay as they were
        stamp, x, kind = sample
        if kind == REPEAT:                           # re-sent: the same answer again
            if self.last_output and self.last_output[0] == stamp:
                for publisher, message in self.last_output[1]:
                    publisher.publish(message)
            return
        # late first: a sample re-sent after a long outage must not start a new run (the
        # controller's max_state_age; the observer's clock has none)
        if self.clock.max_age and not self.clock.lockstep and \
                self.clock.late(stamp, self.now_ns()):
            self.stats.count('late')
            return
        if kind == RESTART:
            self.get_logger().info(f'new plant run ({self.clock.restart_reason()}): '
                                   f'{self.kind} reset')
            self.start_new_run(keep=stamp)
        self.take_state(stamp, x)

    def take_state(self, stamp, x):
        """Hook: a state sample of this run, admitted.

        Parameters
        ----------
        stamp : int
            The sample's stamp, in nanoseconds.
        x : tuple of float
            The state (x1, x2, x3).

        Raises
        ------
        NotImplementedError
            Unless a subclass implements it.
        """
        raise NotImplementedError

    def receive(self, data, read):
        """(stamp, ``read(values, input_limit)``) of a loop message this node takes, or None.

        None if injected loss drops it, it is garbled (counted ``garbled``), or ``read`` finds
        its values non-finite or beyond ±input_limit, or it is of a foreign frame (counted
        ``refused``).

        Parameters
        ----------
        data : bytes
            The message, serialized.
        read : callable
            ``read(values, input_limit)``: the value taken, or None to refuse it
            (e.g. :func:`~nftsmc_ros.interface.read_estimate`).

        Returns
        -------
        tuple or None
            (stamp, value), or None.
        """
        if self.loss.drop():
            return None
        message = decoded(self, data)
        if message is None:
            return None
        stamp, frame_id, values = message
        value = read(values, self.params.values['input_limit'])
        if value is None or frame_id != interface.FRAME_ID:
            self.stats.count('refused')
            return None
        return stamp, value

    def on_plant_status(self, status):
        """Hook: every plant_status document (realtime).

        Parameters
        ----------
        status : dict
            The document (:func:`~nftsmc_ros.documents.read_plant_status`).
        """

    def assess(self, figures):
        """(level, message) of a second's figures (nftsmc_ros.diagnostics.Diagnostics).

        Parameters
        ----------
        figures : dict
            The window's figures (:meth:`~nftsmc_ros.diagnostics.LoopStats.window`).

        Returns
        -------
        level : bytes
            OK, WARN or ERROR of nftsmc_ros.diagnostics.
        message : str
            The status message.

        Raises
        ------
        NotImplementedError
            Unless a subclass implements it.
        """
        raise NotImplementedError

    def diagnostic_extra(self):
        """{name: value} to report beside the counts.

        Returns
        -------
        dict
            Empty here.
        """
        return {}

    def start_new_run(self, floor_ns=None, keep=None):
        """Forget the old run (subclasses clear their own state too).

        Parameters
        ----------
        floor_ns : int or None, optional
            Samples stamped before ``floor_ns`` are the old run's; None by default.
        keep : int or None, optional
            Else the stamp of the new run's first state (a subclass may keep what it already has
            of that sample); None by default.
        """
        self.clock.reset(floor_ns)
        self.stats.restart()
        self.last_output = None

    def emit(self, stamp, outputs):
        """Publish the answer to the state stamped ``stamp``, keep it for a re-sent state,
        count the sample and mark it the first computed with a change if it is.

        Parameters
        ----------
        stamp : int
            The state's stamp, in nanoseconds.
        outputs : sequence of (publisher, bytes)
            What answers it, published in this order.
        """
        for publisher, message in outputs:
            publisher.publish(message)
        self.last_output = (stamp, tuple(outputs))
        self.stats.sample(stamp)
        self.params.applied(stamp)       # the first sample computed with a change, if it is

    def _apply_parameters(self, values):
        self.core.params = values.part(self.kind)
        self.clock.max_interval = values['max_interval']
        self.clock.restart_after = values['restart_after']
        self.clock.max_age = values.get('max_state_age', 0.0)   # the controller's only
