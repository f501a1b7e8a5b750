"""The JSON documents of the latched topics ``config``, ``lifecycle`` and ``plant_status``,
their readers, and the reasons a ``plant_status`` gives (constants its writers and readers
share).  ROS-free, text in and out: :mod:`nftsmc_ros.interface` wraps them in std_msgs/String."""
from collections import namedtuple
import json

__all__ = ['Config', 'config_document', 'read_config', 'LIFECYCLE_STATES',
           'lifecycle_document', 'read_lifecycle', 'PLANT_STATES', 'status_document',
           'read_plant_status', 'STARTED', 'RUN_STARTS', 'RESUMED', 'COMMANDS_BACK',
           'CONTROLLER_INACTIVE', 'NO_COMMAND']

PLANT_STATES = ('running', 'safe', 'paused', 'ended')
# plant_status reasons: the plant process up; a run's first sample; a run going on after a
# pause; commands again after the safe command; the safe command because the controller
# left ``active`` or because its commands stopped
STARTED, RUN_STARTS, RESUMED = 'started', 'run starts', 'resumed'
COMMANDS_BACK, CONTROLLER_INACTIVE, NO_COMMAND = 'commands back', 'controller inactive', \
    'no command'

Config = namedtuple('Config', 'node parameters applies_from')


def config_document(node, values, applies_from=None):
    """The ``config`` document of ``node`` with its parameter ``values``.

    Parameters
    ----------
    node : str
        The node's kind ('plant', 'observer' or 'controller').
    values : mapping
        {name: value}; tuples are sent as lists.
    applies_from : int or None, optional
        After a change, the stamp (ns) of the first sample computed with them; None by default.

    Returns
    -------
    str
        JSON ``{"node": ..., "parameters": {...}, "applies_from": ...}``.
    """
    parameters = {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
    return json.dumps({'node': node, 'parameters': parameters, 'applies_from': applies_from})


def read_config(text):
    """:class:`Config` of a ``config`` message's data.

    Parameters
    ----------
    text : str
        The message's data.

    Returns
    -------
    Config
        (node, {name: value}, applies_from: stamp ns or None).

    Raises
    ------
    ValueError
        If ``text`` is not JSON, lacks node or parameters, or has a non-integer applies_from.
    """
    document = json.loads(text)
    if not (isinstance(document, dict) and isinstance(document.get('node'), str)
            and isinstance(document.get('parameters'), dict)):
        raise ValueError('config message is not {"node": ..., "parameters": {...}}')
    stamp = document.get('applies_from')
    if stamp is not None and (not isinstance(stamp, int) or isinstance(stamp, bool)):
        raise ValueError(f'config applies_from is not a stamp in ns: {stamp!r}')
    return Config(document['node'], document['parameters'], stamp)


LIFECYCLE_STATES = ('unconfigured', 'inactive', 'active', 'finalized')


def lifecycle_document(node, state, transition, stamp_ns, name=None, refused=None,
                       links=None):
    """The ``lifecycle`` document of a loop node that has just reached ``state``.

    Parameters
    ----------
    node : str
        The node's kind ('plant', 'observer' or 'controller').
    state : str
        One of :data:`LIFECYCLE_STATES`.
    transition : str or None
        The transition that reached it ('configure', 'activate', ...), None at start.
    stamp_ns : int
        The node's ROS time of the transition: the first sample stamped after it is the
        first the transition acts on.
    name : str or None, optional
        The node's fully qualified name; None by default.
    refused : tuple or None, optional
        (transition, reason) of a transition that failed just now, the node staying in
        ``state``; None by default.
    links : dict or None, optional
        {topic: readers its writer matched} of the node's loop outputs (DDS sends only to
        matched readers, which ``count_subscribers`` does not tell); None by default.

    Returns
    -------
    str
        JSON ``{"node": ..., "name": ..., "state": ..., "transition": ..., "stamp": ...}``,
        with ``refused_transition`` and ``refused`` after a failed transition and ``links``
        where given (republished with ``transition`` null when they change).
    """
    document = {'node': node, 'name': name, 'state': state, 'transition': transition,
                'stamp': stamp_ns}
    if links is not None:
        document['links'] = links
    if refused is not None:
        document['refused_transition'], document['refused'] = refused
    return json.dumps(document)


_RAISE = object()


def read_lifecycle(text, default=_RAISE):
    """The document of a ``lifecycle`` message's data.

    Parameters
    ----------
    text : str
        The message's data.
    default : object, optional
        What to return if ``text`` is not such a document (another node's, a garbled
        one); by default ValueError is raised.

    Returns
    -------
    dict
        node, state, transition and stamp (:func:`lifecycle_document`), or ``default``.

    Raises
    ------
    ValueError
        If ``text`` is not such a document and no ``default`` was given.
    """
    document = _json_or_none(text)
    stamp = document.get('stamp') if isinstance(document, dict) else None
    if isinstance(document, dict) and isinstance(document.get('node'), str) \
            and document.get('state') in LIFECYCLE_STATES \
            and isinstance(stamp, int) and not isinstance(stamp, bool):
        return document
    return _refused('not a lifecycle document', default)


def _json_or_none(text):
    try:
        return json.loads(text)
    except ValueError:
        return None


def _refused(reason, default):
    """A reader's answer to text that is not its document: ``default``, if one was given."""
    if default is _RAISE:
        raise ValueError(reason)
    return default


def status_document(state, **fields):
    """The plant's ``plant_status`` document: JSON ``{"state": state, **fields}``.

    Parameters
    ----------
    state : {'running', 'safe', 'paused', 'ended'}
        The plant's state.
    **fields : dict
        Further entries of the document.

    Returns
    -------
    str
        The document.
    """
    return json.dumps({'state': state, **fields})


def read_plant_status(text, default=_RAISE):
    """The document of a ``plant_status`` message's data.

    Parameters
    ----------
    text : str
        The message's data.
    default : object, optional
        What to return if ``text`` is not a plant status (a foreign publisher's, a garbled
        one); by default ValueError is raised.

    Returns
    -------
    dict
        The document, its ``state`` one of :data:`PLANT_STATES`, or ``default``.

    Raises
    ------
    ValueError
        If ``text`` is not JSON or not a plant status and no ``default`` was given.
    """
    document = _json_or_none(text)
    if isinstance(document, dict) and document.get('state') in PLANT_STATES:
        return document
    return _refused('not a plant status', default)
