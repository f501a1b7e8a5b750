"""The loop's message contract: the field mapping of the stamped topics (:data:`FIELDS`), their
wire codecs, and the std_msgs wrappers of the JSON documents (:mod:`.documents`).

The names (re-exported, part of the contract) are in :mod:`.names`, the QoS in :mod:`.qos`,
and the topics with their types and who writes and reads each in :mod:`nftsmc_ros.topics`
(docs/nodes.md's tables are generated from it and from :data:`FIELDS`).  Only std_msgs and
geometry_msgs types cross the loop, plus rosgraph_msgs/Clock on /clock in lockstep (how ROS
distributes sim time).

Every output except the bare ``command`` carries the stamp of the state sample it was computed
from.  Stamps never repeat across one plant's runs: a new run continues the clock (in lockstep
skipping one sample, so the gap marks it), so a stamp names one sample of one run.
``plant_status`` announces a run (reason ``run starts``, with ``run``, an id, and
``first_stamp``, the run's origin); in realtime observer and controller start a new run on it.
The plant applies the u of ``controller_state``, whose stamp names the state it answers so an
old one can be refused, or with ``command_source: bare`` the u of ``command``.

``config`` is transient-local, one message per node: its whole parameter set at start and on
an accepted change (``applies_from`` null), and again with the first sample computed with the
change (``applies_from`` its stamp), so a late recording (``ros2 bag record`` too) still knows
the run's scenario and an analysis places each change at the sample it took effect.
"""
from collections import namedtuple
import math

from geometry_msgs.msg import TwistStamped, Vector3Stamped
from std_msgs.msg import Float64, String

from nftsmc_core.functions import bounded

from . import cdr, documents
from .names import (COMMAND, CONFIG, CONTROLLER_STATE, DISTURBANCE, ESTIMATE, FLAG_HELD,
                    FLAG_HELD_ESTIMATE, FLAG_NO_ESTIMATE, FLAG_SATURATED, FRAME_ID, LIFECYCLE,
                    PLANT_STATUS, REFERENCE, REFERENCE_STATE, STATE)

__all__ = ['STATE', 'DISTURBANCE', 'ESTIMATE', 'COMMAND', 'CONTROLLER_STATE', 'CONFIG', 'FRAME_ID',
           'REFERENCE', 'REFERENCE_STATE',
           'FIELDS',
           'config_message', 'LIFECYCLE', 'lifecycle_message',
           'PLANT_STATUS', 'status_message', 'FLAG_SATURATED', 'FLAG_HELD',
           'FLAG_NO_ESTIMATE',
           'FLAG_HELD_ESTIMATE', 'stamp_ns',
           'set_stamp', 'pack', 'unpack', 'state_message', 'read_state', 'disturbance_message',
           'read_estimate', 'read_command', 'read_controller_state',
           'command_message', 'Estimate', 'ControllerState', 'CODECS', 'encode', 'decode',
           'encode_command', 'decode_command', 'estimate_values', 'controller_state_values']

def config_message(node, values, applies_from=None):
    """:func:`~nftsmc_ros.documents.config_document` as a std_msgs/String.

    Parameters
    ----------
    node : str
        The node's kind.
    values : mapping
        {name: value}.
    applies_from : int or None, optional
        The stamp of the first sample computed with them; None by default.

    Returns
    -------
    std_msgs.msg.String
        The message.
    """
    return String(data=documents.config_document(node, values, applies_from))


def lifecycle_message(node, state, transition, stamp_ns, **fields):
    """:func:`~nftsmc_ros.documents.lifecycle_document` as a std_msgs/String.

    Parameters
    ----------
    node : str
        The node's kind.
    state : str
        The state reached.
    transition : str or None
        The transition that reached it.
    stamp_ns : int
        The node's ROS time of the transition.
    **fields : dict
        ``name``, ``refused``, ``links``.

    Returns
    -------
    std_msgs.msg.String
        The message.
    """
    return String(data=documents.lifecycle_document(node, state, transition, stamp_ns,
                                                    **fields))


def status_message(state, **fields):
    """:func:`~nftsmc_ros.documents.status_document` as a std_msgs/String.

    Parameters
    ----------
    state : str
        The plant's state.
    **fields : dict
        Further entries of the document.

    Returns
    -------
    std_msgs.msg.String
        The message.
    """
    return String(data=documents.status_document(state, **fields))


def stamp_ns(msg):
    """header.stamp of a stamped message as integer nanoseconds.

    Parameters
    ----------
    msg : object
        A message with a header.

    Returns
    -------
    int
        The stamp, in nanoseconds.
    """
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def set_stamp(msg, stamp_ns):
    """Set header.stamp from integer nanoseconds and header.frame_id to :data:`FRAME_ID`.

    Parameters
    ----------
    msg : object
        A message with a header.
    stamp_ns : int
        The stamp, in nanoseconds.

    Returns
    -------
    object
        ``msg``.
    """
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    msg.header.frame_id = FRAME_ID
    return msg


# topic -> (type, the value each field carries, in order: Vector3 x, y, z or Twist linear
# x, y, z, angular x, y, z; None = unused)
FIELDS = {
    STATE: (Vector3Stamped, ('x1', 'x2', 'x3')),
    DISTURBANCE: (Vector3Stamped, ('d', 'u_held', 't_model')),
    ESTIMATE: (TwistStamped, ('d_hat_f', 'd_hat_f_dot', 'd_hat', 's_o', 'z', None)),
    CONTROLLER_STATE: (TwistStamped, ('u', 'udot', 's', 'sigma', 'w', 'flags')),
    REFERENCE_STATE: (TwistStamped, ('r', 'r_dot', 'r_ddot', 'r_dddot', 'r_ddddot',
                                     'r_level')),
}
Estimate = namedtuple('Estimate', [n for n in FIELDS[ESTIMATE][1] if n])
ControllerState = namedtuple('ControllerState', FIELDS[CONTROLLER_STATE][1])


def _fields_of(topic, values):
    """``values`` as floats in FIELDS order, the unused fields 0.0."""
    values = [float(v) for v in values]
    return values + [0.0] * (len(FIELDS[topic][1]) - len(values))


def pack(topic, stamp_ns, values, into=None):
    """The message of ``topic`` stamped ``stamp_ns`` carrying ``values`` in FIELDS order.

    Parameters
    ----------
    topic : str
        A stamped topic of :data:`FIELDS`.
    stamp_ns : int
        The stamp, in nanoseconds.
    values : sequence of float
        The values; the unused fields after them are 0.0.
    into : geometry_msgs.msg.Vector3Stamped or geometry_msgs.msg.TwistStamped, optional
        A message of the topic's type to fill instead of a new one, which saves CPU where
        message objects are published every period (docs/benchmarks.md); None by default.

    Returns
    -------
    geometry_msgs.msg.Vector3Stamped or geometry_msgs.msg.TwistStamped
        The message, with frame :data:`FRAME_ID`.
    """
    kind = FIELDS[topic][0]
    values = _fields_of(topic, values)
    msg = set_stamp(kind() if into is None else into, stamp_ns)
    if kind is Vector3Stamped:
        msg.vector.x, msg.vector.y, msg.vector.z = values
    else:
        (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z,
         msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z) = values
    return msg


def unpack(msg):
    """The values of a stamped loop message in FIELDS order.

    Parameters
    ----------
    msg : geometry_msgs.msg.Vector3Stamped or geometry_msgs.msg.TwistStamped
        The message.

    Returns
    -------
    tuple of float
        3 or 6 values.
    """
    if isinstance(msg, Vector3Stamped):
        return (msg.vector.x, msg.vector.y, msg.vector.z)
    lin, ang = msg.twist.linear, msg.twist.angular
    return (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


# --- the wire form --------------------------------------------------------------------------
# The loop nodes publish serialized CDR (``Publisher.publish(bytes)``) and subscribe raw
# (``raw=True``) in nftsmc_ros.cdr's fixed layout: one struct call each way instead of rclpy's
# message classes (docs/benchmarks.md).  Readers with message classes see the same messages.
CODECS = {topic: cdr.StampedCodec(FRAME_ID, 3 if kind is Vector3Stamped else 6)
          for topic, (kind, _) in FIELDS.items()}


def encode(topic, stamp_ns, values):
    """The serialized message of ``topic`` stamped ``stamp_ns``, frame :data:`FRAME_ID`.

    Parameters
    ----------
    topic : str
        A stamped topic of :data:`FIELDS`.
    stamp_ns : int
        The stamp, in nanoseconds.
    values : sequence of float
        The values in FIELDS order; the unused fields after them are 0.0.

    Returns
    -------
    bytes
        The serialized CDR (:meth:`~nftsmc_ros.cdr.StampedCodec.encode`).

    Raises
    ------
    ValueError
        If the codec cannot encode them (a negative stamp, say).
    """
    return CODECS[topic].encode(stamp_ns, _fields_of(topic, values))


# the loop's own layouts by size, which decode reads with one struct call
_OURS = {codec.size: codec for codec in CODECS.values()}


def decode(data):
    """(stamp ns, frame_id, values) of a serialized stamped loop message (any frame).

    Parameters
    ----------
    data : bytes
        The message (any bytes-like object).

    Returns
    -------
    stamp_ns : int
        The stamp, in nanoseconds.
    frame_id : str
        The header.frame_id.
    values : tuple of float
        3 or 6 values in FIELDS order.

    Raises
    ------
    ValueError
        If the bytes are not such a message.
    """
    ours = _OURS.get(len(data))
    if ours is not None:
        try:
            stamp_ns, values = ours.decode(data)
            return stamp_ns, FRAME_ID, values
        except ValueError:
            pass             # another frame or encapsulation of that size: read it out
    return cdr.decode_stamped(bytes(data))


def encode_command(u):
    """The serialized ``command`` (std_msgs/Float64) of u.

    Parameters
    ----------
    u : float
        The command.

    Returns
    -------
    bytes
        The serialized CDR.
    """
    return cdr.encode_float64(float(u))


def decode_command(data):
    """u of a serialized ``command``.

    Parameters
    ----------
    data : bytes
        The message (any bytes-like object).

    Returns
    -------
    float
        u.

    Raises
    ------
    ValueError
        If the bytes are not a Float64.
    """
    return cdr.decode_float64(bytes(data))


# --- the values of each topic ---------------------------------------------------------------
def state_message(stamp_ns, x, into=None):
    """The ``state`` message of ``x`` stamped ``stamp_ns`` (:func:`pack`).

    Parameters
    ----------
    stamp_ns : int
        The stamp, in nanoseconds.
    x : sequence of float
        The state (x1, x2, x3).
    into : geometry_msgs.msg.Vector3Stamped, optional
        A message to fill instead of a new one; None by default.

    Returns
    -------
    geometry_msgs.msg.Vector3Stamped
        The message.
    """
    return pack(STATE, stamp_ns, x, into)


def read_state(x, limit=math.inf):
    """(x1, x2, x3) of a state's values, or None.

    Parameters
    ----------
    x : sequence of float
        The values of a state message.
    limit : float, optional
        The bound on their magnitude; infinite by default.

    Returns
    -------
    tuple of float or None
        The state, or None if the values are not three or any is NaN/Inf or beyond ±limit.
    """
    return tuple(x) if len(x) == 3 and bounded(*x, limit=limit) else None


def disturbance_message(stamp_ns, d, u, t, into=None):
    """The true disturbance of the sample stamped ``stamp_ns``, taken at model time ``t``.

    Parameters
    ----------
    stamp_ns : int
        The stamp, in nanoseconds.
    d : float
        The true lumped d.
    u : float
        The u held at the sample.
    t : float
        The plant's model time (s since its run start).
    into : geometry_msgs.msg.Vector3Stamped, optional
        A message to fill instead of a new one (:func:`pack`); None by default.

    Returns
    -------
    geometry_msgs.msg.Vector3Stamped
        The ``disturbance`` message.
    """
    return pack(DISTURBANCE, stamp_ns, (d, u, t), into)


def estimate_values(estimate, z):
    """The ``estimate`` values of an ObserverEstimate and the observer's z, in FIELDS order.

    Parameters
    ----------
    estimate : ObserverEstimate
        The observer's estimate of the sample.
    z : float
        The observer's z.

    Returns
    -------
    tuple of float
        (d̂_f, d̂_f', d̂, s_o, z).
    """
    return (estimate.d_hat_f, estimate.d_hat_f_dot, estimate.d_hat, estimate.s_o, z)


def read_estimate(values, limit=math.inf):
    """:class:`Estimate` of an estimate's six values, or None.

    Parameters
    ----------
    values : sequence of float
        The values of an estimate message.
    limit : float, optional
        The bound on the magnitude of d̂_f and d̂_f'; infinite by default.

    Returns
    -------
    Estimate or None
        The estimate, or None if the values are not six or d̂_f or d̂_f' is NaN/Inf or beyond
        ±limit.
    """
    if len(values) != 6:
        return None
    values = tuple(values[:len(Estimate._fields)])
    return Estimate(*values) if bounded(*values[:2], limit=limit) else None


def read_command(u, limit=math.inf):
    """u of a ``command``, or None if it is NaN/Inf or beyond ±limit.

    Parameters
    ----------
    u : float
        The command's data.
    limit : float, optional
        The bound on its magnitude; infinite by default.

    Returns
    -------
    float or None
        u, or None.
    """
    return u if bounded(u, limit=limit) else None


def controller_state_values(control, flags=0):
    """The ``controller_state`` values of a ControlOutput, in FIELDS order.

    Parameters
    ----------
    control : ControlOutput
        The controller's output of the sample.
    flags : int, optional
        The sample's other FLAG_* (the estimate's), summed; 0 by default.

    Returns
    -------
    tuple
        (u, u̇, s, σ, w, flags), flags with FLAG_SATURATED and FLAG_HELD added from ``control``.
    """
    flags |= (FLAG_SATURATED if control.saturated else 0) | (FLAG_HELD if control.held else 0)
    return (control.u, control.u_dot, control.s, control.sigma, control.w, flags)


def read_controller_state(values, limit=math.inf):
    """:class:`ControllerState` of a controller_state's six values, or None.

    Parameters
    ----------
    values : sequence of float
        The values of a controller_state message.
    limit : float, optional
        The bound on the magnitude of u; infinite by default.

    Returns
    -------
    ControllerState or None
        The controller state, its flags an int (0 if not finite), or None if the values are
        not six or u is NaN/Inf or beyond ±limit.
    """
    if len(values) != 6 or not bounded(values[0], limit=limit):
        return None
    flags = int(values[5]) if math.isfinite(values[5]) else 0
    return ControllerState(*values[:5], flags)


def command_message(u, into=None):
    """The ``command`` message (std_msgs/Float64) of u.

    Parameters
    ----------
    u : float
        The command.
    into : std_msgs.msg.Float64, optional
        A message to fill instead of a new one; None by default.

    Returns
    -------
    std_msgs.msg.Float64
        The message.
    """
    msg = Float64() if into is None else into
    msg.data = float(u)
    return msg
