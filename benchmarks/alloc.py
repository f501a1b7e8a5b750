"""What a new message per sample costs against one reused.

    bash scripts/bench.sh alloc [--messages N] [--repeats N]

Each way fills a stamped loop message (TwistStamped, as the estimate and the controller_state)
and publishes it on a publisher of the loop's QoS, in this one process, with no subscriber:
CPU time per message, the ways interleaved and repeated so that a busy machine shows as
spread rather than as a difference.  The nodes reuse one message per topic
(``interface.pack(..., into=msg)``).
"""
import statistics
import time

import rclpy
from rclpy.node import Node

from nftsmc_bringup.api import CliError
from nftsmc_ros import interface, qos
from nftsmc_ros.node_main import limit_discovery

from .common import parser, run

WAYS = ('new message + publish', 'reused message + publish', 'new message only',
        'publish only')


def main(argv=None):
    cmd = parser('alloc', 'CPU per published message: new message or one reused')
    cmd.add_argument('--messages', type=int, default=20000,
                     help='messages per way and repeat (default 20000)')
    cmd.add_argument('--repeats', type=int, default=3, help='repeats of all ways (default 3)')
    run(cmd, _bench_alloc, argv)


def _bench_alloc(args):
    if args.messages < 1 or args.repeats < 1:
        raise CliError('--messages and --repeats must be at least 1')
    per_way = measure(args.messages, args.repeats)
    print(f'CPU µs per message, {args.messages} messages x {args.repeats} repeats '
          '(median, min-max):')
    for way in WAYS:
        values = per_way[way]
        print(f'  {way:26s} {statistics.median(values):6.1f}  '
              f'({min(values):.1f}-{max(values):.1f})')
    saved = (statistics.median(per_way[WAYS[0]]) - statistics.median(per_way[WAYS[1]]))
    print(f'reusing saves {saved:.1f} µs per message '
          f'({saved / statistics.median(per_way[WAYS[0]]):.0%} of new + publish)')
    return 0


def measure(messages, repeats):
    """{way: [CPU µs per message, one per repeat]}."""
    limit_discovery()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('bench_alloc', context=context)
    try:
        publisher = node.create_publisher(interface.TwistStamped, 'bench_alloc',
                                          qos.loop_qos('realtime', publisher=True))
        values = (0.1, 0.2, 0.3, 0.4, 0.5, 6.0)
        reused = interface.TwistStamped()
        ways = {
            WAYS[0]: lambda k: publisher.publish(interface.pack(interface.CONTROLLER_STATE, k,
                                                                values)),
            WAYS[1]: lambda k: publisher.publish(interface.pack(interface.CONTROLLER_STATE, k,
                                                                values, reused)),
            WAYS[2]: lambda k: interface.pack(interface.CONTROLLER_STATE, k, values),
            WAYS[3]: lambda k: publisher.publish(reused),
        }
        per_way = {way: [] for way in ways}
        for _ in range(repeats):
            for way, once in ways.items():
                start = time.process_time()
                for k in range(messages):
                    once(k)
                per_way[way].append((time.process_time() - start) / messages * 1e6)
        return per_way
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    main()
