"""One side of the floor of ``bash scripts/bench.sh loop``: a bare rclpy ping-pong.

    python -m benchmarks.pingpong ping|pong RATE_HZ DURATION [raw]

The ping publishes at RATE_HZ and times each echo as the plant times the loop
(nftsmc_ros.timing.PlantTiming); the pong echoes.  Each prints one JSON line at the end.
"""
import json
import signal
import sys
import time

import rclpy
from rclpy.node import Node

from nftsmc_ros import interface, qos
from nftsmc_ros.node_main import limit_discovery, make_executor, raise_priority
from nftsmc_ros.timing import PlantTiming

PING, PONG = 'nftsmc_ping', 'nftsmc_pong'


def _pingpong(role, rate_hz, duration, raw=False):
    """One side of the floor; ``raw``: serialized bytes both ways, as the loop nodes send
    and take them (else message objects)."""
    limit_discovery()
    rclpy.init()
    node = Node(f'pingpong_{role}')
    profile = qos.loop_qos('realtime')
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    if role == 'pong':
        echo = node.create_publisher(interface.Vector3Stamped, PONG, profile)
        node.create_subscription(interface.Vector3Stamped, PING, echo.publish, profile, raw=raw)
    else:
        out = node.create_publisher(interface.Vector3Stamped, PING, profile)
        timing = PlantTiming(rate_hz, int(rate_hz * duration) + 10)   # as the plant times
        count = [0]                        # sent
        message = interface.state_message(0, (1.0, 2.0, 3.0))
        clock = node.get_clock()

        def back(msg):
            stamp = interface.decode(msg)[0] if raw else interface.stamp_ns(msg)
            timing.answered_at(stamp, clock.now().nanoseconds)

        def tick():
            if count[0] < int(rate_hz * duration):
                now = clock.now().nanoseconds
                if raw:
                    out.publish(interface.encode(interface.STATE, now, (1.0, 2.0, 3.0)))
                else:
                    interface.set_stamp(message, now)
                    out.publish(message)
                timing.published(now)
                count[0] += 1
            else:
                stop.append(1)
        node.create_subscription(interface.Vector3Stamped, PONG, back, profile, raw=raw)
        while (out.get_subscription_count() < 1 or node.count_publishers(PONG) < 1) \
                and not stop:              # both directions of the echo matched
            time.sleep(0.01)
        node.create_timer(1.0 / rate_hz, tick)
    raise_priority(node, -10)
    executor = make_executor()
    executor.add_node(node)
    cpu = time.process_time()
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    cpu = time.process_time() - cpu
    if role == 'ping':
        end = time.monotonic() + 0.5       # the last echoes
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        print(json.dumps({**timing.summary(), 'cpu_seconds': cpu}), flush=True)
    else:
        print(json.dumps({'cpu_seconds': cpu}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    _pingpong(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), raw=sys.argv[4:] == ['raw'])
