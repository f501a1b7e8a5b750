"""What the benchmarks share: their command line, the machine they ran on, an isolated domain."""
import argparse
import os
import platform
import sys

import numpy as np
import scipy

from nftsmc_bringup.api import CliError
from nftsmc_bringup.api.arguments import Parser, positive
from nftsmc_ros.discovery import discovery_settings

__all__ = ['parser', 'run', 'positive_int', 'machine', 'bench_environment']


def parser(name, description):
    """The argument parser of benchmark ``name`` (errors are one line, exit status 2)."""
    return Parser(prog=f'scripts/bench.sh {name}', description=description)


def run(parser, main, argv=None):
    """Parse ``argv`` and run ``main(args)``; a bad input prints one line and exits 2."""
    try:
        status = main(parser.parse_args(argv))
    except CliError as exc:
        print(f'{parser.prog}: error: {exc}', file=sys.stderr)
        status = 2
    sys.exit(status)


def add_rate(cmd, default=1000.0):
    """The ``--rate`` option of a benchmark that runs the loop: its rate in Hz."""
    cmd.add_argument('--rate', type=positive(float), default=default,
                     help=f'the loop rate in Hz (default {default:g})')


def add_duration(cmd, default, what, kind=None):
    """The ``--duration`` option: ``what`` its seconds are (``kind``: the argparse type,
    default a positive float)."""
    cmd.add_argument('--duration', type=kind or positive(float), default=default,
                     help=f'{what} (default {default:g})')


def positive_int(text):
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {text}')
    return value


def machine():
    """Python, numpy, scipy, CPU count and model, in one line."""
    return (f'Python {platform.python_version()}, numpy {np.__version__}, '
            f'scipy {scipy.__version__}, {os.cpu_count()} CPUs ({_cpu_model()}), '
            f'{platform.system()} {platform.machine()}')


def _cpu_model():
    # platform.processor() is empty on most Linux systems; /proc/cpuinfo has the name.
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown CPU'


def bench_environment():
    """The nodes' environment, as the product sets it (nftsmc_ros.discovery), in a ROS domain
    of this benchmark's own."""
    env = dict(os.environ)
    env.update(discovery_settings(env))
    env['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 60)
    return env
