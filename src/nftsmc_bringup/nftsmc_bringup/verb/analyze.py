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
    from nftsmc_analysis.recording import load_runs
    runs = load_runs(args.bag, args.example)
    out = args.out or os.path.normpath(args.bag) + '_analysis'
    if len(runs) == 1:
        report(runs[0], out, not args.no_reference)
        return 0
    # several runs of the plant (x0 set while it ran): one report each, and their index
    index = []
    for number, run in enumerate(runs, 1):
        print(f'run {number} of {len(runs)} ({run.run_id}):')
        metrics = report(run, os.path.join(out, f'run-{number}'), not args.no_reference)
        index.append(index_line(number, run, metrics))
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, 'runs.txt'), 'w') as stream:
        stream.write(''.join(line + '\n' for line in index))
    print(f'{len(runs)} runs in {args.bag}:')
    print('\n'.join('  ' + line for line in index))
    print(f'  wrote {out}/runs.txt and {out}/run-1 .. run-{len(runs)}/')
    return 0


def report(run, out, reference):
    """Write and print the analysis of one run; its metrics."""
    from nftsmc_analysis.recording import summary_lines, write_analysis
    metrics, timing, extra = write_analysis(run, out, reference=reference)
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
    return metrics


def index_line(number, run, metrics):
    """One line of the index of a bag's runs."""
    settle = metrics['settle_time']
    return (f'run-{number}: id {run.run_id}, first stamp {run.first_stamp}, '
            f'x0 = {list(run.params["x0"])}, {run.trace.t.size} samples, '
            f'{len(run.changes)} change(s), settle '
            + (f'{settle:.3f} s' if settle is not None else 'not settled'))
