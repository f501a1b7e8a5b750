"""The ``main`` every node executable shares (Jazzy's shutdown handling)."""
import gc
import os
import signal
import sys
import threading

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

__all__ = ['run_node', 'run_nodes', 'make_executor', 'spin', 'limit_discovery', 'raise_priority']


EXECUTORS = {'events': EventsExecutor, 'single': SingleThreadedExecutor}


def make_executor(context=None):
    """The executor named by NFTSMC_EXECUTOR: 'events' (default) or 'single'.

    rclpy.experimental.EventsExecutor dispatches each event without rebuilding a
    wait set: measured here, half the CPU of SingleThreadedExecutor for the same
    1 kHz timer and publisher, which is what lets three Python nodes share two cores.
    """
    name = os.environ.get('NFTSMC_EXECUTOR', 'events')
    if name not in EXECUTORS:
        raise ValueError(f'NFTSMC_EXECUTOR must be one of {", ".join(EXECUTORS)}, got {name!r}')
    return EXECUTORS[name](context=context)


def spin(executor, context, keep_going=lambda: True):
    """Dispatch until the context shuts down or ``keep_going()`` is false.

    spin_once in a loop: EventsExecutor.spin() of the Jazzy wheels starves timers.
    """
    while context.ok() and keep_going():
        executor.spin_once(timeout_sec=0.1)


def limit_discovery():
    """Keep DDS discovery on this host unless the user chose a range (before rclpy.init)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def raise_priority(node, niceness):
    """Set ``niceness`` (negative: more CPU under contention) on every thread of the process.

    Linux keeps a niceness per thread, and the DDS threads exist by now (they were made
    with the participant), so each thread of /proc/self/task is set, not just this one.
    Where not permitted the node logs it and keeps its niceness.
    """
    if niceness == 0:
        return
    try:
        for tid in os.listdir('/proc/self/task'):
            os.setpriority(os.PRIO_PROCESS, int(tid), niceness)
    except PermissionError:
        node.get_logger().info(f'niceness {niceness} not permitted; running at {os.nice(0)}')
    except (FileNotFoundError, ProcessLookupError):
        pass     # a thread ended meanwhile, or no /proc: the rest keep what they have


def run_node(node_class, args=None):
    """Create ``node_class()``, spin it until Ctrl-C, SIGTERM or its own end; clean up.

    SIGINT/SIGTERM only set a flag that the spin loop checks every 0.1 s: nothing is
    raised inside a callback (the events executor turns an exception in a callback
    into an abort, and an interrupt arriving mid-dispatch left a node hanging here).
    A node that cannot start with its parameters prints one line and exits 2; a node
    ends its own run by setting ``node.exit_status``.
    """
    return run_nodes([node_class], args)


def run_nodes(node_classes, args=None):
    """:func:`run_node` for several nodes in one process on one executor (composed mode).

    They stay separate nodes on the same topics; the run ends when any of them ends
    its own (the plant, after ``duration``), and the process takes the highest priority
    any of them asks for (niceness is per thread, and the executor's thread is shared).
    """
    limit_discovery()
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda signum, frame: stop.set())
    nodes, executor = [], None
    status = 0
    failing = node_classes[0]
    try:
        for failing in node_classes:
            nodes.append(failing())
        failing = None
        raise_priority(nodes[0], min(node.params.values['niceness']
                                     if getattr(node, 'params', None) else node.niceness
                                     for node in nodes))  # the recorder has no schema
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # what start-up made (modules, nodes) lives as long as the process: out of the
        # collector's sight, a full collection no longer scans it (about 10 ms here, ten
        # periods at 1 kHz, each time one ran)
        gc.collect()
        gc.freeze()

        def ended():
            return next((n.exit_status for n in nodes if n.exit_status is not None), None)
        spin(executor, nodes[0].context, lambda: ended() is None and not stop.is_set())
        status = ended() or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        # the node being created, else the one node of the process, else the process
        who = failing or (node_classes[0] if len(node_classes) == 1 else None)
        print(f'{who.__name__ if who else "composed"}: error: {exc}', file=sys.stderr)
        status = 2
    finally:
        if executor is not None:
            for node in nodes:
                if hasattr(node, 'drain'):
                    node.drain(executor)   # e.g. the recorder takes what is still in DDS
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
