"""``nftsmc dashboard`` and ``nftsmc foxglove``: verbs that are an executable of
nftsmc_dashboard.

Every argument goes to the executable as it is (its options, ``--ros-args``): the
executable defines and checks them (one line, exit 2), so ``nftsmc dashboard --help``
lists them.
"""
import argparse
import os

from ..api.processes import executable_argv

__all__ = ['ExecutableVerb', 'dashboard', 'foxglove']


class ExecutableVerb:
    """A verb (as the modules of this package are one: NAME, HELP, add_arguments, main)
    that replaces this process with ``executable`` of ``package``."""

    PASS_THROUGH = True       # cli.main hands the arguments over before parsing them

    def __init__(self, name, help, package, executable, options):
        self.NAME, self.HELP = name, help
        self.package, self.executable, self.options = package, executable, options

    def add_arguments(self, cmd):
        cmd.add_argument('args', nargs=argparse.REMAINDER, metavar='...',
                         help=f'the options of the {self.executable} executable '
                              f'({self.options}, --ros-args ...)')

    def main(self, args):
        argv = executable_argv(self.package, self.executable) + list(args.args)
        os.execv(argv[0], argv)


dashboard = ExecutableVerb(
    'dashboard', 'serve the web dashboard of the live loop: live plots and gain controls',
    'nftsmc_dashboard', 'dashboard', '--host, --port, --window, --max-rate, --origin, '
    '--niceness')
foxglove = ExecutableVerb(
    'foxglove', 'serve the live loop to the Foxglove app over the Foxglove WebSocket protocol',
    'nftsmc_dashboard', 'foxglove', '--host, --port, --niceness, --all-topics')
