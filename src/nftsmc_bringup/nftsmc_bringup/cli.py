"""The ``nftsmc`` command: one entry point for every verb of the project.

    nftsmc run      [--mode realtime|lockstep] [--duration S] + the options of simulate
    nftsmc simulate [--example N | --plant MODULE:ATTR] [--law LAW] [--rate HZ]
                    [--duration S] [--params FILE] [--out DIR] [NAME=VALUE ...]
    nftsmc analyze  BAG [--out DIR] [--example N] [--no-reference]   (a recorded run)
    nftsmc compare  BAG [BAG ...] [--out DIR]     (recorded runs side by side)
    nftsmc record   [-o BAG]                      (the recorder node alone)
    nftsmc reindex  BAG                           (rebuild a killed recorder's bag)
    nftsmc compare-laws [--doc FILE] [--figures DIR] [--duration S]
    nftsmc bench    [--runs N] [--duration S] [--seed SEED] [--ivp-duration S]
    nftsmc bench-record [--samples N] [--dir DIR]  /  nftsmc bench-loop [--rates HZ ...]
    nftsmc bench-soak [--minutes M] [--rate HZ]
    nftsmc bench-loss [--drop-rates P ...] [--repeats N] [NAME=VALUE ...]
    nftsmc bench-alloc [--messages N] [--repeats N]   (a new message per sample or one reused)
    nftsmc params   [--update README.md]   (the parameter table, markdown)
    nftsmc param    list|get|describe|set|dump NODE ...   (live tuning)

Bad input prints one line ``nftsmc: error: ...`` on stderr and exits with 2.
"""
import argparse
import os
import re
import sys

import yaml

from nftsmc_core import params as schema
from nftsmc_core.params import LAWS
from nftsmc_core.plants import EXAMPLES, load_plant

from .errors import CliError

__all__ = ['CliError', 'main', 'resolve_params', 'parse_override', 'load_params_file']


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e-6 as a float (YAML 1.2, and ROS's own parser, do)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'), list('-+0123456789'))


def read_yaml(text_or_stream):
    """yaml.safe_load with YAML 1.2 exponent floats."""
    return yaml.load(text_or_stream, Loader=_Loader)


# Parameters every rclpy node has; a ROS params file may set them, the simulator has no use.
ROS_BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service', 'qos_overrides')


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise CliError(message)


def parse_override(text):
    """``NAME=VALUE`` -> (name, value); VALUE is read as YAML (numbers, true/false, lists)."""
    name, sep, raw = text.partition('=')
    if not sep or not name.strip():
        raise CliError(f'override {text!r} is not NAME=VALUE')
    try:
        value = read_yaml(raw) if raw.strip() else raw
    except yaml.YAMLError:
        raise CliError(f'override {text!r}: cannot read value {raw!r}') from None
    return name.strip(), value


def load_params_file(path):
    """Read a parameter YAML: a flat mapping, or a ROS 2 params file (node: ros__parameters:)."""
    try:
        with open(path) as stream:
            data = read_yaml(stream)
    except OSError as exc:
        raise CliError(f'cannot read parameter file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise CliError(f'parameter file {path} is not valid YAML: '
                       f'{str(exc).splitlines()[0]}') from None
    if not isinstance(data, dict):
        raise CliError(f'parameter file {path} must hold a mapping')
    if all(isinstance(v, dict) and 'ros__parameters' in v for v in data.values()) and data:
        flat = {}
        for node in data.values():
            flat.update(node['ros__parameters'] or {})
        return {k: v for k, v in flat.items() if k not in ROS_BUILTIN_PARAMETERS}
    return data


def resolve_params(example=None, plant=None, params_file=None, law=None, rate=None,
                   overrides=()):
    """Build the validated parameter set of a run; later sources win.

    Order: schema defaults, the paper's values of ``example``, ``params_file``,
    ``law``/``rate``, then ``NAME=VALUE`` overrides.
    """
    values = schema.defaults()
    if example is not None:
        values.update(schema.EXAMPLE_PARAMS[example], model=f'example{example}')
    if plant is not None:
        values['model'] = plant
    updates = dict(load_params_file(params_file)) if params_file else {}
    if law is not None:
        updates['law'] = law
    if rate is not None:
        updates['rate_hz'] = rate
    updates.update(parse_override(text) for text in overrides)
    for name, value in updates.items():
        try:
            values[name] = schema.coerce(name, value)
        except KeyError:
            raise CliError(f'unknown parameter {name!r}') from None
        except ValueError as exc:
            raise CliError(str(exc)) from None
    try:
        return schema.validate(values)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _positive(kind):
    def convert(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
        if not value > 0 or value != value or value == float('inf'):
            raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
        return value
    return convert


def add_scenario_arguments(cmd):
    """Arguments shared by the verbs that run a scenario (simulate, run)."""
    source = cmd.add_mutually_exclusive_group()
    source.add_argument('--example', type=int, choices=sorted(EXAMPLES), default=None,
                        help='paper example (plant and its gains); default 1')
    source.add_argument('--plant', help="user plant as 'package.module:attribute'")
    cmd.add_argument('--law', choices=LAWS, help='control law (default nftsmc)')
    cmd.add_argument('--rate', type=_positive(float), help='sample rate in Hz (default 1000)')
    cmd.add_argument('--params', metavar='FILE', help='parameter YAML (flat or ROS params file)')
    cmd.add_argument('--out', metavar='DIR', help='output folder')
    cmd.add_argument('overrides', nargs='*', metavar='NAME=VALUE', help='parameter overrides')


def _add_simulate(commands):
    cmd = commands.add_parser('simulate', help='run the closed loop offline and write a report')
    add_scenario_arguments(cmd)
    cmd.add_argument('--duration', type=_positive(float), default=10.0,
                     help='simulated seconds (default 10)')
    cmd.set_defaults(run=_simulate)


def _simulate(args):
    from nftsmc_core.sim import simulate
    from .report import write_run
    example = 1 if args.example is None and args.plant is None else args.example
    params = resolve_params(example, args.plant, args.params, args.law, args.rate,
                            args.overrides)
    try:
        plant = load_plant(params['model'])
    except ValueError as exc:
        raise CliError(str(exc)) from None
    out = args.out or os.path.join('out', f'{plant.name}_{params["law"]}')
    trace = simulate(plant, params, duration=args.duration)
    metrics = write_run(trace, out)
    settle = metrics['settle_time']
    print(f'{plant.name}, law {params["law"]}, {params["rate_hz"]:g} Hz, {args.duration:g} s')
    print(f'  settle (|x| < {metrics["settle_threshold"]:g} and staying): '
          + (f'{settle:.3f} s' if settle is not None else f'not within {args.duration:g} s'))
    print(f'  |x(T)| = {metrics["x_final_norm"]:.3e}   max|u| = {metrics["max_abs_u"]:.3f}   '
          f'observer RMS error after {metrics["observer_transient"]:g} s = '
          + _number(metrics['rms_observer_error_filtered'], '.4f'))
    print(f'  wrote {out}/trace.csv, metrics.json and figures')
    return 0


def _add_params(commands):
    cmd = commands.add_parser('params', help='print the parameter table (markdown)')
    cmd.add_argument('--update', metavar='FILE',
                     help="rewrite the table's section of FILE (e.g. README.md) instead")
    cmd.set_defaults(run=_params)


def _params(args):
    from .markdown import update_file
    if args.update:
        update_file(args.update, 'params', schema.markdown_table(), 'Parameters')
    else:
        print(schema.markdown_table())
    return 0


def _number(value, spec):
    return 'n/a' if value is None else format(value, spec)


def build_parser():
    """The argument parser of ``nftsmc`` (every verb)."""
    from . import allocbench, bench, compare, loopbench, lossbench, recordings, run, tune
    parser = _Parser(prog='nftsmc', description='NFTSMC + TSM disturbance observer stack.')
    commands = parser.add_subparsers(dest='verb', required=True, parser_class=_Parser)
    run.add_parser(commands, add_scenario_arguments)
    _add_simulate(commands)
    _add_params(commands)
    compare.add_parser(commands)
    recordings.add_parsers(commands)
    bench.add_parser(commands)
    loopbench.add_parser(commands)
    lossbench.add_parser(commands)
    allocbench.add_parser(commands)
    tune.add_parser(commands)
    return parser


def main(argv=None):
    """Console entry point; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return args.run(args)
    except CliError as exc:
        print(f'nftsmc: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('nftsmc: interrupted', file=sys.stderr)
        return 130
    except OSError as exc:          # an output that cannot be written: say which, no trace
        where = f'{exc.filename}: ' if exc.filename else ''
        print(f'nftsmc: error: {where}{exc.strerror or exc}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
