"""The main job's monitor: an rclpy node that records the loop's stamped topics."""
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions

from nftsmc_core.plants import EXAMPLES
from nftsmc_ros import interface as io
from nftsmc_ros.node_main import make_executor, spin

from .alignment import loop_timing, trace_from_records

__all__ = ['Monitor', 'Spinner', 'monitor_run']


class Monitor(Node):
    """Keeps every serialized message of the loop's stamped topics with its arrival time.

    Raw subscriptions: a callback only appends bytes, so watching costs the loop
    little CPU; :meth:`records` decodes after the run.
    """

    def __init__(self, mode, context=None):
        super().__init__('nftsmc_monitor', context=context)
        qos = io.loop_qos(mode)
        qos.depth = 10000     # a reader that falls behind a burst must not drop samples
        self.raw = {topic: [] for topic in io.FIELDS}
        for topic, (kind, _) in io.FIELDS.items():
            store = self.raw[topic]
            self.create_subscription(kind, topic,
                                     lambda data, store=store: store.append((time.time_ns(), data)),
                                     qos, raw=True)

    def count(self, topic):
        return len(self.raw[topic])

    def records(self):
        """{topic: [(stamp_ns, received_ns, values), ...]} decoded from the raw messages."""
        snapshot = {topic: list(items) for topic, items in self.raw.items()}   # one instant
        decoded = {}
        for topic, (kind, _) in io.FIELDS.items():
            rows = decoded[topic] = []
            for received, data in snapshot[topic]:
                msg = deserialize_message(data, kind)
                rows.append((io.stamp_ns(msg), received, io.unpack(msg)))
        return decoded

    def publishers_ready(self):
        return all(self.count_publishers(topic) > 0 for topic in (io.ESTIMATE, io.DIAGNOSTICS))


def monitor_run(values, params_file, out, env, duration, start, stop, node_command):
    """Start the nodes, record until the plant ends its run or Ctrl-C, stop all, report."""
    from .report import write_run
    from .run import NODES, write_summary
    # This process handles SIGINT/SIGTERM itself (stop the nodes, then report), so rclpy
    # must not shut the context down under the monitor's feet.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    previous = {number: signal.signal(number, _interrupt)       # even where SIGINT was
                for number in (signal.SIGINT, signal.SIGTERM)}      # ignored (a `&` job)
    monitor = Monitor(values['mode'])
    spinner = Spinner(monitor)
    processes, logs = [], []
    interrupted = False
    started = None
    try:
        for package, executable, node in NODES:
            if node == 'plant':
                _wait_until(lambda: monitor.publishers_ready() or _any_ended(processes), 30.0)
            process, log = start(node_command(package, executable, params_file), env,
                                 os.path.join(out, f'{node}.log'))
            processes.append(process)
            logs.append(log)
        started = time.monotonic()
        limit = duration * (1.0 if values['mode'] == 'realtime' else 100.0) + 30.0
        _wait_until(lambda: _any_ended(processes), limit)   # the plant ends a good run
        count = -1
        while count != monitor.count(io.DIAGNOSTICS):   # take what is still in flight
            count = monitor.count(io.DIAGNOSTICS)
            time.sleep(0.1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        elapsed = time.monotonic() - started if started else 0.0
        codes = stop(processes)
        for log in logs:
            log.close()
        spinner.stop()
        monitor.destroy_node()
        rclpy.try_shutdown()
        for number, handler in previous.items():
            signal.signal(number, handler)
    names = [n for _, _, n in NODES]
    failed = [f'{name} (exit {code})' for name, code in zip(names, codes)
              if code != 0 and not interrupted]
    if failed:
        print(f'nftsmc: error: {", ".join(failed)} ended the run; see the node logs in {out}/',
              file=sys.stderr)
    records = monitor.records()
    if not records['state']:
        print(f'nftsmc: error: no state sample was received; see the node logs in {out}/',
              file=sys.stderr)
        return 1
    example = {f'example{n}': n for n in EXAMPLES}.get(values['model'])
    trace = trace_from_records(records, values, {'plant': values['model'], 'example': example,
                                                 'mode': values['mode'], 'params': dict(values)})
    metrics = write_run(trace, out)
    timing = loop_timing(records, values['rate_hz']) if values['mode'] == 'realtime' else {
        'samples': len(records['state'])}
    if values['mode'] == 'lockstep' and elapsed > 0:
        steps = len(records['state'])
        timing.update(steps_per_second=steps / elapsed,
                      real_time_factor=steps / values['rate_hz'] / elapsed)
    write_summary(out, metrics, timing, values, dict(zip(names, codes)))
    return 130 if interrupted else (1 if failed else 0)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


class Spinner:
    """Dispatches a node's callbacks in a background thread until :meth:`stop`."""

    def __init__(self, node):
        self.executor = make_executor(node.context)
        self.executor.add_node(node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=spin, daemon=True, args=(
            self.executor, node.context, lambda: not self._stopping.is_set()))
        self._thread.start()

    def stop(self):
        self._stopping.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()


def _any_ended(processes):
    return any(process.poll() is not None for process in processes)


def _wait_until(condition, timeout, poll=0.05):
    """Poll ``condition`` (a process or graph state, no message) until true or timeout."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(poll)
