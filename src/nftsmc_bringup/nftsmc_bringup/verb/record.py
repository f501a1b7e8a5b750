"""``nftsmc record``: the recorder node alone, like ``ros2 bag record`` of the loop topics."""
import os

from ..api.processes import EXECUTABLES, executable_argv

NAME = 'record'
HELP = 'run the recorder node alone (like ros2 bag record of the loop topics)'


def add_arguments(cmd):
    cmd.add_argument('-o', '--output', help='bag folder to create (default rosbag2_<date>-<time>)')


def main(args):
    argv = executable_argv(*EXECUTABLES['recorder']) + (['-o', args.output] if args.output
                                                         else [])
    os.execv(argv[0], argv)
