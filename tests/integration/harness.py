"""Real processes for the integration tests: isolated domains, a monitor, clean teardown.

Every test gets its own ROS_DOMAIN_ID and DDS on this host as the product sets it
(nftsmc_ros.discovery: loopback UDP), so
parallel runs never see each other; the processes start as the product starts them
(nftsmc_bringup.api.loop.LoopProcesses), and every one a test starts is killed at its
end (and dies with the test process through PR_SET_PDEATHSIG).
"""
from contextlib import closing
import itertools
import os
import pathlib
import subprocess
import time

import numpy as np
import rclpy

from nftsmc_bringup.api.loop import LoopProcesses
from nftsmc_bringup.api.monitor import Monitor
from nftsmc_bringup.api.parameters import ParameterTool
from nftsmc_ros import interface, qos
from nftsmc_ros.discovery import discovery_settings
from nftsmc_ros.node_main import Spinner

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros2_ws' / 'install'
_domains = itertools.count()
# the product's own discovery and transport, for the nodes and this process's participants
LOOP_DISCOVERY = discovery_settings({})
# ... set at import: Fast DDS reads its profile once, at a process's first participant
os.environ.update(LOOP_DISCOVERY)


# The realtime tests run at 250 Hz: they check that real processes close the loop, not the
# machine's speed (the 1 kHz timing figures are benchmarks: bash scripts/bench.sh loop).
RATE_HZ = 250.0

# What a slow host cannot break: ‖x‖ below LOOSE (20 times below ‖x(0)‖ = 2.06) from a
# deadline well after the offline run's settle time (3.9 s into 3e-2 at 250 Hz), and
# finite.  Control quality is judged exactly, on a driven clock, by tests/ros.
LOOSE = 0.1


def samples_in(seconds):
    """Samples the realtime loop makes in ``seconds`` at RATE_HZ."""
    return int(round(seconds * RATE_HZ))


def not_converged(trace, since, band=LOOSE):
    """Why ``trace``'s error (x - (r, r', r''); x without a reference) is not below
    ``band`` from ``since`` s on, or None if it is."""
    norm = np.linalg.norm(trace.error, axis=1)
    window = (trace.t >= since) & np.isfinite(trace['r'])   # r unknown: no reference_state
    if not window.any():
        return f'no sample after t = {since:.3f} s'
    outside = window & ~(norm < band)          # NaN too
    if outside.any():
        i = np.flatnonzero(outside)
        return (f'|e| = {norm[i[0]]:.3g} >= {band:g} at t = {trace.t[i[0]]:.3f} s and '
                f'{i.size - 1} more samples after {since:g} s')
    return None


def sourced_environment():
    """os.environ plus what ros2_ws/install/setup.sh exports (the colcon overlay).

    This process finds the node executables through the same overlay (the ament index
    of AMENT_PREFIX_PATH), as a sourced shell would."""
    setup = INSTALL / 'setup.sh'
    if not setup.is_file():
        raise RuntimeError(f'{setup} is missing: run scripts/bootstrap.sh (scripts/test.sh does)')
    out = subprocess.run(['sh', '-c', f'. "{setup}" && env -0'], capture_output=True,
                         check=True).stdout.decode()
    env = dict(item.split('=', 1) for item in out.split('\0') if '=' in item)
    os.environ['AMENT_PREFIX_PATH'] = env['AMENT_PREFIX_PATH']
    return env


def job_environment():
    """Environment for a main-job process: the overlay, a fresh domain, localhost only."""
    return {**sourced_environment(), 'ROS_DOMAIN_ID': str(new_domain()),
            **LOOP_DISCOVERY, 'PYTHONUNBUFFERED': '1'}


def main_job(*args):
    """argv of the product's main-job command from the colcon install."""
    return [executable('nftsmc_bringup', 'nftsmc'), *args]


def run_main_job(tmp_path, *args, timeout=300):
    """Run ``nftsmc run --out tmp_path/out ARGS`` to its end; (out folder, stdout).
    A realtime job runs at RATE_HZ, a lockstep one at the example's rate."""
    out = tmp_path / 'out'
    if 'lockstep' not in args:
        args = (*args, '--rate', f'{RATE_HZ:g}')
    result = subprocess.run(main_job('run', '--out', str(out), *args), env=job_environment(),
                            capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr + result.stdout
    return out, result.stdout


def background_job(out, *args):
    """``nftsmc run --out out ARGS`` at RATE_HZ, started in the background in a domain of
    its own, with a ModelTime on its clock: (process, environment, model time).  The caller
    ends it (SIGINT, or its duration) and closes the ModelTime."""
    env = job_environment()
    model = ModelTime(int(env['ROS_DOMAIN_ID']))
    job = subprocess.Popen(main_job('run', '--rate', f'{RATE_HZ:g}', '--out', str(out), *args),
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    return job, env, model


def children_of(pid):
    """Pids whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as stream:
                    fields = stream.read().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


def cmdline(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as stream:
            return stream.read().decode(errors='replace')
    except OSError:
        return ''


def domain_band(worker=None, count=1):
    """The domain ids a pytest process draws from: one without xdist workers (the
    real-process session of scripts/test.sh, or a plain run) 1-40; xdist worker ``gwN`` of
    ``count`` its share of 41-200.  test.sh runs both kinds of session at once, and a domain
    two of them used at the same time would join their tests' graphs."""
    if worker is None:
        return range(1, 41)
    width = 160 // max(1, count)
    start = 41 + int(worker.removeprefix('gw')) % max(1, count) * width
    return range(start, start + width)


def new_domain():
    """A domain id of this process's band (:func:`domain_band`) that no other test of this
    session uses at the same time (a parallel session of the same kind starts elsewhere in
    the band, by pid)."""
    band = domain_band(os.environ.get('PYTEST_XDIST_WORKER'),
                       int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1')))
    return band[(os.getpid() * 17 + next(_domains)) % len(band)]


def executable(package, name):
    return str(INSTALL / package / 'lib' / package / name)


class Loop:
    """Processes of one test, in one ROS domain, with a monitor node in this process."""

    def __init__(self, tmp_path, mode='realtime'):
        self.domain = new_domain()
        self.env = {**sourced_environment(), 'ROS_DOMAIN_ID': str(self.domain),
                    **LOOP_DISCOVERY, 'PYTHONUNBUFFERED': '1'}
        self.tmp = tmp_path
        self.mode = mode
        self.nodes = LoopProcesses(self.env, tmp_path)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.monitor = Monitor(mode, context=self.context, clock=mode == 'lockstep')
        self.spinner = Spinner(self.monitor)

    @property
    def processes(self):
        return self.nodes.processes

    def _rate(self, ros_args):
        # in realtime at RATE_HZ (last, so it wins over a params file)
        return (*ros_args, '-p', f'rate_hz:={RATE_HZ}') if self.mode == 'realtime' else ros_args

    def start_node(self, node, *ros_args, **options):
        """A node process (recorder, observer, controller or plant); ``options`` as
        LoopProcesses.start takes them."""
        if node != 'recorder':
            ros_args = self._rate(ros_args)
        return self.nodes.start(node, *ros_args, **options)

    def start_loop(self, *ros_args, subscribers=3):
        """Observer, controller and plant, as the product starts them; returns the plant's
        process once its run starts.

        The plant is told that this process's monitor is the third subscriber of its
        loop (a recorder the fourth), so its run starts only once they are matched too
        (discovery of a late participant can otherwise take one 3 s announcement period).
        """
        return self.nodes.start_loop(self._rate(ros_args),
                                     ('-p', f'wait_for_subscribers:={subscribers}'))

    def log(self, name):
        return self.nodes.log(name)

    def get_parameters(self, node, names):
        """{name: value} ``node`` holds now, through its parameter services."""
        with closing(ParameterTool(node, 10.0, context=self.context)) as tool:
            return tool.get(names)

    def set_parameters(self, node, values):
        """Set {name: value} on ``node`` in one atomic request: (successful, reason)."""
        with closing(ParameterTool(node, 10.0, context=self.context)) as tool:
            return tool.set(values)

    def close(self):
        self.nodes.stop(timeout=5.0)
        self.spinner.stop()
        self.monitor.destroy_node()
        rclpy.try_shutdown(context=self.context)


class ModelTime:
    """The plant's model time as its ``disturbance`` topic tells it, in ROS domain ``domain``:
    a test waits on the run's own clock, not on the wall's."""

    def __init__(self, domain):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('model_time', context=self.context)
        self.latest = 0.0
        self.node.create_subscription(interface.Vector3Stamped, interface.DISTURBANCE,
                                      self._on_sample,
                                      qos.loop_qos('realtime'))
        self.spinner = Spinner(self.node)

    def _on_sample(self, msg):
        self.latest = max(self.latest, msg.vector.z)

    def seconds(self):
        return self.latest

    def close(self):
        self.spinner.stop()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def wait_for(condition, timeout, what):
    """Poll ``condition`` until true; fail the test with ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
        time.sleep(0.02)
