"""``nftsmc run``: the main job — plant, observer and controller as three processes.

Starts the three node executables from the colcon install with one validated
parameter file, watches the loop with a monitor node in this process, stops
the nodes after the run (or on Ctrl-C: every child gets SIGINT, then SIGKILL
after 2 s), and writes the same report as ``simulate`` plus loop timing.
"""
import ctypes
import json
import os
import signal
import subprocess
import sys
import time

import yaml

from nftsmc_core import params as schema

from .errors import CliError

__all__ = ['add_parser', 'NODES', 'node_command', 'write_node_params', 'example_config_header',
           'ros_environment', 'stop_processes', 'prepare_node_process']

# (package, executable, node) in start order: observer and controller listen before the
# plant's first sample
NODES = (('nftsmc_observer', 'observer_node', 'observer'),
         ('nftsmc_controller', 'controller_node', 'controller'),
         ('nftsmc_plant', 'plant_node', 'plant'))
STOP_TIMEOUT = 2.0


def add_parser(commands, add_scenario_arguments):
    cmd = commands.add_parser('run', help='run the three nodes as processes (the main job)')
    add_scenario_arguments(cmd)
    cmd.add_argument('--mode', choices=('realtime', 'lockstep'), default=None,
                     help='timing mode (default realtime)')
    cmd.add_argument('--duration', type=float, default=10.0,
                     help='seconds to run: wall (realtime) or simulated (lockstep); default 10')
    cmd.set_defaults(run=_run)


def node_command(package, executable, params_file, extra=()):
    """argv of one node executable of the colcon install, with the parameter file."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f'package {package} is not installed: build and source the workspace '
                       '(scripts/bootstrap.sh)') from None
    path = os.path.join(prefix, 'lib', package, executable)
    return [sys.executable, path, '--ros-args', '--params-file', params_file, *extra]


def write_node_params(values, path, header=''):
    """A ROS 2 parameter file with each node's section of the validated ``values``."""
    document = {}
    for _, _, node in NODES:
        section = {}
        for spec in schema.specs_for(node):
            value = values[spec.name]
            section[spec.name] = list(value) if isinstance(value, tuple) else value
        if values['mode'] == 'lockstep':
            section['use_sim_time'] = True      # the plant's /clock is the time of the run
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


def ros_environment(environ=None):
    """The environment of the nodes: discovery limited to this host unless the user chose."""
    env = dict(os.environ if environ is None else environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def prepare_node_process():
    """In a node's child process, before exec: die with the parent.

    PR_SET_PDEATHSIG: the child gets SIGTERM if this process dies, even by SIGKILL, so
    nothing is left behind.  (Each node raises its own priority: parameter ``niceness``.)
    """
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG


def _start(argv, env, log_path):
    log = open(log_path, 'w')
    return subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, preexec_fn=prepare_node_process), log


def stop_processes(processes, timeout=STOP_TIMEOUT):
    """SIGINT every live process, SIGKILL what is left after ``timeout`` s; returns codes."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    for process in processes:
        try:
            process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return [process.returncode for process in processes]


def _run(args):
    from .cli import resolve_params
    if not (args.duration > 0 and args.duration < float('inf')):
        raise CliError(f'--duration must be a finite number > 0, got {args.duration}')
    overrides = list(args.overrides)
    if args.mode:
        overrides.append(f'mode={args.mode}')
    overrides.append(f'duration={args.duration!r}')
    overrides.append('wait_for_subscribers=3')      # observer, controller and the monitor
    example = 1 if args.example is None and args.plant is None else args.example
    values = resolve_params(example, args.plant, args.params, args.law, args.rate, overrides)
    out = args.out or os.path.join('out', time.strftime('run-%Y%m%d-%H%M%S'))
    os.makedirs(out, exist_ok=True)
    params_file = write_node_params(values, os.path.join(out, 'params.yaml'))
    env = ros_environment()
    os.environ.update(env)                 # the monitor in this process discovers alike
    from .monitor import monitor_run
    return monitor_run(values, params_file, out, env, args.duration, _start, stop_processes,
                       node_command)


def write_summary(out, metrics, timing, values, status):
    """metrics.json gets the loop timing; the summary lines go to stdout."""
    from .report import write_json
    path = os.path.join(out, 'metrics.json')
    with open(path) as stream:
        document = json.load(stream)
    document['loop'] = timing
    document['node_exit_codes'] = status
    write_json(path, document)
    settle = metrics['settle_time']
    lines = [f'{values["model"]}, law {values["law"]}, {values["mode"]}, '
             f'{values["rate_hz"]:g} Hz: {timing["samples"]} samples',
             '  settle (|x| < 1e-2 and staying): '
             + (f'{settle:.3f} s' if settle is not None else 'not settled'),
             f'  |x(T)| = {metrics["x_final_norm"]:.3e}   max|u| = {metrics["max_abs_u"]}']
    if 'latency_p50_ms' in timing:
        lines.append(f'  period {timing["period_mean_ms"]:.3f} ± {timing["period_std_ms"]:.3f} ms'
                     f'   state->command latency p50 {timing["latency_p50_ms"]:.3f} / p99 '
                     f'{timing["latency_p99_ms"]:.3f} / max {timing["latency_max_ms"]:.3f} ms'
                     f'   late {timing["late_commands"]}, missing {timing["missing_commands"]}')
    if 'steps_per_second' in timing:
        lines.append(f'  lockstep: {timing["steps_per_second"]:.0f} steps/s '
                     f'({timing["real_time_factor"]:.2f}x real time)')
    lines.append(f'  wrote {out}/ (trace.csv, metrics.json, figures, node logs, params.yaml)')
    print('\n'.join(lines))
