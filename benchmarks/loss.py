"""The highest message loss at which the loop still converges.

    bash scripts/bench.sh loss [--drop-rates 0 0.1 ...] [--repeats N] [--duration 10]
                               [--hold 5] [--rate 1000] [--out DIR] [NAME=VALUE ...]

Each run is the main job (``nftsmc run``, realtime, Example 1, recorded and analysed) at
``--rate`` (1 kHz), with the loop nodes taking the loop topics best-effort and
``drop_rate`` set on all three nodes: every state, estimate and command a node receives is
discarded with that probability.  A run meets the goal if ‖x‖ < 1e-2 from some time
within ``--duration`` (10 s) on and stays there for the ``--hold`` seconds (5) the run goes on (the analysis' settle time of a run of
duration + hold): a run that just dips below 1e-2 at its last sample does not count.
Prints one row per drop rate and the highest rate at
which every run met it.  The bags stay in ``--out`` (default: a temporary folder).
A benchmark: figures for docs/reliability.md, not a test.
"""
import json
import os
import subprocess
import tempfile

import numpy as np

from nftsmc_bringup.api import CliError
from nftsmc_bringup.api.processes import executable_argv

from .common import add_rate, parser, run

DEFAULT_RATES = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5)


def main(argv=None):
    cmd = parser('loss', 'convergence under injected message loss')
    cmd.add_argument('--drop-rates', type=float, nargs='+', default=list(DEFAULT_RATES))
    cmd.add_argument('--repeats', type=int, default=1, help='runs per drop rate (default 1)')
    cmd.add_argument('--duration', type=float, default=10.0,
                     help='seconds within which ‖x‖ < 1e-2 must be reached (default 10)')
    cmd.add_argument('--hold', type=float, default=5.0,
                     help='seconds the run goes on after that, ‖x‖ staying < 1e-2 (default 5)')
    add_rate(cmd)
    cmd.add_argument('--out', default=None, help='keep each run here (default: discard)')
    cmd.add_argument('overrides', nargs='*', metavar='NAME=VALUE',
                     help='more parameters of every run (e.g. phi=0.05)')
    run(cmd, _bench_loss, argv)


def _bench_loss(args):
    if any(not 0.0 <= r < 1.0 for r in args.drop_rates):
        raise CliError('--drop-rates must lie in [0, 1)')
    if args.repeats < 1:
        raise CliError('--repeats must be at least 1')
    if not (args.duration > 0 and args.hold >= 0):
        raise CliError('--duration must be > 0 and --hold >= 0')
    nftsmc = executable_argv('nftsmc_bringup', 'nftsmc')
    with tempfile.TemporaryDirectory() as scratch:
        out = args.out or scratch
        rows = []
        for rate in args.drop_rates:
            runs = []
            for repeat in range(args.repeats):
                folder = os.path.join(out, f'drop{rate:g}-{repeat}')
                result = subprocess.run(
                    nftsmc + ['run', '--duration', repr(args.duration + args.hold), '--out', folder,
                              '--rate', repr(args.rate), 'reliability=best_effort',
                              f'drop_rate={rate!r}',
                              *args.overrides], capture_output=True, text=True)
                if result.returncode != 0:
                    raise CliError(f'the run at drop_rate {rate:g} failed: '
                                   f'{(result.stderr.strip().splitlines() or ["?"])[-1]}')
                with open(os.path.join(folder, 'metrics.json')) as stream:
                    document = json.load(stream)
                document['tail_max_norm'] = _tail_max_norm(folder, args.duration)
                runs.append(document)
            rows.append((rate, runs))
    print(_table(rows, args))
    return 0


def _tail_max_norm(folder, start):
    """max ‖x‖ over t >= ``start`` of a run's trace.csv: how close the residual is to 1e-2."""
    trace = np.genfromtxt(os.path.join(folder, 'trace.csv'), delimiter=',', names=True)
    norm = np.sqrt(trace['x1'] ** 2 + trace['x2'] ** 2 + trace['x3'] ** 2)
    return float(np.nanmax(norm[trace['t'] >= start]))


def _table(rows, args):
    lines = [f'Message loss: realtime 1 kHz, Example 1, best-effort loop topics, each node '
             f'drops each received state/estimate/command with the given probability; '
             f'{args.repeats} run(s) of {args.duration + args.hold:g} s per rate'
             + (f', with {" ".join(args.overrides)}' if args.overrides else '') + '.', '',
             '| drop rate | settle (‖x‖ < 1e-2 to the end) s | ‖x(T)‖ | '
             f'max ‖x‖ after {args.duration:g} s | samples without a command |',
             '|---:|---|---|---|---:|']
    best = None
    for rate, runs in rows:
        settles = [r['metrics']['settle_time'] for r in runs]
        met = all(s is not None and s <= args.duration for s in settles)
        if met and (best is None or rate > best):
            best = rate
        lines.append(
            f'| {rate:g} | ' + ', '.join('not settled' if s is None else f'{s:.2f}'
                                         for s in settles)
            + ' | ' + ', '.join(f'{r["metrics"]["x_final_norm"]:.1e}' for r in runs)
            + ' | ' + ', '.join(f'{r["tail_max_norm"]:.1e}'
                                for r in runs)
            + ' | ' + ', '.join(f'{m["samples_without_command"] / m["samples"]:.0%}'
                                for m in (r['metrics'] for r in runs)) + ' |')
    lines += ['', 'Highest drop rate at which every run met ‖x‖ < 1e-2 within '
              f'{args.duration:g} s and kept it for {args.hold:g} s: '
              + ('none' if best is None else f'{best:g}') + '.']
    return '\n'.join(lines)


if __name__ == '__main__':
    main()
