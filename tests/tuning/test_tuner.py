"""nftsmc_tuning.tuner without the CLI: its checks raise TuningError before any study, and a
tiny two-objective run returns the tuned gains and writes its files through the writer it
is given."""
import pytest

from nftsmc_core.params import for_example, validate
from nftsmc_tuning import TuningError
from nftsmc_tuning.tuner import LABELS, TuneOptions, tune

#: the tiny problem of conftest.TINY
TINY = dict(runs=8, duration=6.0, validate_runs=8, workers=0)


def _scenario(**changes):
    return validate({**for_example(1), 'rate_hz': 250.0, 'substeps': 2, **changes})


def _refuse(*args, **kwargs):
    raise AssertionError('no file is written for options that are refused')


@pytest.mark.parametrize('changes, message', [
    (dict(params=_scenario(law='smc')), "not law = 'smc'"),
    (dict(objectives=('settle', 'speed')), "got 'settle,speed'"),
    (dict(objectives=' settle, settle'), "got ' settle, settle'"),
    (dict(u_max=500.0), 'exceeds'),
    (dict(workers=-1), '--workers must be >= 0'),
    (dict(gains='kappa,u_max'), 'not a tunable gain'),
    (dict(bounds=('kappa=5:1',)), 'LOW < HIGH'),
    (dict(objectives='settle,peak_u', population=1), '--population must be >= 2'),
], ids=['law', 'objective', 'repeated-objective', 'u-max', 'workers', 'gain', 'bound',
        'population'])
def test_bad_options_raise_tuning_error_before_any_study(tmp_path, changes, message):
    options = TuneOptions(**{'params': _scenario(), 'out': str(tmp_path / 'out'), **TINY,
                             **changes})
    with pytest.raises(TuningError) as raised:
        tune(options, _refuse, progress=_refuse)
    assert message in str(raised.value) and '\n' not in str(raised.value)
    assert not (tmp_path / 'out' / 'study.db').exists()


def test_a_pareto_run_returns_the_tuned_gains_and_writes_a_file_per_front_trial(tmp_path):
    written, lines = {}, []

    def write_params(values, path, header):
        written[path] = (dict(values), header)
        open(path, 'w').close()

    # generations of two (NSGA-II's smallest): the paper's gains and one other, then a
    # trial that beats the paper's on both objectives
    options = TuneOptions(_scenario(), trials=3, population=2, out=str(tmp_path),
                          objectives=('settle', 'peak_u'), gains=('kappa', 'lambda'),
                          command='nftsmc tune (test)', **TINY)
    result = tune(options, write_params, progress=lines.append)
    assert set(result.tuned) == {'kappa', 'lambda'}
    assert result.tuned != {name: _scenario()[name] for name in result.tuned}
    assert {name: result.params[name] for name in result.tuned} == result.tuned
    assert lines[0].startswith('tuning kappa, lambda of example1') and len(lines) == 4
    assert tuple(result.fresh) == LABELS
    assert result.params_file == str(tmp_path / 'params.yaml')
    assert result.report == str(tmp_path / 'report.md')
    assert len(result.pareto_files) == len(result.front) >= 1
    assert set(written) == {result.params_file, *result.pareto_files}
    values, header = written[result.params_file]
    assert values == dict(result.params)
    assert header.startswith('Gains tuned by: nftsmc tune (test)\n')


def test_an_unreachable_scheduler_leaves_no_study_that_would_refuse_the_next_run(tmp_path):
    out = tmp_path / 'out'
    options = TuneOptions(params=_scenario(), out=str(out), **{**TINY, 'workers': 2},
                          scheduler='tcp://127.0.0.1:1', timeout=0.2)
    with pytest.raises(TuningError) as raised:
        tune(options, _refuse, progress=lambda line: None)
    assert 'tcp://127.0.0.1:1' in str(raised.value) and '\n' not in str(raised.value)
    assert not (out / 'study.db').exists()
