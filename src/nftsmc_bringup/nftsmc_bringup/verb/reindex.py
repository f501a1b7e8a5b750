"""``nftsmc reindex``: rebuild the bag of a killed recorder, like ``ros2 bag reindex``."""
from ..api import CliError

NAME = 'reindex'
HELP = "rebuild a killed recorder's bag (like ros2 bag reindex)"


def add_arguments(cmd):
    cmd.add_argument('bag', metavar='BAG', help='rosbag2 folder')


def main(args):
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
