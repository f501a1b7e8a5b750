"""Candidates evaluated on a Dask LocalCluster: both workers run trials, and the study is
the one this process would have run alone (the result depends on the seed, not on the
workers)."""
import functools

import pytest

from nftsmc_tuning.executors import DaskExecutor, InlineExecutor
from nftsmc_tuning.objective import Problem, evaluate, evaluate_many
from nftsmc_tuning.space import SearchSpace
from nftsmc_tuning.study import open_study, run_study

SPACE = SearchSpace.build(('kappa', 'gamma', 'lambda'))
START = {'kappa': 1.0, 'gamma': 3.0, 'lambda': 10.0}


def tune(executor, problem, trials=4, population=4, shares=False):
    study, _ = open_study(None, {}, problem.objectives, 0, population, START)
    lines = []
    run_study(study, SPACE, functools.partial(evaluate, problem), trials, executor,
              population, problem.objectives, progress=lines.append,
              score_many=functools.partial(evaluate_many, problem) if shares else None)
    return study, lines


@pytest.mark.parametrize('shares', (False, True), ids=('a task a candidate', 'a share a worker'))
def test_a_local_cluster_runs_trials_on_both_its_workers(tiny_problem, shares):
    # The first second of the tiny problem, scored by peak |u|: a value of its own for
    # every candidate (none settles that soon), so a result told to another trial shows.
    problem = Problem(tiny_problem.model, tiny_problem.params, tiny_problem.uncertainty,
                      tiny_problem.runs, tiny_problem.seed, 1.0, tiny_problem.u_max,
                      ('peak_u',))
    executor = DaskExecutor.local(n_workers=2)
    try:
        workers = executor.workers
        study, lines = tune(executor, problem, shares=shares)
    finally:
        executor.close()
    assert len(workers) == 2
    assert {t.user_attrs['worker'] for t in study.trials} == set(workers)
    assert len(lines) == 4 and lines[-1].startswith('trial 4/4')
    assert len({t.values[0] for t in study.trials}) == 4
    alone, _ = tune(InlineExecutor(), problem)
    assert [(t.params, t.values) for t in study.trials] == \
        [(t.params, t.values) for t in alone.trials]


@pytest.mark.filterwarnings('ignore:Port .* is already in use')
def test_tune_runs_on_a_cluster_that_already_runs_given_by_its_address(tmp_path):
    import json

    from distributed import Client, LocalCluster

    from nftsmc_bringup import cli

    from .conftest import TINY
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.wait_for_workers(2)           # as a cluster that already runs: workers are up
        status = cli.main(['tune', '--scheduler', cluster.scheduler_address, '--trials', '4',
                           '--population', '4', '--out', str(tmp_path), *TINY])
        workers = set(cluster.scheduler_info['workers'])
    assert status == 0
    summary = json.loads((tmp_path / 'tuning.json').read_text())
    assert summary['executor'] == f'Dask scheduler {cluster.scheduler_address}'
    assert set(summary['workers_used']) == workers
