"""One candidate's score: its gains on a Monte-Carlo batch of closed loops, compiled where
the plant has a compilable form (nftsmc_core.kernel), else vectorised numpy.

The objectives, each over the batch of N runs:

* ``settle`` — the 95th percentile of the settle time (‖x‖ < 1e-2 and staying there,
  :func:`nftsmc_core.metrics.settle_time`); a run that never settles counts as the
  whole duration;
* ``peak_u`` — the largest |u| of any run;
* ``chattering`` — the 95th percentile of ∫|u̇| dt = Σ|u_k − u_(k−1)|, the total
  variation of u (the chattering index of metrics.json);
* ``tracking`` — the 95th percentile, over the runs and the references of
  :data:`TRACKING_REFERENCES` (steps both ways and two sines, docs/theory.md §9), of the
  rms of the tracking error e1 = x1 − r over the second half of each run: the same batch
  of perturbed plants and initial states once per reference, through the compiled kernel.

The constraints: every run converges (settles within the duration) and in every run
|u| <= u_max without the controller clipping its demand (with ``tracking``, in every run
of every reference too).  A candidate that breaks one
is infeasible; its ``violation`` (0 exactly when feasible) says how far it is: the
share of runs that do not converge, the share that hit the limit, and the relative
excess of the peak |u| over u_max, added up.

:func:`evaluate` and :func:`evaluate_many` take and return plain data, so they run in this
process or on a Dask worker alike.
"""
from dataclasses import dataclass, field
import json
import sys
import time
import warnings

import numpy as np

from nftsmc_core.kernel import set_threads, simulate_candidates
from nftsmc_core.params import validate

from .uncertainty import UncertaintySet, draw_batch, perturbed_plant, plant_factory

__all__ = ['OBJECTIVES', 'Problem', 'evaluate', 'evaluate_many', 'penalised', 'PENALTY',
           'TRACKING_REFERENCES']

#: name -> (label, unit) of the objectives; all are minimised.
OBJECTIVES = {
    'settle': ('settle time p95', 's'),
    'peak_u': ('peak |u|', ''),
    'chattering': ('∫|u̇| dt p95', ''),
    'tracking': ('rms tracking error p95', ''),
}
#: The references the ``tracking`` objective scores a candidate on, each a set of the
#: reference parameters.
TRACKING_REFERENCES = (
    {'reference': 'step', 'reference_amplitude': 1.0, 'reference_time_constant': 0.5},
    {'reference': 'step', 'reference_amplitude': -0.5, 'reference_time_constant': 0.3},
    {'reference': 'sine', 'reference_amplitude': 0.5, 'reference_frequency': 0.2},
    {'reference': 'sine', 'reference_amplitude': 0.3, 'reference_frequency': 0.5},
)
#: What an infeasible candidate is charged on top of its values with one objective: it
#: ranks after every feasible one, the nearer to feasible the better.
PENALTY = 1e6


@dataclass(frozen=True)
class Problem:
    """Everything a worker needs to score a candidate: plain data, picklable.

    ``params``: the complete validated parameter set the gains are put into (a dict);
    ``seed``: the batch's seed (an int or a list of ints); ``u_max``: the constraint's
    actuator limit.
    """

    model: str
    params: dict
    uncertainty: UncertaintySet = UncertaintySet()
    runs: int = 64
    seed: object = 0
    duration: float = 8.0
    u_max: float = 100.0
    objectives: tuple = ('settle',)
    key: str = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        key = json.dumps([self.model, dict(self.params), self.uncertainty.describe(), self.runs,
                          self.seed, self.duration, self.u_max], sort_keys=True, default=list)
        object.__setattr__(self, 'key', key)

    def with_batch(self, runs, seed):
        """The same problem on another batch (the fresh cases of the report)."""
        return Problem(self.model, self.params, self.uncertainty, runs, seed, self.duration,
                       self.u_max, self.objectives)


_CACHE = {}       # problem key -> (plant, batch): drawn once per process


def _plant_and_batch(problem):
    if problem.key not in _CACHE:
        factory, _ = plant_factory(problem.model)
        # the scenario's x(0) where the schema has one (as simulate and the plant node take it)
        x0 = problem.params.get('x0', factory(0.0).x0)
        batch = draw_batch(problem.uncertainty, problem.runs, problem.seed, x0)
        _CACHE.clear()              # one problem at a time per worker: keep memory flat
        _CACHE[problem.key] = (perturbed_plant(factory, batch), batch)
    return _CACHE[problem.key]


def evaluate(problem, gains, detail=False):
    """Score ``gains`` ({name: value}) on ``problem``'s batch; returns a dict of plain values:
    ``values`` {objective: value}, ``feasible``, ``violation``, the batch statistics,
    ``compiled`` (the batch ran on the compiled kernel, nftsmc_core.kernel), ``seconds``
    and ``worker`` (the Dask worker's address, or 'local'); ``detail``: also
    ``settle_runs``, each run's settle time (None: not settled)."""
    return evaluate_many(problem, [gains], detail)[0]


def evaluate_many(problem, candidates, detail=False):
    """:func:`evaluate` of each of ``candidates`` (a list of gains), as one batch of all
    candidates x all runs where the kernel can (nftsmc_core.kernel.simulate_candidates):
    a generation's share of a worker in one call.  ``seconds`` is each one's share of the
    wall time."""
    started = time.perf_counter()
    worker = _worker()
    if worker is not None:
        # a worker's threads are its share of the cores (the cluster runs one a core):
        # the kernel's threads stay within it
        set_threads(worker.state.nthreads)
    plant, batch = _plant_and_batch(problem)
    param_sets = [validate({**problem.params, **gains}) for gains in candidates]
    with np.errstate(all='ignore'), warnings.catch_warnings():
        # a candidate that makes the loop diverge is an expected outcome, not a fault
        warnings.simplefilter('ignore', RuntimeWarning)
        figures = simulate_candidates(plant, param_sets, problem.duration, batch.x0)
        results = [batch_statistics(f, problem.duration, problem.u_max, detail)
                   for f in figures]
        if 'tracking' in problem.objectives:
            tracked = [simulate_candidates(
                plant, [validate({**params, **reference}) for params in param_sets],
                problem.duration, batch.x0) for reference in TRACKING_REFERENCES]
            for result, runs in zip(results, zip(*tracked)):
                result.update(tracking_statistics(runs, problem.u_max))
                result['violation'] += result['tracking_over_limit']
                result['feasible'] = result['violation'] == 0.0
    seconds = (time.perf_counter() - started) / max(len(results), 1)
    address = 'local' if worker is None else worker.address
    for result, f in zip(results, figures):
        result['values'] = {name: result[name] for name in problem.objectives}
        result['compiled'] = f.compiled
        result['seconds'] = seconds
        result['worker'] = address
    return results


def batch_statistics(figures, duration, u_max, detail=False):
    """The objectives, constraints and a few more figures of a batch's per-run figures
    (a :class:`nftsmc_core.kernel.BatchResult`)."""
    settle = figures.settle
    converged = np.isfinite(settle)
    settle_or_all = np.where(converged, settle, duration)
    peak, variation = figures.peak_u, figures.variation
    over = figures.saturated | (peak > u_max)
    peak_u = float(np.max(peak))
    excess = max(0.0, peak_u / u_max - 1.0) if np.isfinite(peak_u) else 1.0
    violation = float(np.mean(~converged) + np.mean(over) + excess)
    result = {
        'settle': float(np.percentile(settle_or_all, 95)),
        'peak_u': peak_u if np.isfinite(peak_u) else 1e300,
        'chattering': float(np.percentile(np.nan_to_num(variation, posinf=1e300), 95)),
        'settle_p50': float(np.percentile(settle_or_all, 50)),
        'settle_max': float(np.max(settle_or_all)),
        'converged': float(np.mean(converged)),
        'over_limit': float(np.mean(over)),
        'feasible': bool(violation == 0.0),
        'violation': violation,
        'runs': int(settle.size),
    }
    if detail:
        result['settle_runs'] = [float(v) if np.isfinite(v) else None for v in settle]
    return result


def tracking_statistics(figures, u_max):
    """``tracking`` and ``tracking_over_limit`` (the share of the runs that reach u_max) of
    one candidate's BatchResults, one per reference of :data:`TRACKING_REFERENCES`."""
    rms = np.concatenate([f.tracking_rms for f in figures])
    over = np.concatenate([f.saturated | (f.peak_u > u_max) for f in figures])
    return {'tracking': float(np.percentile(np.nan_to_num(rms, nan=1e300, posinf=1e300), 95)),
            'tracking_over_limit': float(np.mean(over))}


def penalised(result, objective):
    """The value an optimiser with one objective sees: the objective, plus
    :data:`PENALTY` × (1 + violation) if the candidate is infeasible."""
    value = result['values'][objective]
    return value if result['feasible'] else value + PENALTY * (1.0 + result['violation'])


def _worker():
    """The Dask worker this runs on, or None."""
    if 'distributed' not in sys.modules:        # not on a Dask worker: nothing to import
        return None
    from distributed import get_worker
    try:
        return get_worker()
    except ValueError:                          # distributed is loaded, but this is no worker
        return None


def broken_constraints(result):
    """What an infeasible candidate broke, in words: its ``evaluate`` result, or the
    user_attrs of its trial."""
    reasons = []
    if result.get('converged', 1.0) < 1.0:
        reasons.append(f'{1 - result["converged"]:.0%} of runs do not settle within the '
                       'duration')
    if result.get('over_limit', 0.0) > 0.0:
        reasons.append(f'{result["over_limit"]:.0%} of runs reach u_max')
    if result.get('tracking_over_limit', 0.0) > 0.0:
        reasons.append(f'{result["tracking_over_limit"]:.0%} of the tracking runs reach '
                       'u_max')
    return ' and '.join(reasons) or f'violation {result["violation"]:.3g}'
