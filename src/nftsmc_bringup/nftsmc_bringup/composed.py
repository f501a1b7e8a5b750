"""``ros2 run nftsmc_bringup composed``: plant, observer and controller in one process.

The composed mode: the three nodes on one executor in one process, still three
separate nodes on the same topics with the same parameters (one params file, each
node reads its own section).  It saves the context switches and the two extra
interpreters of three processes; it gives up their isolation (one crash ends the loop,
and the three share one Python thread).  ``nftsmc run --composed`` starts it.

    ros2 run nftsmc_bringup composed --ros-args --params-file example1.yaml
"""
from nftsmc_controller.controller_node import ControllerNode
from nftsmc_observer.observer_node import ObserverNode
from nftsmc_plant.plant_node import PlantNode
from nftsmc_ros.node_main import run_nodes

__all__ = ['main']


def main(args=None):
    # observer and controller first: they subscribe before the plant's first sample
    return run_nodes([ObserverNode, ControllerNode, PlantNode], args)
