"""The recorder as a real process next to the loop: a complete lockstep bag read by two
readers, with a live change marked in its analysis; kill -9 and recovery.  Each test runs
in its own ROS domain."""
import os
import pathlib
import signal

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from nftsmc_analysis.recording import load_run
from nftsmc_bringup.api.parameters import ParameterTool
from nftsmc_bringup.api.processes import stop_processes
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate
from nftsmc_recorder.bag import TYPESTORE, reindex
from nftsmc_ros import documents, interface

from .harness import ModelTime, wait_for

pytestmark = pytest.mark.integration

# state, disturbance, estimate, controller_state: a regulator's (it tracks no reference)
STAMPED = tuple(topic for topic in interface.FIELDS if topic != interface.REFERENCE_STATE)


def start_recorder(loop, *ros_args, args=(), cwd=None):
    process = loop.start_node('recorder', *ros_args, args=args, cwd=cwd)
    wait_for(lambda: 'recording to' in loop.log('recorder'), 30, 'the recorder to start')
    return process


def finish(loop, recorder):
    """SIGINT the recorder (after the loop nodes) and wait until it has closed the bag."""
    stop_processes([p for p in loop.processes if p is not recorder], 5.0)
    stop_processes([recorder], 30.0)
    assert recorder.returncode == 0, loop.log('recorder')


def messages_rosbags(bag):
    """{topic: [(log_time, decoded message)]} read with rosbags."""
    found = {}
    with Reader(bag) as reader:
        for connection, log_time, data in reader.messages():
            found.setdefault(connection.topic.lstrip('/'), []).append(
                (log_time, TYPESTORE.deserialize_cdr(data, connection.msgtype)))
    return found


def messages_mcap(bag):
    """{topic: [(log_time, decoded message)]} read with mcap + mcap-ros2-support."""
    found = {}
    (path,) = pathlib.Path(bag).glob('*.mcap')
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            found.setdefault(channel.topic.lstrip('/'), []).append((message.log_time, decoded))
    return found


def stamped_values(message):
    """(stamp_ns, values) of a decoded stamped loop message (either reader's objects)."""
    stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
    if hasattr(message, 'vector'):
        v = message.vector
        return stamp, (v.x, v.y, v.z)
    lin, ang = message.twist.linear, message.twist.angular
    return stamp, (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


def test_lockstep_bag_holds_every_message_two_readers_agree_and_a_change_is_marked(
        make_loop, tmp_path):
    loop = make_loop('lockstep')
    # no output argument: like ros2 bag record; at the loop's priority, as the main job's
    # lockstep recorder (starved of CPU for a second, a recorder loses samples in DDS)
    recorder = start_recorder(loop, '-p', 'niceness:=-10', cwd=tmp_path)
    duration = 2.0
    loop.start_loop('-p', 'mode:=lockstep', '-p', f'duration:={duration}', subscribers=4)
    wait_for(lambda: loop.monitor.count(interface.CONTROLLER_STATE) >= 1000, 60,
             '1000 lockstep samples')
    tool = ParameterTool('controller', 10.0, context=loop.context)
    successful, reason = tool.set({'kappa': 3.0})        # what `nftsmc param set` does
    tool.close()
    assert successful, reason
    plant = loop.processes[-1]
    wait_for(lambda: plant.poll() is not None, 120, 'the lockstep run to end')
    assert plant.returncode == 0, loop.log('plant')
    finish(loop, recorder)
    (bag,) = tmp_path.glob('rosbag2_*')
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', f'{bag.name}_0.mcap']
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    # every sample of the run, once or more: the lockstep plant re-sends a sample whose
    # command has not come within 0.5 s (a loaded host), and the nodes answer it again
    samples = int(duration * 1000) + 1
    monitor = loop.monitor.records()
    for topic in STAMPED:
        assert len({stamp for stamp, _, _ in monitor[topic]}) == samples, topic
        assert counts['/' + topic] == loop.monitor.count(topic), topic
    assert '/command' not in counts      # its u is the controller_state's, stamped
    # one /clock per state sent, from the first: the run started once /clock had its readers
    assert counts['/clock'] == len(loop.monitor.clock) == counts['/state']
    # one per loop node at start; the controller's when it accepted the change and with the
    # first sample it computed with it
    assert counts['/config'] == 5
    for topic in info['topics_with_message_count']:
        meta = topic['topic_metadata']
        assert meta['type_description_hash'] == TYPESTORE.hash_rihs01(meta['type'])
        if meta['name'] in ('/state', '/config'):     # the plant's; each node's config
            assert 1 <= len(meta['offered_qos_profiles']) <= 3
            for qos in meta['offered_qos_profiles']:
                assert qos['reliability'] == 'reliable'
                assert qos['durability'] == 'transient_local'
    by_rosbags, by_mcap = messages_rosbags(bag), messages_mcap(bag)
    for found in (by_rosbags, by_mcap):      # each node's whole parameter set, latched
        configs = [documents.read_config(message.data)[:2] for _, message in found['config']]
        first = dict(reversed(configs))
        assert sorted(first) == ['controller', 'observer', 'plant']
        assert first['controller']['kappa'] == for_example(1)['kappa']
        assert first['plant']['mode'] == 'lockstep'
        assert dict(configs)['controller']['kappa'] == 3.0
    for topic in STAMPED:
        sent = sorted((stamp, tuple(values)) for stamp, _, values in monitor[topic])
        for found in (by_rosbags, by_mcap):
            got = sorted(stamped_values(message) for _, message in found[topic])
            assert got == sent, topic            # the same floats, bit for bit
    for found in (by_rosbags, by_mcap):
        assert [t for t, _ in found['state']] == sorted(t for t, _ in found['state'])
    assert [t for t, _ in by_rosbags['state']] == [t for t, _ in by_mcap['state']]
    # the analysis finds the change in the bag, marked at its sample: the run is the offline
    # run with kappa changed there
    run = load_run(bag)
    (change,) = run.changes
    assert change['node'] == 'controller' and change['parameters'] == {'kappa': 3.0}
    values = validate({**for_example(1), 'mode': 'lockstep'})
    unchanged = simulate(EXAMPLES[1](), values, duration=duration)
    k = first_difference(run.trace, unchanged)
    assert k is not None and k >= 1000
    # the mark is the sample the controller's config says the change applied from
    assert change['k'] == k, (change['k'], k)
    assert change['t'] == pytest.approx(run.trace.t[change['k']])
    replay = simulate(EXAMPLES[1](), values, duration=duration, schedule={k: {'kappa': 3.0}})
    np.testing.assert_allclose(run.trace['u'], replay['u'], rtol=0, atol=1e-9)
    assert run.params['kappa'] == for_example(1)['kappa']      # the scenario at the start


def test_kill_9_of_the_recorder_leaves_a_bag_that_reindex_recovers(loop, tmp_path):
    # what a slow host cannot break: the recovered bag is a gap-free prefix of what was
    # published, bit for bit, in both readers.  How much the flush cadence loses at most is
    # measured without processes (tests/recorder/test_bag.py)
    bag = tmp_path / 'bag'
    recorder = start_recorder(loop, args=('-o', str(bag)))
    model = ModelTime(loop.domain)
    try:
        loop.start_loop('-p', 'duration:=4.0', subscribers=4)
        plant = loop.processes[-1]
        wait_for(lambda: model.seconds() >= 2.5, 60, '2.5 s of the run')
        os.killpg(recorder.pid, signal.SIGKILL)
        recorder.wait()
        wait_for(lambda: plant.poll() is not None, 60, 'the run to end')
    finally:
        model.close()
    assert not (bag / 'metadata.yaml').exists()
    kept = reindex(bag)
    assert kept['messages'] > 0 and (bag / 'metadata.yaml').is_file()
    by_rosbags, by_mcap = messages_rosbags(bag), messages_mcap(bag)
    published = loop.monitor.records()
    for topic in STAMPED:
        sent = sorted((stamp, tuple(values)) for stamp, _, values in published[topic])
        got = sorted(stamped_values(message) for _, message in by_rosbags[topic])
        assert got, topic
        assert got == sorted(stamped_values(message) for _, message in by_mcap[topic])
        # the witness subscribes volatile and may match a topic after its first samples
        # (the plant waits for its state readers only): judged from the first it saw
        got = [message for message in got if message[0] >= sent[0][0]]
        first, last = sent.index(got[0]), sent.index(got[-1])
        assert got == sent[first:last + 1], topic          # nothing missing in between
    assert len(by_rosbags['state']) == kept['topics']['/state']


def first_difference(trace, reference, names=('u', 'x1', 'x2', 'x3'), atol=1e-9):
    """Index of the first sample where ``trace`` and ``reference`` differ beyond atol."""
    differs = np.zeros(trace.t.size, dtype=bool)
    for name in names:
        differs |= ~(np.abs(trace[name] - reference[name][:trace.t.size]) <= atol)
    return int(np.argmax(differs)) if differs.any() else None
