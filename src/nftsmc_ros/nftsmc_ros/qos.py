"""The QoS of the loop's topics, and the matched readers of a publisher (a topic published
only while something reads it)."""
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from nftsmc_core.params import defaults

__all__ = ['loop_qos', 'node_qos', 'CONFIG_QOS', 'CONFIG_READER_QOS', 'ReaderCount',
           'read_by']

DEFAULTS = defaults()


def loop_qos(mode, publisher=False, reliability=DEFAULTS['reliability'],
             depth=DEFAULTS['qos_depth']):
    """QoS of every loop topic.

    Parameters
    ----------
    mode : {'realtime', 'lockstep'}
        realtime: volatile; a subscription ``reliability`` (parameter of the same name) and
        keep-last ``depth`` (parameter ``qos_depth``; the nodes act on the freshest sample),
        a publisher reliable whatever ``reliability`` says.
        lockstep: reliable, transient-local, keep-last 100, so a reader that matches a
        little after the plant's first sample (a monitor, a recorder) still gets it.
    publisher : bool, optional
        The profile of a publisher, which keeps the last 1000 in both modes; False by default.
    reliability : {'best_effort', 'reliable'}, optional
        Realtime subscriptions only; by default the parameter's default, 'best_effort'.
    depth : int, optional
        Realtime only: the keep-last depth of a subscription; by default the parameter's,
        10.

    Returns
    -------
    rclpy.qos.QoSProfile
        The profile.

    Notes
    -----
    A publisher keeps the last 1000 (1 s at 1 kHz) in both modes, so a reader that
    falls behind for a while (a recorder at low priority, a busy monitor) gets every
    sample re-sent instead of losing it inside DDS: with only the readers' depths a
    starved reader loses samples under load (docs/recording.md).  Depth is not part of
    QoS matching; a late-joining loop node still gets at most its own depth of history.
    Reliability is, one way: a reliable reader does not match a best-effort writer.  So the
    loop's writers offer reliable always, and ``reliability`` is what each loop node asks
    of its inputs: with best_effort a node is sent each sample once (a lagging node is not
    sent its backlog again, which only costs it more), while a reliable reader beside it (a
    recorder, a monitor) still gets every sample re-sent.  best_effort is the default:
    a reliable reader's heartbeats and acknowledgements wake its node's and the writer's
    DDS event threads every sample, which at 1 kHz on two cores cost the loop most of its
    late commands (docs/benchmarks.md, "Best-effort inputs").
    """
    if mode == 'lockstep':
        return QoSProfile(depth=1000 if publisher else 100, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    policy = ReliabilityPolicy.RELIABLE if publisher else {
        'reliable': ReliabilityPolicy.RELIABLE,
        'best_effort': ReliabilityPolicy.BEST_EFFORT}[reliability]
    return QoSProfile(depth=1000 if publisher else depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=policy, durability=DurabilityPolicy.VOLATILE)


def node_qos(params, publisher=False):
    """:func:`loop_qos` of a node with schema parameters ``params``.

    Parameters
    ----------
    params : mapping
        The node's parameters; mode, reliability and qos_depth are read.
    publisher : bool, optional
        The profile of a publisher; False by default.

    Returns
    -------
    rclpy.qos.QoSProfile
        The profile.
    """
    return loop_qos(params['mode'], publisher, params['reliability'], params['qos_depth'])


class ReaderCount:
    """How many readers a publisher has matched, kept by its matched events: a topic that
    only some runs read (the bare ``command``, the truth ``disturbance``) is published
    while ``count`` is not 0, at no per-sample cost of asking DDS.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that makes the publisher.
    msg_type : type
        The message class, as for ``node.create_publisher``.
    topic : str
        The topic.
    qos : rclpy.qos.QoSProfile
        The publisher's profile.
    on_change : callable, optional
        ``on_change(count)`` after a matched event changed the count.

    Attributes
    ----------
    publisher : rclpy.publisher.Publisher
        The publisher.
    count : int
        Its readers, as of the last matched event taken (or :meth:`sync`).
    """

    def __init__(self, node, msg_type, topic, qos, on_change=lambda count: None):
        self.count = 0
        self.on_change = on_change
        self.publisher = node.create_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(matched=self._matched))

    def _matched(self, status):
        changed = status.current_count != self.count
        self.count = status.current_count
        if changed:
            self.on_change(self.count)

    def sync(self):
        """The count DDS has now, for a moment when a matched event may still wait to be
        taken (a run's first sample)."""
        self.count = self.publisher.get_subscription_count()


# latched: a late reader gets each node's last config
CONFIG_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


# a reader of every node's config: one latched message per writer, so depth > 1
CONFIG_READER_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)


def read_by(node, publisher, remote):
    """Whether the node named ``remote`` reads ``publisher``'s topic and every reader the
    graph lists there is matched: a message published then reaches it (one sent when only
    a recorder had matched would miss it).

    Parameters
    ----------
    node : rclpy.node.Node
        The node of ``publisher``, for the graph.
    publisher : rclpy.publisher.Publisher
        The writer.
    remote : str
        The reader's fully qualified node name, e.g. ``/controller``.

    Returns
    -------
    bool
        True if so.
    """
    readers = node.get_subscriptions_info_by_topic(publisher.topic_name)
    ours = any(f'{r.node_namespace.rstrip("/")}/{r.node_name}' == remote for r in readers)
    return ours and publisher.get_subscription_count() >= len(readers)
