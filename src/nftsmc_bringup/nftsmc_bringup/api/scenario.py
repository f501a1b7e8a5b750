"""The parameters of a run: the schema's defaults, an example, a parameter file, overrides.

Also the ROS 2 parameter file the nodes of a run are started with.
"""
import re

import yaml

from nftsmc_core import params as schema
from nftsmc_core.plants import load_plant

from . import CliError

__all__ = ['read_yaml', 'parse_override', 'load_params_file', 'resolve_params',
           'write_node_params', 'example_config_header', 'LOOP_NODES']

LOOP_NODES = ('observer', 'controller', 'plant')
# Parameters every rclpy node has; a ROS params file may set them, the simulator has no use.
ROS_BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service', 'qos_overrides')


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e-6 as a float (YAML 1.2, and ROS's own parser, do)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$'), list('-+0123456789'))


def read_yaml(text_or_stream):
    """yaml.safe_load with YAML 1.2 exponent floats."""
    return yaml.load(text_or_stream, Loader=_Loader)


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
        flat, given_by = {}, {}
        for node, section in data.items():
            for name, value in (section['ros__parameters'] or {}).items():
                if name in flat and flat[name] != value:
                    # one run takes one value of each parameter: which node's is not for
                    # this reader to choose
                    raise CliError(f'parameter file {path}: {name} is {flat[name]!r} for '
                                   f'{given_by[name]} but {value!r} for {node}; a run takes '
                                   'one value for every node')
                flat[name], given_by[name] = value, node
        return {k: v for k, v in flat.items() if k not in ROS_BUILTIN_PARAMETERS}
    return data


def resolve_params(example=None, plant=None, params_file=None, law=None, rate=None,
                   overrides=(), rate_for_mode=None):
    """Build the validated parameter set of a run; later sources win.

    Order: schema defaults, the paper's values of ``example``, ``params_file``,
    ``law``/``rate``, then ``NAME=VALUE`` overrides; ``x0``, unless given, is the model's own.
    ``rate_for_mode(mode)``, if given, is the rate (Hz, or None for the schema's) of a run
    whose sources name none.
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
    if 'x0' not in updates:
        values['x0'] = _own_x0(values['model'], values['x0'])
    for name, value in updates.items():
        try:
            values[name] = schema.coerce(name, value)
        except KeyError:
            raise CliError(f'unknown parameter {name!r}') from None
        except ValueError as exc:
            raise CliError(str(exc)) from None
    if rate_for_mode is not None and 'rate_hz' not in updates:
        values['rate_hz'] = rate_for_mode(values['mode']) or values['rate_hz']
    try:
        return schema.validate(values)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _own_x0(model, fallback):
    """The model's own initial state (a user plant's ``x0``), unless it cannot be loaded:
    then ``fallback``, and the verb that loads it says why."""
    try:
        return tuple(float(v) for v in load_plant(model).x0)
    except ValueError:
        return fallback


def write_node_params(values, path, header=''):
    """A ROS 2 parameter file with each node's section of the validated ``values``."""
    document = {}
    for node in LOOP_NODES:
        section = {}
        # no use_sim_time in lockstep either: the loop nodes time every sample by its stamp,
        # and a /clock subscription in each would cost a callback a sample; /clock is for
        # the other nodes that follow the run (rviz, a recorder)
        for spec in schema.specs_for(node):
            value = values[spec.name]
            section[spec.name] = list(value) if isinstance(value, tuple) else value
        document[node] = {'ros__parameters': section}
    with open(path, 'w') as stream:
        stream.write(''.join(f'# {line}\n' for line in header.splitlines()))
        yaml.safe_dump(document, stream, sort_keys=False)
    return path


def example_config_header(example):
    """The comment on top of config/exampleN.yaml."""
    return (f'Example {example} of the paper with its gains (Section 4); load with\n'
            f'  ros2 run <pkg> <node> --ros-args --params-file example{example}.yaml\n'
            'Generated from the schema in nftsmc_core.params (tests keep it in sync).'
            + ('\nThe paper gives no gamma for Example 2: gamma = 3 as in Example 1.'
               if example == 2 else ''))
