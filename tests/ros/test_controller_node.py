"""The controller node wired to its pairing, driven directly (no other process); the
pairing's rules themselves: tests/ros/test_sampling.py."""
import rclpy

from nftsmc_controller.controller_node import ControllerNode
from nftsmc_ros import interface

from integration.harness import new_domain


def test_the_controller_completes_the_observers_step_unless_it_missed_a_sample_it_took(
        monkeypatch):
    from nftsmc_core import params as schema
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')
    rclpy.init(domain_id=new_domain())
    try:
        node = ControllerNode()
        observer = {spec.name: schema.for_example(1)[spec.name]
                    for spec in schema.specs_for('observer')}
        node.on_config(interface.config_message('observer', observer))
        ms = 1_000_000
        estimate = (0.1, 0.0, 0.1, 0.0, 1.0)
        node.on_state(interface.encode(interface.STATE, 0, (-1.0, 1.5, 1.0)))
        assert node.last_output is None                 # a run's first sample waits
        node.on_estimate(interface.encode(interface.ESTIMATE, 0, estimate))
        node.on_state(interface.encode(interface.STATE, ms, (-1.0, 1.5, 1.0)))
        assert node.last_output[0] == ms                # completed: no estimate of it yet
        for k in (1, 2):                                # the observer took sample 2 ...
            node.on_estimate(interface.encode(interface.ESTIMATE, k * ms, estimate))
        node.on_state(interface.encode(interface.STATE, 3 * ms, (-1.0, 1.5,
                                                                 1.0)))   # ... this one not
        assert node.last_output[0] == ms                # so it waits for the estimate of 3
        node.on_estimate(interface.encode(interface.ESTIMATE, 3 * ms, estimate))
        assert node.last_output[0] == 3 * ms
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
