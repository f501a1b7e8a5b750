"""nftsmc_ros.cdr against rclpy's own serialization (rmw_fastrtps); no node is started."""
import struct

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist, TwistStamped, Vector3, Vector3Stamped
from hypothesis import given, settings, strategies as st
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64, Header

from nftsmc_ros import cdr

NS = 1_000_000_000
stamps = st.builds(lambda sec, nanosec: sec * NS + nanosec,
                   st.integers(0, 2**31 - 1), st.integers(0, NS - 1))
frame_ids = st.text(st.characters(min_codepoint=1, max_codepoint=127), max_size=40)
doubles = st.floats(allow_nan=True, allow_infinity=True)
value_lists = st.sampled_from([3, 6]).flatmap(lambda n: st.lists(doubles, min_size=n, max_size=n))
SETTINGS = settings(max_examples=300, deadline=None)   # the first call loads typesupport


def bits(values):
    """The bytes of the float64s: equal only if bit-exact (every NaN payload too)."""
    return struct.pack(f'<{len(values)}d', *values)


def message(ns, frame_id, values):
    header = Header(stamp=Time(sec=ns // NS, nanosec=ns % NS), frame_id=frame_id)
    vectors = [Vector3(x=x, y=y, z=z) for x, y, z in zip(*[iter(values)] * 3)]
    if len(vectors) == 1:
        return Vector3Stamped(header=header, vector=vectors[0])
    return TwistStamped(header=header, twist=Twist(linear=vectors[0], angular=vectors[1]))


def fields(msg):
    vectors = [msg.vector] if isinstance(msg, Vector3Stamped) else [msg.twist.linear,
                                                                     msg.twist.angular]
    stamp = msg.header.stamp
    return (stamp.sec * NS + stamp.nanosec, msg.header.frame_id,
            bits([c for v in vectors for c in (v.x, v.y, v.z)]))


def without_padding(data):
    """``data`` without the padding after frame_id, which rmw_fastrtps leaves uninitialised."""
    end = 16 + struct.unpack_from('<I', data, 12)[0]
    return data[:end] + data[4 + (end - 4 + 7) // 8 * 8:]


@SETTINGS
@given(stamps, frame_ids, value_lists)
def test_stamped_round_trip_is_bit_exact(ns, frame_id, values):
    data = cdr.encode_stamped(ns, frame_id, values)
    ns2, frame_id2, values2 = cdr.decode_stamped(data)
    assert (ns2, frame_id2, bits(values2)) == (ns, frame_id, bits(values))
    codec = cdr.StampedCodec(frame_id, len(values))
    assert codec.encode(ns, values) == data and len(data) == codec.size
    ns3, values3 = codec.decode(data)
    assert (ns3, bits(values3)) == (ns, bits(values))


@SETTINGS
@given(stamps, frame_ids, value_lists)
def test_stamped_bytes_are_those_of_rclpy(ns, frame_id, values):
    msg = message(ns, frame_id, values)
    data, theirs = cdr.encode_stamped(ns, frame_id, values), serialize_message(msg)
    assert len(data) == len(theirs) and without_padding(data) == without_padding(theirs)
    assert fields(deserialize_message(data, type(msg))) == fields(msg)
    ns2, frame_id2, values2 = cdr.decode_stamped(theirs)
    assert (ns2, frame_id2, bits(values2)) == fields(msg)


@pytest.mark.parametrize('n_values', [3, 6])
def test_every_frame_id_length_and_padding_matches_rclpy(n_values):
    paddings = set()
    for length in range(41):
        frame_id, values = 'f' * length, [float(j + 1) for j in range(n_values)]
        data = cdr.encode_stamped(1_700_000_000_123_456_789, frame_id, values)
        theirs = serialize_message(message(1_700_000_000_123_456_789, frame_id, values))
        assert without_padding(data) == without_padding(theirs), length
        assert cdr.decode_stamped(theirs) == (1_700_000_000_123_456_789, frame_id, tuple(values))
        paddings.add(len(data) - len(without_padding(data)))
    assert paddings == set(range(8))


@SETTINGS
@given(doubles)
def test_float64_round_trip_and_bytes_of_rclpy(value):
    data = cdr.encode_float64(value)
    assert data == serialize_message(Float64(data=value))
    assert bits([cdr.decode_float64(data)]) == bits([value])
    assert bits([deserialize_message(data, Float64).data]) == bits([value])


@pytest.mark.parametrize('n_values', [3, 6])
def test_truncated_data_is_refused(n_values):
    codec = cdr.StampedCodec('base_link', n_values)
    data = codec.encode(5 * NS + 7, [0.5] * n_values)
    for end in range(len(data)):
        with pytest.raises(ValueError):
            codec.decode(data[:end])
        if (n_values, end) != (6, len(data) - 24):   # that prefix is a whole Vector3Stamped
            with pytest.raises(ValueError):
                cdr.decode_stamped(data[:end])
    good = cdr.encode_float64(1.0)
    for end in range(len(good)):
        with pytest.raises(ValueError, match='Float64 has 12'):
            cdr.decode_float64(good[:end])


def test_trailing_garbage_is_refused():
    codec = cdr.StampedCodec('odom', 3)
    data = codec.encode(0, [1.0, 2.0, 3.0])
    for extra in range(1, 24):                 # 24 more would make a TwistStamped
        with pytest.raises(ValueError, match='expected'):
            cdr.decode_stamped(data + b'\xff' * extra)
        with pytest.raises(ValueError, match='bytes'):
            codec.decode(data + b'\xff' * extra)
    with pytest.raises(ValueError):
        cdr.decode_float64(cdr.encode_float64(1.0) + b'\0')


def test_other_encapsulations_are_refused():
    data = cdr.encode_stamped(NS, 'map', [1.0] * 6)
    big_endian = b'\x00\x00\x00\x00' + struct.pack('>iII4s6d', 1, 0, 4, b'map\0', *[1.0] * 6)
    with pytest.raises(ValueError, match='big-endian'):
        cdr.decode_stamped(big_endian)
    with pytest.raises(ValueError, match='big-endian'):
        cdr.StampedCodec('map', 6).decode(big_endian)
    with pytest.raises(ValueError, match='big-endian'):
        cdr.StampedCodec('map', 6).decode(big_endian + b'\0')     # and of another length
    for head in (b'\x00\x03', b'\x00\x07', b'\x01\x00'):       # PL_CDR_LE, XCDR2, garbage
        with pytest.raises(ValueError, match='not CDR_LE'):
            cdr.decode_stamped(head + data[2:])
        with pytest.raises(ValueError, match='not CDR_LE'):
            cdr.decode_float64(head + cdr.encode_float64(1.0)[2:])
    with pytest.raises(ValueError, match='big-endian'):
        cdr.decode_float64(b'\x00\x00\x00\x00' + struct.pack('>d', 1.0))


def test_garbled_frame_id_is_refused():
    data = bytearray(cdr.encode_stamped(NS, 'map', [1.0] * 3))
    for length in (0, 2, 10_000):               # no NUL where it should be, or too long
        garbled = data[:12] + struct.pack('<I', length) + data[16:]
        with pytest.raises(ValueError, match='frame_id length'):
            cdr.decode_stamped(bytes(garbled))
    with pytest.raises(ValueError, match='UTF-8'):
        cdr.decode_stamped(bytes(data[:16] + b'\xff' + data[17:]))
    with pytest.raises(ValueError, match="frame_id is not 'pam'"):
        cdr.StampedCodec('pam', 3).decode(bytes(data))


def test_what_cannot_be_encoded_is_refused():
    codec = cdr.StampedCodec('map', 3)
    for ns, values in ((-1, [0.0] * 3), (2**31 * NS, [0.0] * 3), (0, [0.0] * 2),
                       (0, ['x'] * 3), (0.5, [0.0] * 3)):
        with pytest.raises(ValueError):
            codec.encode(ns, values)
    with pytest.raises(ValueError):
        cdr.encode_stamped(0, 'map', [0.0] * 4)
    with pytest.raises(ValueError, match='NUL'):
        cdr.StampedCodec('a\0b', 3)
    with pytest.raises(ValueError):
        cdr.encode_float64('1.0')


def test_a_clock_encoded_here_is_the_message_rclpy_reads():
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        msg = deserialize_message(cdr.encode_clock(ns), Clock)
        assert msg.clock.sec * 1_000_000_000 + msg.clock.nanosec == ns
    with pytest.raises(ValueError, match='cannot encode clock'):
        cdr.encode_clock(2 ** 80)
    with pytest.raises(ValueError, match='negative'):
        cdr.encode_clock(-1)
