"""The ``nftsmc`` command line (nftsmc_bringup.cli): user errors and a real simulate run."""
import csv
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from nftsmc_bringup import cli
from nftsmc_bringup.api import CliError
from nftsmc_bringup.api.scenario import load_params_file, parse_override, resolve_params
from nftsmc_core import params as schema

REPO = pathlib.Path(__file__).resolve().parents[2]
ENV = {**os.environ, 'PYTHONPATH': os.pathsep.join(
    [str(REPO / 'src' / name) for name in ('nftsmc_core', 'nftsmc_bringup', 'nftsmc_analysis')])}

REQUIRED_COLUMNS = ('t', 'x1', 'x2', 'x3', 'u', 'udot', 'd', 'd_hat', 'd_hat_f', 's_o', 's',
                    'sigma')
METRIC_KEYS = ('settle_time', 'settle_threshold', 'x_final_norm', 'max_abs_u', 'ise_x', 'ise_u',
               'tv_u', 'observer_transient', 'rms_observer_error_filtered',
               'rms_observer_error_raw', 'saturated_samples', 'held_samples', 'samples')
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture
def files(tmp_path):
    """Parameter files of every kind the error cases need."""
    (tmp_path / 'invalid.yaml').write_text('kappa: [1.0, 2.0\nbeta: : :\n')
    (tmp_path / 'list.yaml').write_text('- kappa\n- beta\n')
    (tmp_path / 'empty.yaml').write_text('')
    (tmp_path / 'unknown.yaml').write_text('kappa: 1.5\nlamda: 3.0\n')
    (tmp_path / 'bad_eta.yaml').write_text('eta: 1.2\n')
    (tmp_path / 'ros.yaml').write_text(
        'observer:\n  ros__parameters:\n    beta: 1.25\n    tau_d: 0.02\n'
        'controller:\n  ros__parameters:\n    kappa: 1.5\n    law: nftsmc\n')
    (tmp_path / 'flat.yaml').write_text('kappa: 1.75\nderivative_mode: delayed\n')
    return tmp_path


def run_main(argv, capsys):
    status = cli.main(argv)
    out, err = capsys.readouterr()
    return status, out, err


# --- bad input: one line on stderr, exit status 2, no traceback -----------------------------

BAD_INPUT = [
    pytest.param(['--example', '3'], id='unknown-example'),
    pytest.param(['--example', 'one'], id='non-numeric-example'),
    pytest.param(['--law', 'pid'], id='unknown-law'),
    pytest.param(['law=pid'], id='unknown-law-override'),
    pytest.param(['--rate', '0'], id='rate-zero'),
    pytest.param(['--rate', '-100'], id='rate-negative'),
    pytest.param(['--rate', 'fast'], id='rate-not-a-number'),
    pytest.param(['--rate', 'nan'], id='rate-nan'),
    pytest.param(['rate_hz=0'], id='rate-zero-override'),
    pytest.param(['--duration', '0'], id='duration-zero'),
    pytest.param(['--duration', '-2'], id='duration-negative'),
    pytest.param(['kappa'], id='override-without-equals'),
    pytest.param(['=1.0'], id='override-without-name'),
    pytest.param(['kappa=abc'], id='override-not-a-number'),
    pytest.param(['kappa=[1, 2'], id='override-unreadable-yaml'),
    pytest.param(['kappa=0'], id='gain-zero'),
    pytest.param(['kappa=-1'], id='gain-negative'),
    pytest.param(['lamda=3'], id='unknown-parameter'),
    pytest.param(['eta=1.2'], id='eta-above-one'),
    pytest.param(['eta=0.5'], id='eta-at-one-half'),
    pytest.param(['p0=5'], id='p0-not-below-q0'),
    pytest.param(['use_observer=1'], id='bool-as-int'),
    pytest.param(['pp_poles=[-1, -2]'], id='poles-wrong-length'),
    pytest.param(['model=no_such_module_xyz:P'], id='unloadable-plant'),
    pytest.param(['--plant', 'os:path'], id='not-a-plant'),
    pytest.param(['--example', '1', '--plant', 'x:y'], id='example-and-plant'),
    pytest.param(['--params', '{tmp}/missing.yaml'], id='missing-params-file'),
    pytest.param(['--params', '{tmp}'], id='params-file-is-a-directory'),
    pytest.param(['--params', '{tmp}/invalid.yaml'], id='invalid-yaml'),
    pytest.param(['--params', '{tmp}/list.yaml'], id='yaml-not-a-mapping'),
    pytest.param(['--params', '{tmp}/empty.yaml'], id='empty-yaml'),
    pytest.param(['--params', '{tmp}/unknown.yaml'], id='unknown-name-in-file'),
    pytest.param(['--params', '{tmp}/bad_eta.yaml'], id='bad-value-in-file'),
    pytest.param(['--bogus-flag'], id='unknown-option'),
]


@pytest.mark.parametrize('args', BAD_INPUT)
def test_bad_simulate_input_prints_one_error_line_and_exits_2(args, files, capsys, tmp_path):
    argv = ['simulate', '--duration', '0.01', '--out', str(tmp_path / 'out')]
    argv += [a.replace('{tmp}', str(files)) for a in args]
    status, out, err = run_main(argv, capsys)
    assert status == 2
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith('nftsmc: error: ')
    assert 'Traceback' not in err and out == ''
    assert not (tmp_path / 'out').exists()         # nothing was run or written


@pytest.mark.parametrize('argv', [[], ['fly'], ['simulate', '--law'],
                                  ['bench-loop'],
                                  ['compare-laws', '--duration', '0'],
                                  ['run', '--composed', '--duration', '0']])
def test_bad_verbs_and_missing_values_are_user_errors_too(argv, capsys):
    status, _, err = run_main(argv, capsys)
    assert status == 2 and len(err.splitlines()) == 1 and err.startswith('nftsmc: error: ')


@pytest.mark.parametrize('args, mentions', [
    (['--law', 'pid'], 'pid'),
    (['eta=1.2'], 'eta'),
    (['lamda=3'], 'lamda'),
    (['kappa=abc'], 'kappa'),
    (['--params', '{tmp}/missing.yaml'], 'missing.yaml'),
])
def test_error_line_names_the_offending_input(args, mentions, files, capsys):
    argv = ['simulate'] + [a.replace('{tmp}', str(files)) for a in args]
    _, _, err = run_main(argv, capsys)
    assert mentions in err


@pytest.mark.parametrize('args', [
    ['--law', 'pid'],
    ['eta=1.2'],
    ['--params', '{tmp}/invalid.yaml'],
    ['--rate', '0'],
])
def test_bad_input_in_a_real_process_exits_2_with_one_stderr_line(args, files, tmp_path):
    argv = [a.replace('{tmp}', str(files)) for a in args]
    result = subprocess.run([sys.executable, '-m', 'nftsmc_bringup.cli', 'simulate', '--duration',
                             '0.01', *argv], env=ENV, cwd=tmp_path, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1, result.stderr
    assert result.stderr.startswith('nftsmc: error: ')
    assert 'Traceback' not in result.stderr and result.stdout == ''


# --- parameter sources ---------------------------------------------------------------------------

def test_parse_override_reads_the_value_as_yaml():
    assert parse_override('kappa=1.5') == ('kappa', 1.5)
    assert parse_override('use_observer=false') == ('use_observer', False)
    assert parse_override('pp_poles=[-1, -2, -3]') == ('pp_poles', [-1, -2, -3])
    assert parse_override(' law = smc') == ('law', 'smc')


def test_a_ros_params_file_is_flattened_over_its_nodes(files):
    values = load_params_file(files / 'ros.yaml')
    assert values == {'beta': 1.25, 'tau_d': 0.02, 'kappa': 1.5, 'law': 'nftsmc'}


def test_a_ros_params_file_giving_nodes_different_values_is_refused_in_one_line(tmp_path):
    path = tmp_path / 'per_node.yaml'
    path.write_text('observer:\n  ros__parameters:\n    thread_priority: 40\n    k: 2.0\n'
                    'plant:\n  ros__parameters:\n    thread_priority: 60\n    k: 2.0\n')
    with pytest.raises(CliError, match=r'thread_priority is 40 for observer but 60 for plant'):
        load_params_file(path)
    path.write_text('observer:\n  ros__parameters:\n    niceness: -5\n'
                    'plant:\n  ros__parameters:\n    niceness: -5\n')
    assert load_params_file(path) == {'niceness': -5}          # the same value: one value


@pytest.mark.parametrize('name', ['ros.yaml', 'flat.yaml'])
def test_resolve_params_applies_a_params_file_over_the_example(files, name):
    params = resolve_params(example=2, params_file=files / name)
    expected = load_params_file(files / name)
    for key, value in expected.items():
        assert params[key] == value
    untouched = set(schema.EXAMPLE_PARAMS[2]) - set(expected)
    for key in untouched:
        assert params[key] == schema.EXAMPLE_PARAMS[2][key]
    assert params['model'] == 'example2'


def test_later_sources_win_file_then_flags_then_overrides(files):
    params = resolve_params(example=1, params_file=files / 'flat.yaml', law='smc', rate=500.0,
                                overrides=('kappa=2.5', 'law=ftsmc'))
    assert params['kappa'] == 2.5                 # override over file
    assert params['law'] == 'ftsmc'               # override over --law
    assert params['rate_hz'] == 500.0
    assert params['derivative_mode'] == 'delayed'  # from the file


def test_the_main_jobs_rate_applies_where_no_source_names_one(files, tmp_path):
    from nftsmc_bringup.api.loop import REALTIME_RATE_HZ, loop_rate
    def rate(**sources):
        return resolve_params(example=1, rate_for_mode=loop_rate, **sources)['rate_hz']
    assert REALTIME_RATE_HZ != schema.defaults()['rate_hz']     # else this proves nothing
    assert rate() == REALTIME_RATE_HZ                          # realtime, named nowhere
    assert rate(overrides=('mode=lockstep',)) == schema.defaults()['rate_hz']
    assert rate(rate=1000.0) == 1000.0                         # --rate
    assert rate(overrides=('rate_hz=250',)) == 250.0
    named = tmp_path / 'rate.yaml'
    named.write_text('rate_hz: 200.0\n')
    assert rate(params_file=named) == 200.0                    # the user's file
    assert rate(params_file=files / 'flat.yaml') == REALTIME_RATE_HZ   # a file without one
    assert resolve_params(example=1)['rate_hz'] == schema.defaults()['rate_hz']   # simulate


# --- a successful run ------------------------------------------------------------------------

def strict_json(text):
    def refuse(constant):
        raise ValueError(f'non-standard JSON constant {constant}')
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope='module')
def simulate_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('run') / 'ex1'
    status = cli.main(['simulate', '--duration', '2', '--out', str(out)])
    return status, out


def test_simulate_succeeds_and_writes_trace_metrics_and_figures(simulate_run):
    status, out = simulate_run
    assert status == 0
    assert (out / 'trace.csv').is_file() and (out / 'metrics.json').is_file()
    pngs = sorted(out.glob('*.png'))
    assert len(pngs) >= 4                         # states, control, surfaces, observer
    for png in pngs:
        assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 1000


def test_trace_csv_has_the_required_columns_and_one_row_per_sample(simulate_run):
    _, out = simulate_run
    with open(out / 'trace.csv') as stream:
        rows = list(csv.reader(stream))
    header = rows[0]
    for column in REQUIRED_COLUMNS:
        assert column in header, column
    assert len(rows) == 1 + 2001                  # 2 s at the default 1 kHz, k = 0 .. 2000
    data = np.array(rows[1:], dtype=float)
    assert np.all(np.isfinite(data))
    t = data[:, header.index('t')]
    np.testing.assert_allclose(t[[0, -1]], [0.0, 2.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data[0, [header.index(c) for c in ('x1', 'x2', 'x3')]],
                               (-1.0, 1.5, 1.0), rtol=0)


def test_metrics_json_holds_the_metric_keys_consistent_with_the_trace(simulate_run):
    _, out = simulate_run
    document = strict_json((out / 'metrics.json').read_text())
    metrics = document['metrics']
    for key in METRIC_KEYS:
        assert key in metrics, key
    with open(out / 'trace.csv') as stream:
        rows = list(csv.reader(stream))
    header, last = rows[0], np.array(rows[-1], dtype=float)
    final = np.linalg.norm([last[header.index(c)] for c in ('x1', 'x2', 'x3')])
    np.testing.assert_allclose(metrics['x_final_norm'], final, rtol=1e-9)
    u = np.array([float(r[header.index('u')]) for r in rows[1:]])
    np.testing.assert_allclose(metrics['max_abs_u'], np.max(np.abs(u)), rtol=1e-9)
    assert metrics['samples'] == len(rows) - 1
    assert document['run']['params']['law'] == 'nftsmc'


def test_simulate_accepts_a_ros_params_file(files, tmp_path, capsys):
    out = tmp_path / 'ros_run'
    status, stdout, err = run_main(['simulate', '--duration', '1.5', '--params',
                                    str(files / 'ros.yaml'), '--out', str(out)], capsys)
    assert status == 0, err
    params = strict_json((out / 'metrics.json').read_text())['run']['params']
    assert params['beta'] == 1.25 and params['kappa'] == 1.5 and params['tau_d'] == 0.02
    assert 'example1' in stdout


def test_params_verb_prints_one_table_row_per_parameter(capsys):
    status, out, _ = run_main(['tables', 'parameters'], capsys)
    assert status == 0
    for spec in schema.SCHEMA:
        assert f'`{spec.name}`' in out
