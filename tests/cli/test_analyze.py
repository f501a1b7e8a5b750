"""``nftsmc analyze`` / ``compare`` / ``reindex`` on bags written here without ROS processes:
an offline run encoded as the loop's messages must come back as the same trace; bad
paths give one line and exit 2; a bag missing a topic is analysed with what it has."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from nftsmc_analysis import RecordingError
from nftsmc_analysis.recording import load_run, load_runs, reference_trace, write_analysis
from nftsmc_bringup import cli
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import ControllerOutage, simulate
from nftsmc_recorder.bag import TYPESTORE, BagWriter
from nftsmc_ros import interface

T = TYPESTORE.types
START = 1_800_000_000 * 10 ** 9          # wall-clock log times of the synthetic recording
#: s of the recorded run (1 kHz; write_bag flushes the bag every 250 samples)
DURATION = 1.0


def header(ns):
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9),
        frame_id=interface.FRAME_ID)


def vector3(ns, values):
    return T['geometry_msgs/msg/Vector3Stamped'](
        header=header(ns), vector=T['geometry_msgs/msg/Vector3'](*values))


def twist(ns, values):
    v3 = T['geometry_msgs/msg/Vector3']
    return T['geometry_msgs/msg/TwistStamped'](
        header=header(ns), twist=T['geometry_msgs/msg/Twist'](v3(*values[:3]), v3(*values[3:])))


def serialize(message):
    return TYPESTORE.serialize_cdr(message, message.__msgtype__)


def write_bag(path, trace, values, skip=(), change=None, safe=None, names=None,
              stamped=True, next_runs=(), stop=None, published=None):
    """The loop's messages of an offline ``trace`` (a lockstep run: stamps = sim time);
    ``change = (k, {name: value})``: a controller change set between samples k-1 and k, its
    config stamped with sample k (``stamped``) or, as in older recordings, not; ``(k,
    {name: value}, j)``: its parameter event recorded between samples j-1 and j instead;
    ``safe = (k0, k1)``: the plant says safe at sample k0 and running again at k1;
    ``stop = (k0, k1)``: the controller deactivated just before sample k0 and activated just
    before k1 (its lifecycle, the plant's safe status at k0, commands back at k1: the trace
    has no controller between);
    ``names``: {topic: the name it is written under} (an older recording);
    ``published``: the states the last run's ``ended`` status says the plant published;
    ``next_runs``: [(trace, x0)] of later runs of the plant, each started by a set of x0,
    its stamps two samples after the run before's last, as the lockstep plant does."""
    bag = BagWriter(path)
    names = names or {}
    types = {interface.STATE: 'geometry_msgs/msg/Vector3Stamped',
             interface.DISTURBANCE: 'geometry_msgs/msg/Vector3Stamped',
             interface.ESTIMATE: 'geometry_msgs/msg/TwistStamped',
             interface.CONTROLLER_STATE: 'geometry_msgs/msg/TwistStamped',
             interface.COMMAND: 'std_msgs/msg/Float64', interface.CONFIG: 'std_msgs/msg/String',
             'parameter_events': 'rcl_interfaces/msg/ParameterEvent',
             interface.PLANT_STATUS: 'std_msgs/msg/String',
             'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}     # quiet: a short run
    if values['reference'] != 'none':           # what the controller tracked
        types[interface.REFERENCE_STATE] = 'geometry_msgs/msg/TwistStamped'
    if stop:
        types[interface.LIFECYCLE] = 'std_msgs/msg/String'
    if 'diagnostics' in names.values():       # an older recording: no DiagnosticArray
        skip = (*skip, 'diagnostics')
    for topic, msgtype in types.items():
        if topic not in skip:
            bag.add_topic('/' + names.get(topic, topic), msgtype)

    def write(topic, log, message):
        if topic not in skip:
            bag.write('/' + names.get(topic, topic), log, serialize(message))

    def text(message):
        return T['std_msgs/msg/String'](message.data)

    for node in ('plant', 'observer', 'controller'):
        write(interface.CONFIG, START, text(interface.config_message(node, values)))
    period_ns = round(1e9 / values['rate_hz'])
    runs = [(trace, None)] + list(next_runs)
    first, log = 0, START
    for number, (run, x0) in enumerate(runs):
        statuses = {0: interface.status_message('running', reason='run starts', run=f'run{number}',
                                         first_stamp=first)}
        if number == len(runs) - 1:
            counted = {} if published is None else {'samples': published}
            statuses[run.t.size - 1] = interface.status_message('ended', t=float(run.t[-1]),
                                                         run=f'run{number}', **counted)
        if stop and number == 0:
            statuses[stop[0]] = interface.status_message(
                'safe', reason='controller inactive', run='run0', t=float(run.t[stop[0]]))
            statuses[stop[1]] = interface.status_message('running', reason='commands back',
                                                         run='run0', t=float(run.t[stop[1]]))
        if safe and number == 0:
            statuses[safe[0]] = interface.status_message('safe', reason='no command', run='run0',
                                                  t=float(run.t[safe[0]]))
            statuses[safe[1]] = interface.status_message('running', reason='commands back',
                                                  run='run0', t=float(run.t[safe[1]]))
        for k, t in enumerate(run.t):
            ns = first + int(round(t * 1e9))
            log += 1_000_000
            flags = float(run['saturated'][k]) + 2.0 * float(run['held'][k])
            messages = {
                interface.STATE: vector3(ns, (run['x1'][k], run['x2'][k], run['x3'][k])),
                interface.DISTURBANCE: vector3(ns, (run['d'][k], 0.0, t)),
                interface.ESTIMATE: twist(ns, (run['d_hat_f'][k], run['d_hat_f_dot'][k],
                                        run['d_hat'][k], run['s_o'][k], 0.0, 0.0)),
                interface.CONTROLLER_STATE: twist(ns, (run['u'][k], run['udot'][k], run['s'][k],
                                           run['sigma'][k], run['w'][k], flags)),
                interface.COMMAND: T['std_msgs/msg/Float64'](run['u'][k])}
            if interface.REFERENCE_STATE in types:
                messages[interface.REFERENCE_STATE] = twist(ns, (
                    run['r'][k], run['r_dot'][k], run['r_ddot'][k], 0.0, 0.0,
                    values['reference_offset']))
            if np.isnan(run['u'][k]):              # no controller: no answer
                del messages[interface.CONTROLLER_STATE], messages[interface.COMMAND]
                messages.pop(interface.REFERENCE_STATE, None)
            if stop and number == 0 and k in stop:     # the transition just before sample k
                write(interface.LIFECYCLE, log - 5, text(interface.lifecycle_message(
                    'controller', 'inactive' if k == stop[0] else 'active',
                    'deactivate' if k == stop[0] else 'activate', ns - 1)))
            for i, (topic, message) in enumerate(messages.items()):
                write(topic, log + i * 10, message)
            if k % 250 == 249:
                bag.flush()                            # as the recorder does, every 0.25 s
            if k in statuses and interface.PLANT_STATUS not in skip:
                write(interface.PLANT_STATUS, log + 90, text(statuses[k]))
            if number == 0 and change and k == (change + (change[0],))[2] - 1:  # set before k
                write('parameter_events', log + 100, parameter_event(change[1]))
                write(interface.CONFIG, log + 105, text(interface.config_message(
                    'controller', {**values, **change[1]})))        # the node accepted it
            if number == 0 and change and stamped and k == change[0]:
                write(interface.CONFIG, log + 110, text(interface.config_message(
                    'controller', {**values, **change[1]}, applies_from=ns)))
            if x0 is not None and k == 0:              # the plant's config of the new x0
                write(interface.CONFIG, log + 110, text(interface.config_message(
                    'plant', {**values, 'x0': tuple(x0)}, applies_from=ns)))
        first = ns + 2 * period_ns
    bag.close()
    return path


def parameter_event(changes):
    value = T['rcl_interfaces/msg/ParameterValue']
    parameters = [T['rcl_interfaces/msg/Parameter'](name, value(
        type=3, bool_value=False, integer_value=0, double_value=v, string_value='',
        byte_array_value=np.array([], dtype=np.uint8),
        bool_array_value=np.array([], dtype=bool),
        integer_array_value=np.array([], dtype=np.int64),
        double_array_value=np.array([], dtype=np.float64), string_array_value=[]))
        for name, v in changes.items()]
    return T['rcl_interfaces/msg/ParameterEvent'](
        stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0), node='/controller',
        new_parameters=[], changed_parameters=parameters, deleted_parameters=[])


@pytest.fixture(scope='module')
def lockstep():
    values = validate({**for_example(1), 'mode': 'lockstep'})
    return values, simulate(EXAMPLES[1](), values, duration=DURATION)


def test_a_bag_of_an_offline_run_analyses_back_to_that_run(tmp_path, lockstep):
    values, trace = lockstep
    run = load_run(write_bag(tmp_path / 'bag', trace, values))
    assert run.missing == [] and run.notes == [] and run.changes == []
    assert dict(run.params) == dict(values)
    np.testing.assert_allclose(run.trace.t, trace.t, rtol=0, atol=1e-15)   # stamps are ns
    for name in ('x1', 'x2', 'x3', 'u', 'd', 'd_hat_f', 's', 'sigma', 'saturated'):
        np.testing.assert_array_equal(run.trace[name], trace[name], err_msg=name)
    # ṡ is not sent; the analysis derives it as w - λ s
    np.testing.assert_allclose(run.trace['s_dot'], trace['s_dot'], rtol=0, atol=1e-12)


def test_an_older_bag_with_the_controller_state_on_diagnostics_analyses_the_same(
        tmp_path, lockstep):
    values, trace = lockstep
    run = load_run(write_bag(tmp_path / 'bag', trace, values,
                             names={interface.CONTROLLER_STATE: 'diagnostics'}))
    assert run.missing == ['diagnostics']
    assert run.counts[interface.CONTROLLER_STATE] == trace.t.size
    for name in ('u', 's', 'sigma', 'saturated'):
        np.testing.assert_array_equal(run.trace[name], trace[name], err_msg=name)


def test_the_plants_safe_periods_are_read_from_the_bag_and_noted(tmp_path, lockstep):
    values, trace = lockstep
    run = load_run(write_bag(tmp_path / 'bag', trace, values, safe=(300, 420)))
    assert [s['state'] for s in run.statuses] == ['running', 'safe', 'running', 'ended']
    assert run.notes == ['the plant applied its safe command 1 time(s), at t = 0.300 s']
    document = write_analysis(run, tmp_path / 'analysis')[2]
    assert document['plant_status'] == run.statuses


def test_what_the_recording_lost_of_the_states_the_plant_published_is_noted(
        tmp_path, lockstep):
    values, trace = lockstep
    n = trace.t.size
    complete = load_run(write_bag(tmp_path / 'complete', trace, values, published=n))
    assert complete.notes == []
    lagged = load_run(write_bag(tmp_path / 'lagged', trace, values, published=n + 7))
    assert lagged.notes == [f'the bag holds {n} of the {n + 7} states the plant published in '
                            'this run: 7 lost by the recording (a reader that lagged or joined '
                            'late loses what DDS cannot keep for it; the loop does not wait for '
                            'it)']


def test_a_controller_stop_is_marked_at_its_samples_and_replayed_by_the_reference(tmp_path):
    values = validate({**for_example(1), 'mode': 'lockstep'})
    stopped, back = 300, 420
    replay = simulate(EXAMPLES[1](), values, duration=DURATION,
                      outages=[ControllerOutage(stopped, back, stopped=True)])
    run = load_run(write_bag(tmp_path / 'bag', replay, values, stop=(stopped, back)))
    assert run.transitions == [
        {'t': 0.3, 'k': stopped, 'node': 'controller', 'transition': 'deactivate',
         'state': 'inactive'},
        {'t': 0.42, 'k': back, 'node': 'controller', 'transition': 'activate',
         'state': 'active'}]
    reference = reference_trace(run)        # the stop replayed: the run itself
    for name in ('x1', 'x2', 'x3', 'u'):
        np.testing.assert_array_equal(reference[name], replay[name], err_msg=name)
    # without the replay it would differ from the stop on
    assert not np.allclose(simulate(EXAMPLES[1](), values, duration=DURATION)['x1'][back:],
                           replay['x1'][back:])
    _, _, document = write_analysis(run, tmp_path / 'analysis')
    assert document['lifecycle_transitions'] == run.transitions
    assert document['reference']['max_state_deviation'] == 0.0


def test_analyze_writes_the_simulator_outputs_and_marks_a_change(tmp_path, lockstep, capsys):
    values, _ = lockstep
    change = {'kappa': 3.0}
    replay = simulate(EXAMPLES[1](), values, duration=DURATION, schedule={700: change})
    bag = write_bag(tmp_path / 'bag', replay, values, change=(700, change))
    out = tmp_path / 'analysis'
    assert cli.main(['analyze', str(bag), '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 't = 0.700 s: controller kappa = 3.0' in printed
    assert 'max |x - x_ref| = 0.000e+00' in printed        # the reference replays the change
    document = json.loads((out / 'metrics.json').read_text())
    assert document['parameter_changes'] == [
        {'t': 0.7, 'k': 700, 'node': 'controller', 'parameters': change}]
    assert document['reference']['max_state_deviation'] == 0.0
    names = {p.name for p in out.iterdir()}
    assert {'trace.csv', 'metrics.json', 'fig1_states.png', 'fig2_control.png',
            'fig3_surfaces.png', 'observer_ex1.png'} <= names
    header = (out / 'trace.csv').read_text().splitlines()[0].split(',')
    simulated = tmp_path / 'sim'
    assert cli.main(['simulate', '--duration', '0.01', '--out', str(simulated)]) == 0
    assert header == (simulated / 'trace.csv').read_text().splitlines()[0].split(',')


def test_a_change_of_an_older_recording_is_placed_at_the_first_state_after_its_event(
        tmp_path, lockstep):
    values, _ = lockstep
    change = {'kappa': 3.0}
    replay = simulate(EXAMPLES[1](), values, duration=DURATION, schedule={700: change})
    run = load_run(write_bag(tmp_path / 'bag', replay, values, change=(700, change),
                             stamped=False))
    assert run.changes == [{'t': 0.7, 'k': 700, 'node': 'controller', 'parameters': change}]


def test_a_change_is_marked_at_the_stamp_its_config_names_not_where_the_event_came(
        tmp_path, lockstep):
    values, _ = lockstep
    change = {'kappa': 3.0}
    replay = simulate(EXAMPLES[1](), values, duration=DURATION, schedule={700: change})
    bag = write_bag(tmp_path / 'bag', replay, values, change=(700, change, 800))
    # the event recorded 100 samples late (a recorder that lagged) moves
    # nothing: the config says where the change applied
    run = load_run(bag)
    assert [c['k'] for c in run.changes] == [700]
    np.testing.assert_array_equal(reference_trace(run)['u'], replay['u'])


def test_a_bag_of_several_runs_is_analysed_run_by_run_each_against_its_own_reference(
        tmp_path, lockstep, capsys):
    values, _ = lockstep
    x0 = (0.5, -0.5, 0.25)
    first = simulate(EXAMPLES[1](), values, duration=0.6)
    second = simulate(EXAMPLES[1](), {**values, 'x0': x0}, duration=0.8)
    bag = write_bag(tmp_path / 'bag', first, values, next_runs=[(second, x0)])
    with pytest.raises(RecordingError, match='holds 2 runs'):
        load_run(bag)
    runs = load_runs(bag)
    assert [r.run_id for r in runs] == ['run0', 'run1']
    assert [r.trace.t.size for r in runs] == [first.t.size, second.t.size]
    assert runs[0].params['x0'] == values['x0'] and runs[1].params['x0'] == x0
    assert runs[1].first_stamp == round(0.6e9) + 2 * 1_000_000
    assert [r.changes for r in runs] == [[], []]          # x0 starts run 2: no mark
    for run, trace in zip(runs, (first, second)):
        np.testing.assert_allclose(run.trace.t, trace.t, rtol=0, atol=1e-15)   # ns stamps
        np.testing.assert_array_equal(run.trace['x1'], trace['x1'])
        np.testing.assert_array_equal(reference_trace(run).x, trace.x)
    out = tmp_path / 'analysis'
    assert cli.main(['analyze', str(bag), '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    index = (out / 'runs.txt').read_text().splitlines()
    assert len(index) == 2 and index[0].startswith('run-1: id run0') and \
        'x0 = [0.5, -0.5, 0.25]' in index[1]
    assert '2 runs in' in printed
    for number in (1, 2):
        document = json.loads((out / f'run-{number}' / 'metrics.json').read_text())
        assert document['reference']['max_state_deviation'] == 0.0
    assert json.loads((out / 'run-2' / 'metrics.json').read_text())['plant_status'][-1][
        'state'] == 'ended'


def test_a_bag_missing_a_topic_is_analysed_with_what_it_has(tmp_path, lockstep, capsys):
    values, trace = lockstep
    bag = write_bag(tmp_path / 'bag', trace, values, skip=(interface.ESTIMATE, interface.CONFIG))
    assert cli.main(['analyze', str(bag), '--out', str(tmp_path / 'a')]) == 0
    printed = capsys.readouterr().out
    assert 'no /estimate in the bag: the observer signals are empty' in printed
    assert 'no /config in the bag' in printed and 'Example 1' in printed
    run = load_run(bag)
    assert np.all(np.isnan(run.trace['d_hat_f']))
    np.testing.assert_array_equal(run.trace['u'], trace['u'])
    document = json.loads((tmp_path / 'a' / 'metrics.json').read_text())
    assert set(document['bag']['missing_topics']) == {'/estimate', '/config'}


def test_a_tracking_run_is_analysed_with_its_r_and_noted_without_it(tmp_path, capsys):
    values = validate({**for_example(1), 'mode': 'lockstep', 'reference': 'sine'})
    trace = simulate(EXAMPLES[1](), values, duration=DURATION)
    run = load_run(write_bag(tmp_path / 'bag', trace, values))
    for name in ('r', 'r_dot', 'r_ddot', 'e1'):
        np.testing.assert_allclose(run.trace[name], trace[name], rtol=0, atol=1e-12)
    assert run.notes == []
    bag = write_bag(tmp_path / 'without', trace, values, skip=(interface.REFERENCE_STATE,))
    assert cli.main(['analyze', str(bag), '--out', str(tmp_path / 'a')]) == 0
    assert 'no /reference_state in the bag: r and the tracking error' in capsys.readouterr().out
    assert np.all(np.isnan(load_run(bag).trace['r']))


def test_compare_puts_two_tunings_side_by_side(tmp_path, lockstep, capsys):
    values, trace = lockstep
    other = validate({**values, 'kappa': 3.0})
    first = write_bag(tmp_path / 'kappa1', trace, values)
    second = write_bag(tmp_path / 'kappa3', simulate(EXAMPLES[1](), other, duration=DURATION),
                       other)
    out = tmp_path / 'cmp'
    assert cli.main(['compare', str(first), str(second), '--out', str(out)]) == 0
    rows = json.loads((out / 'compare.json').read_text())['runs']
    assert [row['bag'] for row in rows] == [str(first), str(second)]
    assert [row['parameters'] for row in rows] == [{'kappa': values['kappa']}, {'kappa': 3.0}]
    assert rows[0]['max_abs_u'] != rows[1]['max_abs_u']
    assert (out / 'compare_states.png').read_bytes()[:4] == b'\x89PNG'
    table = capsys.readouterr().out
    assert table.startswith('| bag | kappa | law |') and 'kappa3' in table


def bad_bag(root, lockstep, case):
    """(path, words of its error) of the bad bag ``case``, made in ``root``."""
    values, trace = lockstep
    if case == 'missing':
        return root / 'nope', 'no such bag'
    if case == 'empty folder':
        (root / 'empty').mkdir()
        return root / 'empty', 'is not a bag'
    if case == 'a file':
        (root / 'file.txt').write_text('not a bag\n')
        return root / 'file.txt', 'is not a bag'
    if case == 'not a bag':
        (root / 'junk').mkdir()
        (root / 'junk' / 'notes.txt').write_text('hello\n')
        return root / 'junk', 'is not a bag'
    if case == 'truncated':
        good = write_bag(root / 'truncated', trace, values)
        (mcap,) = good.glob('*.mcap')
        mcap.write_bytes(mcap.read_bytes()[:len(mcap.read_bytes()) // 2])
        return good, 'nftsmc reindex'
    if case == 'killed':
        killed = write_bag(root / 'killed', trace, values)
        (killed / 'metadata.yaml').unlink()
        return killed, 'did not end cleanly'
    assert case == 'bad metadata', case
    (root / 'badmeta').mkdir()
    (root / 'badmeta' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    return root / 'badmeta', 'cannot be read'


@pytest.mark.parametrize('case', ['missing', 'empty folder', 'a file', 'not a bag', 'truncated',
                                  'killed', 'bad metadata'])
def test_bad_bag_gives_one_line_and_exit_2(tmp_path, lockstep, case):
    path, words = bad_bag(tmp_path, lockstep, case)
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)}
    result = subprocess.run([sys.executable, '-m', 'nftsmc_bringup.cli', 'analyze', str(path)],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('nftsmc: error: '), result.stderr
    assert words in lines[0], lines[0]
    assert result.stdout == ''


def test_reindex_rebuilds_a_truncated_bag_that_then_analyses(tmp_path, lockstep, capsys):
    values, trace = lockstep
    bag = write_bag(tmp_path / 'bag', trace, values)
    (mcap,) = bag.glob('*.mcap')
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])            # through a chunk of the data section
    (bag / 'metadata.yaml').unlink()
    assert cli.main(['reindex', str(bag)]) == 0
    assert 'the incomplete end was dropped' in capsys.readouterr().out
    assert (bag / 'bag_0.mcap.damaged').read_bytes() == data[:len(data) // 2]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['relative_file_paths'] == ['bag_0.mcap']
    run = load_run(bag)
    n = run.trace.t.size
    assert 0 < n < trace.t.size
    np.testing.assert_array_equal(run.trace['x1'], trace['x1'][:n])
    assert cli.main(['reindex', str(tmp_path / 'nope')]) == 2


def test_an_output_that_cannot_be_written_gives_one_line(tmp_path, lockstep):
    values, trace = lockstep
    bag = write_bag(tmp_path / 'bag', trace, values)
    (tmp_path / 'file').write_text('x')
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)}
    result = subprocess.run([sys.executable, '-m', 'nftsmc_bringup.cli', 'analyze', str(bag),
                             '--out', str(tmp_path / 'file' / 'sub')],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('nftsmc: error: '), result.stderr


def test_summary_of_a_run_without_any_command_says_so():
    # a run interrupted before the first command (seen: Ctrl-C early on a slow machine)
    # printed a TypeError instead of its summary
    from nftsmc_analysis.recording import summary_lines
    from nftsmc_core.metrics import compute_metrics
    values = for_example(1)
    trace = simulate(EXAMPLES[1](), values, duration=0.01)
    trace.signals['u'] = np.full(trace.t.size, np.nan)
    metrics = compute_metrics(trace)
    assert metrics['max_abs_u'] is None
    lines = summary_lines(metrics, {'samples': trace.t.size}, values)
    assert 'max|u| = none (no command recorded)' in lines[2]


def test_a_bag_from_before_x0_was_a_parameter_starts_its_reference_at_the_models_x0(
        tmp_path):
    values = validate({**for_example(2), 'mode': 'lockstep'})
    trace = simulate(EXAMPLES[2](), values, duration=0.5)
    older = {name: value for name, value in values.items() if name != 'x0'}
    run = load_run(write_bag(tmp_path / 'bag', trace, older))
    assert run.params['x0'] == tuple(EXAMPLES[2]().x0) != for_example(1)['x0']
    reference = reference_trace(run)
    np.testing.assert_allclose(reference.x, trace.x, rtol=0, atol=1e-12)
