"""The loop's real nodes in this process on one executor the test spins, in lockstep, and a
listener node that keeps what they publish (tests of the plant's lockstep runs)."""
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMessage

from nftsmc_controller.controller_node import ControllerNode
from nftsmc_core.params import for_example, specs_for, validate
from nftsmc_observer.observer_node import ObserverNode
from nftsmc_plant.plant_node import PlantNode
from nftsmc_ros import documents, interface, qos

from .conftest import RATE_HZ

GUARD = 60.0          # s of wall time a lockstep run of a second may take on a loaded host
NODES = {'observer': ObserverNode, 'controller': ControllerNode, 'plant': PlantNode}
EVERY = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)


def lockstep_values(**changes):
    return validate({**for_example(1), 'mode': 'lockstep', 'rate_hz': RATE_HZ,
                     'niceness': 0, **changes})


def overrides(name, values):
    return [Parameter(spec.name, value=values[spec.name]) for spec in specs_for(name)]


def spin_until(executor, condition, what):
    deadline = time.monotonic() + GUARD
    while not condition():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=0.05)


class Listener:
    """A node of the test that keeps every stamped loop message, /clock and plant_status."""

    def __init__(self, context, executor, clock=True):
        self.node = rclpy.create_node('plant_test_listener', context=context)
        self.records = {topic: [] for topic in interface.FIELDS}
        self.clock, self.statuses = [], []
        for topic, (kind, _) in interface.FIELDS.items():
            self.node.create_subscription(kind, topic, self._keeper(self.records[topic]),
                                          EVERY, raw=True)
        if clock:
            self.listen_to_clock()
        self.node.create_subscription(interface.String, interface.PLANT_STATUS,
                                      lambda msg: self.statuses.append(
            documents.read_plant_status(msg.data)), qos.CONFIG_READER_QOS)
        executor.add_node(self.node)

    def listen_to_clock(self):
        self.node.create_subscription(
            ClockMessage, '/clock', lambda msg: self.clock.append(
                msg.clock.sec * 1_000_000_000 + msg.clock.nanosec), EVERY)

    @staticmethod
    def _keeper(rows):
        def keep(data):
            stamp, _, values = interface.decode(data)
            rows.append((stamp, 0, values))
        return keep


def ended(plant):
    """The exit status the plant ended its run with, or None while it runs."""
    return plant.run_done.result() if plant.run_done.done() else None


def start_lockstep(context, values):
    """(executor, listener, {name: node}) of the three nodes on ``values``, not yet spun."""
    executor = SingleThreadedExecutor(context=context)
    listener = Listener(context, executor)
    nodes = {name: cls(context=context, parameter_overrides=overrides(name, values))
             for name, cls in NODES.items()}
    for node in nodes.values():
        executor.add_node(node)
    return executor, listener, nodes
