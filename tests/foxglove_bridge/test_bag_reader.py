"""A bag of the recorder read with Foxglove's own libraries, as the Foxglove app reads one
(tests/foxglove_bridge/client/readbag.mjs under Node.js: @mcap/core's indexed reader
checking the summary and every chunk CRC, @foxglove/rosmsg2-serialization decoding every
message from its channel's schema, @foxglove/crc for the data section): it opens indexed,
every message decodes, every CRC is present and right, and one flipped byte is refused."""
import json
import pathlib
import shutil
import struct
import subprocess

import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from benchmarks.foxglove import CLIENT_DIR
from nftsmc_recorder.bag import BagWriter, reindex

from integration.harness import run_main_job


def read_with_foxglove(path):
    node = shutil.which('node')
    if node is None or not (pathlib.Path(CLIENT_DIR) / 'node_modules').is_dir():
        pytest.fail('Node.js and tests/foxglove_bridge/client/node_modules are needed '
                    '(scripts/node-client.sh installs them; scripts/test.sh calls it)')
    done = subprocess.run([node, 'readbag.mjs', str(path)], cwd=CLIENT_DIR,
                          capture_output=True, text=True, timeout=120)
    return done.returncode, json.loads(done.stdout)


def state(i):
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_000_000 + i // 1000, (i % 1000) * 10 ** 6
    msg.header.frame_id = 'nftsmc_state'
    msg.vector.x, msg.vector.y, msg.vector.z = i / 7, -i / 3, 0.5
    return serialize_message(msg)


@pytest.fixture
def bag(tmp_path):
    writer = BagWriter(tmp_path / 'run')
    writer.add_topic('/state', 'geometry_msgs/msg/Vector3Stamped')
    writer.add_topic('/config', 'std_msgs/msg/String')
    writer.write('/config', 10 ** 18, serialize_message(String(data='{"node": "plant"}')))
    for i in range(600):
        writer.write('/state', 10 ** 18 + i * 10 ** 6, state(i))
        if i % 200 == 199:
            writer.flush()                               # a chunk per flush
    writer.close()
    return tmp_path / 'run' / 'run_0.mcap'


def test_foxglove_reads_every_message_of_a_recorded_bag_and_finds_every_crc_right(bag):
    status, result = read_with_foxglove(bag)
    assert status == 0, result
    assert result['topics'] == {
        '/state': {'schemaName': 'geometry_msgs/msg/Vector3Stamped', 'encoding': 'cdr',
                   'read': 600, 'decoded': 600},
        '/config': {'schemaName': 'std_msgs/msg/String', 'encoding': 'cdr',
                    'read': 1, 'decoded': 1}}
    assert_every_crc(result)
    assert result['chunks'] >= 3


def assert_every_crc(result):
    """Every chunk, data-section and summary CRC present (a reader skips a 0) and right."""
    assert len(result['chunkCrcs']) == result['chunks'] and all(result['chunkCrcs'])
    assert result['summaryCrc'] != 0                     # checked as the reader opened it
    assert result['dataSectionCrc'] != 0
    assert result['dataSectionCrc'] == result['dataSectionCrcComputed']


def test_a_bag_rebuilt_by_reindex_reads_in_foxglove_with_every_crc(bag):
    (bag.parent / 'metadata.yaml').unlink()              # as a killed recorder leaves it
    assert reindex(bag.parent)['messages'] == 601
    status, result = read_with_foxglove(bag)
    assert status == 0, result
    assert {t: v['decoded'] for t, v in result['topics'].items()} == {'/state': 600,
                                                                      '/config': 1}
    assert_every_crc(result)


@pytest.mark.integration
def test_the_main_jobs_bag_reads_in_foxglove_every_message_decoded_every_crc_right(tmp_path):
    out, _ = run_main_job(tmp_path, '--duration', '2')
    (path,) = (out / 'bag').glob('*.mcap')
    status, result = read_with_foxglove(path)
    assert status == 0, result
    topics = result['topics']
    for topic in ('/state', '/disturbance', '/estimate', '/controller_state', '/config',
                  '/lifecycle', '/plant_status', '/diagnostics'):
        assert topics[topic]['read'] > 0, topic
    assert all(t['decoded'] == t['read'] for t in topics.values()), topics
    assert_every_crc(result)


def test_foxglove_refuses_a_copy_with_one_flipped_byte_in_a_chunk(bag, tmp_path):
    data = bytearray(bag.read_bytes())
    # the last state's x, y, z as they are in its record (its whole CDR is not searched:
    # the serializer leaves its alignment padding as it finds it)
    last = data.rfind(struct.pack('<3d', 599 / 7, -599 / 3, 0.5))
    assert last > 0, 'the last state is not in the bag'
    data[last + 5] ^= 0x01
    copy = tmp_path / 'flipped.mcap'
    copy.write_bytes(bytes(data))
    status, result = read_with_foxglove(copy)
    assert status == 1
    assert result['error'].startswith('Incorrect chunk CRC')
