"""``ros2 run nftsmc_dashboard dashboard`` (and ``nftsmc dashboard``): serve the page.

    dashboard [--host 127.0.0.1] [--port 8080] [--window 10] [--max-rate 250]
              [--origin URL ...] [--niceness 10] [--ros-args ...]

Prints the URL once it listens.  A bad port or host, or a port in use, prints one line
``dashboard: error: ...`` and exits 2.
"""
import argparse
import asyncio
import os
import signal
import sys

import rclpy
from aiohttp import web
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from nftsmc_ros.node_main import Spinner, limit_discovery

from . import model
from .bridge import DashboardNode
from .server import ORIGINS, PUSH_RATE, make_app

__all__ = ['main', 'build_parser', 'Parser', 'server_parser', 'serve_main']


class Parser(argparse.ArgumentParser):
    """An argument parser whose error is one line and exit status 2."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message}\n')


def _positive(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not 0 < value < 1e6:
        raise argparse.ArgumentTypeError(f'must be > 0 and < 1e6, got {text}')
    return value


def _origin(text):
    if not text.startswith(('http://', 'https://')) or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f'an origin is http(s)://HOST:PORT, got {text!r}')
    return text


def server_parser(prog, description, port):
    """A :class:`Parser` with the options of a process serving the loop: ``--host``,
    ``--port`` (default ``port``) and ``--niceness``."""
    parser = Parser(prog=prog, description=description)
    parser.add_argument('--host', default='127.0.0.1',
                        help='address to listen on (default 127.0.0.1: this machine only)')
    parser.add_argument('--port', type=model.port_number, default=port,
                        help=f'TCP port (default {port}; 0: any free one)')
    parser.add_argument('--niceness', type=int, default=10, choices=range(0, 20),
                        metavar='0-19', help='process niceness (default 10: the loop '
                        'nodes come first)')
    return parser


def build_parser():
    parser = server_parser('dashboard', 'Web dashboard of the live NFTSMC loop: live plots '
                           'and gain controls (docs/dashboard.md).', 8080)
    parser.add_argument('--window', type=_positive, default=10.0,
                        help='seconds of model time the plots keep (default 10)')
    parser.add_argument('--max-rate', type=_positive, default=250.0,
                        help='samples per second of model time sent to the page (default 250)')
    parser.add_argument('--origin', type=_origin, action='append', default=[],
                        help='another Origin a page may connect from (e.g. the name you '
                             'reach a --host 0.0.0.0 dashboard by); repeatable')
    return parser


def main(argv=None):
    return serve_main(build_parser(), _serve, argv)


def serve_main(parser, serve, argv=None):
    """The main of an executable that serves the loop from an asyncio loop: ``argv`` (the
    ROS arguments aside) parsed by ``parser``, its ``--niceness`` taken, DDS kept on this
    host, then ``await serve(args, argv)``; its exit status (0 on Ctrl-C)."""
    argv = sys.argv if argv is None else argv
    args = parser.parse_args(remove_ros_args(argv)[1:])
    try:
        os.nice(args.niceness)
    except OSError:
        pass                 # keep the niceness we have
    limit_discovery()
    try:
        return asyncio.run(serve(args, argv))
    except KeyboardInterrupt:
        return 0


async def _serve(args, argv):
    loop = asyncio.get_running_loop()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = DashboardNode(loop, args.window, args.max_rate, PUSH_RATE)
    spinner = Spinner(node)
    runner = None
    try:
        origins = model.allowed_origins(args.host, args.port, args.origin)
        app = make_app(node, origins)
        runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await runner.setup()
        site = web.TCPSite(runner, args.host, args.port, reuse_address=True)
        try:
            await site.start()
        except (OSError, ValueError) as exc:
            number = getattr(exc, 'errno', None)    # aiohttp wraps it in a long message
            reason = os.strerror(number) if isinstance(number, int) and number > 0 else (
                getattr(exc, 'strerror', None) or str(exc))
            print(f'dashboard: error: cannot listen on {args.host}:{args.port}: {reason}',
                  file=sys.stderr)
            return 2
        port = runner.addresses[0][1]
        if args.port == 0:            # the page's own origin has the port it got
            app[ORIGINS].update(model.allowed_origins(args.host, port, args.origin))
        host = f'[{args.host}]' if ':' in args.host else args.host
        print(f'dashboard: http://{host}:{port}/', flush=True)
        stop = asyncio.Event()
        for number in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(number, stop.set)
        watcher = asyncio.ensure_future(node.watch())
        await stop.wait()
        watcher.cancel()
        return 0
    finally:
        if runner is not None:
            await runner.cleanup()
        spinner.stop()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
