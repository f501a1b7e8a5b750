"""The verbs of recorded runs: ``record``, ``analyze``, ``compare`` and ``reindex``.

Parsers only; the work is imported when a verb runs, so ``nftsmc simulate`` needs no ROS.
"""
import os
import time

from nftsmc_core.plants import EXAMPLES

from .errors import CliError

__all__ = ['add_parsers']


def add_parsers(commands):
    cmd = commands.add_parser('analyze', help='report a recorded bag like the simulator')
    cmd.add_argument('bag', metavar='BAG', help='rosbag2 folder')
    cmd.add_argument('--out', metavar='DIR', help='output folder (default BAG_analysis, beside '
                     'the bag)')
    cmd.add_argument('--example', type=int, choices=sorted(EXAMPLES),
                     help='scenario to assume if the bag has no /config')
    cmd.add_argument('--no-reference', action='store_true',
                     help='skip the offline reference overlay')
    cmd.set_defaults(run=_analyze)
    cmd = commands.add_parser('compare', help='recorded bags side by side (tunings)')
    cmd.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folders')
    cmd.add_argument('--out', metavar='DIR', help='output folder (default out/compare-<time>)')
    cmd.set_defaults(run=_compare)
    cmd = commands.add_parser('record', help='run the recorder node alone (like ros2 bag '
                              'record of the loop topics)')
    cmd.add_argument('-o', '--output', help='bag folder to create (default rosbag2_<date>-<time>)')
    cmd.set_defaults(run=_record)
    cmd = commands.add_parser('reindex', help="rebuild a killed recorder's bag "
                              '(like ros2 bag reindex)')
    cmd.add_argument('bag', metavar='BAG', help='rosbag2 folder')
    cmd.set_defaults(run=_reindex)


def _analyze(args):
    from .run import summary_lines
    from .analysis import load_run, write_analysis
    run = load_run(args.bag, args.example)
    out = args.out or os.path.normpath(args.bag) + '_analysis'
    metrics, timing, extra = write_analysis(run, out, reference=not args.no_reference)
    print('\n'.join(summary_lines(metrics, timing, run.params)))
    for change in run.changes:
        print(f'  t = {change["t"]:.3f} s: {change["node"]} '
              + ', '.join(f'{k} = {v}' for k, v in change['parameters'].items()))
    if 'reference' in extra:
        print(f'  offline reference: max |x - x_ref| = '
              f'{extra["reference"]["max_state_deviation"]:.3e}')
    for note in run.notes:
        print(f'  note: {note}')
    print(f'  wrote {out}/ (trace.csv, metrics.json, figures)')
    return 0


def _compare(args):
    from nftsmc_core.metrics import compute_metrics
    from .analysis import load_run, run_timing
    from .report import write_comparison
    runs = [load_run(path) for path in args.bags]
    out = args.out or os.path.join('out', time.strftime('compare-%Y%m%d-%H%M%S'))
    # the tunings: every parameter whose value differs between the runs
    differing = [name for name in runs[0].params
                 if len({repr(run.params[name]) for run in runs}) > 1]
    rows = []
    for run in runs:
        metrics = compute_metrics(run.trace)
        timing = run_timing(run)
        rows.append({'bag': run.path, 'law': run.params['law'], 'mode': run.params['mode'],
                     'changes': len(run.changes), **{k: metrics[k] for k in (
                         'settle_time', 'x_final_norm', 'max_abs_u',
                         'rms_observer_error_filtered')},
                     'latency_p99_ms': timing.get('latency_p99_ms'),
                     'late_fraction': timing.get('late_fraction'),
                     'parameters': {name: run.params[name] for name in differing}})
    table = write_comparison(runs, rows, out, differing)
    print(table)
    print(f'  wrote {out}/ (compare.md, compare.json, compare_states.png)')
    return 0


def _record(args):
    from .run import RECORDER, executable_argv
    argv = executable_argv(*RECORDER[:2]) + (['-o', args.output] if args.output else [])
    os.execv(argv[0], argv)


def _reindex(args):
    from nftsmc_recorder.bag import BagError, reindex
    try:
        kept = reindex(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    topics = ', '.join(f'{t} {n}' for t, n in kept['topics'].items())
    print(f'{args.bag}: rebuilt, {kept["messages"]} messages ({topics})'
          + ('; the incomplete end was dropped, the old file kept as *.damaged'
             if kept['damaged'] else ''))
    return 0

