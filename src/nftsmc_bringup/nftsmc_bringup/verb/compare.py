"""``nftsmc compare``: recorded bags side by side (tunings)."""
import os
import time

NAME = 'compare'
HELP = 'recorded bags side by side (tunings)'


def add_arguments(cmd):
    cmd.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folders')
    cmd.add_argument('--out', metavar='DIR', help='output folder (default out/compare-<time>)')


def main(args):
    from nftsmc_analysis.recording import compare_runs
    out = args.out or os.path.join('out', time.strftime('compare-%Y%m%d-%H%M%S'))
    print(compare_runs(args.bags, out))
    print(f'  wrote {out}/ (compare.md, compare.json, compare_states.png)')
    return 0
