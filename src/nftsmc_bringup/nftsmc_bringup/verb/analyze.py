"""``nftsmc analyze``: a recorded bag reported like the simulator (nftsmc_analysis)."""
import os

from nftsmc_core.plants import EXAMPLES

NAME = 'analyze'
HELP = 'report a recorded bag like the simulator'


def add_arguments(cmd):
    cmd.add_argument('bag', metavar='BAG', help='rosbag2 folder')
    cmd.add_argument('--out', metavar='DIR', help='output folder (default BAG_analysis, beside '
                     'the bag)')
    cmd.add_argument('--example', type=int, choices=sorted(EXAMPLES),
                     help='scenario to assume if the bag has no /config')
    cmd.add_argument('--no-reference', action='store_true',
                     help='skip the offline reference overlay')


def main(args):
    from nftsmc_analysis.recording import load_run, summary_lines, write_analysis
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
