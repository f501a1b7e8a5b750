"""The controller node's sample bookkeeping, driven directly (no other process)."""
import rclpy

from nftsmc_controller.controller_node import ControllerNode
from nftsmc_ros import interface as io

from integration.harness import new_domain


def test_a_lockstep_restart_drops_the_sample_of_the_old_run_that_waited(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')   # this process only
    rclpy.init(args=['--ros-args', '-p', 'mode:=lockstep'], domain_id=new_domain())
    try:
        node = ControllerNode()
        for k in range(3):                        # samples 0..2 computed, 3 waits
            node.on_estimate(io.encode(io.ESTIMATE, k * 1_000_000, (0, 0, 0, 0, 0)))
            node.on_state(io.encode(io.STATE, k * 1_000_000, (-1.0, 1.5, 1.0)))
        node.on_state(io.encode(io.STATE, 3_000_000, (-1.0, 1.5, 1.0)))
        assert node.state[0] == 3_000_000 and node.clock.last_ns == 2_000_000
        node.on_state(io.encode(io.STATE, 0, (0.5, 1.0, 1.0)))          # new plant run
        assert node.state[0] == 0 and node.last_output is None     # waits for its estimate
        node.on_estimate(io.encode(io.ESTIMATE, 0, (0, 0, 0, 0, 0)))
        assert node.last_output[0] == 0 and node.clock.last_ns == 0
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_the_controller_completes_from_the_newest_estimate_of_a_state_it_holds(monkeypatch):
    from nftsmc_core import params as schema
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')
    rclpy.init(domain_id=new_domain())
    try:
        node = ControllerNode()
        observer = {spec.name: schema.for_example(1)[spec.name]
                    for spec in schema.specs_for('observer')}
        node.on_config(io.config_message('observer', observer))
        ms = 1_000_000
        estimate = (0.1, 0.0, 0.1, 0.0, 1.0)
        for k in range(3):                   # a run's first states, before any estimate
            node.on_state(io.encode(io.STATE, k * ms, (-1.0, 1.5, 1.0)))
        assert node.last_output is None
        node.on_estimate(io.encode(io.ESTIMATE, 0, estimate))
        # the newest state answered at once, through the two it took after sample 0
        assert node.last_output[0] == 2 * ms and node.completed[0] == 2 * ms
        assert node.fallback is None
        node.on_estimate(io.encode(io.ESTIMATE, 2 * ms, estimate))
        node.on_estimate(io.encode(io.ESTIMATE, 3 * ms, estimate))   # a state it lost
        node.on_state(io.encode(io.STATE, 4 * ms, (-1.0, 1.5, 1.0)))
        assert node.last_output[0] == 4 * ms and node.completed[0] == 4 * ms
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
