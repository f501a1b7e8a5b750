"""``nftsmc dashboard``: the web dashboard of the live loop (live plots, gain controls).

Every argument goes to the dashboard executable as it is (its options, ``--ros-args``):
the executable defines and checks them (one line, exit 2), so ``nftsmc dashboard --help``
lists them.
"""
import argparse
import os

from ..api.processes import executable_argv

NAME = 'dashboard'
HELP = 'serve the web dashboard of the live loop: live plots and gain controls'
PASS_THROUGH = True       # cli.main hands the arguments over before parsing them


def add_arguments(cmd):
    cmd.add_argument('args', nargs=argparse.REMAINDER, metavar='...',
                     help='the options of the dashboard executable (--host, --port, --window, '
                          '--max-rate, --origin, --niceness, --ros-args ...)')


def main(args):
    argv = executable_argv('nftsmc_dashboard', 'dashboard') + list(args.args)
    os.execv(argv[0], argv)
