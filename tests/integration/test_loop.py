"""The three nodes as real processes: realtime convergence, lockstep = offline, live tuning,
bad input, shutdown.  Each test runs in its own ROS domain and kills what it starts."""
import json
import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from std_msgs.msg import Float64

from nftsmc_bringup.alignment import trace_from_records
from nftsmc_bringup.analysis import load_run
from nftsmc_bringup.monitor import Spinner
from nftsmc_bringup.tune import ParameterTool
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import SIGNALS, simulate
from nftsmc_ros import interface as io

from .harness import (RATE_HZ, ROOT, HostTooBusy, assert_converged, excused,
                      job_environment, main_job, not_converged, not_converged_at_end,
                      offline_run, plant_samples, realtime_values, run_main_job, samples_in,
                      settle_deadline, timing_faults, wait_for)

pytestmark = pytest.mark.integration

CONFIG = ROOT / 'src' / 'nftsmc_bringup' / 'config'


def run_realtime(loop, *ros_args, duration=8.0):
    """A realtime run of ``duration`` s that the plant ends itself; returns when it has."""
    loop.start_loop(*ros_args, '-p', f'duration:={duration}')
    plant = loop.processes[-1]
    wait_for(lambda: plant.poll() is not None, duration + 60, 'the realtime run to end')
    assert plant.returncode == 0, loop.log('plant')
    count = -1
    while count != loop.monitor.count(io.DIAGNOSTICS):     # what is still in flight
        count = loop.monitor.count(io.DIAGNOSTICS)
        time.sleep(0.1)


def recorded_trace(loop, values, with_records=False):
    records = loop.monitor.records()
    trace = trace_from_records(records, values)
    return (trace, records) if with_records else trace


def test_bare_nodes_converge_in_realtime_within_1_5_s_of_offline(loop):
    # bare: defaults (Example 1) but the tests' rate, and the plant's
    # wait_for_subscribers = 3 so that the test's monitor sees the run from its start
    run_realtime(loop)
    values = realtime_values()
    trace, records = recorded_trace(loop, values, with_records=True)
    why = not_converged(trace, records, values, settle_deadline(1))
    assert_converged(why, loop.log('plant'))


def test_example2_parameter_file_converges_in_realtime(loop, tmp_path):
    run_realtime(loop, '--params-file', str(CONFIG / 'example2.yaml'))
    values = realtime_values(2)
    trace, records = recorded_trace(loop, values, with_records=True)
    trace.to_csv(tmp_path / 'trace.csv')        # kept by pytest for a failure's post-mortem
    why = not_converged(trace, records, values, settle_deadline(2))
    assert_converged(why)


def read_trace_csv(path):
    with open(path) as stream:
        header = stream.readline().strip().split(',')
    return header, np.loadtxt(path, delimiter=',', skiprows=1)


@pytest.mark.parametrize('example, composed', [(1, False), (2, False), (1, True)])
def test_lockstep_reproduces_the_offline_simulator_within_1e_9(tmp_path, example, composed):
    out, stdout = run_main_job(tmp_path, '--mode', 'lockstep', '--example', str(example),
                               '--duration', '10', *(['--composed'] if composed else []))
    # composed: the three nodes ran in one process, whose log holds all three
    assert (out / 'loop.log').exists() == composed and (out / 'plant.log').exists() != composed
    header, data = read_trace_csv(out / 'trace.csv')
    reference = simulate(EXAMPLES[example](), for_example(example), duration=10.0)
    assert data.shape == (reference.t.size, len(SIGNALS) + 1)
    for j, name in enumerate(header):
        expected = reference.t if name == 't' else reference[name]
        np.testing.assert_allclose(data[:, j], expected, rtol=0, atol=1e-9, err_msg=name)
    assert 'lockstep' in stdout
    # the trace came from the bag the main job recorded, and is next to it
    assert (out / 'bag' / 'metadata.yaml').is_file() and 'bag/ (rosbag2, MCAP)' in stdout


def test_composed_main_job_converges_in_realtime(tmp_path):
    out, stdout = run_main_job(tmp_path, '--composed', '--duration', '8')
    document = json.loads((out / 'metrics.json').read_text())
    # one process for the three nodes: a host too slow for that at this rate (CI saw 1588
    # of 2000) cannot judge the loop
    if not document['loop']['samples'] > 0.875 * samples_in(8.0):
        raise HostTooBusy(f"{document['loop']['samples']} samples in 8 s, fewer than "
                          f'{0.875 * samples_in(8.0):g} | {stdout}')
    run = load_run(out / 'bag')
    why = not_converged(run.trace, run.records, run.params, settle_deadline(1))
    assert_converged(why, stdout)
    assert document['node_exit_codes'] == {'loop': 0, 'recorder': 0}


def first_difference(trace, reference, names=('u', 'x1', 'x2', 'x3'), atol=1e-9):
    """Index of the first sample where ``trace`` and ``reference`` differ beyond atol."""
    differs = np.zeros(trace.t.size, dtype=bool)
    for name in names:
        differs |= ~(np.abs(trace[name] - reference[name][:trace.t.size]) <= atol)
    return int(np.argmax(differs)) if differs.any() else None


@pytest.mark.parametrize('change', [{'kappa': 3.0}, {'lambda': 4.0},
                                    {'kappa': 3.0, 'lambda': 4.0}],
                         ids=['kappa', 'lambda', 'kappa+lambda atomically'])
def test_live_change_applies_from_the_next_samples_all_at_once(make_loop, change):
    loop = make_loop('lockstep')
    duration = 3.0
    loop.start_loop('-p', 'mode:=lockstep', '-p', f'duration:={duration}')
    wait_for(lambda: loop.monitor.count(io.DIAGNOSTICS) >= 300, 60, '300 lockstep samples')
    tool = ParameterTool('controller', context=loop.context)
    before = loop.monitor.count(io.DIAGNOSTICS)
    successful, reason = tool.set(change)
    after = loop.monitor.count(io.DIAGNOSTICS)
    tool.close()
    assert successful, reason
    plant = loop.processes[-1]
    wait_for(lambda: plant.poll() is not None, 120, 'the lockstep run to end')
    values = validate({**for_example(1), 'mode': 'lockstep'})
    trace = recorded_trace(loop, values)
    unchanged = simulate(EXAMPLES[1](), values, duration=duration)
    k = first_difference(trace, unchanged)
    # the change shows from a sample after the request, around its reply (the monitor's
    # count lags the loop by the samples in flight, a few at lockstep speed) ...
    assert k is not None and before - 1 <= k <= after + 25, (before, k, after)
    assert np.max(np.abs(trace['u'][k:] - unchanged['u'][k:trace.t.size])) > 1e-3
    # ... and the run is exactly the offline run with every change made at that one sample
    replay = simulate(EXAMPLES[1](), values, duration=duration, schedule={k: change})
    for name in ('x1', 'x2', 'x3', 'u', 'sigma', 'd_hat_f'):
        np.testing.assert_allclose(trace[name], replay[name], rtol=0, atol=1e-9, err_msg=name)


REJECTED = [({'eta': 1.2}, 'eta'), ({'gamma': -1.0}, 'gamma'), ({'kappa': 'abc'}, 'type'),
            ({'p0': 7}, 'p0'), ({'eta': 0.5}, 'eta'), ({'law': 'pid'}, 'law'),
            ({'kappa': 2.0, 'eta': 1.5}, 'eta'), ({'model': 'example2'}, 'read-only'),
            ({'no_such_gain': 1.0}, 'undeclared')]


def test_rejected_values_come_back_with_a_reason_and_change_nothing(make_loop):
    loop = make_loop('lockstep')
    duration = 3.0
    loop.start_loop('-p', 'mode:=lockstep', '-p', f'duration:={duration}')
    wait_for(lambda: loop.monitor.count(io.DIAGNOSTICS) >= 300, 60, '300 lockstep samples')
    tools = {name: ParameterTool(name, context=loop.context) for name in ('controller',
                                                                          'observer')}
    try:
        names = ['eta', 'gamma', 'kappa', 'law', 'model']
        old = tools['controller'].get(names)
        for change, word in REJECTED:
            tool = tools['observer' if 'p0' in change else 'controller']
            successful, reason = tool.set(change)
            assert not successful, change
            assert reason and word in reason, (change, reason)
        assert tools['controller'].get(names) == old
        assert tools['observer'].get(['p0', 'q0']) == {'p0': 3, 'q0': 5}
        during = loop.monitor.count(io.DIAGNOSTICS)
    finally:
        for tool in tools.values():
            tool.close()
    plant = loop.processes[-1]
    wait_for(lambda: plant.poll() is not None, 120, 'the lockstep run to end')
    assert during < duration * 1000, 'the rejections were not made while the loop ran'
    # the loop ran on, exactly as if nothing had been asked
    values = validate({**for_example(1), 'mode': 'lockstep'})
    trace = recorded_trace(loop, values)
    reference = simulate(EXAMPLES[1](), values, duration=duration)
    assert trace.t.size == reference.t.size
    for name in ('x1', 'x2', 'x3', 'u', 'sigma', 'd_hat_f'):
        np.testing.assert_allclose(trace[name], reference[name], rtol=0, atol=1e-9,
                                   err_msg=name)


def test_malformed_state_and_command_never_reach_the_actuator(loop):
    # restart_after 5 s, not 1 s: the flood once starved the controller for over a second
    # on the slow host, a gap after which it rightly started a new run; no bad sample may
    # start one (checked below: a stale stamp 0 must not, a foreign frame must not)
    # duration: the run ends before the test decodes what it recorded, which took a core
    # while the loop still ran (72 timing faults in the last 2 s of one run on the slow host)
    loop.start_loop('-p', 'restart_after:=5.0', '-p', 'duration:=10.0')
    plant_process = loop.processes[-1]
    node = rclpy.create_node('foreign', context=loop.context)
    commands = []
    node.create_subscription(Float64, io.COMMAND, lambda m: commands.append(m.data), 100)
    spinner = Spinner(node)
    state_pub = node.create_publisher(Vector3Stamped, io.STATE, 10)
    command_pub = node.create_publisher(Float64, io.COMMAND, 10)
    stamped_pub = node.create_publisher(TwistStamped, io.DIAGNOSTICS, 10)
    estimate_pub = node.create_publisher(TwistStamped, io.ESTIMATE, 10)
    wait_for(lambda: loop.monitor.count(io.STATE) >= samples_in(2.0), 60, '2 s of loop')
    # NaN, Inf, and huge finite values (a 1e10 state wound the law to -u_max and the observer
    # to 1e297 before input_limit)
    bad = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf), (1e300, 0.0, 0.0),
           (1e10, 1e10, 1e10), (0.0, 0.0, -2e6)]
    marker = 50.0        # the u of every finite stamped command that must be refused
    for i in range(300):
        now = node.get_clock().now().nanoseconds
        state_pub.publish(io.state_message(now, bad[i % len(bad)]))
        # estimates the controller must ignore: non-finite, huge, of a foreign frame
        for values, frame in (((math.nan, 0.0), io.FRAME_ID), ((1e300, 1e300), io.FRAME_ID),
                              ((5.0, 5.0), 'someone_else')):
            estimate = io.pack(io.ESTIMATE, now, (*values, 0.0, 0.0, 0.0, 0.0))
            estimate.header.frame_id = frame
            estimate_pub.publish(estimate)
        wrong_frame = io.state_message(now, (5.0, 5.0, 5.0))
        wrong_frame.header.frame_id = 'someone_else'
        state_pub.publish(wrong_frame)
        command_pub.publish(Float64(data=(math.nan, math.inf, -math.inf, 1e300)[i % 4]))
        stale = io.state_message(0, (3.0, -3.0, 3.0))     # finite, our frame, stamp 0
        state_pub.publish(stale)
        # stamped commands the plant must refuse: non-finite u, a foreign frame, the
        # answer to an ancient state, one stamped in the future
        for stamp, u, frame in ((now, (math.nan, math.inf, -math.inf)[i % 3], io.FRAME_ID),
                                (now, marker, 'someone_else'), (now - 10**9, marker, io.FRAME_ID),
                                (now + 10**9, marker, io.FRAME_ID)):
            command = io.pack(io.DIAGNOSTICS, stamp, (u, 0.0, 0.0, 0.0, 0.0, 0.0))
            command.header.frame_id = frame
            stamped_pub.publish(command)
        time.sleep(0.005)         # 13 messages each time: spread so as not to starve the loop
    wait_for(lambda: plant_process.poll() is not None, 60, 'the 10 s run to end')
    # the plant's own topic: a plant its host starved of 2 s of its 10 s (CI saw 1350 of
    # 2500 samples) leaves too little to judge
    sent = loop.monitor.count(io.DISTURBANCE)
    if sent < samples_in(8.0):
        raise HostTooBusy(f'the plant sent {sent} samples in its 10 s run, fewer than '
                          f'{samples_in(8.0)}')
    ours = [u for u in commands if math.isfinite(u)]
    assert len(ours) > samples_in(3.0)
    applied = [values[1] for _, _, values in loop.monitor.records()[io.DISTURBANCE]]
    assert len(applied) > samples_in(7.0) and marker not in applied
    assert all(math.isfinite(u) and abs(u) <= for_example(1)['u_max'] for u in applied)
    trace, records = recorded_trace(loop, realtime_values(), with_records=True)
    # the samples with a finite u: the plant's, and the foreign states that share a stamp
    # with a foreign marker command
    answered = np.isfinite(trace['u'])
    u = trace['u'][answered]
    u_max = for_example(1)['u_max']
    assert u.size > samples_in(3.0) and np.all(np.abs(u[np.abs(u) != marker]) <= u_max)
    assert np.all(np.isfinite(trace.x[answered])), 'the plant took a non-finite command'
    # the observer's own state stayed sane on the plant's samples (the test's foreign
    # estimates share the foreign states' stamps): of a normal run's order where the host
    # kept the timing (the delay of realtime doubles the offline peak), and far from the
    # 1e300 they reached before input_limit everywhere.  A stall of the plant kicks s_o by
    # the x3 the observer did not integrate (it integrates max_interval periods at most):
    # offline a 0.2 s stall at 0.2 s gives 0.80 (13 times the normal peak), back within 10
    # times in 0.26 s (seen in CI: 0.89 in this test)
    values = realtime_values(restart_after=5.0)
    ours, spared = plant_samples(records), excused(trace.t, timing_faults(records, values))
    normal = offline_run()
    for name in ('d_hat_f', 's_o'):
        peak, size = np.max(np.abs(normal[name])), np.abs(trace[name])
        assert np.nanmax(size[ours & ~spared]) < 10.0 * peak, (name, peak)
        assert np.nanmax(size[ours]) < 100.0 * peak, (name, peak)
    why = not_converged_at_end(trace, records, values, only=ours)
    assert_converged(why)
    spinner.stop()
    assert 'ignoring a state sample with non-finite' in loop.log('controller')
    assert 'ignoring a state sample with non-finite' in loop.log('observer')
    assert 'ignoring a non-finite estimate (or beyond' in loop.log('controller')
    assert "ignoring an estimate of frame 'someone_else'" in loop.log('controller')
    assert 'ignoring command ' in loop.log('observer')           # its command input
    assert 'older than the last one used' in loop.log('controller')
    assert 'reset' not in loop.log('controller') + loop.log('observer')
    plant = loop.log('plant')
    assert 'ignoring non-finite command' in plant
    assert "refusing a command of frame 'someone_else'" in plant
    assert 'periods old (command_max_age = 50)' in plant and 'in the future' in plant


def children_of(pid):
    """Pids whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as stream:
                    fields = stream.read().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


def cmdline(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as stream:
            return stream.read().decode(errors='replace')
    except OSError:
        return ''


def alive(pid):
    try:
        with open(f'/proc/{pid}/stat') as stream:
            return stream.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def test_ctrl_c_stops_all_three_nodes_within_2_s_and_leaves_nothing(tmp_path):
    out = tmp_path / 'out'
    job = subprocess.Popen(main_job('run', '--duration', '60', '--rate', f'{RATE_HZ:g}',
                                    '--out', str(out)),
                           env=job_environment(), stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(lambda: (out / 'plant.log').exists() and 'run starts' in
                 (out / 'plant.log').read_text(), 60, 'the plant to start its run')
        children = children_of(job.pid)
        recorder = [pid for pid in children if 'recorder_node' in cmdline(pid)]
        nodes = [pid for pid in children if pid not in recorder]
        assert len(nodes) == 3 and len(recorder) == 1
        job.send_signal(signal.SIGINT)           # the job alone, not its process group
        start = time.monotonic()
        try:
            wait_for(lambda: not any(alive(pid) for pid in nodes), 2.0, 'the nodes to stop')
        except AssertionError:      # say which (an intermittent hang, not reproduced yet)
            late = [cmdline(pid).split('\0')[1].rsplit('/', 1)[-1] for pid in nodes
                    if alive(pid)]
            raise AssertionError(f'still running 2 s after Ctrl-C: {late}') from None
        stopped = time.monotonic() - start
        stdout, stderr = job.communicate(timeout=120)
    finally:
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    assert stopped <= 2.0
    assert job.returncode == 130, stderr
    assert 'wrote' in stdout and (out / 'metrics.json').is_file()
    assert not any(alive(pid) for pid in children)
    codes = json.loads((out / 'metrics.json').read_text())['node_exit_codes']
    assert codes == {'plant': 0, 'observer': 0, 'controller': 0, 'recorder': 0}
    # the interrupted run's bag was closed with its metadata, and analysed
    assert (out / 'bag' / 'metadata.yaml').is_file() and (out / 'trace.csv').is_file()
