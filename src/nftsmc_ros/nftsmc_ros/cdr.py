"""The CDR bytes of the loop's messages, as rmw_fastrtps serializes them (XCDR1, little-endian).

For rclpy raw subscriptions (``create_subscription(..., raw=True)`` hands the callback
``bytes``) and ``Publisher.publish(bytes)``, which publishes the bytes as they are.

Layout (offsets after the 4-byte encapsulation header; every field aligned to its size
from there, so a float64 starts at a multiple of 8)::

    00 01 00 00        encapsulation: CDR_LE, options 0 (00 00 would be big-endian CDR_BE)
    0   int32  sec     header.stamp
    4   uint32 nanosec
    8   uint32 n       length of frame_id in bytes, NUL included
    12  n bytes        frame_id (UTF-8), then NUL
        0..7 bytes     padding to the next multiple of 8
        float64 * 3    Vector3Stamped: vector.x, y, z
        float64 * 6    TwistStamped: twist.linear.x, y, z, angular.x, y, z

std_msgs/Float64 is the encapsulation header and one float64; rosgraph_msgs/Clock the header,
int32 sec and uint32 nanosec.  rmw_fastrtps leaves the
padding bytes uninitialised, so they are never checked when reading (written as zeros).
"""
from functools import lru_cache
import struct

__all__ = ['StampedCodec', 'encode_stamped', 'decode_stamped', 'encode_float64',
           'decode_float64', 'encode_clock']

CDR_LE = b'\x00\x01'           # representation identifier; the 2 option bytes are ignored
_NS = 1_000_000_000
_FLOAT64 = struct.Struct('<2s2xd')
_CLOCK = struct.Struct('<2s2xiI')
_LENGTH = struct.Struct('<I')
_KINDS = {3: 'Vector3Stamped', 6: 'TwistStamped'}


def _encapsulation_error(head):
    if head == b'\x00\x00':
        return 'big-endian CDR (CDR_BE) data; only CDR_LE is read'
    return f'encapsulation {bytes(head).hex()} is not CDR_LE (0001)'


class StampedCodec:
    """The bytes of a Vector3Stamped or TwistStamped of one frame_id.

    ``encode`` and ``decode`` are one struct call each.

    Parameters
    ----------
    frame_id : str
        The header.frame_id of every message.
    n_values : {3, 6}
        3: Vector3Stamped, 6: TwistStamped.

    Raises
    ------
    ValueError
        If ``n_values`` is neither 3 nor 6, or ``frame_id`` holds a NUL (rmw would cut the
        string there).
    """

    def __init__(self, frame_id, n_values):
        if n_values not in _KINDS:
            raise ValueError(f'n_values must be 3 or 6, not {n_values!r}')
        if '\0' in frame_id:       # rmw would cut the string at the NUL
            raise ValueError(f'frame_id {frame_id!r} holds a NUL')
        name = frame_id.encode('utf-8') + b'\0'
        self.frame_id, self.n_values = frame_id, n_values
        self._string = _LENGTH.pack(len(name)) + name
        padding = -(8 + len(self._string)) % 8
        self._struct = struct.Struct(f'<2s2xiI{len(self._string)}s{padding}x{n_values}d')
        self.size = self._struct.size

    def encode(self, stamp_ns, values):
        """The message stamped ``stamp_ns`` holding the floats ``values``.

        Parameters
        ----------
        stamp_ns : int
            The stamp, in nanoseconds >= 0.
        values : sequence of float
            The ``n_values`` values.

        Returns
        -------
        bytes
            The serialized message.

        Raises
        ------
        ValueError
            If the stamp is negative or beyond int32 seconds, or the values are of the wrong
            count or type.
        """
        if stamp_ns < 0:                 # would pack as a negative sec
            raise ValueError(f'stamp {stamp_ns} ns is negative')
        try:
            return self._struct.pack(CDR_LE, stamp_ns // _NS, stamp_ns % _NS, self._string,
                                     *values)
        except struct.error as error:     # stamp beyond int32 s, wrong count or type
            raise ValueError(f'cannot encode stamp {stamp_ns!r}, values {values!r}: '
                             f'{error}') from None

    def decode(self, data):
        """``(ns, values)`` of the message ``data``; ValueError unless it has this layout.

        Parameters
        ----------
        data : bytes
            A serialized message (any bytes-like object).

        Returns
        -------
        stamp_ns : int
            The stamp, in nanoseconds.
        values : tuple of float
            The ``n_values`` values.

        Raises
        ------
        ValueError
            If ``data`` is of another size, encapsulation (CDR_BE, say) or frame_id.
        """
        if len(data) != self.size:
            if len(data) >= 2 and data[:2] != CDR_LE:   # the more telling reason
                raise ValueError(_encapsulation_error(data[:2]))
            raise ValueError(f'{len(data)} bytes, a {_KINDS[self.n_values]} with frame_id '
                             f'{self.frame_id!r} has {self.size}')
        fields = self._struct.unpack(data)
        if fields[0] != CDR_LE:
            raise ValueError(_encapsulation_error(fields[0]))
        if fields[3] != self._string:
            raise ValueError(f'frame_id is not {self.frame_id!r}')
        return fields[1] * _NS + fields[2], fields[4:]


@lru_cache(maxsize=64)             # one codec per frame_id and type met, bounded for garbage
def _codec(frame_id, n_values):
    return StampedCodec(frame_id, n_values)


def encode_stamped(stamp_ns, frame_id, values):
    """A Vector3Stamped (3 values) or TwistStamped (6) stamped ``stamp_ns`` nanoseconds.

    Parameters
    ----------
    stamp_ns : int
        The stamp, in nanoseconds >= 0.
    frame_id : str
        The header.frame_id.
    values : sequence of float
        3 or 6 values: their number selects the type.

    Returns
    -------
    bytes
        The serialized message.

    Raises
    ------
    ValueError
        As :meth:`StampedCodec.encode` and :class:`StampedCodec` do.
    """
    return _codec(frame_id, len(values)).encode(stamp_ns, values)


def decode_stamped(data):
    """``(ns, frame_id, values)`` of a Vector3Stamped or TwistStamped, told by the length.

    Parameters
    ----------
    data : bytes
        A serialized message (any bytes-like object).

    Returns
    -------
    stamp_ns : int
        The stamp, in nanoseconds.
    frame_id : str
        The header.frame_id.
    values : tuple of float
        3 (Vector3Stamped) or 6 (TwistStamped) values.

    Raises
    ------
    ValueError
        If ``data`` is too short, not CDR_LE, has no NUL-ended UTF-8 frame_id, or leaves
        neither 24 nor 48 bytes for the values.
    """
    if len(data) < 16:
        raise ValueError(f'{len(data)} bytes are too few for a stamped message')
    if data[:2] != CDR_LE:
        raise ValueError(_encapsulation_error(data[:2]))
    (n,) = _LENGTH.unpack_from(data, 12)
    if not 1 <= n <= len(data) - 16 or data[15 + n] != 0:
        raise ValueError(f'frame_id length {n} is not that of a NUL-ended string in '
                         f'{len(data)} bytes')
    try:
        frame_id = bytes(data[16:15 + n]).decode('utf-8')
    except UnicodeDecodeError as error:
        raise ValueError(f'frame_id is not UTF-8: {error}') from None
    rest = len(data) - 4 - (12 + n + 7) // 8 * 8      # bytes left for the float64s
    if rest not in (24, 48):
        raise ValueError(f'{len(data)} bytes with a frame_id of {n - 1} bytes leave {rest} '
                         'for the values; 24 (Vector3Stamped) or 48 (TwistStamped) expected')
    stamp_ns, values = _codec(frame_id, rest // 8).decode(data)
    return stamp_ns, frame_id, values


def encode_float64(value):
    """A std_msgs/Float64 holding ``value``.

    Parameters
    ----------
    value : float
        The data.

    Returns
    -------
    bytes
        The serialized message.

    Raises
    ------
    ValueError
        If ``value`` cannot be packed as a float64.
    """
    try:
        return _FLOAT64.pack(CDR_LE, value)
    except struct.error as error:
        raise ValueError(f'cannot encode {value!r} as float64: {error}') from None


def decode_float64(data):
    """The value of the std_msgs/Float64 ``data``.

    Parameters
    ----------
    data : bytes
        A serialized message (any bytes-like object).

    Returns
    -------
    float
        Its data.

    Raises
    ------
    ValueError
        If ``data`` is not the size of a Float64 or not CDR_LE.
    """
    if len(data) != _FLOAT64.size:
        raise ValueError(f'{len(data)} bytes, a Float64 has {_FLOAT64.size}')
    head, value = _FLOAT64.unpack(data)
    if head != CDR_LE:
        raise ValueError(_encapsulation_error(head))
    return value


def encode_clock(stamp_ns):
    """A rosgraph_msgs/Clock at ``stamp_ns`` nanoseconds (>= 0).

    Parameters
    ----------
    stamp_ns : int
        The time, in nanoseconds >= 0.

    Returns
    -------
    bytes
        The serialized message.

    Raises
    ------
    ValueError
        If the stamp is negative or cannot be packed (not an int, or seconds beyond
        int32).
    """
    if stamp_ns < 0:                  # would pack as a negative sec, as StampedCodec refuses
        raise ValueError(f'clock {stamp_ns} ns is negative')
    try:
        return _CLOCK.pack(CDR_LE, stamp_ns // _NS, stamp_ns % _NS)
    except struct.error as error:
        raise ValueError(f'cannot encode clock {stamp_ns!r}: {error}') from None
