"""Real processes for the integration tests: isolated domains, a monitor, clean teardown.

Every test gets its own ROS_DOMAIN_ID and discovery limited to localhost, so
parallel runs never see each other; every process a test starts is killed at
its end (and dies with the test process through PR_SET_PDEATHSIG).
"""
import bisect
import functools
import itertools
import os
import pathlib
import signal
import subprocess
import time

import numpy as np
import rclpy

from nftsmc_bringup.alignment import state_stamps
from nftsmc_bringup.monitor import Monitor, Spinner
from nftsmc_bringup.run import prepare_node_process
from nftsmc_core.metrics import settle_time
from nftsmc_core.params import for_example, validate
from nftsmc_core.plants import EXAMPLES
from nftsmc_core.sim import simulate

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = ROOT / 'ros2_ws' / 'install'
_domains = itertools.count()


def _test_rate(text):
    try:
        return validate({**for_example(1), 'rate_hz': float(text)})['rate_hz']
    except ValueError as exc:
        raise ValueError(f'NFTSMC_TEST_RATE_HZ={text!r}: {exc}') from None


# The realtime tests check behaviour, not speed, so they run at a rate that leaves the
# machine CPU to spare.  At 1 kHz they tested its speed as well: on 2026-12-16 this
# machine ran Python 3 to 7 times slower than on the day of the benchmarks, the three-process
# loop fell to about 600 samples/s and 12 realtime tests failed; at 250 Hz it kept
# 4.000 ± 0.057 ms (8 late commands of 2002).  The 1 kHz figures are benchmarks
# (``nftsmc bench-loop``, docs/reliability.md).  Lockstep tests keep the paper's 1 kHz.
RATE_HZ = _test_rate(os.environ.get('NFTSMC_TEST_RATE_HZ', '250'))

# Converged, for the realtime tests: ‖x‖ below BAND, 69 times below ‖x(0)‖ = 2.06.  The
# paper's 1e-2 lies close to the band the sgn term leaves at 250 Hz (0.0073 offline, 0.0059
# at 1 kHz), and that band widens with the loop's latency and with lost messages: on the slow
# day, spikes to 0.017 without loss (2 ms latency p50) and 0.025 with 5 % dropped.  Offline
# at 250 Hz ‖x‖ stays below 2e-2 from 4.0 s (Example 1) and 4.87 s (Example 2).  The paper's
# 1e-2 is checked where timing cannot blur it (lockstep equals the offline simulator to
# 1e-9) and measured at 1 kHz by ``nftsmc run`` and the benchmarks.
BAND = 3e-2


def samples_in(seconds):
    """Samples the realtime loop makes in ``seconds`` at the tests' RATE_HZ."""
    return int(round(seconds * RATE_HZ))


def realtime_values(example=1, **changes):
    """The example's parameters at the tests' realtime RATE_HZ (what the nodes run)."""
    return validate({**for_example(example), 'rate_hz': RATE_HZ, **changes})


@functools.lru_cache
def offline_run(example=1):
    """The offline simulation of what the realtime tests run: a normal run's figures."""
    return simulate(EXAMPLES[example](), realtime_values(example), duration=10.0)


# A realtime run is judged only where the host kept the loop's timing.  A timing fault is
# - a sample of the plant stamped more than max_interval periods after its previous one: the
#   plant's timer stalled, so the host did (observer and controller, in other processes, then
#   answer late too), and beyond max_interval they no longer integrate the interval
#   (SampleClock), so the loop is not the sampled loop of the design.  The plant's samples
#   are the stamps of its disturbance topic, which no test publishes on, so neither a
#   foreign state nor a lost state record makes a fault;
# - a sample at which the plant held a command answering a state more than LAG periods
#   before (the design's: 1 period): observer or controller fell behind while the plant
#   kept time, and the plant ran open-loop meanwhile.  Offline a command frozen for 16-20 ms
#   kicks ‖x‖ of Example 1 to 0.013-0.015 and for 40 ms to 0.025 (tests/ros/test_stall.py);
#   on the slow host commands 27-141 ms old without a stall of the plant kicked it to
#   0.030-0.034 and failed CI.  At 3 periods such faults came every few samples there (30 in
#   2 s) and left nothing to judge; ages over 20 ms came 1-2 times in an 8 s run (3 runs,
#   99.9th percentile of the age 16-20 ms).  The cut lies half a period past LAG.  The age
#   is the plant's view (the controller's stamp on the command it held): no delay of the
#   process that took the records is in it.
# On the slow host faults came in clusters (periods of 12-26 ms, commands 10-27 ms late)
# and kicked ‖x‖ to 0.038-0.061; every sample out of BAND came within 0.21 s of a long
# period.  The recovery excused is RECOVERY, or twice the fault if longer.  ‖x‖ must never
# reach DIVERGED (NaN neither), and JUDGED s of the window (half of a shorter one) must lie
# outside the excused stretches; if they do not, the host broke the timing too often to
# tell (a miss among so few samples included, or a kick beyond OUTER) and the test fails
# with HostTooBusy (rerun once: conftest.py), instead of excusing it.  Where enough is
# judged, ‖x‖ must never reach OUTER (20 and 15 times below ‖x(0)‖ of Examples 1 and 2),
# excused or not.  DIVERGED is a quarter and a third of ‖x(0)‖.
RECOVERY = 0.3
OUTER = 0.1
DIVERGED = 0.5
JUDGED = 1.0
LAG = 5


class TooBusy(str):
    """What not_converged says of a run whose timing the host broke too often to judge it."""


class HostTooBusy(AssertionError):
    """The host broke the loop's timing too often for a realtime run to be judged.

    The one failure rerun (once, by the flaky marker tests/integration/conftest.py puts on
    every test here): the run said nothing about the code."""


def assert_converged(why, *context):
    """Fail the test with ``why``, a verdict of not_converged, and ``context``; as
    HostTooBusy if the host broke the timing too often to tell.  Nothing if ``why`` is None."""
    if why is not None:
        message = ' | '.join(str(part) for part in (why, *context))
        raise (HostTooBusy if isinstance(why, TooBusy) else AssertionError)(message)


def _plant_stamps(records):
    return state_stamps(records, 'disturbance' if records.get('disturbance') else 'state')


def plant_samples(records):
    """Per state sample of ``records`` (in the order of its Trace): the plant's own?"""
    return np.isin(state_stamps(records), _plant_stamps(records))


def plant_periods(records):
    """Per state sample of ``records`` (in the order of its Trace): ms since the plant's
    previous sample; NaN for the first one and for a sample not the plant's."""
    states, sent = state_stamps(records), _plant_stamps(records)
    before = np.searchsorted(sent, states) - 1
    periods = np.where(before >= 0, (states - sent[np.maximum(before, 0)]) / 1e6, np.nan)
    return np.where(np.isin(states, sent), periods, np.nan)


def command_ages(records):
    """Per state sample of ``records`` (in the order of its Trace): ms from the state that
    the command the plant then held answered (its disturbance's u_held, found among the
    controller's stamped commands) to this sample; NaN where unknown.  The plant's view:
    no delay of the process that took the records is in it."""
    answering = {}                        # u -> stamps of the commands that carried it
    for stamp, _, values in records.get('diagnostics', []):
        answering.setdefault(values[0], []).append(stamp)
    for stamps in answering.values():
        stamps.sort()
    held = {stamp: values[1] for stamp, _, values in records.get('disturbance', [])}
    states = state_stamps(records)
    ages = np.full(states.size, np.nan)
    for i, stamp in enumerate(states):
        stamps = answering.get(held.get(stamp))
        j = bisect.bisect_left(stamps, stamp) - 1 if stamps else -1    # an earlier state's
        if j >= 0:
            ages[i] = (stamp - stamps[j]) / 1e6
    return ages


def timing_faults(records, values):
    """Per state sample of ``records`` (in the order of its Trace): the length (ms) of the
    fault there, else 0: the plant's period if longer than max_interval periods (a stall),
    or the age of the command it held if older than LAG periods (the loop fell behind)."""
    return _fault_lengths(plant_periods(records), command_ages(records), values)


def _fault_lengths(period, age, values):
    period_ms = 1e3 / values['rate_hz']
    stall = np.where(period > values['max_interval'] * period_ms, period, 0.0)
    # half a period over: an age of exactly LAG periods reads a little more or less than
    # that in wall time, so the cut between LAG and LAG + 1 periods is made between them
    return np.maximum(stall, np.where(age > (LAG + 0.5) * period_ms, age, 0.0))


def excused(t, faults):
    """Per sample at times ``t`` (s; a Trace's t): within the recovery of a timing fault
    (``faults``: what timing_faults gives), RECOVERY s or twice the fault, whichever is
    longer (a stall is a disturbance as long as itself)."""
    spared = np.zeros(t.size, dtype=bool)
    for i in np.flatnonzero(faults):
        spared |= (t >= t[i]) & (t <= t[i] + max(RECOVERY, 2e-3 * faults[i]))
    return spared


def judged_stamps(records, values):
    """The stamps of the state samples of ``records`` outside every recovery of a timing
    fault: where a realtime test may judge what the loop did, flags as well as ‖x‖."""
    stamps = state_stamps(records)
    start = stamps[0] if stamps.size else 0
    spared = excused((stamps - start) / 1e9, timing_faults(records, values))
    return set(stamps[~spared].tolist())


def not_converged(trace, records, values, since, only=None, band=BAND):
    """Why ``trace`` is not in ``band`` from ``since`` s on (None if it is), judged where the
    host kept the loop's timing (see RECOVERY); a TooBusy reason if it hardly did.  ``only``
    selects the samples to judge.  assert_converged turns the verdict into a failure."""
    norm = np.linalg.norm(trace.x, axis=1)
    window = trace.t >= since
    if only is not None:
        window &= only
    if not window.any():
        return f'no sample after t = {since:.3f} s'
    period, ages = plant_periods(records), command_ages(records)
    lengths = _fault_lengths(period, ages, values)
    faults, spared = lengths > 0, excused(trace.t, lengths)
    judged = window & ~spared
    outside = judged & ~(norm < band)
    settle = settle_time(trace.t, np.where(spared, 0.0, norm), band)
    about = (f'from t = {since:.3f} s: {faults[window].sum()} timing faults, '
             f'{spared[window].mean():.0%} of the samples in their recovery; longest '
             f'period {np.nanmax(period[window], initial=0):.1f} ms, oldest command held '
             f'{np.nanmax(ages[window], initial=0):.1f} ms; in band, faults aside, from '
             f'{settle if settle is None else round(settle, 3)} s')
    if not np.all(norm[window] < DIVERGED):    # NaN too: never the host's
        peak = norm[window][~(norm[window] < DIVERGED)][0]
        return f'|x| reached {peak:.3g}: diverged (DIVERGED {DIVERGED}) ({about})'
    # too few samples judged say nothing either way, a miss or a kick beyond OUTER among
    # them included: seen in CI, one sample just past a recovery with 94-100 % of the
    # window excused, and 0.102-0.107 with 66-90 % excused (periods up to 45 ms, commands
    # up to 69 ms old)
    span = trace.t[window][-1] - trace.t[window][0]
    needed = min(JUDGED, span / 2)
    if judged.sum() / values['rate_hz'] < needed:
        return TooBusy(f'only {judged.sum()} samples judged, fewer than {needed:.2f} s: the '
                       f'host broke the timing too often to tell ({about})')
    if not np.all(norm[window] < OUTER):       # excused or not
        peak = norm[window][~(norm[window] < OUTER)][0]
        return f'|x| reached {peak:.3g} (OUTER {OUTER}) ({about})'
    if outside.any():
        i = np.flatnonzero(outside)
        return (f'|x| = {norm[i[0]]:.3g} >= {band:.3g} at t = {trace.t[i[0]]:.3f} s and '
                f'{i.size - 1} more samples, none in the recovery of a timing fault ({about})')
    return None


def not_converged_at_end(trace, records, values, seconds=2.0, only=None, band=BAND):
    """not_converged over the last ``seconds`` s of the samples ``only`` selects (all of
    them by default): where a fault test's loop must have converged again."""
    t = trace.t if only is None else trace.t[only]
    return not_converged(trace, records, values, t[-1] - seconds, only=only, band=band)


def settle_deadline(example=1, slack=1.5):
    """The latest settle time into BAND a realtime run may have: the offline run's at the
    same rate (3.88 s for Example 1, 4.57 s for Example 2 at 250 Hz; realtime runs on the
    slow host gave 3.85 s and 4.36 s) plus ``slack`` s for the loop's latency."""
    trace = offline_run(example)
    return settle_time(trace.t, np.linalg.norm(trace.x, axis=1), BAND) + slack


def sourced_environment():
    """os.environ plus what ros2_ws/install/setup.sh exports (the colcon overlay)."""
    setup = INSTALL / 'setup.sh'
    if not setup.is_file():
        raise RuntimeError(f'{setup} is missing: run scripts/bootstrap.sh (scripts/test.sh does)')
    out = subprocess.run(['sh', '-c', f'. "{setup}" && env -0'], capture_output=True,
                         check=True).stdout.decode()
    return dict(item.split('=', 1) for item in out.split('\0') if '=' in item)


def job_environment():
    """Environment for a main-job process: the overlay, a fresh domain, localhost only."""
    return {**sourced_environment(), 'ROS_DOMAIN_ID': str(new_domain()),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONUNBUFFERED': '1'}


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


def new_domain():
    """A domain id no other test of this session (or a parallel session, by pid) uses."""
    return 1 + (os.getpid() * 17 + next(_domains)) % 200


def executable(package, name):
    return str(INSTALL / package / 'lib' / package / name)


class Loop:
    """Processes of one test, in one ROS domain, with a monitor node in this process."""

    def __init__(self, tmp_path, mode='realtime'):
        self.domain = new_domain()
        self.env = {**sourced_environment(), 'ROS_DOMAIN_ID': str(self.domain),
                    'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PYTHONUNBUFFERED': '1'}
        self.tmp = tmp_path
        self.mode = mode
        self.processes = []
        # this process's participant must use the same discovery range as the nodes
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain)
        self.monitor = Monitor(mode, context=self.context)
        self.spinner = Spinner(self.monitor)

    def start(self, argv, name, cwd=None):
        log = open(self.tmp / f'{name}.log', 'w')
        process = subprocess.Popen(argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, start_new_session=True,
                                   preexec_fn=prepare_node_process, cwd=cwd)
        self.processes.append(process)
        return process

    def start_node(self, node, *ros_args):
        """A node process; in realtime at RATE_HZ (last, so it wins over a params file)."""
        if self.mode == 'realtime':
            ros_args = (*ros_args, '-p', f'rate_hz:={RATE_HZ}')
        argv = [executable(f'nftsmc_{node}', f'{node}_node')]
        if ros_args:
            argv += ['--ros-args', *ros_args]
        return self.start(argv, node)

    def start_loop(self, *ros_args, subscribers=3):
        """Observer and controller first; the plant once the monitor sees both.

        The plant is told that this process's monitor is the third subscriber of its
        loop (a recorder the fourth), so its run starts only once they are matched too
        (discovery of a late participant can otherwise take one 3 s announcement period).
        """
        self.start_node('observer', *ros_args)
        self.start_node('controller', *ros_args)
        wait_for(self.monitor.publishers_ready, 30, 'observer and controller publishers')
        self.start_node('plant', *ros_args, '-p', f'wait_for_subscribers:={subscribers}')

    def log(self, name):
        return (self.tmp / f'{name}.log').read_text()

    def close(self):
        stop(self.processes)
        self.spinner.stop()
        self.monitor.destroy_node()
        rclpy.try_shutdown(context=self.context)


def stop(processes, timeout=5.0):
    for process in processes:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
    deadline = time.monotonic() + timeout
    for process in processes:
        try:
            process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def wait_for(condition, timeout, what):
    """Poll ``condition`` until true; fail the test with ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')
        time.sleep(0.02)
