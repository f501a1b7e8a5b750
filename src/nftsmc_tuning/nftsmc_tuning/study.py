"""The search: an Optuna study asked and told generation by generation.

One objective: CMA-ES (``optuna.samplers.CmaEsSampler``), started at the paper's gains
(the reference gains of the scenario, clipped to the bounds);
infeasible candidates are charged :data:`~.objective.PENALTY`.  Several objectives:
NSGA-II (``NSGAIISampler``) with the constraint violation as its constraint, giving a
Pareto front.  The first trial of a new study is the paper's gains (clipped to the
bounds), so every report has them as a reference point.

A generation of ``population`` candidates is asked at once, evaluated in parallel on an
executor (:mod:`.executors`), and told in trial order once all are back: the result
depends on the seed, not on how many workers there are or which finished first.  The
study lives in SQLite (``optuna.storages.RDBStorage``); opening the same file again
resumes it: trials that were being evaluated when the run was interrupted are
evaluated again with their parameters, and the search goes on to ``trials`` in all.
"""
import json
import math
import time
import warnings

import optuna

from . import TuningError
from .objective import broken_constraints, penalised

__all__ = ['STUDY_NAME', 'open_study', 'run_study', 'best_trials', 'feasible_trials',
           'default_population']

STUDY_NAME = 'nftsmc-tune'
MULTI_OBJECTIVE_POPULATION = 16


def default_population(n_gains, n_objectives):
    """CMA-ES's own population size 4 + ⌊3 ln n⌋, or 16 for NSGA-II."""
    if n_objectives > 1:
        return MULTI_OBJECTIVE_POPULATION
    return 4 + int(3 * math.log(n_gains))


def _sampler(n_objectives, seed, population, start):
    if n_objectives == 1:
        # CMA-ES starts at the reference gains: often the only point known to work, and the
        # centre of the bounds may lie where nothing converges.  (x0 is deprecated since
        # Optuna 4.9, to go in 6.0; requirements.txt pins 5.0.)
        with warnings.catch_warnings():
            warnings.filterwarnings('ignore', '`x0`', FutureWarning)
            return optuna.samplers.CmaEsSampler(x0=start, seed=seed, popsize=population,
                                                n_startup_trials=0,
                                                warn_independent_sampling=False)
    # the constraint is each trial's violation (Trial.set_constraint): feasible at 0
    return optuna.samplers.NSGAIISampler(seed=seed, population_size=population)


def open_study(path, settings, objectives, seed, population, start):
    """Create the study in the SQLite file ``path``, or open it to resume (``path`` None:
    a study in memory, for tests and benchmarks).

    ``settings`` (JSON-able) are kept with the study; a study of other settings in the
    same file is refused (:class:`TuningError` naming what differs).  ``start``: the
    gains of the first trial of a new study (the paper's), where CMA-ES starts.
    Returns (study, number of trials it already holds).
    """
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings('ignore', category=optuna.exceptions.ExperimentalWarning)
    storage = (optuna.storages.InMemoryStorage() if path is None
               else optuna.storages.RDBStorage(f'sqlite:///{path}'))
    settings = json.loads(json.dumps(settings))        # as it reads back from storage
    existing = None
    try:
        existing = optuna.load_study(study_name=STUDY_NAME, storage=storage)
    except KeyError:
        pass
    held = 0
    if existing is not None:
        stored = existing.user_attrs.get('settings', {})
        differ = sorted(key for key in set(stored) | set(settings)
                        if stored.get(key) != settings.get(key))
        if differ:
            raise TuningError(f'{path} holds a study with other {", ".join(differ)}: give the '
                              'same options to resume it, or another --out')
        held = len(existing.trials)
    # a resumed run continues with fresh draws: seeded from the seed and the trials so far
    sampler = _sampler(len(objectives), seed + held, population, start)
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, sampler=sampler,
                                directions=['minimize'] * len(objectives),
                                load_if_exists=True)
    if existing is None:
        study.set_user_attr('settings', settings)
        study.set_user_attr('objectives', list(objectives))
        study.enqueue_trial(start, user_attrs={'origin': 'start (paper gains)'})
    return study, held


def _finished(study):
    return [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]


def feasible_trials(study):
    return [t for t in _finished(study) if t.user_attrs.get('feasible')]


def best_trials(study):
    """The best feasible trial (one objective) or the feasible Pareto front, in trial order."""
    feasible = feasible_trials(study)
    if not feasible:
        return []
    if len(study.directions) == 1:
        return [min(feasible, key=lambda t: (t.values[0], t.number))]
    front = [t for t in feasible if not any(_dominates(o, t) for o in feasible)]
    return sorted(front, key=lambda t: t.number)


def _dominates(a, b):
    return all(x <= y for x, y in zip(a.values, b.values)) and a.values != b.values


def run_study(study, space, score, trials, executor, population, objectives, progress=print,
              score_many=None):
    """Run ``study`` until it holds ``trials`` finished trials.

    ``score(gains) -> result`` is the objective (a dict as :func:`.objective.evaluate`
    returns: ``values``, ``feasible``, ``violation``, ...); it must be picklable for a Dask
    executor.  ``score_many(list of gains) -> list of results``, if given, is used instead:
    a generation goes out as one share per worker (:meth:`run_shares` of the executors).
    ``progress(line)`` gets one line per finished trial.
    """
    distributions = space.distributions()
    interrupted = [optuna.trial.Trial(study, t._trial_id) for t in study.trials
                   if t.state == optuna.trial.TrialState.RUNNING]
    done = len(_finished(study))
    clock = _Remaining(done, trials)
    while done < trials:
        generation = interrupted[:trials - done]
        interrupted = interrupted[len(generation):]
        while len(generation) < min(population, trials - done):
            generation.append(study.ask(distributions))
        results = [None] * len(generation)
        candidates = [{n: t.params[n] for n in space.names} for t in generation]
        finished = (executor.run(score, [(gains,) for gains in candidates])
                    if score_many is None else executor.run_shares(score_many, candidates))
        for index, result in finished:
            results[index] = result
            done += 1
            progress(_progress_line(study, generation[index], result, done, trials,
                                    objectives, results) + clock.text(done))
        for trial, result in zip(generation, results):
            _record(trial, result, constrained=len(objectives) > 1)
            values = (penalised(result, objectives[0]) if len(objectives) == 1
                      else [result['values'][name] for name in objectives])
            study.tell(trial, values)
    return study


class _Remaining:
    """The time left, at the pace of this call's trials so far (a resumed study's earlier
    trials do not count: they ran at another time)."""

    def __init__(self, done, trials, clock=time.monotonic):
        self.clock = clock
        self.start, self.first, self.trials = clock(), done, trials

    def text(self, done):
        if done >= self.trials:
            return ''
        pace = (self.clock() - self.start) / max(done - self.first, 1)
        seconds = round(pace * (self.trials - done))
        return f'  ~{seconds // 60}m{seconds % 60:02d}s left'


def _record(trial, result, constrained):
    for key, value in result.items():
        if key != 'values':
            trial.set_user_attr(key, value)
    trial.set_user_attr('objective_values', result['values'])
    if constrained:       # NSGA-II's convention: feasible when every value is <= 0
        trial.set_constraint('violation', result['violation'])


def _progress_line(study, trial, result, done, trials, objectives, pending):
    values = '  '.join(f'{name} {result["values"][name]:.4g}' for name in objectives)
    state = 'feasible' if result['feasible'] else f'infeasible ({broken_constraints(result)})'
    # best so far: the told trials and the finished ones of this generation
    feasible = [t.user_attrs['objective_values'] for t in feasible_trials(study)] + [
        r['values'] for r in pending if r is not None and r['feasible']]
    if not feasible:
        best = 'best: none feasible yet'
    elif len(objectives) == 1:
        best = f'best {min(v[objectives[0]] for v in feasible):.4g}'
    else:
        best = f'{len(feasible)} feasible'
    return (f'trial {done}/{trials} (#{trial.number}): {values}  {state}  {best}  '
            f'[{result["worker"]}, {result.get("seconds", 0.0):.1f} s]')
