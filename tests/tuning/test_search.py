"""The search (nftsmc_tuning.study) on synthetic objectives: it finds a known optimum,
respects feasibility, gives a Pareto front, is reproducible and resumes."""
import math

import optuna
import pytest

from nftsmc_tuning import TuningError
from nftsmc_tuning.executors import InlineExecutor
from nftsmc_tuning.space import SearchSpace
from nftsmc_tuning.study import best_trials, open_study, run_study

from .conftest import OPTIMUM, bowl, trade_off

SPACE = SearchSpace.build(('kappa', 'lambda'))
START = {'kappa': 1.0, 'lambda': 10.0}


def search(score, trials, objectives=('settle',), seed=0, path=None, population=6,
           settings=None):
    study, _ = open_study(path, settings or {'test': 1}, objectives, seed, population, START)
    return run_study(study, SPACE, score, trials, InlineExecutor(), population, objectives,
                     progress=lambda line: None)


def test_cma_es_finds_the_minimum_of_a_quadratic_bowl_and_stays_feasible():
    study = search(bowl, 60)
    best = best_trials(study)[0]
    assert best.user_attrs['feasible']
    for name, value in OPTIMUM.items():
        assert abs(math.log(best.params[name] / value)) < 0.1, (name, best.params)
    # the first trial is the start point (the paper's gains), the reference of the report
    assert study.trials[0].params == START
    # infeasible trials were charged more than any feasible one
    feasible = [t.values[0] for t in study.trials if t.user_attrs['feasible']]
    infeasible = [t.values[0] for t in study.trials if not t.user_attrs['feasible']]
    assert infeasible and min(infeasible) > max(feasible)


def test_several_objectives_give_a_pareto_front_of_non_dominated_trials():
    study = search(trade_off, 24, objectives=('settle', 'peak_u'), population=8)
    front = best_trials(study)
    assert len(front) >= 3
    for a in front:
        for b in study.trials:
            dominates = all(x <= y for x, y in zip(b.values, a.values)) and b.values != a.values
            assert not dominates, (a.number, b.number)


def test_the_same_seed_gives_the_same_trials_and_another_seed_others():
    first, again, other = (search(bowl, 12, seed=seed) for seed in (3, 3, 4))
    assert [t.params for t in first.trials] == [t.params for t in again.trials]
    assert [t.params for t in first.trials][1:] != [t.params for t in other.trials][1:]


def test_a_study_resumes_with_its_trials_and_reevaluates_one_that_was_interrupted(tmp_path):
    path = str(tmp_path / 'study.db')
    study = search(bowl, 8, path=path)
    before = [(t.params, t.values) for t in study.trials]
    # an interrupted run: a trial was asked and never told
    hanging, _ = open_study(path, {'test': 1}, ('settle',), 0, 6, START)
    asked = hanging.ask(SPACE.distributions()).number
    resumed = search(bowl, 12, path=path)
    trials = resumed.trials
    assert [(t.params, t.values) for t in trials[:8]] == before
    assert trials[asked].state == optuna.trial.TrialState.COMPLETE
    assert trials[asked].values[0] == pytest.approx(bowl(trials[asked].params)['values']['settle'])
    assert sum(t.state == optuna.trial.TrialState.COMPLETE for t in trials) == 12
    assert len(trials) == 12


def test_a_stored_study_of_other_settings_is_refused_naming_what_differs(tmp_path):
    path = str(tmp_path / 'study.db')
    search(bowl, 2, path=path, settings={'runs': 8, 'seed': 0})
    with pytest.raises(TuningError, match='other runs'):
        search(bowl, 4, path=path, settings={'runs': 16, 'seed': 0})


def test_each_line_tells_the_time_left_at_this_runs_pace():
    from nftsmc_tuning.study import _Remaining
    now = [100.0]
    remaining = _Remaining(2, 10, clock=lambda: now[0])    # resumed: 2 trials held
    now[0] = 108.0                                          # 4 trials of this run in 8 s
    assert remaining.text(6) == '  ~0m08s left'
    now[0] = 160.0
    assert remaining.text(7) == '  ~0m36s left'             # 12 s a trial, 3 left
    assert remaining.text(10) == ''


def test_a_search_reports_every_trial_with_the_time_left_but_the_last():
    lines = []
    study, _ = open_study(None, {'test': 1}, ('settle',), 0, 4, START)
    run_study(study, SPACE, bowl, 8, InlineExecutor(), 4, ('settle',), progress=lines.append)
    assert [line.split(' (')[0] for line in lines] == [f'trial {k}/8' for k in range(1, 9)]
    assert all(line.endswith('s left') for line in lines[:-1])
    assert not lines[-1].endswith('left')
