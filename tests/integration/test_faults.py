"""A real node process killed with SIGKILL and started again: the plant applies its safe
command, a new controller process takes over, the loop converges; SIGTERM ends the others
cleanly.  Judged on facts a slow
host cannot break; the watchdog's exact sample and the replay of the outage are tested on a
driven clock (tests/ros/test_sim_faults.py)."""
import os
import signal

import numpy as np
import pytest
from std_msgs.msg import String

from nftsmc_analysis.alignment import trace_from_records
from nftsmc_core.params import for_example
from nftsmc_ros import documents, interface, qos
from nftsmc_ros.node_main import Spinner

from .harness import LOOSE, ModelTime, not_converged, wait_for

pytestmark = pytest.mark.integration

KILL_AT, DURATION = 2.0, 10.0        # s of the plant's model time


class StatusWatch:
    """The plant's latched plant_status messages, as this test process receives them."""

    def __init__(self, loop):
        import rclpy
        self.node = rclpy.create_node('status_watch', context=loop.context)
        self.seen = []
        self.node.create_subscription(String, interface.PLANT_STATUS,
                                      lambda m: self.seen.append(documents.read_plant_status(m.data)),
                                      qos.CONFIG_QOS)
        self.spinner = Spinner(self.node)

    def has(self, state, reason=None):
        return any(s['state'] == state and (reason is None or s.get('reason') == reason)
                   for s in self.seen)

    def close(self):
        self.spinner.stop()
        self.node.destroy_node()


def test_a_killed_controller_process_gives_the_safe_command_and_a_new_one_takes_over(loop):
    status = StatusWatch(loop)
    model = ModelTime(loop.domain)
    try:
        loop.start_loop('-p', f'duration:={DURATION}')
        plant = loop.processes[-1]
        wait_for(lambda: model.seconds() >= KILL_AT, 60, f'{KILL_AT:g} s of the run')
        (controller,) = [p for p in loop.processes if 'controller_node' in ' '.join(p.args)]
        os.killpg(controller.pid, signal.SIGKILL)
        controller.wait()
        wait_for(lambda: status.has('safe'), 60, 'the plant to apply its safe command')
        loop.start_node('controller')
        wait_for(lambda: status.has('running', 'commands back'), 60, 'commands to come back')
        wait_for(lambda: plant.poll() is not None, 120, 'the run to end')
        assert plant.returncode == 0, loop.log('plant')
        for process in loop.processes:   # observer and controller run on: SIGTERM ends them
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                assert process.wait(60) == 0, ' '.join(process.args)
    finally:
        model.close()
        status.close()
    safe = next(s for s in status.seen if s['state'] == 'safe')
    assert safe['safe_command'] == 'zero' and safe['u'] == 0.0 and safe['t'] >= KILL_AT
    records = loop.monitor.records()
    # every sample the plant took while safe held u = 0 (its disturbance.y)
    back = next(s for s in status.seen if s.get('reason') == 'commands back')
    held = [values[1] for _, _, values in records[interface.DISTURBANCE]
            if safe['t'] < values[2] < back['t']]
    assert held and not any(held)
    trace = trace_from_records(records, for_example(1))
    u = trace['u'][np.isfinite(trace['u'])]
    assert np.all(np.abs(u) <= for_example(1)['u_max'])
    assert not_converged(trace, DURATION - 2.0, LOOSE) is None
    assert 'applying the safe command zero' in loop.log('plant')
