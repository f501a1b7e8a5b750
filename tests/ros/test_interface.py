"""The stamped messages: a reused message filled anew equals a new one, for every topic."""
import math

from benchmarks.alloc import WAYS, measure
from nftsmc_ros import interface, qos


def test_a_reused_message_filled_anew_equals_a_new_one_for_every_topic():
    for topic, (kind, names) in interface.FIELDS.items():
        reused = kind()
        for ns, base in ((1_700_000_000_123_456_789, 1.0), (42, -7.5)):
            values = [base * (j + 1) for j in range(len(names))]
            fresh = interface.pack(topic, ns, values)
            filled = interface.pack(topic, ns, values, into=reused)
            assert filled is reused and filled == fresh, topic
            assert interface.stamp_ns(filled) == ns and interface.unpack(filled) == tuple(values)
    command = interface.Float64()
    assert interface.command_message(2.5, command) is command and command.data == 2.5


def test_bench_alloc_measures_every_way():
    per_way = measure(messages=200, repeats=2)
    assert set(per_way) == set(WAYS)
    assert all(len(v) == 2 and all(math.isfinite(x) and x > 0 for x in v)
               for v in per_way.values())


def test_the_wire_form_of_every_topic_is_the_message_rclpy_would_send():
    from rclpy.serialization import deserialize_message, serialize_message
    for topic, (kind, names) in interface.FIELDS.items():
        values = [0.5 * (j - 2) for j in range(len(names))]
        ns = 1_700_000_000_123_456_789
        sent = interface.encode(topic, ns, values[:4])        # the rest 0.0, as pack fills it
        assert deserialize_message(sent, kind) == interface.pack(topic, ns, values[:4]), topic
        assert interface.decode(serialize_message(interface.pack(topic, ns, values))) == (
            ns, interface.FRAME_ID, tuple(values)), topic
    assert deserialize_message(interface.encode_command(-1.25), interface.Float64).data == -1.25
    assert interface.decode_command(serialize_message(interface.command_message(3.5))) == 3.5


def test_loop_writers_offer_reliable_so_a_best_effort_node_leaves_a_recorder_every_sample():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy, qos_check_compatible
    from rclpy.qos import QoSCompatibility
    writer = qos.loop_qos('realtime', publisher=True, reliability='best_effort')
    reader = qos.loop_qos('realtime', reliability='best_effort', depth=1)
    assert writer.reliability == ReliabilityPolicy.RELIABLE and writer.depth == 1000
    assert reader.reliability == ReliabilityPolicy.BEST_EFFORT and reader.depth == 1
    assert writer.durability == reader.durability == DurabilityPolicy.VOLATILE
    assert qos.loop_qos('realtime').reliability == ReliabilityPolicy.BEST_EFFORT  # default
    recorder = qos.loop_qos('realtime', reliability='reliable')      # a reliable reader
    for taker in (reader, recorder):      # (a WARNING only for the system-default liveliness)
        assert qos_check_compatible(writer, taker)[0] != QoSCompatibility.ERROR
    best_effort_writer = qos.loop_qos('realtime', reliability='best_effort')
    assert qos_check_compatible(best_effort_writer, recorder)[0] == QoSCompatibility.ERROR
    assert qos.loop_qos('lockstep', reliability='best_effort').reliability \
        == ReliabilityPolicy.RELIABLE                          # lockstep waits for every one
