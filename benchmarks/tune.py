"""Candidate evaluations per second of the tuner, in one process and on a Dask LocalCluster,
and the cost of one evaluation against the Monte-Carlo batch size.

    bash scripts/bench.sh tune [--evaluations N] [--runs N] [--batch-sizes 16 64 256 1000]
                               [--duration S] [--workers N] [--seed SEED]

throughput
    ``--evaluations`` candidates (the paper's gains of Example 1 scaled by factors drawn
    from ``numpy.random.default_rng(seed)``, all feasible-looking) scored by
    :func:`nftsmc_tuning.objective.evaluate` on a batch of ``--runs`` closed loops of
    ``--duration`` s at 1 kHz, first one after the other in this process, then on a
    ``--workers``-process LocalCluster (after one warm-up evaluation per worker, so each
    has imported the stack and drawn its batch; the cluster's start is timed apart).
batch size
    One evaluation of the paper's gains in this process for each batch size.

The output is a markdown block for docs/benchmarks.md.  Wall times are single
measurements on whatever else the machine is doing.
"""
import functools
import time

import numpy as np

from nftsmc_core.params import for_example
from nftsmc_tuning.executors import DaskExecutor, InlineExecutor
from nftsmc_tuning.objective import Problem, evaluate
from nftsmc_tuning.space import DEFAULT_GAINS
from nftsmc_tuning.uncertainty import UncertaintySet


from .common import add_duration, machine, parser, positive_int, run

EXAMPLE = 1


def main(argv=None):
    cmd = parser('tune', 'evaluations per second of the tuner: one process against a Dask '
                         'LocalCluster, and the cost against the batch size')
    cmd.add_argument('--evaluations', type=positive_int, default=8,
                     help='candidates scored on each path (default 8)')
    cmd.add_argument('--runs', type=positive_int, default=64,
                     help='Monte-Carlo runs per candidate for the throughput (default 64)')
    cmd.add_argument('--batch-sizes', type=positive_int, nargs='+', default=[16, 64, 256, 1000],
                     metavar='N', help='batch sizes of the cost table (default 16 64 256 1000)')
    add_duration(cmd, 10.0, 'simulated seconds of each run')
    cmd.add_argument('--workers', type=positive_int, default=2,
                     help='worker processes of the LocalCluster (default 2)')
    cmd.add_argument('--seed', type=int, default=0, help='seed of the candidates and batch')
    run(cmd, _bench, argv)


def _problem(runs, duration, seed):
    return Problem(f'example{EXAMPLE}', dict(for_example(EXAMPLE)), UncertaintySet(), runs,
                   seed, duration, 100.0)


def _candidates(count, seed):
    """The paper's gains, each scaled by a factor in [0.8, 1.25]."""
    paper = for_example(EXAMPLE)
    rng = np.random.default_rng(seed)
    gains = []
    for _ in range(count):
        scale = np.exp(rng.uniform(np.log(0.8), np.log(1.25), len(DEFAULT_GAINS)))
        candidate = {name: float(paper[name] * s) for name, s in zip(DEFAULT_GAINS, scale)}
        candidate['eta'] = min(max(candidate['eta'], 0.55), 0.95)
        gains.append(candidate)
    return gains


def _timed(executor, score, candidates):
    started = time.perf_counter()
    results = list(executor.run(score, [(c,) for c in candidates]))
    return time.perf_counter() - started, results


def _bench(args):
    problem = _problem(args.runs, args.duration, args.seed)
    score = functools.partial(evaluate, problem)
    candidates = _candidates(args.evaluations, args.seed)
    evaluate(problem, candidates[0])                 # imports and the batch, not timed
    alone, _ = _timed(InlineExecutor(), score, candidates)

    started = time.perf_counter()
    executor = DaskExecutor.local(args.workers)
    startup = time.perf_counter() - started
    try:
        _timed(executor, score, candidates[:args.workers])          # warm-up, per worker
        spread, results = _timed(executor, score, candidates)
        used = len({result['worker'] for _, result in results})
    finally:
        executor.close()

    lines = [f'Example {EXAMPLE}, {args.runs} runs of {args.duration:g} s at '
             f'{problem.params["rate_hz"]:g} Hz per candidate, {args.evaluations} candidates:',
             '', '| path | wall s | evaluations/s | speed-up |', '|---|---|---|---|',
             f'| one process | {alone:.1f} | {args.evaluations / alone:.3f} | 1.00 |',
             f'| LocalCluster, {args.workers} workers ({used} used) | {spread:.1f} | '
             f'{args.evaluations / spread:.3f} | {alone / spread:.2f} |',
             '', f'LocalCluster start: {startup:.1f} s (not in the wall time above).', '',
             '| batch size | s per evaluation | ms per run |', '|---|---|---|']
    for size in args.batch_sizes:
        sized = _problem(size, args.duration, args.seed)
        started = time.perf_counter()
        evaluate(sized, candidates[0])
        seconds = time.perf_counter() - started
        lines.append(f'| {size} | {seconds:.2f} | {1e3 * seconds / size:.1f} |')
    lines += ['', f'Machine: {machine()}']
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    main()
