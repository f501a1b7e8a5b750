"""``nftsmc run``: the main job — plant, observer and controller as three processes.

Starts the recorder and the three node executables from the colcon install with
one validated parameter file, waits for the plant to end its run (a monitor node
in this process sees the last answers arrive), stops the nodes (on Ctrl-C too:
every child gets SIGINT, then SIGKILL after 2 s; the recorder gets 15 s to close
its bag), and analyses the bag (``nftsmc analyze``) into the same output folder.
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

__all__ = ['add_parser', 'NODES', 'RECORDER', 'main_job', 'summary_lines', 'cpu_seconds',
           'cpu_used_since', 'executable_argv', 'node_command', 'write_node_params',
           'example_config_header', 'ros_environment', 'start_process', 'stop_processes',
           'prepare_node_process']

# (package, executable, node) in start order: observer and controller listen before the
# plant's first sample
NODES = (('nftsmc_observer', 'observer_node', 'observer'),
         ('nftsmc_controller', 'controller_node', 'controller'),
         ('nftsmc_plant', 'plant_node', 'plant'))
RECORDER = ('nftsmc_recorder', 'recorder_node', 'recorder')   # started first, stopped last
COMPOSED = (('nftsmc_bringup', 'composed', 'loop'),)   # the three nodes in one process
STOP_TIMEOUT = 2.0
RECORDER_STOP_TIMEOUT = 15.0     # it writes what is queued and closes the bag


def add_parser(commands, add_scenario_arguments):
    cmd = commands.add_parser('run', help='run the three nodes as processes (the main job)')
    add_scenario_arguments(cmd)
    cmd.add_argument('--mode', choices=('realtime', 'lockstep'), default=None,
                     help='timing mode (default realtime)')
    cmd.add_argument('--duration', type=float, default=10.0,
                     help='seconds to run: wall (realtime) or simulated (lockstep); default 10')
    cmd.add_argument('--composed', action='store_true',
                     help='the three nodes in one process on one executor (composed mode)')
    cmd.set_defaults(run=_run)


def executable_argv(package, executable):
    """argv of an executable of the colcon install, run by this Python."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f'package {package} is not installed: build and source the workspace '
                       '(scripts/bootstrap.sh)') from None
    return [sys.executable, os.path.join(prefix, 'lib', package, executable)]


def node_command(package, executable, params_file, extra=()):
    """argv of one node executable of the colcon install, with the parameter file."""
    return [*executable_argv(package, executable), '--ros-args', '--params-file', params_file,
            *extra]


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


def start_process(argv, env, log_path):
    """A node process with its output in ``log_path``; dies with this one."""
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
    overrides.append('wait_for_subscribers=3')      # observer, controller and the recorder
    example = 1 if args.example is None and args.plant is None else args.example
    values = resolve_params(example, args.plant, args.params, args.law, args.rate, overrides)
    out = args.out or os.path.join('out', time.strftime('run-%Y%m%d-%H%M%S'))
    os.makedirs(out, exist_ok=True)
    if os.path.exists(os.path.join(out, 'bag')):
        raise CliError(f'{out}/bag exists already: choose another --out')
    params_file = write_node_params(values, os.path.join(out, 'params.yaml'))
    env = ros_environment()
    os.environ.update(env)                 # the monitor in this process discovers alike
    return main_job(values, params_file, out, env, args.duration, args.composed)


def main_job(values, params_file, out, env, duration, composed=False):
    """Start recorder and nodes, wait for the plant to end its run (or Ctrl-C), stop all,
    then analyse the bag into ``out``.  Returns the exit status."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from nftsmc_ros import interface as io
    from .monitor import Monitor, Spinner
    # This process handles SIGINT/SIGTERM itself (stop the nodes, then report), so rclpy
    # must not shut the context down under the monitor's feet.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    previous = {number: signal.signal(number, _interrupt)       # even where SIGINT was
                for number in (signal.SIGINT, signal.SIGTERM)}      # ignored (a `&` job)
    # In lockstep the monitor counts the answers still in flight after the plant's last
    # sample; in realtime it only watches the graph (every subscription costs the loop CPU)
    watched = (io.CONTROLLER_STATE,) if values['mode'] == 'lockstep' else ()
    monitor = Monitor(values['mode'], topics=watched)
    spinner = Spinner(monitor)
    bag = os.path.join(out, 'bag')
    started, logs = {}, []          # node name -> process, in start order
    baseline = {}
    interrupted, failure = False, None
    loop_nodes = COMPOSED if composed else NODES
    try:
        for package, executable, node in (RECORDER,) + loop_nodes:
            if node == 'plant':
                _wait_until(lambda: _ready_to_record(monitor, values, len(watched))
                            or _any_ended(started.values()), 30.0)
            # (composed: the plant's wait_for_subscribers counts the recorder's state reader)
            if node in ('plant', 'loop'):
                if started[RECORDER[2]].poll() is not None:
                    raise _StartFailure(f'the recorder ended at start: '
                                        f'{_last_line(os.path.join(out, "recorder.log"))}')
                baseline = {n: cpu_seconds(p.pid) for n, p in started.items()}
            extra = ()
            if node == RECORDER[2]:
                extra = ('-p', f'output:={bag}')
                if values['mode'] == 'lockstep':
                    # the loop waits for every sample: no deadline to protect, while a
                    # recorder starved behind other load for a second loses samples in
                    # DDS (seen beside two CPU hogs at niceness 10): the loop's priority
                    extra += ('-p', f'niceness:={values["niceness"]}')
            started[node], log = start_process(
                node_command(package, executable, params_file, extra), env,
                os.path.join(out, f'{node}.log'))
            logs.append(log)
        loop = [started[n] for _, _, n in loop_nodes]
        limit = duration * (1.0 if values['mode'] == 'realtime' else 100.0) + 30.0
        _wait_until(lambda: _any_ended(loop), limit)   # the plant ends a good run
        count = -1
        while count != monitor.count(io.CONTROLLER_STATE):   # let what is in flight arrive
            count = monitor.count(io.CONTROLLER_STATE)
            time.sleep(0.1)
    except KeyboardInterrupt:
        interrupted = True
    except _StartFailure as exc:
        failure = str(exc)
    finally:
        for number in previous:                # a second Ctrl-C must not cut the clean-up
            signal.signal(number, signal.SIG_IGN)
        # CPU from the plant's start on (the plant's own start-up included)
        cpu = {n: cpu_used_since(p.pid, baseline.get(n)) for n, p in started.items()}
        loop_names = [n for n in started if n != RECORDER[2]]
        status = dict(zip(loop_names, stop_processes([started[n] for n in loop_names])))
        if RECORDER[2] in started:            # last: it drains and closes the bag
            status[RECORDER[2]], = stop_processes([started[RECORDER[2]]],
                                                  RECORDER_STOP_TIMEOUT)
        for log in logs:
            log.close()
        spinner.stop()
        monitor.destroy_node()
        rclpy.try_shutdown()
        for number, handler in previous.items():
            signal.signal(number, handler)
    if failure:
        print(f'nftsmc: error: {failure}; see the node logs in {out}/', file=sys.stderr)
        return 1
    failed = [f'{name} (exit {code})' for name, code in status.items()
              if code != 0 and not interrupted]
    if failed:
        print(f'nftsmc: error: {", ".join(failed)} ended the run; see the node logs in {out}/',
              file=sys.stderr)
    try:
        notes = _complete_bag(bag)
        from .analysis import load_run, write_analysis
        run = load_run(bag)
        metrics, timing, _ = write_analysis(run, out)
    except CliError as exc:
        print(f'nftsmc: error: {exc}; see the node logs in {out}/', file=sys.stderr)
        return 1
    path = os.path.join(out, 'metrics.json')
    with open(path) as stream:
        document = json.load(stream)
    document['node_exit_codes'] = status
    wall = max(timing.get('samples', 0) / values['rate_hz'], 1e-9)
    document['cpu'] = {name: {'seconds': seconds, 'share_of_one_core_during_run':
                              None if seconds is None else seconds / wall}
                       for name, seconds in cpu.items()}
    from .report import write_json
    write_json(path, document)
    print('\n'.join(summary_lines(metrics, timing, values)))
    if values['mode'] == 'realtime':
        print('  CPU, share of one core over the run: ' + ', '.join(
            f'{name} {entry["share_of_one_core_during_run"]:.0%}'
            for name, entry in document['cpu'].items() if entry['seconds'] is not None))
    for note in notes + run.notes:
        print(f'  note: {note}')
    print(f'  wrote {out}/: bag/ (rosbag2, MCAP), trace.csv, metrics.json, figures, node logs, '
          'params.yaml')
    return 130 if interrupted else (1 if failed else 0)


def cpu_seconds(pid):
    """User + system CPU seconds a live process used so far (/proc), or None."""
    try:
        with open(f'/proc/{pid}/stat') as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class _StartFailure(Exception):
    pass


def _last_line(path):
    try:
        with open(path) as stream:
            lines = [line.strip() for line in stream if line.strip()]
    except OSError:
        return 'no log'
    return lines[-1] if lines else 'no output'


def cpu_used_since(pid, before):
    """CPU seconds a live process used since it had used ``before``, or None."""
    now = cpu_seconds(pid)
    return None if now is None else now - (before or 0.0)


def _complete_bag(bag):
    """A recorder that could not close its bag (killed) leaves no metadata.yaml: rebuild."""
    from nftsmc_recorder.bag import BagError, reindex
    if os.path.isfile(os.path.join(bag, 'metadata.yaml')) or not os.path.isdir(bag):
        return []
    try:
        kept = reindex(bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    return [f'the recorder did not close the bag; rebuilt it ({kept["messages"]} messages)']


def _ready_to_record(monitor, values, monitoring):
    """Observer and controller are up, and the recorder subscribed to their outputs."""
    from nftsmc_ros import interface as io
    # controller_state: the recorder, the monitor if it counts, and the observer unless it
    # takes a bare command
    readers = 1 + monitoring + (values['mode'] == 'lockstep'
                                or values['command_source'] == 'stamped')
    return (monitor.publishers_ready()
            and monitor.count_subscribers(io.ESTIMATE) >= 2        # controller, recorder
            and monitor.count_subscribers(io.CONTROLLER_STATE) >= readers)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _any_ended(processes):
    return any(process.poll() is not None for process in processes)


def _wait_until(condition, timeout, poll=0.05):
    """Poll ``condition`` (a process or graph state, no message) until true or timeout."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(poll)


def summary_lines(metrics, timing, values):
    """The lines ``run`` and ``analyze`` print about a run."""
    settle = metrics['settle_time']
    lines = [f'{values["model"]}, law {values["law"]}, {values["mode"]}, '
             f'{values["rate_hz"]:g} Hz: {timing["samples"]} samples',
             '  settle (|x| < 1e-2 and staying): '
             + (f'{settle:.3f} s' if settle is not None else 'not settled'),
             f'  |x(T)| = {metrics["x_final_norm"]:.3e}   max|u| = '
             + (f'{metrics["max_abs_u"]:.4f}' if metrics['max_abs_u'] is not None
                else 'none (no command recorded)')]
    if 'latency_p50_ms' in timing:
        lines.append(f'  period {timing["period_mean_ms"]:.3f} ± {timing["period_std_ms"]:.3f} ms'
                     f'   state->command latency at the recorder p50 '
                     f'{timing["latency_p50_ms"]:.3f} / p99 '
                     f'{timing["latency_p99_ms"]:.3f} / max {timing["latency_max_ms"]:.3f} ms'
                     f'   late {timing["late_commands"]}, missing {timing["missing_commands"]}')
    if 'steps_per_second' in timing:
        lines.append(f'  lockstep: {timing["steps_per_second"]:.0f} steps/s '
                     f'({timing["real_time_factor"]:.2f}x real time)')
    return lines
