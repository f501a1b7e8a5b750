"""One tuning run from its options to its files: what ``nftsmc tune`` does, without ROS.

:func:`tune` checks the options, builds the :class:`~.objective.Problem`, opens (or
resumes) the study in ``OUT/study.db``, evaluates it on an executor, takes the best
feasible trial, scores both gain sets on fresh runs, and writes ``OUT/params.yaml``
(and ``OUT/pareto/`` for several objectives), ``report.md``, ``tuning.json`` and the
figures.  A request that cannot be carried out raises :class:`~nftsmc_tuning.TuningError`
with a one-line message that names the option of ``nftsmc tune`` to change.
"""
import dataclasses
import functools
import os
from typing import Optional

from nftsmc_core.kernel import available as kernel_available
from nftsmc_core.params import validate
from nftsmc_core.sim import simulate

from . import TuningError
from .executors import DaskExecutor, InlineExecutor
from .objective import OBJECTIVES, Problem, broken_constraints, evaluate, evaluate_many
from .report import write_report
from .space import DEFAULT_GAINS, SearchSpace
from .study import best_trials, default_population, feasible_trials, open_study, run_study
from .uncertainty import UncertaintySet, plant_factory

__all__ = ['TuneOptions', 'TuneResult', 'tune', 'LABELS']

#: the two gain sets the report compares: the scenario's own, and the tuned ones
LABELS = ('paper gains', 'tuned gains')
TUNED_LAWS = ('nftsmc', 'ftsmc')       # ftsmc has the same gains


@dataclasses.dataclass(frozen=True)
class TuneOptions:
    """What to tune and how; the defaults are those of ``nftsmc tune``.

    ``params`` is the scenario (a complete parameter mapping, see
    :func:`nftsmc_core.params.validate`): its model is the plant, its gains the reference
    and start, everything not tuned stays fixed.
    """

    params: dict
    trials: int = 100
    seed: int = 0
    out: Optional[str] = None             # default out/tune-<plant>
    scheduler: Optional[str] = None       # a running Dask scheduler, e.g. tcp://HOST:8786
    workers: int = 2                      # of a LocalCluster; 0: in this process
    objectives: object = 'settle'         # names, or comma-separated text
    gains: object = None                  # likewise; default DEFAULT_GAINS
    bounds: tuple = ()                    # 'NAME=LOW:HIGH' texts
    runs: int = 64
    duration: float = 10.0
    x0_spread: float = 0.5
    f_uncertainty: float = 0.2
    b_uncertainty: float = 0.2
    u_max: Optional[float] = None         # default the controller's u_max
    population: Optional[int] = None      # default study.default_population
    validate_runs: int = 256
    timeout: float = 10.0                 # s for a Dask scheduler to answer
    command: str = ''                     # the command line, recorded in the files


@dataclasses.dataclass(frozen=True)
class TuneResult:
    """The outcome of :func:`tune`.

    ``tuned``: {gain: value}; ``params``: the scenario with them (validated);
    ``front``: the best trial, or the feasible Pareto front (Optuna FrozenTrials);
    ``fresh``: {label of :data:`LABELS`: evaluation on ``validate_runs`` fresh runs};
    then the folder and the files written into it.
    """

    tuned: dict
    params: dict
    front: list
    fresh: dict
    validate_runs: int
    out: str
    params_file: str
    pareto_files: tuple
    report: str


def tune(options, write_params, progress=print):
    """Run the tuning ``options`` ask for; return a :class:`TuneResult`.

    ``write_params(values, path, header)`` writes a validated parameter set as a ROS 2
    parameter file (``nftsmc_bringup.api.scenario.write_node_params``: the nodes'
    sections are the launch side's to know).  ``progress(line)`` gets the plan, then one
    line per finished trial.  Raises :class:`TuningError` for options that cannot be
    carried out, a study of other options in the folder, an unreachable scheduler, or
    a study without a feasible trial.
    """
    try:
        base = validate(dict(options.params))
    except ValueError as exc:
        raise TuningError(str(exc)) from None
    if base['law'] not in TUNED_LAWS:
        raise TuningError(f"tune tunes the gains of the nftsmc and ftsmc laws, not law = "
                          f"{base['law']!r}")
    objectives = _objectives(options.objectives)
    u_max = base['u_max'] if options.u_max is None else options.u_max
    if u_max > base['u_max']:
        raise TuningError(f"--u-max {u_max:g} exceeds the controller's u_max = "
                          f"{base['u_max']:g} (set u_max={u_max:g} to raise it)")
    if options.workers < 0:
        raise TuningError(f'--workers must be >= 0, got {options.workers}')
    gains = DEFAULT_GAINS if options.gains is None else _names(options.gains)
    space = SearchSpace.build(gains, options.bounds)
    factory, takes_phase = plant_factory(base['model'])
    uncertainty = UncertaintySet(options.x0_spread, options.f_uncertainty,
                                 options.b_uncertainty, phase=takes_phase)
    problem = Problem(base['model'], dict(base), uncertainty, options.runs, options.seed,
                      options.duration, u_max, objectives)
    population = options.population or default_population(len(space.names), len(objectives))
    smallest = 4 if len(objectives) == 1 else 2      # CMA-ES needs a parent pair
    if population < smallest:
        raise TuningError(f'--population must be >= {smallest} with '
                          f'{"one objective" if smallest == 4 else "several objectives"}, '
                          f'got {population}')
    paper = {name: base[name] for name in space.names}
    out = options.out or os.path.join('out', f'tune-{factory(0.0).name}')

    # what a resumed study must share with the one in the folder
    settings = {'model': base['model'], 'params': dict(base), 'objectives': list(objectives),
                'bounds': space.describe(), 'uncertainty': uncertainty.describe(),
                'runs': options.runs, 'seed': options.seed, 'duration': options.duration,
                'u_max': u_max, 'population': population}
    # the executor first: a scheduler that cannot be reached leaves no study behind
    executor = _executor(options)
    try:
        os.makedirs(out, exist_ok=True)
        study, held = open_study(os.path.join(out, 'study.db'), settings, objectives,
                                 options.seed, population, space.clip(paper))
    except BaseException:
        executor.close()
        raise
    sampler = 'CMA-ES' if len(objectives) == 1 else 'NSGA-II'
    progress(f'tuning {", ".join(space.names)} of {base["model"]} ({base["law"]}): '
             f'{options.trials} trials ({held} in {out}/study.db), {sampler}, population '
             f'{population}, {options.runs} runs x {options.duration:g} s at '
             f'{base["rate_hz"]:g} Hz, on {executor.description}')
    if factory(0.0).compiled is None or not kernel_available():
        progress(f'{base["model"]} has no compiled form here: its batches run on numpy, '
                 'many times slower (docs/theory.md §8 says how a plant gets one)')
    try:
        run_study(study, space, functools.partial(evaluate, problem), options.trials,
                  executor, population, objectives, progress=progress,
                  score_many=functools.partial(evaluate_many, problem))
        trials = [t for t in study.trials if 'objective_values' in t.user_attrs]
        front = best_trials(study)
        if not front:
            closest = min(trials, key=lambda t: t.user_attrs['violation'])
            raise TuningError(f'no feasible trial in {len(trials)}: the closest '
                              f'(#{closest.number}): {broken_constraints(closest.user_attrs)}; widen the '
                              'bounds, raise --u-max or --duration, or shrink the '
                              'uncertainty set')
        tuned = {name: front[0].params[name] for name in space.names}
        # the same uncertainty set, draws the search never saw
        fresh_problem = problem.with_batch(options.validate_runs, [options.seed, 1])
        fresh = dict(zip(LABELS, (result for _, result in sorted(executor.run(
            functools.partial(evaluate, fresh_problem, detail=True), [(paper,), (tuned,)])))))
    finally:
        executor.close()

    tuned_params = validate({**base, **tuned})
    header = (f'Gains tuned by: {options.command}\nObjective: {", ".join(objectives)} over '
              f'{options.runs} Monte-Carlo runs (report.md). Load with\n'
              '  ros2 run <pkg> <node> --ros-args --params-file params.yaml\n'
              '  nftsmc simulate --params params.yaml')
    params_file = os.path.join(out, 'params.yaml')
    write_params(tuned_params, params_file, header)
    pareto_files = []
    if len(objectives) > 1:
        os.makedirs(os.path.join(out, 'pareto'), exist_ok=True)
        for t in front:
            path = os.path.join(out, 'pareto', f'trial_{t.number}.yaml')
            write_params(validate({**base, **{n: t.params[n] for n in space.names}}), path,
                         f'Pareto trial {t.number}: ' + ', '.join(
                             f'{n} {v:.4g}' for n, v in zip(objectives, t.values)))
            pareto_files.append(path)
    nominal = factory(0.0)
    paper_traces = {LABELS[0]: simulate(nominal, base, duration=options.duration),
                    LABELS[1]: simulate(nominal, tuned_params, duration=options.duration)}
    summary = {'plant': nominal.name, 'model': base['model'], 'law': base['law'],
               'objectives': list(objectives), 'u_max': u_max, 'duration': options.duration,
               'rate_hz': base['rate_hz'], 'runs': options.runs, 'seed': options.seed,
               'sampler': sampler, 'population': population, 'executor': executor.description,
               'workers_used': sorted({t.user_attrs['worker'] for t in trials}),
               'seconds_per_trial': sum(t.user_attrs['seconds'] for t in trials) / len(trials),
               'uncertainty': uncertainty.describe(), 'phase_drawn': takes_phase,
               'bounds': space.describe(), 'feasible_trials': len(feasible_trials(study)),
               'trials': len(trials), 'command': options.command}
    report = write_report(out, summary, trials, front, paper, tuned, paper_traces, fresh,
                          space.names)
    return TuneResult(tuned, tuned_params, front, fresh, options.validate_runs, out,
                      params_file, tuple(pareto_files), report)


def _names(value):
    """Names from comma-separated text or a sequence; blanks dropped."""
    if isinstance(value, str):
        value = value.split(',')
    return tuple(name.strip() for name in value if name.strip())


def _objectives(value):
    objectives = _names(value)
    unknown = [name for name in objectives if name not in OBJECTIVES]
    if unknown or not objectives or len(set(objectives)) != len(objectives):
        text = value if isinstance(value, str) else ','.join(value)
        raise TuningError(f'--objective takes distinct names of {", ".join(OBJECTIVES)}, '
                          f'got {text!r}')
    return objectives


def _executor(options):
    if options.scheduler:
        try:
            return DaskExecutor.connect(options.scheduler, options.timeout)
        except ConnectionError as exc:
            raise TuningError(str(exc)) from None
    if options.workers == 0:
        return InlineExecutor()
    return DaskExecutor.local(options.workers)
