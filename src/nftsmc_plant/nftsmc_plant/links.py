"""When the plant may start a run: every link of the loop in place.  ROS-free: the counts DDS
gives the node's endpoints (:func:`links_of`) and its peers' ``lifecycle`` documents
(:class:`Peers`) are judged here; tested in samples without rclpy (tests/plant/test_links.py)."""
from dataclasses import dataclass, field

from nftsmc_ros.names import COMMAND, CONTROLLER_STATE, DISTURBANCE, ESTIMATE, LIFECYCLE, STATE

__all__ = ['LoopLinks', 'missing_links', 'StartGate', 'Peers', 'links_of']


class Peers:
    """Observer and controller as their latched ``lifecycle`` documents tell them.

    Attributes
    ----------
    states : dict
        {'observer', 'controller': lifecycle state}.
    links : dict
        {...: {topic: readers its writer matched}}.
    """

    def __init__(self):
        self.states, self.links = {}, {}

    def update(self, document):
        """A ``lifecycle`` document (another node's, or {}, changes nothing).

        Parameters
        ----------
        document : dict
            The document (nftsmc_ros.documents.read_lifecycle).

        Returns
        -------
        bool
            True if the controller left ``active`` with it: stopped on purpose.
        """
        kind, state = document.get('node'), document.get('state')
        if kind not in ('observer', 'controller'):
            return False
        before, self.states[kind] = self.states.get(kind), state
        self.links[kind] = document.get('links') or {}
        return kind == 'controller' and before == 'active' and state != 'active'


@dataclass
class LoopLinks:
    """What the plant knows of the loop's links when it asks whether a run may start.

    ``state_readers``, ``disturbance_readers`` and ``clock_readers`` are its own writers'
    matched readers (``clock_readers`` None: realtime, no /clock); ``command_writers`` its
    command reader's matched writers; ``estimate_writers`` the graph's writers of
    ``estimate``; ``peers`` {'observer', 'controller': lifecycle state} and ``peer_links``
    {...: {topic: readers its writer matched}} from their ``lifecycle`` documents.
    """
    wanted: int
    state_readers: int
    command_topic: str
    command_writers: int = 0
    estimate_writers: int = 0
    disturbance_readers: int = 0
    clock_readers: int | None = None
    peers: dict = field(default_factory=dict)
    peer_links: dict = field(default_factory=dict)


def links_of(node):
    """The :class:`LoopLinks` of a plant node now: its endpoints' matched counts (its
    writers' readers, its command reader's writers, the graph's estimate writers) and its
    peers.

    Parameters
    ----------
    node : nftsmc_plant.plant_node.PlantNode
        The node, configured.

    Returns
    -------
    LoopLinks
        What it knows of the loop's links.
    """
    stepping, clock = node.stepping, node.stepping.clock_pub
    return LoopLinks(
        node.params.values['wait_for_subscribers'],
        node.outputs.state.get_subscription_count(), stepping.command_topic,
        stepping.command_subscription.get_publisher_count(), node.count_publishers(ESTIMATE),
        node.outputs.disturbance.get_subscription_count(),
        None if clock is None else clock.get_subscription_count(),
        node.peers.states, node.peers.links)


def missing_links(links):
    """What the loop still lacks, one phrase a link (empty once it is closed).

    ``wanted`` (``wait_for_subscribers``) readers of ``state`` must be matched.  With two or
    more the loop must be closed as well: observer and controller active, the observer's
    estimate read by the controller, the controller's command by the plant (its own reader
    matched) and the observer; and each reader beyond those two (a recorder, a monitor)
    must read every loop topic, ``/clock`` too in lockstep, so it gets the run's first
    sample of each (a reader matched late gets at most the publisher's depth of history).
    The readers of the observer's and the controller's outputs are those their writers
    matched (``peer_links``): the graph shows a reader some time before another
    participant's writer has matched it and sends to it.

    Parameters
    ----------
    links : LoopLinks
        The counts.

    Returns
    -------
    list of str
        The phrases, in the order above.
    """
    missing = []

    def need(topic, have, count, what):
        if have < count:
            missing.append(f'{topic}: {have} of {count} readers ({what})')
    need(STATE, links.state_readers, links.wanted, 'wait_for_subscribers')
    if links.wanted < 2:
        return missing           # not the observer-and-controller loop: readers only
    for kind in ('observer', 'controller'):
        if links.peers.get(kind) != 'active':
            missing.append(f'{LIFECYCLE}: the {kind} is '
                           f'{links.peers.get(kind, "not seen")}, not active')
    extra, command = links.wanted - 2, links.command_topic
    if not links.command_writers:
        missing.append(f'{command}: the plant has no matched writer (the controller)')
    if not links.estimate_writers:
        missing.append(f'{ESTIMATE}: no writer (the observer)')
    observer, controller = (links.peer_links.get(k, {}) for k in ('observer', 'controller'))
    need(ESTIMATE, observer.get(ESTIMATE, 0), 1 + extra, 'the controller')
    need(DISTURBANCE, links.disturbance_readers, extra, 'beyond observer and controller')
    need(command, controller.get(command, 0), 2 + extra * (command != COMMAND),
         'the plant, the observer')
    if command == COMMAND:     # bare: the other readers take controller_state
        need(CONTROLLER_STATE, controller.get(CONTROLLER_STATE, 0), extra,
             'beyond observer and controller')
    if links.clock_readers is not None:         # lockstep
        need('/clock', links.clock_readers, extra, 'beyond observer and controller')
    return missing


class StartGate:
    """Open once nothing is missing; until then, what is missing is told every ``every_s``
    seconds of the (steady) times it is asked at.

    Parameters
    ----------
    every_s : float
        Seconds between two lines while it waits.
    """

    def __init__(self, every_s):
        self.every_ns = every_s * 1e9
        self.started = False
        self.waiting_since = self.told_at = None     # ns

    def check(self, missing, now_ns):
        """Asked at ``now_ns`` with what is ``missing``; (started, the line to log or None).

        Parameters
        ----------
        missing : list of str
            :func:`missing_links`.
        now_ns : int
            Steady time, in ns.

        Returns
        -------
        tuple
            (True once open, a warning line when one is due).
        """
        if self.started or not missing:
            self.started = True
            return True, None
        if self.waiting_since is None:
            self.waiting_since = self.told_at = now_ns
        elif now_ns - self.told_at >= self.every_ns:
            self.told_at = now_ns
            return False, (f'waiting {(now_ns - self.waiting_since) / 1e9:.0f} s for the '
                           'loop: ' + '; '.join(missing))
        return False, None
