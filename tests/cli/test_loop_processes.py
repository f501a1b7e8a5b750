"""nftsmc_bringup.api.loop.LoopProcesses, the one way the loop's processes start and stop,
on stand-in executables: a short script per node that says it started and ends on SIGINT."""
import os
import signal
import sys
import time

import pytest

from nftsmc_bringup.api import loop as loop_api
from nftsmc_bringup.api.loop import LoopProcesses, LoopStartError

# A stand-in node: prints its argv (a plant or loop also the line of a run that starts, or
# with STAND_IN_SILENT what it waits for), then waits for SIGINT and exits 0 (or ends at once
# with the status in NODE_EXIT, after burning a little CPU).
STAND_IN = '''
import os, signal, sys, time
signal.signal(signal.SIGINT, lambda *_: (print('stopped', flush=True), sys.exit(0)))
print('started', *sys.argv[1:], flush=True)
if os.path.basename(sys.argv[0]) in ('plant', 'loop'):
    print('waiting 5 s for the loop: estimate: no writer (the observer)' if
          os.environ.get('STAND_IN_SILENT') else '3 state subscribers, loop closed: run starts',
          flush=True)
status = os.environ.get('NODE_EXIT_' + os.path.basename(sys.argv[0]))
if status is not None:
    deadline = time.process_time() + 0.05
    while time.process_time() < deadline:
        pass
    sys.exit(int(status))
while True:
    time.sleep(0.01)
'''


@pytest.fixture
def stand_ins(tmp_path, monkeypatch):
    """Every node executable replaced by STAND_IN, named after the node."""
    folder = tmp_path / 'bin'
    folder.mkdir()
    for name in loop_api.EXECUTABLES:
        (folder / name).write_text(STAND_IN)
    monkeypatch.setattr(loop_api, 'executable_argv',
                        lambda package, executable: [sys.executable, str(folder / _node(
                            package, executable))])
    return tmp_path


def _node(package, executable):
    return next(name for name, pair in loop_api.EXECUTABLES.items()
                if pair == (package, executable))


def wait_until(condition, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, 'timed out'
        time.sleep(0.01)


def test_the_loop_starts_at_once_returns_when_the_plant_says_its_run_starts_and_stops(
        stand_ins):
    loop = LoopProcesses(dict(os.environ), str(stand_ins), params_file='p.yaml')
    loop.start('recorder', '-p', 'output:=bag')
    plant = loop.start_loop(node_args=('-p', 'rate_hz:=250'),
                            plant_args=('-p', 'duration:=1'))
    assert [name for name, _ in loop.started] == ['recorder', 'observer', 'controller', 'plant']
    assert plant is loop.process('plant')
    assert 'run starts' in loop.log('plant')           # returned once the plant said so
    wait_until(lambda: all('started' in loop.log(n) for n, _ in loop.started))
    assert loop.log('plant').split()[:8] == ['started', '--ros-args', '--params-file',
                                             'p.yaml', '-p', 'rate_hz:=250', '-p',
                                             'duration:=1']
    assert loop.log('recorder').split() == ['started', '--ros-args', '--params-file',
                                            'p.yaml', '-p', 'output:=bag']
    assert loop.stop() == {'recorder': 0, 'observer': 0, 'controller': 0, 'plant': 0}
    assert all('stopped' in loop.log(n) for n, _ in loop.started)


def test_a_node_that_ends_at_start_is_named(stand_ins, monkeypatch):
    env = {**os.environ, 'NODE_EXIT_controller': '3', 'STAND_IN_SILENT': '1'}
    loop = LoopProcesses(env, str(stand_ins))
    with pytest.raises(LoopStartError, match='the controller ended at start'):
        loop.start_loop(timeout=30.0)
    assert loop.stop()['controller'] == 3


def test_a_loop_that_does_not_close_names_what_the_plant_waits_for(stand_ins):
    env = {**os.environ, 'STAND_IN_SILENT': '1'}
    loop = LoopProcesses(env, str(stand_ins))
    with pytest.raises(LoopStartError, match=r'did not close within 0.5 s: estimate: no writer'):
        loop.start_loop(timeout=0.5)
    loop.stop()


def test_an_ended_process_keeps_its_cpu_time_and_exit_code(stand_ins):
    env = {**os.environ, 'NODE_EXIT_plant': '0'}
    loop = LoopProcesses(env, str(stand_ins))
    loop.start('plant')
    wait_until(lambda: loop.ended() == ['plant'])
    assert loop.cpu_seconds()['plant'] >= 0.04        # it burnt 0.05 s of CPU
    assert loop.stop() == {'plant': 0}


def test_a_restarted_node_is_the_newest_of_its_name(stand_ins):
    loop = LoopProcesses(dict(os.environ), str(stand_ins))
    first = loop.start('controller')
    os.killpg(first.pid, signal.SIGKILL)
    wait_until(lambda: loop.ended() == ['controller'])
    second = loop.start('controller', args=('-o', 'x'))
    assert loop.process('controller') is second and loop.processes == [first, second]
    wait_until(lambda: 'started -o x' in loop.log('controller'))
    assert loop.stop() == {'controller': 0}
    assert first.returncode == -signal.SIGKILL


def test_composed_starts_one_process(stand_ins):
    loop = LoopProcesses(dict(os.environ), str(stand_ins), composed=True)
    loop.start_loop()
    assert [name for name, _ in loop.started] == ['loop']
    wait_until(lambda: 'started' in loop.log('loop'))
    assert loop.stop() == {'loop': 0}


def test_a_line_a_process_prints_is_waited_for_and_one_never_printed_fails(stand_ins):
    env = {**os.environ, 'NODE_EXIT_plant': '4'}
    loop = LoopProcesses(env, str(stand_ins))
    loop.start('dashboard', args=('--port', '0'))
    assert loop.wait_for_line('dashboard', r'started (--port \d)').group(1) == '--port 0'
    with pytest.raises(LoopStartError, match=r"printed no 'nothing' within 0.2 s"):
        loop.wait_for_line('dashboard', 'nothing', timeout=0.2)
    loop.start('plant')
    with pytest.raises(LoopStartError, match='the plant ended: started'):
        loop.wait_for_line('plant', 'listening', timeout=30.0)
    assert loop.stop() == {'dashboard': 0, 'plant': 4}
