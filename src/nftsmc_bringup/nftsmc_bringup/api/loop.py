"""The one way to start the loop as processes: ``nftsmc run``, the benchmarks and the tests.

The recorder (if any) first; then observer, controller and plant at once: the plant
starts its run only once the loop is closed (``wait_for_subscribers`` readers of its
state, the estimate and command links matched), which :meth:`LoopProcesses.start_loop`
waits for, naming what is missing if it does not come.  Stopping goes the other way: the loop nodes, then the recorder, which drains its queue and closes the
bag.  ``ros2 launch nftsmc_bringup nftsmc.launch.py`` is the stock-ROS way to the same
processes.
"""
import os
import re
import time

from .processes import (EXECUTABLES, cpu_seconds, executable_argv, last_line, start_process,
                        stop_processes)

__all__ = ['LoopProcesses', 'LoopStartError', 'RECORDER_STOP_TIMEOUT', 'LOOP_NODES',
           'plant_parameters', 'recorder_parameters', 'LIFECYCLE_SEQUENCE',
           'REALTIME_RATE_HZ', 'loop_rate']

RECORDER_STOP_TIMEOUT = 15.0     # it writes what is queued and closes the bag

# The description of the loop's processes that every starter follows (LoopProcesses here,
# so ``nftsmc run``, the benchmarks and the tests; and the launch file): the recorder
# first, then these three at once, with these parameters beside the parameter file's.
LOOP_NODES = ('observer', 'controller', 'plant')

# How a lifecycle manager brings the managed loop nodes up (the launch file does, with
# autostart false): (node, transition, the state it reaches), one after the other.
LIFECYCLE_SEQUENCE = tuple((node, transition, goal) for transition, goal in (
    ('configure', 'inactive'), ('activate', 'active')) for node in LOOP_NODES)


# The main job's rate in realtime when the user names none: the highest rate at which its
# four processes held every second on a 2-core machine (docs/benchmarks.md, "The main
# job's rate"); the offline settle time is the paper's 1 kHz one, which stays `--rate 1000`.
# Lockstep is not bound by the wall clock: it keeps the schema's rate.
REALTIME_RATE_HZ = 750.0


def loop_rate(mode):
    """The rate a loop started in ``mode`` runs at when its user names none: a number
    (Hz) in realtime, None (the schema's rate, the parameter file's) in lockstep."""
    return REALTIME_RATE_HZ if mode == 'realtime' else None


def plant_parameters(record):
    """The plant's: its run starts once observer and controller (and the recorder, if one
    records) read its state and the loop is closed."""
    return {'wait_for_subscribers': 3 if record else 2}


def recorder_parameters(values):
    """The recorder's, for a loop of schema ``values``: in lockstep the loop's niceness (the
    loop waits for every sample, so there is no deadline to protect, while a recorder
    starved behind other load loses samples in DDS); in realtime its own default (above 0:
    it yields the CPU to the loop, and its queue absorbs the delay)."""
    return {'niceness': values['niceness']} if values['mode'] == 'lockstep' else {}


class LoopStartError(Exception):
    """The loop could not be brought up; the message names the process and why."""


class LoopProcesses:
    """The node processes of one run, each a child of this process in its own session.

    ``params_file`` (a ROS 2 parameter file) is given to every node; ``composed`` runs
    plant, observer and controller in one process (its name is ``loop``).  Logs go to
    ``log_dir/<prefix><name>.log``.
    """

    def __init__(self, env, log_dir, params_file=None, composed=False, prefix=''):
        self.env = env
        self.log_dir = log_dir
        self.params_file = params_file
        self.composed = composed
        self.prefix = prefix
        self.started = []        # (name, process), in start order; a restart adds a row
        self._logs = []
        self._cpu_at_end = {}    # pid -> CPU seconds of a process this object reaped

    @property
    def processes(self):
        return [process for _, process in self.started]

    def process(self, name):
        """The newest process started as ``name``."""
        return next(process for started, process in reversed(self.started) if started == name)

    def log_path(self, name):
        return os.path.join(self.log_dir, f'{self.prefix}{name}.log')

    def log(self, name):
        with open(self.log_path(name)) as stream:
            return stream.read()

    def start(self, name, *ros_args, args=(), wrap=None, cwd=None):
        """Start node ``name`` (recorder, observer, controller, plant, loop or dashboard) with
        ``args``, then the parameter file and ``ros_args`` after ``--ros-args``;
        ``wrap(argv)`` may prefix the command (e.g. to run it in a network namespace)."""
        argv = executable_argv(*EXECUTABLES[name]) + list(args)
        ros = [*(('--params-file', self.params_file) if self.params_file else ()), *ros_args]
        if ros:
            argv += ['--ros-args', *ros]
        process, log = start_process(wrap(argv) if wrap else argv, self.env,
                                     self.log_path(name), cwd)
        self.started.append((name, process))
        self._logs.append(log)
        return process

    def start_loop(self, node_args=(), plant_args=(), timeout=30.0):
        """Observer, controller and plant at once (composed: the one process), each with
        ``node_args``, the plant with ``plant_args`` too; returns the plant's process once
        it says its run starts.  LoopStartError names a process that ended meanwhile, or,
        after ``timeout`` s, what the plant's loop still lacked."""
        plant = 'loop' if self.composed else 'plant'
        for name in (plant,) if self.composed else LOOP_NODES:
            self.start(name, *node_args, *(plant_args if name == plant else ()))
        try:
            self.wait_for_line(plant, 'run starts', timeout, watch_all=True)
        except LoopStartError:
            ended = self.ended()
            if ended:
                raise LoopStartError(f'the {ended[0]} ended at start: '
                                     f'{last_line(self.log_path(ended[0]))}') from None
            waiting = [line for line in self.log(plant).splitlines() if 'for the loop:' in line]
            raise LoopStartError(
                f'the loop did not close within {timeout:g} s'
                + (': ' + waiting[-1].split('for the loop: ', 1)[1] if waiting else '')
            ) from None
        return self.process(plant)

    def wait_for_line(self, name, pattern, timeout=30.0, watch_all=False):
        """The first match of the regular expression ``pattern`` in the log of ``name`` (e.g.
        the URL the dashboard prints), polled; LoopStartError if a process of this loop
        ends first (``watch_all``: any, else ``name``) or nothing matches within ``timeout``
        s."""
        deadline = time.monotonic() + timeout
        while True:
            found = re.search(pattern, self.log(name))
            if found:
                return found
            if self._poll(self.process(name)) is not None or (watch_all and self.ended()):
                raise LoopStartError(f'the {name} ended: {self.log(name).strip()}')
            if time.monotonic() > deadline:
                raise LoopStartError(f'the {name} printed no {pattern!r} within {timeout:g} s')
            time.sleep(0.02)

    def ended(self):
        """Names of the processes that have ended (reaped here, keeping their CPU time)."""
        return [name for name, process in self.started if self._poll(process) is not None]

    def _poll(self, process):
        if process.returncode is None:
            try:
                pid, status, usage = os.wait4(process.pid, os.WNOHANG)
            except ChildProcessError:          # reaped by Popen already
                return process.poll()
            if pid:
                process.returncode = os.waitstatus_to_exitcode(status)
                self._cpu_at_end[pid] = usage.ru_utime + usage.ru_stime
        return process.returncode

    def cpu_seconds(self):
        """{name: CPU seconds so far} of the newest process of each name: read off /proc
        while it runs, its total once this object reaped it (None if unknown)."""
        found = {}
        for name in dict(self.started):
            process = self.process(name)
            if self._poll(process) is None:
                found[name] = cpu_seconds(process.pid)
            else:
                found[name] = self._cpu_at_end.get(process.pid)
        return found

    def stop(self, timeout=None):
        """Stop the loop nodes, then the recorder; returns {name: exit code} (newest of each
        name)."""
        loop = [process for name, process in self.started if name != 'recorder']
        recorder = [process for name, process in self.started if name == 'recorder']
        stop_processes(loop, *(() if timeout is None else (timeout,)))
        stop_processes(recorder, RECORDER_STOP_TIMEOUT if timeout is None else timeout)
        for log in self._logs:
            log.close()
        return {name: self.process(name).returncode for name in dict(self.started)}
