"""The shared ``main`` of the node executables (nftsmc_ros.node_main), in this process: a run
ends when a node completes its ``run_done`` future (from a callback or from another thread),
on SIGINT or SIGTERM, or at once with status 2 for a node that cannot start."""
import gc
import os
import signal
import threading
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Empty

from nftsmc_recorder import bag, recorder_node
from nftsmc_ros import node_main
from nftsmc_ros.node_main import run_node, run_nodes

from integration.harness import new_domain

EXECUTORS = sorted(node_main.EXECUTORS)


@pytest.fixture(autouse=True)
def process(monkeypatch):
    """run_nodes inits the default context, installs signal handlers and freezes the
    collector: each test gets a domain of its own and the process back as it was."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')     # this process only
    monkeypatch.setenv('ROS_DOMAIN_ID', str(new_domain()))
    handlers = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    yield
    for number, handler in handlers.items():
        signal.signal(number, handler)
    gc.unfreeze()


class Loop(Node):
    """A node with a timer that runs until stopped, unless ``end_after`` ticks end it."""
    niceness = 0
    end_after = None
    status = 3
    made = []

    def __init__(self):
        super().__init__(f'node_main_test_{type(self).__name__.lower()}')
        self.run_done = Future()
        self.ticks = 0
        self.create_timer(0.001, self.tick)
        Loop.made.append(self)

    def tick(self):
        self.ticks += 1
        if self.ticks == 1:
            self.running()
        if self.ticks == self.end_after and not self.run_done.done():
            self.run_done.set_result(self.status)

    def running(self):
        """Hook: the first tick."""


class EndsItself(Loop):
    end_after = 200


@pytest.mark.parametrize('executor', EXECUTORS)
def test_a_run_ends_with_the_status_its_node_completes_run_done_with(monkeypatch, executor):
    monkeypatch.setenv('NFTSMC_EXECUTOR', executor)
    assert run_node(EndsItself) == 3
    assert Loop.made[-1].ticks == 200


@pytest.mark.parametrize('executor', EXECUTORS)
def test_spinning_until_a_future_is_done_piles_no_callback_on_it(monkeypatch, executor):
    monkeypatch.setenv('NFTSMC_EXECUTOR', executor)
    rclpy.init()
    try:
        node = Loop()
        spinner = node_main.make_executor()
        spinner.add_node(node)
        future = Future()
        node_main.spin_until_done(spinner, future, lambda: node.ticks < 300)
        # rclpy's SingleThreadedExecutor leaves a callback on the future it waits on for
        # each callback it dispatches: here they went with each slice's own future
        assert node.ticks >= 300 and len(future._callbacks) == 0
        spinner.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize('executor', EXECUTORS)
def test_a_run_done_completed_from_another_thread_ends_the_spin_at_once(monkeypatch, executor):
    monkeypatch.setenv('NFTSMC_EXECUTOR', executor)
    monkeypatch.setattr(node_main, 'SLICE', 60.0)     # no slice ends before the test's GUARD

    class EndsFromAThread(Loop):
        def running(self):
            threading.Timer(0.3, self.run_done.set_result, (1,)).start()
    start = time.monotonic()
    assert run_node(EndsFromAThread) == 1
    assert time.monotonic() - start < 20.0
    assert Loop.made[-1].ticks > 1          # its timer fired meanwhile


@pytest.mark.parametrize('number', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('executor', EXECUTORS)
def test_sigint_and_sigterm_end_a_run_with_status_0(monkeypatch, executor, number):
    monkeypatch.setenv('NFTSMC_EXECUTOR', executor)

    class Signalled(Loop):
        def running(self):
            threading.Timer(0.3, os.kill, (os.getpid(), number)).start()
    assert run_node(Signalled) == 0
    assert Loop.made[-1].ticks > 1 and not Loop.made[-1].run_done.done()


@pytest.mark.parametrize('executor', EXECUTORS)
def test_a_signal_ends_a_run_whose_executor_is_never_idle(monkeypatch, executor):
    # as lockstep's three nodes in one process: each callback makes the next event, so a
    # spin slice never times out; the signal must end the run anyway
    monkeypatch.setenv('NFTSMC_EXECUTOR', executor)
    monkeypatch.setattr(node_main, 'SLICE', 60.0)     # no slice ends before the test's bound

    class NeverIdle(Loop):
        def __init__(self):
            super().__init__()
            self.pong = self.create_publisher(Empty, 'never_idle', 10)
            self.create_subscription(Empty, 'never_idle', self.again, 10)
            self.spins = 0

        def again(self, msg):
            self.spins += 1
            self.pong.publish(msg)

        def running(self):
            for _ in range(5):
                self.pong.publish(Empty())
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
            # a guard against a hang: a run that ignored the signal ends here, with 9
            threading.Timer(20.0, lambda: self.run_done.done() or self.run_done.set_result(9)
                            ).start()
    start = time.monotonic()
    assert run_node(NeverIdle) == 0
    assert time.monotonic() - start < 20.0
    assert Loop.made[-1].spins > 100


def test_composed_nodes_end_with_the_first_to_complete_run_done():
    class RunsOn(Loop):
        pass

    class EndsFirst(Loop):
        end_after = 50
        status = 4
    assert run_nodes([RunsOn, EndsFirst]) == 4
    runs_on, ends_first = Loop.made[-2:]
    assert not runs_on.run_done.done() and ends_first.run_done.result() == 4


def test_a_node_that_cannot_start_is_one_line_and_status_2(capsys):
    class Refuses(Loop):
        def __init__(self):
            super().__init__()
            raise ValueError('invalid startup parameters: no')
    assert run_node(Refuses) == 2
    assert capsys.readouterr().err == 'Refuses: error: invalid startup parameters: no\n'


def test_a_recorder_that_cannot_write_ends_its_run_with_status_1(monkeypatch, tmp_path):
    def full(self):
        raise OSError('no space left on device')
    monkeypatch.setattr(bag.BagWriter, 'flush', full)
    args = ['recorder_node', '-o', str(tmp_path / 'bag'), '--ros-args', '-p', 'niceness:=0']
    assert recorder_node.main(args) == 1
