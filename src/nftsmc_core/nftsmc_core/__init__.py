"""ROS-free core of the NFTSMC stack: plants, TSM observer, control laws, simulator.

Importing this package never imports rclpy.
"""
from .params import defaults, for_example, validate
from .plants import Plant, example1, example2, load_plant
from .observer import TSMObserver
from .controller import Controller
from .sim import Trace, simulate
from .metrics import compute_metrics

__all__ = ['defaults', 'for_example', 'validate', 'Plant', 'example1', 'example2', 'load_plant',
           'TSMObserver', 'Controller', 'Trace', 'simulate', 'compute_metrics']
