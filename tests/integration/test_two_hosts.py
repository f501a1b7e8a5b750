"""Two hosts: the plant in one network namespace, observer and controller in another,
joined by a veth pair this test makes; the link is cut for a second and restored.

Checked from the plant's side (a recorder in the plant's namespace): the plant goes safe
during the cut and applies u = 0 to every sample while safe; commands come back after
the restore and lift it; no command that reached the plant after the restore answers a
state from before the cut (the plant's stamped command input and ``command_max_age``);
the loop converges again.
"""
import time

import pytest

from nftsmc_bringup.analysis import load_run
from nftsmc_bringup.run import prepare_node_process
from nftsmc_ros import interface as io

from .harness import (RATE_HZ, assert_converged, executable, new_domain, not_converged,
                      sourced_environment, stop, wait_for)
from .netns import TwoHosts, tag

pytestmark = pytest.mark.integration

CUT_AT, CUT_FOR, DURATION = 5.0, 1.0, 14.0      # s of the plant's run


@pytest.fixture
def hosts():
    instance = TwoHosts(tag())
    yield instance
    instance.close()


def test_a_cut_link_gives_the_safe_command_and_control_resumes_after(hosts, tmp_path):
    import subprocess
    env = hosts.environment({**sourced_environment(), 'ROS_DOMAIN_ID': str(new_domain()),
                             'PYTHONUNBUFFERED': '1'})
    processes = []

    def start(host, argv, name):
        log = open(tmp_path / f'{name}.log', 'w')
        processes.append(subprocess.Popen(
            hosts.command(host, argv), env=env, stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=prepare_node_process))
        return processes[-1]

    def log(name):
        return (tmp_path / f'{name}.log').read_text()

    bag = tmp_path / 'bag'
    try:
        start(0, [executable('nftsmc_recorder', 'recorder_node'), '-o', bag], 'recorder')
        rate = ('--ros-args', '-p', f'rate_hz:={RATE_HZ}')
        start(1, [executable('nftsmc_observer', 'observer_node'), *rate], 'observer')
        start(1, [executable('nftsmc_controller', 'controller_node'), *rate], 'controller')
        plant = start(0, [executable('nftsmc_plant', 'plant_node'), *rate, '-p',
                          f'duration:={DURATION}', '-p', 'wait_for_subscribers:=3'], 'plant')
        wait_for(lambda: 'run starts' in log('plant'), 60, 'the plant to see observer, '
                 'controller and recorder across the link')
        started = time.monotonic()
        # the scenario's timeline is the plant's run: wall time is what it is measured in
        time.sleep(max(0.0, started + CUT_AT - time.monotonic()))
        hosts.cut()
        cut = time.monotonic() - started
        time.sleep(CUT_FOR)
        hosts.restore()
        restored = time.monotonic() - started
        plant.wait(DURATION + 30)
        assert plant.returncode == 0, log('plant')
    finally:
        stop(processes[1:])         # the recorder last: it closes the bag
        stop(processes[:1], timeout=15.0)
    run = load_run(bag)
    statuses = run.statuses
    safe = [s for s in statuses if s['state'] == 'safe']
    back = [s for s in statuses if s.get('reason') == 'commands back']
    assert len(safe) == 1 and len(back) == 1, (statuses, log('plant'))
    # safe within command_timeout (50 periods) of the cut, plus the wake-up slack
    assert cut <= safe[0]['t'] <= cut + 50 / RATE_HZ + 0.15, (cut, safe)
    # back once both directions are repaired: a reliable reader delivers nothing past the
    # gap the cut left until the writer's heartbeat lets it ask for the rest. The 1 kHz
    # runs were back within 2 s; at 250 Hz one took 2.73 s (states back after 1.1 s,
    # commands 1.7 s later: 275 and 425 periods); the bound is 2 s and 500 periods
    assert restored <= back[0]['t'] <= restored + 2.0 + 500 / RATE_HZ, (restored, back)
    # the plant applied u = 0 to every sample from safe to commands back
    held = [(values[2], values[1]) for _, _, values in run.records[io.DISTURBANCE]]
    while_safe = [u for t, u in held if safe[0]['t'] < t < back[0]['t']]
    assert len(while_safe) > 0.8 * RATE_HZ * CUT_FOR and not any(while_safe)
    # no command computed before the cut reached the actuator after it: the controller's
    # diagnostics (stamped u) show what the reliable link re-sent after the restore; none of
    # those twice command_max_age (50 periods) late may be one the plant applied (twice:
    # the recorder's reader and the plant's receive a re-sent sample at different times).
    # The check has teeth only in a run where something was re-sent (one diagnostics, 1 s
    # late, in each run looked at)
    diagnostics = run.records[io.DIAGNOSTICS]
    quickest = min(received - stamp for stamp, received, _ in diagnostics)
    stale = {values[0] for stamp, received, values in diagnostics
             if received - stamp - quickest > 100 / RATE_HZ * 1e9}
    applied_after = {u for t, u in held if t >= back[0]['t']}
    assert not stale & applied_after, stale & applied_after
    why = not_converged(run.trace, run.records, run.params, DURATION - 2.0)
    assert_converged(why)
