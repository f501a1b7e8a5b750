"""``nftsmc tune`` end to end on a tiny problem, in this process: its files, that they load
(``nftsmc simulate --params``, the nodes' ``--params-file``), resume, errors, --apply."""
import json

import pytest
import yaml

from nftsmc_bringup import cli
from nftsmc_bringup.api.scenario import LOOP_NODES
from nftsmc_bringup.verb import tune as tune_verb
from nftsmc_core.params import for_example, specs_for, validate

from .conftest import TINY, once_per_session

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def _tune_and_resume(out):
    runs = []
    for trials in (4, 6):
        argv = ['tune', '--workers', '0', '--trials', str(trials), '--population', '4',
                '--out', str(out), *TINY]
        status = cli.main(argv)
        runs.append(status)
    return runs


@pytest.fixture(scope='module')
def tuned(tmp_path_factory):
    """One tiny study of 4 trials in this process, then resumed to 6: (folder, exit
    statuses); once per session (the tests below only read the folder)."""
    return once_per_session(tmp_path_factory, 'tune', _tune_and_resume)


def _stored(out):
    import optuna
    return optuna.load_study(study_name='nftsmc-tune', storage=f'sqlite:///{out}/study.db')


def test_tune_writes_params_report_and_figures(tuned):
    out, statuses = tuned
    assert statuses == [0, 0]
    report = (out / 'report.md').read_text()
    for name in ('convergence.png', 'paper_case.png', 'fresh_cases.png'):
        assert (out / name).read_bytes().startswith(PNG_MAGIC)
        assert f']({name})' in report
    assert "## The paper's case" in report and '## Fresh Monte-Carlo cases' in report
    summary = json.loads((out / 'tuning.json').read_text())
    assert summary['trials'] == 6 and summary['workers_used'] == ['local']
    assert set(summary['tuned_gains']) == {'kappa', 'gamma', 'lambda', 'mu', 'eta', 'c1', 'c0',
                                           'k', 'beta', 'epsilon'}
    # a trial of the resumed run beat the paper's gains, so the files below tell them apart
    paper = for_example(1)
    assert any(value != paper[name] for name, value in summary['tuned_gains'].items())


def test_a_resumed_study_keeps_its_trials_and_goes_on_to_the_total(tuned):
    out, _ = tuned
    trials = _stored(out).trials
    assert len(trials) == 6 and all(t.state.name == 'COMPLETE' for t in trials)
    assert trials[0].user_attrs['origin'] == 'start (paper gains)'


def test_the_tuned_file_holds_each_nodes_parameters_with_the_tuned_gains(tuned):
    out, _ = tuned
    document = yaml.safe_load((out / 'params.yaml').read_text())
    gains = json.loads((out / 'tuning.json').read_text())['tuned_gains']
    assert set(document) == set(LOOP_NODES)
    for node in LOOP_NODES:
        section = document[node]['ros__parameters']
        validate(section, node=node)                  # complete and admissible for that node
        for name, value in gains.items():
            if name in section:
                assert section[name] == pytest.approx(value)
    assert {s.name for s in specs_for('controller')} >= {'kappa', 'c1', 'eta'}


def test_simulate_loads_the_tuned_file_with_params(tuned, tmp_path):
    out, _ = tuned
    gains = json.loads((out / 'tuning.json').read_text())['tuned_gains']
    assert cli.main(['simulate', '--params', str(out / 'params.yaml'), '--duration', '1',
                     '--out', str(tmp_path / 'sim')]) == 0
    run = json.loads((tmp_path / 'sim' / 'metrics.json').read_text())['run']['params']
    assert {name: run[name] for name in gains} == pytest.approx(gains)
    assert run['rate_hz'] == 250.0


def test_the_nodes_start_with_the_tuned_file_as_params_file(tuned):
    from ros.simloop import SimLoop
    out, _ = tuned
    document = yaml.safe_load((out / 'params.yaml').read_text())
    loop = SimLoop(1, ros_args=['--params-file', str(out / 'params.yaml')], rate_hz=250.0,
                   drop_seed=0)     # the harness's own drop_seed would go on top
    try:
        loop.step(20)
        for name, node in loop.nodes.items():
            section = document[name]['ros__parameters']
            assert {k: node.params.values[k] for k in section} == pytest.approx(
                {k: tuple(v) if isinstance(v, list) else v for k, v in section.items()}), name
    finally:
        loop.close()


def test_resuming_with_other_options_is_one_line_and_exit_2(tuned, capsys):
    out, _ = tuned
    capsys.readouterr()
    argv = ['tune', '--workers', '0', '--trials', '6', '--out', str(out), *TINY]
    argv[argv.index('8')] = '16'                      # --runs 16 instead of 8
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('nftsmc: error: ') and err.count('\n') == 1 and 'runs' in err


@pytest.mark.parametrize('extra, message', [
    (['--bound', 'kappa=5:1'], 'LOW < HIGH'),
    (['--bound', 'eta=0.2:0.9'], 'outside'),
    (['--bound', 'lamda=1:3'], "unknown parameter 'lamda'"),
    (['--gains', 'kappa,u_max'], 'not a tunable gain'),
    (['--objective', 'settle,speed'], '--objective'),
    (['--population', '2'], '--population must be >= 4'),
    (['--u-max', '500'], 'exceeds'),
    (['--b-uncertainty', '1.5'], 'argument --b-uncertainty'),
    (['law=smc'], 'not law'),
], ids=['lower-above-upper', 'outside-schema', 'unknown', 'not-tunable', 'objective',
        'population', 'u-max', 'b-uncertainty', 'law'])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, message):
    status = cli.main(['tune', '--workers', '0', '--trials', '2', '--out', str(tmp_path),
                       *TINY, *extra])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith('nftsmc: error: ') and err.count('\n') == 1 and message in err, err


def test_no_feasible_trial_is_one_line_and_exit_2(tmp_path, capsys):
    argv = ['tune', '--workers', '0', '--trials', '2', '--population', '4', '--u-max', '1',
            '--out', str(tmp_path), *TINY]
    argv[argv.index('--duration') + 1] = '1'      # |u| > 1 comes long before 1 s
    status = cli.main(argv)
    captured = capsys.readouterr()
    assert status == 2
    assert captured.err.count('\n') == 1
    assert captured.err.startswith('nftsmc: error: no feasible trial in 2:')
    assert '100% of runs reach u_max' in captured.err
    assert captured.out.count('\ntrial ') == 2 and 'best: none feasible yet' in captured.out
    assert not (tmp_path / 'params.yaml').exists()


class FakeTool:
    """ParameterTool's interface, recording requests; rejects what ``reject`` names."""

    requests, reject = [], set()

    def __init__(self, remote, timeout, context=None):
        self.remote = remote if remote.startswith('/') else '/' + remote

    def set(self, values):
        FakeTool.requests.append((self.remote, dict(values)))
        refused = sorted(FakeTool.reject & set(values))
        return (not refused, f'{refused} refused' if refused else '')

    def close(self):
        pass


@pytest.fixture
def fake_tool(monkeypatch):
    import nftsmc_bringup.api.parameters as parameters
    monkeypatch.setattr(parameters, 'ParameterTool', FakeTool)
    FakeTool.requests, FakeTool.reject = [], set()
    return FakeTool


GAINS = {'kappa': 1.5, 'lambda': 9.0, 'eta': 0.7, 'k': 3.0, 'beta': 1.2, 'epsilon': 0.8}


@pytest.mark.parametrize('node, observer', [('controller', '/observer'),
                                            ('/rig1/controller', '/rig1/observer')])
def test_apply_sends_one_request_to_the_controller_and_one_to_its_observer(
        fake_tool, node, observer):
    assert tune_verb._apply(node, None, GAINS) == 0
    assert fake_tool.requests == [
        ('/' + node.lstrip('/'), {'kappa': 1.5, 'lambda': 9.0, 'eta': 0.7}),
        (observer, {'k': 3.0, 'beta': 1.2, 'epsilon': 0.8})]


def test_apply_stops_at_a_rejected_request_with_exit_1(fake_tool, capsys):
    fake_tool.reject = {'eta'}
    assert tune_verb._apply('controller', 'obs', GAINS) == 1
    assert len(fake_tool.requests) == 1
    assert 'rejected' in capsys.readouterr().err


def test_apply_sets_the_gains_on_running_controller_and_observer_nodes():
    """Through the real parameter services of the nodes, in this process (own context,
    discovery off, a domain of its own), spun by a background executor."""
    import os
    import threading

    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    from integration.harness import new_domain
    from nftsmc_controller.controller_node import ControllerNode
    from nftsmc_observer.observer_node import ObserverNode

    context = rclpy.Context()
    before = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    try:
        rclpy.init(context=context, domain_id=new_domain())
    finally:
        if before is None:
            del os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']
        else:
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = before
    nodes = [ControllerNode(context=context), ObserverNode(context=context)]
    executor = MultiThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        assert tune_verb._apply('controller', None, GAINS, context=context) == 0
        controller, observer = (node.params.values for node in nodes)
        assert {k: controller[k] for k in ('kappa', 'lambda', 'eta')} == \
            {'kappa': 1.5, 'lambda': 9.0, 'eta': 0.7}
        assert {k: observer[k] for k in ('k', 'beta', 'epsilon')} == \
            {'k': 3.0, 'beta': 1.2, 'epsilon': 0.8}
        # an inadmissible value is refused by the node, and nothing of that request is set
        assert tune_verb._apply('controller', None, {'kappa': 2.5, 'eta': 1.2},
                                context=context) == 1
        assert nodes[0].params.values['kappa'] == 1.5
    finally:
        executor.shutdown()
        spinner.join(timeout=5.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
