"""``nftsmc tune``: robust auto-tuning of the controller and observer gains (nftsmc_tuning).

    nftsmc tune [--example N | --plant MODULE:ATTR] [--trials T] [--seed S] [--out DIR]
                [--scheduler tcp://HOST:8786 | --workers N] [--objective settle,peak_u,...]
                [--gains NAME,...] [--bound NAME=LOW:HIGH ...] [--runs N] [--duration S]
                [--apply NODE] [NAME=VALUE ...]

Writes DIR/params.yaml (a ROS 2 parameter file), DIR/report.md with its figures,
DIR/tuning.json and DIR/study.db (the Optuna study; the same command resumes it).

The tuning itself is nftsmc_tuning.tuner; the verb reads the scenario, prints, and does the
ROS part (--apply).
"""
import functools
import shlex
import sys

from nftsmc_core.params import SCHEMA
from nftsmc_core.plants import EXAMPLES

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
                          'default), peak_u (peak |u|), chattering (95th percentile of ∫|u̇| dt), '
                          'tracking (95th-percentile rms of x1 - r over steps and sines); '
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
    from nftsmc_tuning.tuner import TuneOptions, tune

    example = 1 if args.example is None and args.plant is None else args.example
    params = resolve_params(example, args.plant, args.params, None, args.rate, args.overrides)
    options = TuneOptions(
        params, trials=args.trials, seed=args.seed, out=args.out, scheduler=args.scheduler,
        workers=args.workers, objectives=args.objective, gains=args.gains,
        bounds=tuple(args.bound), runs=args.runs, duration=args.duration, x0_spread=args.x0_spread,
        f_uncertainty=args.f_uncertainty, b_uncertainty=args.b_uncertainty, u_max=args.u_max,
        population=args.population, validate_runs=args.validate_runs, timeout=TIMEOUT,
        command=_command())
    try:
        result = tune(options, write_node_params, progress=functools.partial(print, flush=True))
    except TuningError as exc:
        raise CliError(str(exc)) from None
    print('tuned: ' + '  '.join(f'{name} {value:.4g}' for name, value in result.tuned.items()))
    for label, fresh in result.fresh.items():
        print(f'  {label} on {result.validate_runs} fresh runs: settle p95 '
              f'{fresh["settle"]:.3f} s, {fresh["converged"]:.0%} settle, peak |u| '
              f'{fresh["peak_u"]:.3g}')
    print(f'  wrote {result.out}/params.yaml and {result.report}')
    if args.apply:
        return _apply(args.apply, args.apply_observer, result.tuned)
    return 0


def _command():
    return 'nftsmc ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])


def _observer_beside(node):
    """The node named observer in the namespace of ``node``."""
    namespace = node.rsplit('/', 1)[0] if '/' in node else ''
    return f'{namespace}/observer' if namespace or node.startswith('/') else 'observer'


def _apply(controller, observer, tuned, context=None):
    """One atomic request to the controller, then one to the observer; 0 if both took.
    ``context``: an rclpy context to use (default: one of its own)."""
    from ..api.parameters import set_atomically     # rclpy: only for --apply
    requests = [(controller, {n: v for n, v in tuned.items()
                              if _COMPONENT[n] == 'controller'}),
                (observer or _observer_beside(controller),
                 {n: v for n, v in tuned.items() if _COMPONENT[n] == 'observer'})]
    for node, values in requests:
        if not values:
            continue
        successful, line = set_atomically(node, values, TIMEOUT, context=context)
        if not successful:
            print(f'nftsmc: {line}', file=sys.stderr)
            return 1
        print(line)
    return 0
