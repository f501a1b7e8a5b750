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
from rclpy.task import Future

from .discovery import discovery_settings

__all__ = ['run_node', 'run_nodes', 'make_executor', 'spin', 'Spinner', 'spin_until_done', 'first_done',
           'limit_discovery', 'raise_priority', 'nanoseconds_reader']

SLICE = 0.1     # s: the longest a stop request (SIGINT, SIGTERM) waits to be seen


EXECUTORS = {'events': EventsExecutor, 'single': SingleThreadedExecutor}


def nanoseconds_reader(clock):
    """A function of no argument that reads ``clock`` in ns: ``clock.now().nanoseconds``
    without building a Time, which is most of that call's cost (about ten times the reading
    itself); for the per-message paths.

    Parameters
    ----------
    clock : rclpy.clock.Clock
        The clock, a node's ``get_clock()`` for one; its ROS time override (sim time, a
        driven clock) is read as ``now()`` reads it.

    Returns
    -------
    callable
        ``() -> int``, the clock's time in ns.
    """
    get_now = clock.handle.get_now
    return lambda: get_now().nanoseconds


def make_executor(context=None):
    """The executor named by NFTSMC_EXECUTOR: 'events' (default) or 'single'.

    rclpy.experimental.EventsExecutor dispatches each event without rebuilding a
    wait set: it takes less CPU than SingleThreadedExecutor for the same 1 kHz timer and
    publisher (docs/benchmarks.md), which is what lets three Python nodes share two cores.

    Parameters
    ----------
    context : rclpy.context.Context, optional
        The context of the executor; None (the default): rclpy's default context.

    Returns
    -------
    rclpy.experimental.EventsExecutor or rclpy.executors.SingleThreadedExecutor
        A new executor.

    Raises
    ------
    ValueError
        If NFTSMC_EXECUTOR names another executor.
    """
    name = os.environ.get('NFTSMC_EXECUTOR', 'events')
    if name not in EXECUTORS:
        raise ValueError(f'NFTSMC_EXECUTOR must be one of {", ".join(EXECUTORS)}, got {name!r}')
    return EXECUTORS[name](context=context)


def spin(executor, context, keep_going=lambda: True):
    """Dispatch until the context shuts down or ``keep_going()`` is false.

    spin_once in a loop, each with a timeout of :data:`SLICE` seconds:
    EventsExecutor.spin() of the Jazzy wheels starves timers.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor.
    context : rclpy.context.Context
        Its context.
    keep_going : callable, optional
        ``keep_going()``: False to stop; by default always True.
    """
    while context.ok() and keep_going():
        executor.spin_once(timeout_sec=SLICE)


class Spinner:
    """Dispatches a node's callbacks in a background thread until :meth:`stop`.

    For a process whose main thread does something else: a monitor, a dashboard.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; it gets an executor of its own (:func:`make_executor`), spun in a daemon
        thread.
    """

    def __init__(self, node):
        self.executor = make_executor(node.context)
        self.executor.add_node(node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=spin, daemon=True, name='ros', args=(
            self.executor, node.context, lambda: not self._stopping.is_set()))
        self._thread.start()

    def stop(self):
        """Stop the thread (waiting up to 5 s for it) and shut the executor down."""
        self._stopping.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()


def spin_until_done(executor, future, keep_going=lambda: True):
    """Spin until ``future`` is done, the context shuts down or ``keep_going()`` is false.

    ``executor.spin_until_future_complete(future)``, with ``keep_going()`` looked at every
    :data:`SLICE` seconds.  In slices, each with a timeout: the Jazzy EventsExecutor fires
    no timer in a spin without one.  Each slice waits on a future of its own that ``future``
    completes: Jazzy's SingleThreadedExecutor.spin_once_until_future_complete adds a done
    callback to the future it waits on for every callback it dispatches (ros2/rclpy#1371):
    on a future that lives as long as the run they would pile up, thousands a second.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        The executor (and its context).
    future : rclpy.task.Future
        The future to wait for.
    keep_going : callable, optional
        ``keep_going()``: False to stop; by default always True.
    """
    context = executor.context
    while context.ok() and keep_going() and not future.done():
        piece = Future()

        def finish_piece(_, piece=piece):
            piece.set_result(None)
        future.add_done_callback(finish_piece)
        executor.spin_until_future_complete(piece, timeout_sec=SLICE)
        future.remove_done_callback(finish_piece)


def first_done(futures):
    """A Future done, with its result, as soon as the first of ``futures`` is done.

    Parameters
    ----------
    futures : iterable of rclpy.task.Future
        The futures.

    Returns
    -------
    rclpy.task.Future
        A new future.
    """
    first = Future()

    def forward(future):
        if not first.done():
            first.set_result(future.result())
    for future in futures:
        future.add_done_callback(forward)
    return first


def limit_discovery():
    """Keep DDS on this host, over loopback UDP, unless the user chose (before rclpy.init):
    :func:`nftsmc_ros.discovery.discovery_settings`."""
    os.environ.update(discovery_settings(os.environ))


def raise_priority(node, niceness, thread_priority=0):
    """Set ``niceness`` and SCHED_FIFO ``thread_priority`` on every thread of the process.

    Linux keeps a niceness and a scheduling class per thread, and the DDS threads exist by
    now (they were made with the participant), so each thread of /proc/self/task is set,
    not just this one.  ros2_control's controller_manager gives SCHED_FIFO to its update
    loop (realtime_tools); here the loop runs through DDS, whose receive threads hand the
    executor each state and command, so they run at realtime priority too, and one above the
    executors' (their work is short, as an interrupt handler's): left to the fair scheduler,
    or below the executors, they wait behind the other nodes' realtime threads on a two-core
    machine, and the loop's messages with them (docs/benchmarks.md).  Where not permitted
    the node logs it in one line and keeps what it has.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose logger tells what was set or not permitted.
    niceness : int
        Negative: more CPU under contention; 0 leaves it.
    thread_priority : int, optional
        SCHED_FIFO priority of this thread, which spins the executor, and one priority above
        (at most 99) of the others; 0, the default: none.
    """
    this = threading.get_native_id()
    if niceness:
        try:
            for tid in _threads():
                os.setpriority(os.PRIO_PROCESS, tid, niceness)
        except PermissionError:
            node.get_logger().info(f'niceness {niceness} not permitted; running at '
                                   f'{os.nice(0)}')
        except ProcessLookupError:
            pass     # a thread ended meanwhile: the rest keep what they have
    if thread_priority:
        try:
            for tid in _threads():
                priority = thread_priority if tid == this else min(99, thread_priority + 1)
                try:
                    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                except ProcessLookupError:
                    pass             # it ended meanwhile
        except PermissionError:
            node.get_logger().info(f'SCHED_FIFO priority {thread_priority} not permitted '
                                   '(it needs CAP_SYS_NICE or an rtprio limit): the loop '
                                   'runs at normal priority')
        else:
            node.get_logger().info(f'executor thread at SCHED_FIFO priority {thread_priority}, '
                                   'the DDS threads one above')


def _threads():
    """The thread ids of this process (/proc/self/task); none without /proc."""
    try:
        return [int(tid) for tid in os.listdir('/proc/self/task')]
    except FileNotFoundError:
        return []


def run_node(node_class, args=None):
    """Create ``node_class()``, spin it until Ctrl-C, SIGTERM or its own end; clean up.

    A node ends its own run by completing its ``run_done`` future with the exit status
    (the plant after ``duration``, the recorder when it cannot write).  SIGINT/SIGTERM
    only set a flag that the spin looks at every :data:`SLICE` seconds: nothing is
    raised inside a callback (the events executor turns an exception in a callback
    into an abort) and no future is completed from a signal handler (it may run in the
    middle of a callback that holds that future's lock).

    Parameters
    ----------
    node_class : type
        The node's class, created without arguments.
    args : list of str, optional
        The command line for ``rclpy.init``; None (the default): the process's.

    Returns
    -------
    int
        The exit status: the result of ``run_done`` (0 for None, or when stopped).  A node
        that cannot start with its parameters prints one line and exits 2.
    """
    return run_nodes([node_class], args)


def run_nodes(node_classes, args=None):
    """:func:`run_node` for several nodes in one process on one executor (composed mode).

    They stay separate nodes on the same topics; the run ends with the first of their
    ``run_done`` futures to be done, and its result, and the process takes the highest
    priority any of them asks for (niceness is per thread, and the executor's thread is
    shared).

    Parameters
    ----------
    node_classes : sequence of type
        The nodes' classes, each created without arguments, in this order.
    args : list of str, optional
        The command line for ``rclpy.init``; None (the default): the process's.

    Returns
    -------
    int
        The exit status, as :func:`run_node`'s.
    """
    limit_discovery()
    stop = threading.Event()
    stopping = Future()      # done on a signal: a spin that never idles (lockstep) ends on it
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)

    def on_signal(signum, frame):
        stop.set()
        if not stopping.done():
            stopping.set_result(None)
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, on_signal)
    nodes, executor = [], None
    status = 0
    failing = node_classes[0]
    try:
        for failing in node_classes:
            nodes.append(failing())
        failing = None
        schema_nodes = [node for node in nodes if getattr(node, 'params', None)]
        raise_priority(nodes[0], min(node.params.values['niceness']
                                     if getattr(node, 'params', None) else node.niceness
                                     for node in nodes),  # the recorder has no schema:
                       max((node.params.values['thread_priority'] for node in schema_nodes
                            # lockstep has no deadline, and a realtime loop running flat out
                            # would starve the recorder of every sample it must keep
                            if node.params.values['mode'] == 'realtime'),
                           default=0))                    # its thread stays SCHED_OTHER
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        # what start-up made (modules, nodes) lives as long as the process: out of the
        # collector's sight, a full collection does not scan it (a scan of it takes
        # several periods at 1 kHz)
        gc.collect()
        gc.freeze()

        run_done = first_done([node.run_done for node in nodes])
        spin_until_done(executor, first_done([run_done, stopping]), lambda: not stop.is_set())
        status = (run_done.result() if run_done.done() else None) or 0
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
