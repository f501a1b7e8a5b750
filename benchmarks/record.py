"""The recorder's throughput: its bag writer alone, and the recorder node fed at full speed.

    bash scripts/bench.sh record [--samples N] [--dir DIR] [--node-messages N]
"""
import os
import platform
import tempfile
import time

import rclpy
import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from nftsmc_bringup.api.loop import LoopProcesses
from nftsmc_recorder.bag import BagWriter
from nftsmc_ros import interface
from nftsmc_ros.node_main import limit_discovery

from .common import parser, positive_int, run


def main(argv=None):
    cmd = parser('record', "the recorder's bag writer: messages/s and MB/s to disk")
    cmd.add_argument('--samples', type=positive_int, default=100_000,
                     help='loop samples to write, 5 messages each (default 100000)')
    cmd.add_argument('--dir', metavar='DIR', default=None,
                     help='where to write the bag (default a temporary folder)')
    cmd.add_argument('--node-messages', type=positive_int, default=50_000, metavar='N',
                     help='messages published as fast as possible to the recorder node '
                          '(default 50000)')
    run(cmd, _bench_record, argv)


def _bench_record(args):
    """Write ``samples`` loop samples (state, disturbance, estimate, controller_state, command:
    the loop's real message sizes) through BagWriter with a flush every 0.25 s, as the
    recorder's writer thread does, and print the rates."""
    topics = {'/state': interface.state_message(1, (1.0, 2.0, 3.0)),
              '/disturbance': interface.disturbance_message(1, 0.1, 0.2, 0.3),
              '/estimate': interface.pack(interface.ESTIMATE, 1, range(6)),
              '/controller_state': interface.pack(interface.CONTROLLER_STATE, 1, range(6)),
              '/command': interface.command_message(1.0)}
    payloads = [(topic, serialize_message(msg)) for topic, msg in topics.items()]
    types = {topic: f'{type(msg).__module__.split(".")[0]}/msg/{type(msg).__name__}'
             for topic, msg in topics.items()}
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        bag = BagWriter(os.path.join(folder, 'bench'))
        for topic, msgtype in types.items():
            bag.add_topic(topic, msgtype)
        start = time.perf_counter()
        next_flush = start + 0.25
        t = time.time_ns()
        for k in range(args.samples):
            for topic, data in payloads:
                bag.write(topic, t + k * 1_000_000, data)
            if k % 64 == 0 and time.perf_counter() >= next_flush:
                bag.flush()
                next_flush += 0.25
        bag.close()
        wall = time.perf_counter() - start
        size = os.path.getsize(bag.storage_path)
    messages = args.samples * len(payloads)
    print(f'bag writer: {messages} messages ({args.samples} loop samples) in {wall:.2f} s: '
          f'{messages / wall:,.0f} messages/s, {size / wall / 1e6:.1f} MB/s '
          f'({size / 1e6:.1f} MB, {size / messages:.0f} B per message on disk)')
    print(f'  headroom at 1 kHz (5 messages per sample): {messages / wall / 5000:.1f}x; '
          f'machine: {os.cpu_count()} CPUs, Python {platform.python_version()}')
    _bench_record_node(args.node_messages, args.dir)
    return 0


def _bench_record_node(count, folder):
    """The recorder node as a process, fed by a publisher in this one as fast as rclpy can
    (reliable, keep-last 1000, the loop's state message): messages/s it takes and writes."""
    limit_discovery()
    domain = 150 + os.getpid() % 50
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    with tempfile.TemporaryDirectory(dir=folder) as work:
        bag = os.path.join(work, 'bag')
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        processes = LoopProcesses(env, work)
        recorder = processes.start('recorder', '-p', f'output:={bag}')
        try:
            node = rclpy.create_node('bench_publisher', context=context)
            publisher = node.create_publisher(interface.Vector3Stamped, interface.STATE,
                                              QoSProfile(
                depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            deadline = time.monotonic() + 30
            while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.05)
            message = interface.state_message(0, (1.0, 2.0, 3.0))
            start = time.perf_counter()
            for k in range(count):
                message.header.stamp.nanosec = k
                publisher.publish(message)
            published = time.perf_counter() - start
        finally:
            processes.stop(30.0)
            rclpy.try_shutdown(context=context)
        if recorder.returncode != 0 or not os.path.isfile(os.path.join(bag, 'metadata.yaml')):
            print(processes.log('recorder'))
            raise RuntimeError(f'the recorder failed (exit {recorder.returncode})')
        info = yaml.safe_load(open(os.path.join(bag, 'metadata.yaml')))[
            'rosbag2_bagfile_information']
        written = info['message_count']
        span = info['duration']['nanoseconds'] / 1e9
        size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
    print(f'recorder node: {count} state messages published in {published:.2f} s '
          f'({count / published:,.0f}/s); {written} recorded over {span:.2f} s: '
          f'{written / span:,.0f} messages/s, {size / span / 1e6:.2f} MB/s; '
          f'{count - written} lost (publisher keep-last 1000 overran)')


if __name__ == '__main__':
    main()
