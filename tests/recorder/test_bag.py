"""The bag format side of recording, without ROS: rosbag2 layout and metadata, two readers,
and why the writer flushes: a SIGKILLed writer's bag is rebuilt by reindex."""
import os
import pathlib
import signal
import subprocess
import sys
import textwrap

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from nftsmc_recorder.bag import TYPESTORE, BagError, BagWriter, reindex

FLOAT64 = 'std_msgs/msg/Float64'


def float64(value):
    return TYPESTORE.serialize_cdr(TYPESTORE.types[FLOAT64](data=value), FLOAT64)


def read_both(bag):
    """[(topic, log_time, value)] from rosbags and from mcap + mcap-ros2-support."""
    with Reader(bag) as reader:
        by_rosbags = [(c.topic, t, TYPESTORE.deserialize_cdr(d, c.msgtype).data)
                      for c, t, d in reader.messages()]
    (path,) = pathlib.Path(bag).glob('*.mcap')
    with open(path, 'rb') as stream:
        by_mcap = [(channel.topic, message.log_time, decoded.data) for _, channel, message, decoded
                   in make_reader(stream, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages()]
    return by_rosbags, by_mcap


def test_layout_metadata_and_channel_metadata_are_rosbag2_s(tmp_path):
    bag = BagWriter(tmp_path / 'run')
    bag.add_topic('/command', FLOAT64)
    sent = [('/command', 10 ** 18 + i, float(i) / 3) for i in range(100)]
    for topic, t, value in sent:
        bag.write(topic, t, float64(value))
    bag.close({'note': 'x'})
    assert sorted(p.name for p in (tmp_path / 'run').iterdir()) == ['metadata.yaml',
                                                                  'run_0.mcap']
    info = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['run_0.mcap'] and info['message_count'] == 100
    assert info['custom_data'] == {'note': 'x'}
    (topic,) = info['topics_with_message_count']
    assert topic['topic_metadata']['type_description_hash'] == TYPESTORE.hash_rihs01(FLOAT64)
    by_rosbags, by_mcap = read_both(tmp_path / 'run')
    assert by_rosbags == by_mcap == sent
    with open(tmp_path / 'run' / 'run_0.mcap', 'rb') as stream:
        channel, = make_reader(stream).get_summary().channels.values()
    assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
    assert channel.metadata['topic_type_hash'] == TYPESTORE.hash_rihs01(FLOAT64)
    with pytest.raises(BagError, match='exists already'):
        BagWriter(tmp_path / 'run')


WRITER = textwrap.dedent('''
    import sys
    from nftsmc_recorder.bag import TYPESTORE, BagWriter
    from rosbags.rosbag2 import StoragePlugin, Writer
    path, flushing = sys.argv[1], sys.argv[2] == 'flush'
    data = lambda v: TYPESTORE.serialize_cdr(TYPESTORE.types['std_msgs/msg/Float64'](data=v),
                                             'std_msgs/msg/Float64')
    if flushing:
        bag = BagWriter(path)
        bag.add_topic('/command', 'std_msgs/msg/Float64')
        write, flush = (lambda t, d: bag.write('/command', t, d)), bag.flush
    else:                                   # rosbags' own writer, as it comes
        bag = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        bag.open()
        connection = bag.add_connection('/command', 'std_msgs/msg/Float64',
                                        typestore=TYPESTORE)
        write, flush = (lambda t, d: bag.write(connection, t, d)), (lambda: None)
    i = 0
    while True:                             # 8-byte commands until killed, a flush every 500
        write(10 ** 18 + i * 500_000, data(float(i)))
        i += 1
        if i % 500 == 0:
            flush()
            print(i, flush=True)            # written (and flushed, if flushing) so far
''')


def kill_writer_after(tmp_path, mode, messages):
    """Run the writer until it says it has written ``messages`` (a flush each 500), then
    SIGKILL it; the bag's path and how many it had said it had written."""
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)}
    process = subprocess.Popen([sys.executable, '-c', WRITER, str(tmp_path / mode), mode],
                               env=env, stdout=subprocess.PIPE, text=True)
    try:
        while (written := int(process.stdout.readline())) < messages:
            pass
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    return tmp_path / mode, written


def test_sigkill_of_the_flushing_writer_loses_nothing_it_had_flushed(tmp_path):
    bag, flushed = kill_writer_after(tmp_path, 'flush', 3000)
    assert not (bag / 'metadata.yaml').exists()
    kept = reindex(bag)
    assert kept['damaged']                    # the open chunk was cut off
    by_rosbags, by_mcap = read_both(bag)
    assert by_rosbags == by_mcap
    values = [v for _, _, v in by_rosbags]
    assert values == [float(i) for i in range(len(values))]     # a gapless prefix
    # everything flushed before the kill is back (what came after the last flush may be)
    assert len(values) >= flushed >= 3000
    assert list((bag).glob('*.damaged')), 'the original file is kept'


def test_rosbags_writer_as_it_comes_loses_everything_on_sigkill(tmp_path):
    """Why BagWriter flushes: the same kill leaves rosbags' own writer with nothing."""
    bag, written = kill_writer_after(tmp_path, 'plain', 3000)
    assert written >= 3000
    kept = reindex(bag)
    assert kept['messages'] == 0


def crcs(path):
    """(each chunk's uncompressed_crc, the data end's data_section_crc, the footer's
    summary_crc, the summary CRC computed as the MCAP spec defines it) of ``path``."""
    from mcap.records import Chunk, DataEnd, Footer
    from mcap.stream_reader import StreamReader
    import zlib
    with open(path, 'rb') as stream:
        records = list(StreamReader(stream, skip_magic=False, emit_chunks=True).records)
    data = pathlib.Path(path).read_bytes()
    footer = next(r for r in records if isinstance(r, Footer))
    end = len(data) - 8 - 4              # the magic, then the summary_crc field itself
    return ([r.uncompressed_crc for r in records if isinstance(r, Chunk)],
            next(r for r in records if isinstance(r, DataEnd)).data_section_crc,
            footer.summary_crc, zlib.crc32(data[footer.summary_start:end]))


def test_every_chunk_the_data_section_and_the_summary_carry_a_valid_crc(tmp_path):
    from mcap.stream_reader import StreamReader
    bag = BagWriter(tmp_path / 'run')
    bag.add_topic('/command', FLOAT64)
    for i in range(300):
        bag.write('/command', 10 ** 18 + i, float64(i / 7))
        if i % 100 == 99:
            bag.flush()                                   # a chunk per flush
    bag.close()
    path = tmp_path / 'run' / 'run_0.mcap'
    chunks, data_crc, summary_crc, summary_computed = crcs(path)
    assert len(chunks) == 3 and all(chunks) and data_crc and summary_crc == summary_computed
    with open(path, 'rb') as stream:                     # a reader that checks them all
        assert sum(1 for _ in StreamReader(stream, skip_magic=False,
                                           validate_crcs=True).records) > 300
    by_rosbags, by_mcap = read_both(tmp_path / 'run')
    assert by_rosbags == by_mcap and len(by_mcap) == 300


def test_a_flipped_byte_in_a_chunk_is_refused_and_reindex_keeps_what_is_sound(tmp_path):
    from mcap.stream_reader import CRCValidationError, StreamReader
    bag = BagWriter(tmp_path / 'run')
    bag.add_topic('/command', FLOAT64)
    values = [i / 7 for i in range(200)]
    for i, value in enumerate(values):
        bag.write('/command', 10 ** 18 + i, float64(value))
        if i == 99:
            bag.flush()
    bag.close()
    path = tmp_path / 'run' / 'run_0.mcap'
    data = bytearray(path.read_bytes())
    last = data.rfind(float64(values[-1]))               # in the second chunk's records
    data[last + 5] ^= 0x01
    path.write_bytes(bytes(data))
    with open(path, 'rb') as stream, pytest.raises(CRCValidationError, match='Chunk'):
        list(StreamReader(stream, skip_magic=False, validate_crcs=True).records)
    kept = reindex(tmp_path / 'run')                     # the first chunk, and nothing damaged
    assert kept['damaged'] and kept['messages'] == 100
    chunks, data_crc, summary_crc, summary_computed = crcs(path)
    assert chunks and all(chunks) and data_crc and summary_crc == summary_computed
    by_rosbags, by_mcap = read_both(tmp_path / 'run')
    assert [v for _, _, v in by_mcap] == values[:100] == [v for _, _, v in by_rosbags]
