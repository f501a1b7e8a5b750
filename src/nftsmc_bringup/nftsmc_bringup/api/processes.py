"""The node executables of the colcon install, run as child processes of this one."""
import ctypes
import os
import signal
import subprocess
import sys
import time

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from . import CliError

__all__ = ['EXECUTABLES', 'executable_argv', 'ros_environment', 'prepare_node_process',
           'start_process', 'stop_processes', 'cpu_seconds', 'last_line']

# node name -> (package, executable); 'loop' is plant, observer and controller in one process
EXECUTABLES = {
    'recorder': ('nftsmc_recorder', 'recorder_node'),
    'observer': ('nftsmc_observer', 'observer_node'),
    'controller': ('nftsmc_controller', 'controller_node'),
    'plant': ('nftsmc_plant', 'plant_node'),
    'loop': ('nftsmc_bringup', 'composed'),
    'dashboard': ('nftsmc_dashboard', 'dashboard'),
    'foxglove': ('nftsmc_dashboard', 'foxglove'),
}
# s a loop node may take to end after SIGINT before it is killed: they end in about 0.15 s,
# the rest is margin for a slow middleware teardown (docs/reliability.md, "Known gaps")
STOP_TIMEOUT = 5.0


def executable_argv(package, executable):
    """argv of an executable of the colcon install, run by this Python."""
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise CliError(f'package {package} is not installed: build and source the workspace '
                       '(scripts/bootstrap.sh)') from None
    return [sys.executable, os.path.join(prefix, 'lib', package, executable)]


def ros_environment(environ=None):
    """The environment of the nodes: DDS on this host over loopback UDP unless the user chose
    (:func:`nftsmc_ros.discovery.discovery_settings`)."""
    from nftsmc_ros.discovery import discovery_settings   # `nftsmc simulate` runs without ROS
    env = dict(os.environ if environ is None else environ)
    env.update(discovery_settings(env))
    return env


def prepare_node_process():
    """In a node's child process, before exec: die with the parent.

    PR_SET_PDEATHSIG: the child gets SIGTERM if this process dies, even by SIGKILL, so
    nothing is left behind.  (Each node raises its own priority: parameter ``niceness``.)
    """
    ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG


def start_process(argv, env, log_path, cwd=None):
    """A child process in its own session (a terminal's Ctrl-C reaches this process, which
    stops the children in order), output in ``log_path``; dies with this one.
    Returns (process, open log file)."""
    log = open(log_path, 'w')
    return subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, start_new_session=True,
                            preexec_fn=prepare_node_process, cwd=cwd), log


def stop_processes(processes, timeout=STOP_TIMEOUT):
    """SIGINT each live process's group, SIGKILL what is left after ``timeout`` s; returns
    the exit codes."""
    for process in processes:
        if process.poll() is None:
            _signal_group(process, signal.SIGINT)
    deadline = time.monotonic() + timeout
    for process in processes:
        try:
            process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _signal_group(process, signal.SIGKILL)
            process.wait()
    return [process.returncode for process in processes]


def _signal_group(process, number):
    try:
        os.killpg(process.pid, number)
    except ProcessLookupError:       # ended between the poll and the signal
        pass


def cpu_seconds(pid):
    """User + system CPU seconds a live process used so far (/proc), or None."""
    try:
        with open(f'/proc/{pid}/stat') as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def last_line(path):
    """The last non-empty line of a log file (what a process said before it ended)."""
    try:
        with open(path) as stream:
            lines = [line.strip() for line in stream if line.strip()]
    except OSError:
        return 'no log'
    return lines[-1] if lines else 'no output'
