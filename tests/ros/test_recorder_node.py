"""The recorder node's queue, driven directly: a slow disk is a counted backlog, never a
blocked callback; a full queue drops and counts; the bag is complete at the end."""
import time
import types

import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
import yaml

from nftsmc_recorder.recorder_node import Recorder
from nftsmc_ros import interface as io

from integration.harness import new_domain

STATE_TYPE = 'geometry_msgs/msg/Vector3Stamped'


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


def slow_disk(recorder, seconds):
    write = recorder.bag.write

    def slow(*args):
        time.sleep(seconds)
        write(*args)
    recorder.bag.write = slow


def flooded_recorder(disk_seconds, messages):
    """A Recorder on /state with a slow disk, after ``messages`` callbacks in a row."""
    recorder = Recorder()
    slow_disk(recorder, disk_seconds)
    recorder._subscribe('/state', [publisher_info()])
    keep = recorder.subscriptions_by_topic['/state'].callback
    raw = serialize_message(io.state_message(1, (1.0, 2.0, 3.0)))
    for _ in range(messages):
        keep(raw)
    return recorder


def test_a_slow_disk_shows_as_backlog_and_the_callback_never_waits(ros, tmp_path):
    ros('-p', f'output:={tmp_path / "bag"}')
    recorder = flooded_recorder(0.002, 500)
    # 500 messages queued in far less than the 1 s the slow disk needs for them
    assert recorder.received == 500 and recorder.written < 500
    recorder.close_bag()
    assert recorder.written == 500 and recorder.dropped == 0 and recorder.peak_backlog > 50
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['message_count'] == 500
    assert int(info['custom_data']['nftsmc.recorder.peak_backlog']) == recorder.peak_backlog
    assert float(info['custom_data']['nftsmc.recorder.peak_backlog_age_s']) > 0.05
    recorder.destroy_node()


def test_past_max_backlog_new_messages_are_dropped_and_counted(ros, tmp_path):
    ros('-p', f'output:={tmp_path / "bag"}', '-p', 'max_backlog:=20')
    recorder = flooded_recorder(0.01, 300)
    recorder.close_bag()
    assert recorder.dropped > 0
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
