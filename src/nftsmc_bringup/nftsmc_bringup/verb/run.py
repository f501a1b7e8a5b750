"""``nftsmc run``: the main job — plant, observer and controller as three processes.

Starts the recorder and the three node executables from the colcon install with
one validated parameter file, waits for the plant to end its run (a monitor node
in this process sees the last answers arrive), stops the nodes (on Ctrl-C too:
every child gets SIGINT, then SIGKILL after 2 s; the recorder gets 15 s to close
its bag), and analyses the bag (``nftsmc analyze``) into the same output folder.
"""
import json
import os
import signal
import sys
import time

from nftsmc_analysis import RecordingError

from ..api import CliError
from ..api.arguments import add_scenario_arguments, scenario_params
from ..api.loop import (REALTIME_RATE_HZ, LoopProcesses, LoopStartError, loop_rate,
                        plant_parameters, recorder_parameters)
from ..api.processes import ros_environment
from ..api.scenario import write_node_params

NAME = 'run'
HELP = 'run the three nodes as processes (the main job)'


def add_arguments(cmd):
    add_scenario_arguments(cmd, rate_help="sample rate in Hz; default: the --params file's, "
                           f'else {REALTIME_RATE_HZ:g} in realtime (what two cores hold) and '
                           '1000 in lockstep')
    cmd.add_argument('--mode', choices=('realtime', 'lockstep'), default=None,
                     help='timing mode (default realtime)')
    cmd.add_argument('--duration', type=float, default=10.0,
                     help="seconds of model time to run (the plant's duration: in realtime as "
                          'many on the wall clock); default 10')
    cmd.add_argument('--composed', action='store_true',
                     help='the three nodes in one process on one executor (composed mode)')
    cmd.add_argument('--foxglove', action='store_true',
                     help='serve the loop to the Foxglove app while it runs '
                     '(ws://127.0.0.1:8765, docs/foxglove.md)')
    cmd.add_argument('--foxglove-port', type=int, default=8765, metavar='PORT',
                     help="the Foxglove bridge's port (default 8765; 0: any free one)")


def main(args):
    if not (args.duration > 0 and args.duration < float('inf')):
        raise CliError(f'--duration must be a finite number > 0, got {args.duration}')
    if not 0 <= args.foxglove_port <= 65535:
        raise CliError(f'--foxglove-port must be 0-65535 (0: any free one), got '
                       f'{args.foxglove_port}')
    overrides = [f'mode={args.mode}'] if args.mode else []
    overrides += [f'duration={args.duration!r}',     # it records: the recorder too
                  *(f'{k}={v}' for k, v in plant_parameters(record=True).items())]
    values = scenario_params(args, overrides, rate_for_mode=loop_rate)
    out = args.out or os.path.join('out', time.strftime('run-%Y%m%d-%H%M%S'))
    os.makedirs(out, exist_ok=True)
    if os.path.exists(os.path.join(out, 'bag')):
        raise CliError(f'{out}/bag exists already: choose another --out')
    params_file = write_node_params(values, os.path.join(out, 'params.yaml'))
    env = ros_environment()
    os.environ.update(env)                 # the monitor in this process discovers alike
    return main_job(values, params_file, out, env, args.duration, args.composed,
                    args.foxglove_port if args.foxglove else None)


def main_job(values, params_file, out, env, duration, composed=False, foxglove=None):
    """Start recorder and nodes (and the Foxglove bridge on port ``foxglove``, if given),
    wait for the plant to end its run (or Ctrl-C), stop all, then analyse the bag into
    ``out``.  Returns the exit status."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from nftsmc_analysis.recording import (diagnostics_lines, load_runs, summary_lines,
                                           write_analysis)
    from nftsmc_analysis.report import write_json
    from nftsmc_ros import interface
    from nftsmc_ros.node_main import Spinner
    from ..api.monitor import Monitor
    # This process handles SIGINT/SIGTERM itself (stop the nodes, then report), so rclpy
    # must not shut the context down under the monitor's feet.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    previous = {number: signal.signal(number, _interrupt)       # even where SIGINT was
                for number in (signal.SIGINT, signal.SIGTERM)}      # ignored (a `&` job)
    # In lockstep the monitor counts the answers still in flight after the plant's last
    # sample; in realtime it only watches the graph (every subscription costs the loop CPU)
    watched = (interface.CONTROLLER_STATE,) if values['mode'] == 'lockstep' else ()
    monitor = Monitor(values['mode'], topics=watched)
    spinner = Spinner(monitor)
    bag = os.path.join(out, 'bag')
    loop = LoopProcesses(env, out, params_file, composed)
    baseline = {}
    window = [None, None]        # steady time of the CPU baseline and of the last reading
    interrupted, failure = False, None

    try:
        recorder_args = ['-p', f'output:={bag}']
        for name, value in recorder_parameters(values).items():
            recorder_args += ['-p', f'{name}:={value}']
        if foxglove is not None:      # first: it has found every node when the run starts
            loop.start('foxglove', args=['--port', str(foxglove)])
            print(loop.wait_for_line('foxglove', r'foxglove: ws://\S+\n.*layout.*').group(0),
                  flush=True)
        loop.start('recorder', *recorder_args)
        # the plant's wait_for_subscribers counts the recorder: the run starts once it and
        # the loop nodes are matched on every loop topic
        loop.start_loop()
        baseline.update(loop.cpu_seconds())
        window[0] = time.monotonic()
        limit = duration * (1.0 if values['mode'] == 'realtime' else 100.0) + 30.0
        _wait_until(lambda: any(name != 'recorder' for name in loop.ended()), limit)
        count = -1
        while count != monitor.count(interface.CONTROLLER_STATE):   # let what is in flight arrive
            count = monitor.count(interface.CONTROLLER_STATE)
            time.sleep(0.1)
    except KeyboardInterrupt:
        interrupted = True
    except LoopStartError as exc:
        failure = str(exc)
    finally:
        for number in previous:                # a second Ctrl-C must not cut the clean-up
            signal.signal(number, signal.SIG_IGN)
        # CPU from the run's start on
        cpu = {name: None if seconds is None else seconds - (baseline.get(name) or 0.0)
               for name, seconds in loop.cpu_seconds().items()}
        window[1] = time.monotonic()
        status = loop.stop()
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
        runs = load_runs(bag)
        run = runs[-1]          # the run of ``duration``; earlier ones were cut by a new x0
        metrics, timing, extra = write_analysis(run, out)
    except (CliError, RecordingError) as exc:
        print(f'nftsmc: error: {exc}; see the node logs in {out}/', file=sys.stderr)
        return 1
    path = os.path.join(out, 'metrics.json')
    with open(path) as stream:
        document = json.load(stream)
    document['node_exit_codes'] = status
    # the CPU's own window, on the wall: samples / rate would shrink it, and inflate the
    # shares, exactly when the rate does not hold
    wall = window[1] - window[0] if window[0] is not None else None
    document['cpu'] = {name: {'seconds': seconds, 'share_of_one_core_during_run':
                              None if seconds is None or not wall else seconds / wall}
                       for name, seconds in cpu.items()}
    write_json(path, document)
    print('\n'.join(summary_lines(metrics, timing, values)
                    + diagnostics_lines(extra['diagnostics'], values['rate_hz'])))
    if len(runs) > 1:
        print(f'  note: the bag holds {len(runs)} runs (x0 was set); this is the last: '
              f'nftsmc analyze {bag} reports each')
    if values['mode'] == 'realtime':
        print('  CPU, share of one core over the run: ' + ', '.join(
            f'{name} {entry["share_of_one_core_during_run"]:.0%}'
            for name, entry in document['cpu'].items()
            if entry['share_of_one_core_during_run'] is not None))
    for note in notes + run.notes:
        print(f'  note: {note}')
    print(f'  wrote {out}/: bag/ (rosbag2, MCAP), trace.csv, metrics.json, figures, node logs, '
          'params.yaml')
    return 130 if interrupted else (1 if failed else 0)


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


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _wait_until(condition, timeout, poll=0.05):
    """Poll ``condition`` (a process or graph state, no message) until true or timeout."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(poll)
