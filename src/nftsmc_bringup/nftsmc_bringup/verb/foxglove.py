"""``nftsmc foxglove``: serve the live loop to the Foxglove app (Foxglove WebSocket
protocol: its topics, the loop nodes' parameters and lifecycle services).

Every argument goes to the foxglove executable of nftsmc_dashboard as it is (its options,
``--ros-args``): the executable defines and checks them (one line, exit 2), so
``nftsmc foxglove --help`` lists them.
"""
import argparse
import os

from ..api.processes import executable_argv

NAME = 'foxglove'
HELP = 'serve the live loop to the Foxglove app over the Foxglove WebSocket protocol'
PASS_THROUGH = True       # cli.main hands the arguments over before parsing them


def add_arguments(cmd):
    cmd.add_argument('args', nargs=argparse.REMAINDER, metavar='...',
                     help='the options of the foxglove executable (--host, --port, '
                          '--niceness, --ros-args ...)')


def main(args):
    argv = executable_argv('nftsmc_dashboard', 'foxglove') + list(args.args)
    os.execv(argv[0], argv)
