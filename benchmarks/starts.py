"""The main job's worst case over many starts, as cyclictest judges a loop: by its max.

    bash scripts/bench.sh starts [--runs N] [--rate HZ] [--duration S] [--out DIR]
                                 [--stop-recorder AT [--stopped-for S]]

Starts ``nftsmc run`` (recorder + plant, observer, controller as processes, Example 1) N times
in a row and prints, per start and over all: the longest gap of the ``state``, ``estimate``
and ``controller_state`` streams in nominal periods (from the bag's stamps), the share of
samples the plant saw unanswered before the next and its worst second (its /diagnostics),
the controller's estimate fallbacks, and the settle time against the offline run's.
With ``--stop-recorder AT`` the recorder is stopped (SIGSTOP) AT seconds after the run starts
for ``--stopped-for`` seconds (2), a reader that is not the loop lagging, and a column gives
the plant's unanswered share from the stop to a second after it resumed; that share is
judged instead of the gaps, which are the bag's (what the recorder missed).  Stop it after
the settle time (AT 6 for Example 1): across a hole in the bag the analysis can only place
the settle at the first state after it.
"""
import json
import os
import signal
import subprocess
import tempfile
import time

from nftsmc_analysis.alignment import GAP_TOPICS
from nftsmc_analysis.recording import load_run
from nftsmc_bringup.api.loop import REALTIME_RATE_HZ
from nftsmc_bringup.api.processes import executable_argv

from nftsmc_bringup.api.arguments import positive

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
    cmd.add_argument('--stop-recorder', type=positive(float), default=None, metavar='AT',
                     help='stop the recorder AT s after the run starts (default: never)')
    cmd.add_argument('--stopped-for', type=positive(float), default=2.0,
                     help='s the recorder stays stopped (default 2)')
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


def window_share(statuses, start_s, end_s, rate_hz):
    """The unanswered share over the plant's /diagnostics ``statuses`` (one a second) that
    cover run time ``start_s`` .. ``end_s``, placed by their cumulative sample counts."""
    covered = [s for s in statuses if s.get('samples')
               if s['samples_total'] > start_s * rate_hz
               and s['samples_total'] - s['samples'] < end_s * rate_hz]
    samples = sum(s['samples'] for s in covered)
    return sum(s['unanswered'] for s in covered) / samples if samples else float('nan')


def meets_goals(figures):
    """Why one start misses the goals ('' if it meets them).  With a ``stopped`` share (the
    recorder was stopped) that share is judged instead of the bag's gaps."""
    if 'stopped' in figures:
        misses = [] if figures['stopped'] < MAX_UNANSWERED else [
            f'unanswered while stopped {figures["stopped"]:.2%}']
    else:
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
    stopped = ' unanswered while stopped |' if args.stop_recorder else ''
    header = ('| start | ' + ' | '.join(f'{t} gap' for t in GAP_TOPICS)
              + f' | unanswered | worst second |{stopped} fallbacks | settle (offline) | goals |')
    print(f'Starts: {args.runs} x nftsmc run --rate {args.rate:g} --duration {args.duration:g} '
          f'(Example 1, realtime). {machine()}.\n')
    if args.stop_recorder:
        print(f'The recorder stopped {args.stop_recorder:g} s after the run starts for '
              f'{args.stopped_for:g} s: the bag lacks what it missed, so its gaps are the '
              "recorder's; the loop is judged by the plant's counts.\n")
    print(header)
    print('|' + '---:|' * (len(GAP_TOPICS) + 6 + bool(stopped)))
    with tempfile.TemporaryDirectory() as scratch:
        work = args.out or scratch
        for i in range(1, args.runs + 1):
            out = os.path.join(work, f'run-{i}')
            returncode, stderr = _start([*nftsmc, 'run', '--out', out, '--rate',
                                         f'{args.rate:g}', '--duration', f'{args.duration:g}'],
                                        env, out, args)
            if returncode != 0:
                print(f'| {i} | run failed (exit {returncode}): '
                      f'{(stderr.strip().splitlines() or [""])[-1]} |')
                continue
            with open(os.path.join(out, 'metrics.json')) as stream:
                figures = start_figures(json.load(stream))
            stopped = ''
            if args.stop_recorder:
                figures['stopped'] = window_share(
                    load_run(os.path.join(out, 'bag')).diagnostics.get('plant', []),
                    args.stop_recorder, args.stop_recorder + args.stopped_for + 1, args.rate)
                stopped = f' {figures["stopped"]:.2%} |'
            rows.append(figures)
            miss = meets_goals(figures)
            met += not miss
            print(f'| {i} | ' + ' | '.join(f'{figures["gaps"].get(t, float("nan")):.1f}'
                                           for t in GAP_TOPICS)
                  + f' | {figures["unanswered"]:.2%} | {figures["worst_second"]:.1%} |{stopped} '
                  f'{figures["fallbacks"]} | {_settle(figures)} | {miss or "met"} |', flush=True)
    if rows:
        worst = {t: max(r['gaps'].get(t, float('nan')) for r in rows) for t in GAP_TOPICS}
        print('\nOver all: longest gap ' + ', '.join(f'{t} {g:.1f}' for t, g in worst.items())
              + f' periods; unanswered at most {max(r["unanswered"] for r in rows):.2%}, worst '
              f'second {max(r["worst_second"] for r in rows):.1%}; '
              f'{sum(r["fallbacks"] > 0 for r in rows)} start(s) with an estimate fallback.')
    judged = (f'< {MAX_UNANSWERED:.0%} unanswered from the stop to a second after it'
              if args.stop_recorder else f'every gap < {MAX_GAP_PERIODS:g} periods')
    print(f'{met} of {args.runs} starts met the goals ({judged}, < {MAX_UNANSWERED:.0%} '
          f'unanswered, no fallback, settle within {MAX_SETTLE_DELTA_S:g} s of offline).')
    return 0


def _start(argv, env, out, args):
    """Run one start (stopping its recorder as ``args`` say); its exit status and stderr."""
    if not args.stop_recorder:
        result = subprocess.run(argv, env=env, capture_output=True, text=True)
        return result.returncode, result.stderr
    job = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           text=True)
    recorder = None
    try:
        if _wait_for_start(job, os.path.join(out, 'plant.log')):
            time.sleep(args.stop_recorder)
            recorder = _recorder_of(out)
            os.kill(recorder, signal.SIGSTOP)
            time.sleep(args.stopped_for)
            os.kill(recorder, signal.SIGCONT)
            recorder = None
        _, stderr = job.communicate()
    finally:
        if recorder is not None:
            os.kill(recorder, signal.SIGCONT)
        if job.poll() is None:
            job.kill()
    return job.returncode, stderr


def _wait_for_start(job, log, timeout=120.0):
    """Wait until the plant logs that its run starts; False if the job ended first."""
    deadline = time.monotonic() + timeout
    while job.poll() is None and time.monotonic() < deadline:
        try:
            with open(log) as stream:
                if 'run starts' in stream.read():
                    return True
        except FileNotFoundError:
            pass
        time.sleep(0.05)
    return False


def _recorder_of(out):
    """The pid of the recorder writing to ``out``'s bag."""
    bag = os.path.join(out, 'bag')
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as stream:
                argv = stream.read().decode(errors='replace').split('\0')
        except OSError:
            continue
        if any('recorder_node' in a for a in argv) and f'output:={bag}' in argv:
            return int(pid)
    raise RuntimeError(f'no recorder writing {bag}')


def _settle(figures):
    settle, offline = figures['settle'], figures['offline']
    text = 'not settled' if settle is None else f'{settle:.3f}'
    return text + (f' ({offline:.3f})' if offline is not None else '')


if __name__ == '__main__':
    main()
