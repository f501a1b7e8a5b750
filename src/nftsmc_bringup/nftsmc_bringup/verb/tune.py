"""``nftsmc tune``: robust auto-tuning of the controller and observer gains (nftsmc_tuning).

    nftsmc tune [--example N | --plant MODULE:ATTR] [--trials T] [--seed S] [--out DIR]
                [--scheduler tcp://HOST:8786 | --workers N] [--objective settle,peak_u,...]
                [--gains NAME,...] [--bound NAME=LOW:HIGH ...] [--runs N] [--duration S]
                [--apply NODE] [NAME=VALUE ...]

Writes DIR/params.yaml (a ROS 2 parameter file), DIR/report.md with its figures,
DIR/tuning.json and DIR/study.db (the Optuna study; the same command resumes it).
"""
import functools
import os
import shlex
import sys

from nftsmc_core.params import SCHEMA, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate

from ..api import CliError
from ..api.arguments import number_in, positive
from ..api.scenario import resolve_params, write_node_params

NAME = 'tune'
HELP = 'tune the gains (κ, γ, λ, μ, η, c1, c0, k, β, ε) on Monte-Carlo batches'
TIMEOUT = 10.0        # s for a Dask scheduler or a node to answer
_COMPONENT = {spec.name: spec.component for spec in SCHEMA}


def add_arguments(cmd):
    source = cmd.add_mutually_exclusive_group()
    source.add_argument('--example', type=int, choices=sorted(EXAMPLES), default=None,
                        help="paper example: its plant, and its gains as the reference; default 1")
    source.add_argument('--plant', help="user plant as 'package.module:attribute' (a factory "
                        'taking phase= gets the disturbance phase drawn too)')
    cmd.add_argument('--params', metavar='FILE',
                     help='parameter YAML the gains are put into (fixed values, the reference '
                          'gains)')
    cmd.add_argument('--rate', type=positive(float), help='sample rate in Hz (default 1000)')
    cmd.add_argument('--trials', type=positive(int), default=100,
                     help='finished trials in all, counting those of a resumed study '
                          '(default 100)')
    cmd.add_argument('--seed', type=int, default=0,
                     help='seed of the search and of the Monte-Carlo batch (default 0)')
    cmd.add_argument('--out', metavar='DIR', help='output folder (default out/tune-<plant>)')
    where = cmd.add_mutually_exclusive_group()
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='a running Dask scheduler, e.g. tcp://HOST:8786 (dask scheduler; '
                            'dask worker tcp://HOST:8786 on each machine)')
    where.add_argument('--workers', type=int, default=2,
                       help='worker processes of the local Dask cluster (default 2; 0: '
                            'evaluate in this process, no Dask)')
    cmd.add_argument('--objective', default='settle',
                     help='objectives, comma-separated: settle (95th-percentile settle time, '
                          'default), peak_u (peak |u|), chattering (95th percentile of ∫|u̇| dt); '
                          'several give a Pareto front (NSGA-II)')
    cmd.add_argument('--gains', help='tuned gains, comma-separated (default kappa,gamma,lambda,'
                     'mu,eta,c1,c0,k,beta,epsilon; also phi, phi_o)')
    cmd.add_argument('--bound', action='append', default=[], metavar='NAME=LOW:HIGH',
                     help='bounds of a gain, e.g. kappa=0.2:5 (repeatable; a gain not in '
                          '--gains is added)')
    cmd.add_argument('--runs', type=positive(int), default=64,
                     help='Monte-Carlo runs per candidate (default 64)')
    cmd.add_argument('--duration', type=positive(float), default=10.0,
                     help='simulated seconds of each run; a run must settle within it '
                          '(default 10)')
    cmd.add_argument('--x0-spread', type=number_in(float, 0.0), default=0.5, metavar='W',
                     help='x(0) = the plant\'s x(0) + U(-W, W) per component (default 0.5)')
    cmd.add_argument('--f-uncertainty', type=number_in(float, 0.0, 1.0), default=0.2, metavar='F',
                     help='true f = (1 + δf) f, δf ~ U(-F, F) (default 0.2)')
    cmd.add_argument('--b-uncertainty', type=number_in(float, 0.0, 1.0), default=0.2, metavar='F',
                     help='true b = (1 + δb) b, δb ~ U(-F, F) (default 0.2)')
    cmd.add_argument('--u-max', type=positive(float), metavar='U',
                     help='constraint: |u| <= U in every run, unclipped (default: the '
                          "controller's u_max)")
    cmd.add_argument('--population', type=positive(int),
                     help='candidates per generation, evaluated in parallel (default: '
                          'CMA-ES 4 + 3 ln n, NSGA-II 16)')
    cmd.add_argument('--validate-runs', type=positive(int), default=256, metavar='N',
                     help='fresh Monte-Carlo runs of the report (default 256)')
    cmd.add_argument('--apply', metavar='NODE',
                     help='set the tuned gains on the running controller NODE (one atomic '
                          'request) and the observer\'s k, β, ε on its sibling "observer" '
                          'in the same namespace (or --apply-observer)')
    cmd.add_argument('--apply-observer', metavar='NODE',
                     help='the observer node for --apply (default: observer beside NODE)')
    cmd.add_argument('overrides', nargs='*', metavar='NAME=VALUE',
                     help='fixed parameter overrides (e.g. u_max=50)')


def main(args):
    # optuna, dask, matplotlib: only for this verb
    from nftsmc_tuning import TuningError
    from nftsmc_tuning.executors import DaskExecutor, InlineExecutor
    from nftsmc_tuning.objective import OBJECTIVES, Problem, evaluate
    from nftsmc_tuning.space import DEFAULT_GAINS, SearchSpace
    from nftsmc_tuning.uncertainty import UncertaintySet, plant_factory

    example = 1 if args.example is None and args.plant is None else args.example
    base = resolve_params(example, args.plant, args.params, None, args.rate, args.overrides)
    if base['law'] not in ('nftsmc', 'ftsmc'):
        raise CliError(f"tune tunes the gains of the nftsmc and ftsmc laws, not law = "
                       f"{base['law']!r}")
    objectives = tuple(name.strip() for name in args.objective.split(',') if name.strip())
    unknown = [name for name in objectives if name not in OBJECTIVES]
    if unknown or not objectives or len(set(objectives)) != len(objectives):
        raise CliError(f'--objective takes distinct names of {", ".join(OBJECTIVES)}, '
                       f'got {args.objective!r}')
    u_max = base['u_max'] if args.u_max is None else args.u_max
    if u_max > base['u_max']:
        raise CliError(f"--u-max {u_max:g} exceeds the controller's u_max = {base['u_max']:g} "
                       f'(set u_max={u_max:g} to raise it)')
    if args.workers < 0:
        raise CliError(f'--workers must be >= 0, got {args.workers}')
    gains = DEFAULT_GAINS if args.gains is None else tuple(
        name.strip() for name in args.gains.split(',') if name.strip())
    try:
        space = SearchSpace.build(gains, args.bound)
        factory, takes_phase = plant_factory(base['model'])
        uncertainty = UncertaintySet(args.x0_spread, args.f_uncertainty, args.b_uncertainty,
                                     phase=takes_phase)
    except TuningError as exc:
        raise CliError(str(exc)) from None
    problem = Problem(base['model'], dict(base), uncertainty, args.runs, args.seed,
                      args.duration, u_max, objectives)
    population = args.population or _default_population(len(space.names), len(objectives))
    smallest = 4 if len(objectives) == 1 else 2      # CMA-ES needs a parent pair
    if population < smallest:
        raise CliError(f'--population must be >= {smallest} with '
                       f'{"one objective" if smallest == 4 else "several objectives"}, '
                       f'got {population}')
    paper = {name: base[name] for name in space.names}
    out = args.out or os.path.join('out', f'tune-{factory(0.0).name}')
    os.makedirs(out, exist_ok=True)

    from nftsmc_tuning.study import best_trials, feasible_trials, open_study, run_study
    settings = {'model': base['model'], 'params': dict(base), 'objectives': list(objectives),
                'bounds': space.describe(), 'uncertainty': uncertainty.describe(),
                'runs': args.runs, 'seed': args.seed, 'duration': args.duration,
                'u_max': u_max, 'population': population}
    try:
        study, held = open_study(os.path.join(out, 'study.db'), settings, objectives,
                                 args.seed, population, space.clip(paper))
    except TuningError as exc:
        raise CliError(str(exc)) from None
    executor = _executor(args, DaskExecutor, InlineExecutor)
    sampler = 'CMA-ES' if len(objectives) == 1 else 'NSGA-II'
    print(f'tuning {", ".join(space.names)} of {base["model"]} ({base["law"]}): '
          f'{args.trials} trials ({held} in {out}/study.db), {sampler}, population '
          f'{population}, {args.runs} runs x {args.duration:g} s at {base["rate_hz"]:g} Hz, on '
          f'{executor.description}', flush=True)
    try:
        run_study(study, space, functools.partial(evaluate, problem), args.trials, executor,
                  population, objectives, progress=lambda line: print(line, flush=True))
        trials = [t for t in study.trials if 'objective_values' in t.user_attrs]
        front = best_trials(study)
        if not front:
            closest = min(trials, key=lambda t: t.user_attrs['violation'])
            raise CliError(f'no feasible trial in {len(trials)}: the closest (#{closest.number})'
                           f' {_why(closest.user_attrs)}; widen the bounds, raise --u-max or '
                           '--duration, or shrink the uncertainty set')
        tuned = {name: front[0].params[name] for name in space.names}
        fresh_problem = problem.with_batch(args.validate_runs, [args.seed, 1])
        labels = ('paper gains', 'tuned gains')
        fresh = dict(zip(labels, (result for _, result in sorted(executor.run(
            functools.partial(evaluate, fresh_problem, detail=True), [(paper,), (tuned,)])))))
    finally:
        executor.close()

    from nftsmc_tuning.report import write_report
    tuned_params = validate({**base, **tuned})
    header = (f'Gains tuned by: {_command()}\nObjective: {", ".join(objectives)} over '
              f'{args.runs} Monte-Carlo runs (report.md). Load with\n'
              '  ros2 run <pkg> <node> --ros-args --params-file params.yaml\n'
              '  nftsmc simulate --params params.yaml')
    write_node_params(tuned_params, os.path.join(out, 'params.yaml'), header)
    if len(objectives) > 1:
        os.makedirs(os.path.join(out, 'pareto'), exist_ok=True)
        for t in front:
            write_node_params(validate({**base, **{n: t.params[n] for n in space.names}}),
                              os.path.join(out, 'pareto', f'trial_{t.number}.yaml'),
                              f'Pareto trial {t.number}: ' + ', '.join(
                                  f'{n} {v:.4g}' for n, v in zip(objectives, t.values)))
    nominal = factory(0.0)
    paper_traces = {labels[0]: simulate(nominal, base, duration=args.duration),
                    labels[1]: simulate(nominal, tuned_params, duration=args.duration)}
    summary = {'plant': nominal.name, 'model': base['model'], 'law': base['law'],
               'objectives': list(objectives), 'u_max': u_max, 'duration': args.duration,
               'rate_hz': base['rate_hz'], 'runs': args.runs, 'seed': args.seed,
               'sampler': sampler, 'population': population, 'executor': executor.description,
               'workers_used': sorted({t.user_attrs['worker'] for t in trials}),
               'seconds_per_trial': sum(t.user_attrs['seconds'] for t in trials) / len(trials),
               'uncertainty': uncertainty.describe(), 'phase_drawn': takes_phase,
               'bounds': space.describe(), 'feasible_trials': len(feasible_trials(study)),
               'trials': len(trials), 'command': _command()}
    report = write_report(out, summary, trials, front, paper, tuned, paper_traces, fresh,
                          space.names)
    print('tuned: ' + '  '.join(f'{name} {value:.4g}' for name, value in tuned.items()))
    for label, result in fresh.items():
        print(f'  {label} on {args.validate_runs} fresh runs: settle p95 {result["settle"]:.3f} s, '
              f'{result["converged"]:.0%} settle, peak |u| {result["peak_u"]:.3g}')
    print(f'  wrote {out}/params.yaml and {report}')
    if args.apply:
        return _apply(args.apply, args.apply_observer, tuned)
    return 0


def _default_population(n_gains, n_objectives):
    from nftsmc_tuning.study import default_population
    return default_population(n_gains, n_objectives)


def _executor(args, dask_executor, inline_executor):
    if args.scheduler:
        try:
            return dask_executor.connect(args.scheduler, TIMEOUT)
        except ConnectionError as exc:
            raise CliError(str(exc)) from None
    if args.workers == 0:
        return inline_executor()
    return dask_executor.local(args.workers)


def _why(attrs):
    reasons = []
    if attrs.get('converged', 1.0) < 1.0:
        reasons.append(f'has {1 - attrs["converged"]:.0%} of runs not settling within the '
                       'duration')
    if attrs.get('over_limit', 0.0) > 0.0:
        reasons.append(f'has {attrs["over_limit"]:.0%} of runs reaching u_max')
    return ' and '.join(reasons) or f'violates by {attrs["violation"]:.3g}'


def _command():
    return 'nftsmc ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])


def _observer_beside(node):
    """The node named observer in the namespace of ``node``."""
    namespace = node.rsplit('/', 1)[0] if '/' in node else ''
    return f'{namespace}/observer' if namespace or node.startswith('/') else 'observer'


def _apply(controller, observer, tuned, context=None):
    """One atomic request to the controller, then one to the observer; 0 if both took.
    ``context``: an rclpy context to use (default: one of its own)."""
    from ..api.parameters import ParameterTool     # rclpy: only for --apply
    requests = [(controller, {n: v for n, v in tuned.items()
                              if _COMPONENT[n] == 'controller'}),
                (observer or _observer_beside(controller),
                 {n: v for n, v in tuned.items() if _COMPONENT[n] == 'observer'})]
    for node, values in requests:
        if not values:
            continue
        try:
            tool = ParameterTool(node, TIMEOUT, context=context)
        except ConnectionError as exc:
            print(f'nftsmc: {exc}', file=sys.stderr)
            return 1
        try:
            successful, reason = tool.set(values)
        except ConnectionError as exc:
            print(f'nftsmc: {exc}', file=sys.stderr)
            return 1
        finally:
            tool.close()
        if not successful:
            print(f'nftsmc: {tool.remote} rejected {", ".join(values)}: '
                  f'{reason or "no reason given"}', file=sys.stderr)
            return 1
        print(f'{tool.remote}: set {", ".join(values)}')
    return 0
