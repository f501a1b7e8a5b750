"""One candidate scored on a Monte-Carlo batch of the real simulator (tiny: 8 runs)."""
import pytest

from nftsmc_core.params import for_example
from nftsmc_tuning.objective import (OBJECTIVES, PENALTY, Problem, evaluate, evaluate_many,
                                    penalised)

PAPER = {name: for_example(1)[name] for name in ('kappa', 'gamma', 'lambda', 'mu', 'eta')}


def test_the_papers_gains_settle_every_run_of_the_batch(tiny_problem):
    result = evaluate(tiny_problem, PAPER, detail=True)
    assert result['feasible'] and result['violation'] == 0.0
    assert result['converged'] == 1.0 and result['runs'] == 8
    assert 0.0 < result['settle_p50'] <= result['settle'] <= result['settle_max'] < 6.0
    assert len(result['settle_runs']) == 8 and None not in result['settle_runs']
    assert 0.0 < result['peak_u'] < 100.0 and result['chattering'] > 0.0
    assert result['worker'] == 'local'
    assert penalised(result, 'settle') == result['settle']


def test_every_candidate_is_scored_on_the_same_runs(tiny_problem):
    # the first second of the tiny problem, scored on every objective: the same runs give
    # the same values to the bit, from the cached batch and from the batch drawn again
    short = Problem(tiny_problem.model, tiny_problem.params, tiny_problem.uncertainty,
                    tiny_problem.runs, tiny_problem.seed, 1.0, tiny_problem.u_max,
                    tuple(OBJECTIVES))
    first = evaluate(short, PAPER)['values']
    assert set(first) == set(OBJECTIVES)
    assert evaluate(short, PAPER)['values'] == first
    other = evaluate(short.with_batch(8, [0, 1]), PAPER)['values']
    assert other['peak_u'] != first['peak_u'] and other['chattering'] != first['chattering']
    assert evaluate(short, PAPER)['values'] == first


def test_a_command_beyond_u_max_makes_the_candidate_infeasible(tiny_problem):
    strict = Problem(tiny_problem.model, tiny_problem.params, tiny_problem.uncertainty,
                     tiny_problem.runs, tiny_problem.seed, tiny_problem.duration, u_max=2.0)
    result = evaluate(strict, PAPER)
    assert not result['feasible'] and result['over_limit'] == 1.0
    assert result['violation'] > 1.0
    assert penalised(result, 'settle') > PENALTY


def test_gains_too_slow_to_settle_are_infeasible(tiny_problem):
    result = evaluate(tiny_problem, {**PAPER, 'kappa': 0.1, 'gamma': 0.1, 'lambda': 1.0,
                                     'mu': 0.1})
    assert result['converged'] < 1.0 and not result['feasible']
    assert result['settle'] == pytest.approx(6.0)    # an unsettled run counts as the whole run


def test_a_generation_in_one_call_scores_each_candidate_as_alone(tiny_problem):
    candidates = [{'kappa': 1.0, 'gamma': 3.0}, {'kappa': 4.0, 'gamma': 0.5},
                  {'kappa': 0.3, 'gamma': 9.0}]
    together = evaluate_many(tiny_problem, candidates, detail=True)
    assert len(together) == 3 and all(result['compiled'] for result in together)
    for gains, result in zip(candidates, together):
        alone = evaluate(tiny_problem, gains, detail=True)
        for key in ('values', 'feasible', 'violation', 'settle_runs', 'peak_u', 'chattering'):
            assert result[key] == alone[key], (gains, key)
    assert len({result['values']['settle'] for result in together}) == 3


def tracking_problem(problem, **changes):
    return Problem(problem.model, problem.params, problem.uncertainty, problem.runs,
                   problem.seed, problem.duration, changes.get('u_max', problem.u_max),
                   ('tracking',))


def test_the_tracking_objective_scores_every_reference_on_the_batch(tiny_problem):
    from nftsmc_tuning.objective import TRACKING_REFERENCES
    problem = tracking_problem(tiny_problem)
    paper = evaluate(problem, PAPER)
    assert len(TRACKING_REFERENCES) == 4 and paper['feasible']
    assert 0.0 < paper['values']['tracking'] < 0.05      # the second half of 6 s runs
    assert paper['tracking_over_limit'] == 0.0
    # a slow law follows the references worse
    slow = evaluate(problem, {**PAPER, 'kappa': 0.2, 'gamma': 0.5})
    assert slow['values']['tracking'] > paper['values']['tracking']


def test_a_reference_the_actuator_cannot_follow_makes_the_candidate_infeasible(tiny_problem):
    # u_max = 10: regulation from the batch's x(0) stays inside it, some references do not
    regulation = evaluate(Problem(tiny_problem.model, tiny_problem.params,
                                  tiny_problem.uncertainty, tiny_problem.runs,
                                  tiny_problem.seed, tiny_problem.duration, 10.0), PAPER)
    assert regulation['feasible']
    tracking = evaluate(tracking_problem(tiny_problem, u_max=10.0), PAPER)
    assert tracking['tracking_over_limit'] > 0.0 and not tracking['feasible']
    assert tracking['violation'] == tracking['tracking_over_limit']
