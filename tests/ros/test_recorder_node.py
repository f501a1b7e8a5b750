"""The recorder node's queue, driven directly: a slow disk is a counted backlog, never a
blocked callback; a full queue drops and counts; the bag is complete at the end."""
import threading
import types

import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
import yaml

from nftsmc_recorder.recorder_node import Recorder
from nftsmc_ros import interface

from integration.harness import new_domain

STATE_TYPE = 'geometry_msgs/msg/Vector3Stamped'
GUARD = 60.0     # s a write may wait for the test before it is a deadlock


@pytest.fixture
def ros(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')   # this process only
    yield lambda *args: rclpy.init(args=['--ros-args', *args], domain_id=new_domain())
    rclpy.try_shutdown()


def publisher_info():
    """What get_publishers_info_by_topic reports of one loop publisher."""
    qos = QoSProfile(depth=10)
    qos.deadline = qos.lifespan = qos.liveliness_lease_duration = Duration(seconds=0)
    return types.SimpleNamespace(topic_type=STATE_TYPE, qos_profile=qos,
                                 topic_type_hash='RIHS01_' + '0' * 64)


def stuck_disk(recorder):
    """The bag's disk blocks every write until the returned event is set."""
    write, released = recorder.bag.write, threading.Event()

    def blocked(*args):
        assert released.wait(GUARD), 'the test never released the disk'
        write(*args)
    recorder.bag.write = blocked
    return released


def flooded_recorder(messages):
    """A Recorder on /state whose disk is stuck, after ``messages`` callbacks in a row; the
    recorder and the event that releases its disk."""
    recorder = Recorder()
    released = stuck_disk(recorder)
    recorder._subscribe('/state', [publisher_info()])
    keep = recorder.subscriptions_by_topic['/state'].callback
    raw = serialize_message(interface.state_message(1, (1.0, 2.0, 3.0)))
    for _ in range(messages):
        keep(raw)
    return recorder, released


def test_a_slow_disk_shows_as_backlog_and_the_callback_never_waits(ros, tmp_path):
    ros('-p', f'output:={tmp_path / "bag"}')
    recorder, released = flooded_recorder(500)
    # every callback returned while the disk wrote nothing
    assert recorder.received == 500 and recorder.written == 0
    released.set()
    recorder.close_bag()
    # the writer took one and waited on the disk while the other 499 queued behind it
    assert recorder.written == 500 and recorder.dropped == 0 and recorder.peak_backlog >= 499
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['message_count'] == 500
    assert int(info['custom_data']['nftsmc.recorder.peak_backlog']) == recorder.peak_backlog
    assert info['custom_data']['nftsmc.recorder.peak_backlog_age_s'] == \
        f'{recorder.peak_backlog_age:.3f}' and recorder.peak_backlog_age > 0
    recorder.destroy_node()


def test_past_max_backlog_new_messages_are_dropped_and_counted(ros, tmp_path):
    ros('-p', f'output:={tmp_path / "bag"}', '-p', 'max_backlog:=20')
    recorder, released = flooded_recorder(300)
    released.set()
    recorder.close_bag()
    assert recorder.dropped >= 300 - 20 - 1     # the queue's 20 and the one at the disk
    assert recorder.written + recorder.dropped == recorder.received == 300
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['message_count'] == recorder.written
    assert int(info['custom_data']['nftsmc.recorder.dropped']) == recorder.dropped
    recorder.destroy_node()


def test_an_existing_output_is_refused_with_a_reason(ros, tmp_path):
    (tmp_path / 'bag').mkdir()
    ros('-p', f'output:={tmp_path / "bag"}')
    with pytest.raises(ValueError, match='exists already'):
        Recorder()


@pytest.mark.parametrize('reliability, volatile', [
    ([], ReliabilityPolicy.BEST_EFFORT),
    (['-p', 'reliability:=reliable'], ReliabilityPolicy.RELIABLE)])
def test_the_loop_streams_are_taken_best_effort_unless_asked_and_other_topics_as_offered(
        ros, tmp_path, reliability, volatile):
    ros('-p', f'output:={tmp_path / "bag"}', *reliability)
    recorder = Recorder()
    recorder._subscribe('/state', [publisher_info()])
    recorder._subscribe('/diagnostics', [publisher_info()])
    latched = publisher_info()
    latched.qos_profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
    recorder._subscribe('/config', [latched])
    recorder._subscribe('/estimate', [latched])          # lockstep's streams are latched
    state, diagnostics, config, lockstep = (recorder.subscriptions_by_topic[t].qos_profile
                                            for t in ('/state', '/diagnostics', '/config',
                                                      '/estimate'))
    assert state.reliability == volatile and state.durability == DurabilityPolicy.VOLATILE
    assert diagnostics.reliability == ReliabilityPolicy.RELIABLE
    assert config.reliability == ReliabilityPolicy.RELIABLE
    assert config.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert lockstep.reliability == ReliabilityPolicy.RELIABLE
    recorder.close_bag()
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['custom_data']['nftsmc.recorder.reliability'] == recorder.reliability
    recorder.destroy_node()


def test_an_unknown_reliability_is_refused_with_a_reason(ros, tmp_path):
    ros('-p', f'output:={tmp_path / "bag"}', '-p', 'reliability:=sometimes')
    with pytest.raises(ValueError, match="reliability must be one of best_effort, reliable, "
                                         "not 'sometimes'"):
        Recorder()
    assert not (tmp_path / 'bag').exists()
