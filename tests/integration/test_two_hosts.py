"""Two hosts: the plant in one network namespace, observer and controller in another,
joined by a veth pair this test makes; the link is cut for a second and restored.

Checked from the plant's side (a recorder in the plant's namespace), on facts a slow host
cannot break: the plant goes safe after the cut and applies u = 0 to every sample while
safe; commands come back after the restore and lift it; the loop converges again.  Which
re-sent states and commands are refused, and at which sample, is tested on a driven clock
(tests/ros/test_sim_faults.py).
"""
import time

import pytest

from nftsmc_analysis.recording import load_run
from nftsmc_bringup.api.loop import LoopProcesses
from nftsmc_ros import interface

from .harness import RATE_HZ, new_domain, not_converged, sourced_environment, wait_for
from .netns import TwoHosts, tag

pytestmark = pytest.mark.integration

CUT_AT, CUT_FOR, DURATION = 3.0, 1.0, 9.0       # s of the plant's run


@pytest.fixture
def hosts():
    instance = TwoHosts(tag())
    yield instance
    instance.close()


def test_a_cut_link_gives_the_safe_command_and_control_resumes_after(hosts, tmp_path):
    env = hosts.environment({**sourced_environment(), 'ROS_DOMAIN_ID': str(new_domain()),
                             'PYTHONUNBUFFERED': '1'})
    nodes = LoopProcesses(env, tmp_path)
    log = nodes.log

    def start(host, name, *ros_args, args=()):
        return nodes.start(name, *ros_args, args=args,
                           wrap=lambda argv: hosts.command(host, argv))

    bag = tmp_path / 'bag'
    try:
        start(0, 'recorder', args=('-o', str(bag)))
        rate = ('-p', f'rate_hz:={RATE_HZ}')
        start(1, 'observer', *rate)
        start(1, 'controller', *rate)
        plant = start(0, 'plant', *rate, '-p', f'duration:={DURATION}',
                      '-p', 'wait_for_subscribers:=3')
        wait_for(lambda: 'run starts' in log('plant'), 60, 'the plant to see observer, '
                 'controller and recorder across the link')
        started = time.monotonic()
        # the scenario's timeline is the plant's run: wall time is what it is measured in
        time.sleep(max(0.0, started + CUT_AT - time.monotonic()))
        # each instant taken before the call: the link is down (up) somewhere within it, and
        # `started` (seen in the log) is no earlier than the plant's run start, so the run's
        # own times of what follows are no earlier than these, however slow the host
        cut = time.monotonic() - started
        hosts.cut()
        time.sleep(CUT_FOR)
        restored = time.monotonic() - started
        hosts.restore()
        plant.wait(DURATION + 30)
        assert plant.returncode == 0, log('plant')
    finally:
        nodes.stop()                # the recorder last: it closes the bag
    run = load_run(bag)
    statuses = run.statuses
    safe = [s for s in statuses if s['state'] == 'safe' and s['t'] >= cut]
    assert safe, (statuses, log('plant'))
    back = [s for s in statuses if s.get('reason') == 'commands back' and s['t'] > safe[0]['t']]
    assert back and back[0]['t'] >= restored, (statuses, log('plant'))
    # the plant applied u = 0 to every sample from safe to commands back
    held = [(values[2], values[1]) for _, _, values in run.records[interface.DISTURBANCE]]
    while_safe = [u for t, u in held if safe[0]['t'] < t < back[0]['t']]
    assert while_safe and not any(while_safe)
    assert not_converged(run.trace, DURATION - 2.0) is None
