"""``nftsmc dashboard``: the web dashboard of the live loop (live plots, gain controls)."""
import os

from ..api.processes import executable_argv

NAME = 'dashboard'
HELP = 'serve the web dashboard of the live loop: live plots and gain controls'


def add_arguments(cmd):
    cmd.add_argument('--host', default='127.0.0.1',
                     help='address to listen on (default 127.0.0.1: this machine only)')
    cmd.add_argument('--port', default='8080', help='TCP port (default 8080; 0: any free one)')
    cmd.add_argument('--window', help='seconds the plots keep (default 10)')
    cmd.add_argument('--origin', action='append', default=[],
                     help='another Origin a page may connect from; repeatable')


def main(args):
    # the dashboard executable checks its arguments itself (one line, exit 2)
    argv = executable_argv('nftsmc_dashboard', 'dashboard') + [
        '--host', args.host, '--port', args.port]
    if args.window is not None:
        argv += ['--window', args.window]
    for origin in args.origin:
        argv += ['--origin', origin]
    os.execv(argv[0], argv)
