"""Command-line arguments shared by verbs and benchmarks, and a parser that reports in one line."""
import argparse
import math

from nftsmc_core.params import LAWS
from nftsmc_core.plants import EXAMPLES

from . import CliError
from .scenario import resolve_params

__all__ = ['Parser', 'positive', 'number_in', 'add_scenario_arguments', 'scenario_params']


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are :class:`CliError` (one line, exit status 2)."""

    def error(self, message):
        raise CliError(message)


def number_in(kind, low, high=None, low_open=False):
    """An argparse type: a finite number of ``kind`` (int or float) >= ``low`` (> with
    ``low_open``) and, unless ``high`` is None, < ``high``."""
    wanted = ('> ' if low_open else '>= ') + f'{low:g}' + (
        f' and < {high:g}' if high is not None else '')

    def convert(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
        if not math.isfinite(value) or not (value > low if low_open else value >= low) \
                or (high is not None and not value < high):
            raise argparse.ArgumentTypeError(f'must be a finite number {wanted}, got {text}')
        return value
    return convert


def positive(kind):
    """An argparse type: a finite number of ``kind`` (int or float) > 0."""
    return number_in(kind, 0, low_open=True)


def add_scenario_arguments(cmd, rate_help='sample rate in Hz (default 1000)'):
    """Arguments of the verbs that run a scenario (simulate, run)."""
    source = cmd.add_mutually_exclusive_group()
    source.add_argument('--example', type=int, choices=sorted(EXAMPLES), default=None,
                        help='paper example (plant and its gains); default 1')
    source.add_argument('--plant', help="user plant as 'package.module:attribute'")
    cmd.add_argument('--law', choices=LAWS, help='control law (default nftsmc)')
    cmd.add_argument('--rate', type=positive(float), help=rate_help)
    cmd.add_argument('--params', metavar='FILE', help='parameter YAML (flat or ROS params file)')
    cmd.add_argument('--out', metavar='DIR', help='output folder')
    cmd.add_argument('overrides', nargs='*', metavar='NAME=VALUE', help='parameter overrides')


def scenario_params(args, overrides=(), rate_for_mode=None):
    """The validated parameters of the scenario in ``args`` (Example 1 unless a plant or
    example is given), with ``overrides`` after the user's; ``rate_for_mode``: as in
    :func:`resolve_params`."""
    example = 1 if args.example is None and args.plant is None else args.example
    return resolve_params(example, args.plant, args.params, args.law, args.rate,
                          [*args.overrides, *overrides], rate_for_mode)
