"""The main job's worst case while others join its ROS graph: participants of the stock kind
(rmw_fastrtps's LOCALHOST range, shared memory and UDP, as the ``ros2`` daemon and commands
have), ``ros2 daemon start`` where ros2cli is installed, and the product's own ``nftsmc
param`` and ``nftsmc lifecycle``.  Judged from the bag's stamps: the longest gap of each loop
stream.  Before the loop's transport was loopback UDP, each such participant could stop every
loop stream for 333 ms, Fast DDS's shared-memory port check (docs/reliability.md,
"Transport"); the bound here is far below that and far above a busy host's jitter.
"""
import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

from .harness import background_job, main_job, wait_for

pytestmark = pytest.mark.integration

START_AT = 2.0            # s of the plant's model time before the first joins
MAX_GAP_PERIODS = 25      # 100 ms at 250 Hz: a third of the 333 ms hole
MAX_UNANSWERED = 0.01

# a participant as ros2cli's daemon and DirectNode make one: rclpy with the stock discovery,
# spun for discovery, the graph read, a parameter service called
JOINER = """
import rclpy
from rcl_interfaces.srv import GetParameters
rclpy.init()
node = rclpy.create_node('_ros2cli_like', start_parameter_services=False)
end = node.get_clock().now().nanoseconds + 500_000_000
while node.get_clock().now().nanoseconds < end:
    rclpy.spin_once(node, timeout_sec=0.05)
node.get_topic_names_and_types()
client = node.create_client(GetParameters, '/controller/get_parameters')
if client.wait_for_service(timeout_sec=10.0):
    future = client.call_async(GetParameters.Request(names=['kappa']))
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    print(future.result().values[0].double_value if future.result() else 'no answer')
node.destroy_node()
rclpy.shutdown()
"""


def stock_environment(env):
    """``env`` as a stock ros2 command's: the LOCALHOST range, no profile of ours."""
    stock = {k: v for k, v in env.items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    return {**stock, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def joins(env):
    """Each joiner's argv and environment, in order."""
    stock = stock_environment(env)
    steps = [([sys.executable, '-c', JOINER], stock) for _ in range(2)]
    if shutil.which('ros2'):
        steps.append((['ros2', 'daemon', 'start'], stock))
        steps.append((['ros2', 'param', 'get', '/controller', 'kappa'], stock))
    for _ in range(2):
        steps.append((main_job('param', 'set', 'controller', 'kappa=1.0'), env))
        steps.append((main_job('lifecycle', 'controller', 'get', '--timeout', '60'), env))
    return steps


def test_participants_joining_mid_run_leave_every_loop_stream_without_a_hole(tmp_path):
    out = tmp_path / 'out'
    job, env, model = background_job(out, '--duration', '600')
    daemon = None
    try:
        wait_for(lambda: model.seconds() >= START_AT, 120, f'{START_AT:g} s of the run')
        for argv, joiner_env in joins(env):
            done = subprocess.run(argv, env=joiner_env, capture_output=True, text=True,
                                  timeout=120)
            assert done.returncode == 0, (argv, done.stderr)
            daemon = daemon or (argv[:2] == ['ros2', 'daemon'] and joiner_env)
        job.send_signal(signal.SIGINT)                # the end of the run, analysed
        stdout, stderr = job.communicate(timeout=180)
    finally:
        model.close()
        if daemon:
            subprocess.run(['ros2', 'daemon', 'stop'], env=daemon, capture_output=True)
        if job.poll() is None:
            os.killpg(job.pid, signal.SIGKILL)
    assert job.returncode == 130, stderr
    document = json.loads((out / 'metrics.json').read_text())
    gaps = document['loop']['longest_gap_periods']
    assert set(gaps) == {'state', 'estimate', 'controller_state'}
    assert all(gap < MAX_GAP_PERIODS for gap in gaps.values()), gaps
    plant = document['diagnostics']['plant']['last']
    assert plant['unanswered_total'] < MAX_UNANSWERED * plant['samples_total'], plant
