"""The main job's worst case over many starts, as cyclictest judges a loop: by its max.

    bash scripts/bench.sh starts [--runs N] [--rate HZ] [--duration S] [--out DIR]

Starts ``nftsmc run`` (recorder + plant, observer, controller as processes, Example 1) N times
in a row and prints, per start and over all: the longest gap of the ``state``, ``estimate``
and ``controller_state`` streams in nominal periods (from the bag's stamps), the share of
samples the plant saw unanswered before the next and its worst second (its /diagnostics),
the controller's estimate fallbacks, and the settle time against the offline run's.
"""
import json
import os
import subprocess
import tempfile

from nftsmc_analysis.alignment import GAP_TOPICS
from nftsmc_bringup.api.loop import REALTIME_RATE_HZ
from nftsmc_bringup.api.processes import executable_argv

from .common import add_duration, add_rate, bench_environment, machine, parser, positive_int, run

# the goals of docs/benchmarks.md, "Starts"
MAX_GAP_PERIODS = 5.0
MAX_UNANSWERED = 0.01
MAX_SETTLE_DELTA_S = 0.05


def main(argv=None):
    cmd = parser('starts', "the main job's worst case over many starts")
    cmd.add_argument('--runs', type=positive_int, default=20, help='starts (default 20)')
    add_rate(cmd, default=REALTIME_RATE_HZ)
    add_duration(cmd, 10.0, 'seconds of each run')
    cmd.add_argument('--out', default=None,
                     help="keep each start's output folder (nftsmc run --out) under this one; "
                          'default: a temporary folder, removed')
    run(cmd, _bench_starts, argv)


def start_figures(document):
    """One start's figures from its metrics.json ``document``."""
    diagnostics = document.get('diagnostics', {})
    plant = diagnostics.get('plant', {}).get('last', {})
    controller = diagnostics.get('controller', {}).get('last', {})
    samples = plant.get('samples_total') or 0
    settle = document['metrics']['settle_time']
    offline = document.get('reference', {}).get('metrics', {}).get('settle_time')
    return {
        'gaps': document['loop'].get('longest_gap_periods', {}),
        'unanswered': plant.get('unanswered_total', 0) / samples if samples else float('nan'),
        'worst_second': diagnostics.get('plant', {}).get('worst_late_share', float('nan')),
        'fallbacks': controller.get('fallbacks_total', 0),
        'no_estimate': controller.get('no_estimate_total', 0),
        'settle': settle, 'offline': offline,
    }


def meets_goals(figures):
    """Why one start misses the goals ('' if it meets them)."""
    misses = [f'{topic} gap {gap:.1f}' for topic, gap in figures['gaps'].items()
              if gap >= MAX_GAP_PERIODS]
    if not figures['unanswered'] < MAX_UNANSWERED:
        misses.append(f'unanswered {figures["unanswered"]:.2%}')
    if figures['fallbacks']:
        misses.append(f'{figures["fallbacks"]} fallback changes')
    if figures['settle'] is None or figures['offline'] is None or \
            abs(figures['settle'] - figures['offline']) > MAX_SETTLE_DELTA_S:
        misses.append('settle')
    return ', '.join(misses)


def _bench_starts(args):
    env = bench_environment()
    nftsmc = executable_argv('nftsmc_bringup', 'nftsmc')
    rows, met = [], 0
    header = ('| start | ' + ' | '.join(f'{t} gap' for t in GAP_TOPICS)
              + ' | unanswered | worst second | fallbacks | settle (offline) | goals |')
    print(f'Starts: {args.runs} x nftsmc run --rate {args.rate:g} --duration {args.duration:g} '
          f'(Example 1, realtime). {machine()}.\n')
    print(header)
    print('|' + '---:|' * (len(GAP_TOPICS) + 6))
    with tempfile.TemporaryDirectory() as scratch:
        work = args.out or scratch
        for i in range(1, args.runs + 1):
            out = os.path.join(work, f'run-{i}')
            result = subprocess.run([*nftsmc, 'run', '--out', out, '--rate', f'{args.rate:g}',
                                     '--duration', f'{args.duration:g}'], env=env,
                                    capture_output=True, text=True)
            if result.returncode != 0:
                print(f'| {i} | run failed (exit {result.returncode}): '
                      f'{(result.stderr.strip().splitlines() or [""])[-1]} |')
                continue
            with open(os.path.join(out, 'metrics.json')) as stream:
                figures = start_figures(json.load(stream))
            rows.append(figures)
            miss = meets_goals(figures)
            met += not miss
            print(f'| {i} | ' + ' | '.join(f'{figures["gaps"].get(t, float("nan")):.1f}'
                                           for t in GAP_TOPICS)
                  + f' | {figures["unanswered"]:.2%} | {figures["worst_second"]:.1%} | '
                  f'{figures["fallbacks"]} | {_settle(figures)} | {miss or "met"} |', flush=True)
    if rows:
        worst = {t: max(r['gaps'].get(t, float('nan')) for r in rows) for t in GAP_TOPICS}
        print('\nOver all: longest gap ' + ', '.join(f'{t} {g:.1f}' for t, g in worst.items())
              + f' periods; unanswered at most {max(r["unanswered"] for r in rows):.2%}, worst '
              f'second {max(r["worst_second"] for r in rows):.1%}; '
              f'{sum(r["fallbacks"] > 0 for r in rows)} start(s) with an estimate fallback.')
    print(f'{met} of {args.runs} starts met the goals (every gap < {MAX_GAP_PERIODS:g} periods, '
          f'< {MAX_UNANSWERED:.0%} unanswered, no fallback, settle within '
          f'{MAX_SETTLE_DELTA_S:g} s of offline).')
    return 0


def _settle(figures):
    settle, offline = figures['settle'], figures['offline']
    text = 'not settled' if settle is None else f'{settle:.3f}'
    return text + (f' ({offline:.3f})' if offline is not None else '')


if __name__ == '__main__':
    main()
