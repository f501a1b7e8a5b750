"""``nftsmc bench-loop``: the loop's timing against the floor rclpy sets on this machine.

    nftsmc bench-loop [--rates 250 500 1000] [--duration 10]

In one run: (1) the floor, a bare rclpy ping-pong between two processes at 1 kHz
with the loop's QoS, message type, executor and niceness, timed as the plant times
the loop; (2) the three nodes in realtime at each rate, timed by the plant itself
(``timing_stats``): period jitter, state-to-command latency, commands that came
after the next state, CPU per node; (3) at 1 kHz the variants rclpy offers (composed
mode, best-effort, keep-last 1, SingleThreadedExecutor); (4) lockstep throughput at
1 kHz, three processes and composed.  Every figure is also given as a ratio to the
floor's.  A benchmark: figures for docs/, not a test.
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

__all__ = ['add_parser']

PING, PONG = 'nftsmc_ping', 'nftsmc_pong'


def add_parser(commands):
    cmd = commands.add_parser('bench-soak', help='a long realtime run: memory and rate drift')
    cmd.add_argument('--minutes', type=float, default=10.0)
    cmd.add_argument('--rate', type=float, default=1000.0)
    cmd.set_defaults(run=_bench_soak)
    cmd = commands.add_parser('bench-loop', help='loop timing against an rclpy ping-pong floor')
    cmd.add_argument('--rates', type=float, nargs='+', default=[250.0, 500.0, 1000.0])
    cmd.add_argument('--duration', type=float, default=10.0,
                     help='seconds of each realtime run and of the ping-pong (default 10)')
    cmd.set_defaults(run=_bench_loop)


# --- the two ping-pong processes ------------------------------------------------------
def _pingpong(role, rate_hz, duration, raw=False):
    """One side of the floor; ``raw``: serialized bytes both ways, as the loop nodes send
    and take them (else message objects)."""
    import rclpy
    from rclpy.node import Node
    from nftsmc_ros import interface as io
    from nftsmc_ros.node_main import limit_discovery, make_executor, raise_priority
    limit_discovery()
    rclpy.init()
    node = Node(f'pingpong_{role}')
    qos = io.loop_qos('realtime')
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    if role == 'pong':
        echo = node.create_publisher(io.Vector3Stamped, PONG, qos)
        node.create_subscription(io.Vector3Stamped, PING, echo.publish, qos, raw=raw)
    else:
        from nftsmc_ros.timing import PlantTiming
        out = node.create_publisher(io.Vector3Stamped, PING, qos)
        timing = PlantTiming(rate_hz, int(rate_hz * duration) + 10)   # as the plant times
        count = [0]                        # sent
        message = io.state_message(0, (1.0, 2.0, 3.0))
        clock = node.get_clock()

        def back(msg):
            stamp = io.decode(msg)[0] if raw else io.stamp_ns(msg)
            timing.answered_at(stamp, clock.now().nanoseconds)

        def tick():
            if count[0] < int(rate_hz * duration):
                now = clock.now().nanoseconds
                if raw:
                    out.publish(io.encode(io.STATE, now, (1.0, 2.0, 3.0)))
                else:
                    io.set_stamp(message, now)
                    out.publish(message)
                timing.published(now)
                count[0] += 1
            else:
                stop.append(1)
        node.create_subscription(io.Vector3Stamped, PONG, back, qos, raw=raw)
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


# --- the benchmark --------------------------------------------------------------------
def _env():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 60)
    return env


def _floor(duration, env, raw=False):
    """The ping's timing summary (PlantTiming: the plant's own figures) and CPU per side."""
    me = [sys.executable, '-m', 'nftsmc_bringup.loopbench']
    way = ['raw'] if raw else []
    pong = subprocess.Popen(me + ['pong', '1000', str(duration)] + way, env=env,
                            stdout=subprocess.PIPE, text=True)
    try:
        result = subprocess.run(me + ['ping', '1000', str(duration)] + way, env=env,
                                capture_output=True, text=True, timeout=duration + 60)
    finally:
        pong.send_signal(signal.SIGINT)
        pong_out = pong.communicate(timeout=10)[0]
    floor = json.loads(result.stdout.strip().splitlines()[-1])
    floor['cpu'] = {'ping': floor.pop('cpu_seconds'),
                    'pong': json.loads(pong_out.strip().splitlines()[-1])['cpu_seconds']}
    return floor


def _read(path):
    with open(path) as stream:
        return stream.read()


def _rss_mib(pid):
    try:
        with open(f'/proc/{pid}/status') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def _loop_run(rate, duration, mode, env, work, on_poll=None, composed=False, overrides=(),
              recorder=False):
    """One run of the three nodes; the plant's timing summary, CPU per node, wall time.

    ``composed``: the three in one process (its CPU is reported as ``loop``).
    ``recorder``: the recorder too, started first as in the main job, into ``work``.
    ``on_poll(processes)`` is called about every 10 ms while the run lasts."""
    from .cli import resolve_params
    from .run import (COMPOSED, NODES, RECORDER, cpu_seconds, cpu_used_since, node_command,
                      stop_processes, start_process, write_node_params)
    values = resolve_params(1, None, None, None, rate, [
        f'mode={mode}', f'duration={duration}', 'timing_stats=true', *overrides])
    name = f'{mode}{rate:g}{"_composed" if composed else ""}'
    params = write_node_params(values, os.path.join(work, f'{name}.yaml'))
    logs, processes, streams = {}, {}, []
    for package, executable, node in ((RECORDER,) if recorder else ()) + (
            COMPOSED if composed else NODES):
        logs[node] = os.path.join(work, f'{name}_{node}.log')
        extra = ('-p', f'output:={os.path.join(work, name + "_bag")}') if node == RECORDER[2] \
            else ()
        processes[node], stream = start_process(
            node_command(package, executable, params, extra), env, logs[node])
        streams.append(stream)
    plant_name = 'loop' if composed else 'plant'    # the process the plant runs in
    plant = processes[plant_name]
    baseline = {}
    deadline = time.monotonic() + duration * (1 if mode == 'realtime' else 20) + 60
    ended = None                           # (status, rusage) of the plant, reaped here
    while ended is None and time.monotonic() < deadline:
        if not baseline and 'run starts' in _read(logs[plant_name]):
            baseline = {n: cpu_seconds(p.pid) or 0.0 for n, p in processes.items()}
        pid, status, usage = os.wait4(plant.pid, os.WNOHANG)
        if pid:
            ended = (status, usage)
        elif on_poll is not None:
            on_poll(processes)
        time.sleep(0.01)
    cpu = {n: cpu_used_since(p.pid, baseline.get(n)) or 0.0
           for n, p in processes.items() if n != plant_name}
    if ended is None:
        plant.kill()
        plant.wait()
    else:
        plant.returncode = os.waitstatus_to_exitcode(ended[0])
        cpu[plant_name] = ended[1].ru_utime + ended[1].ru_stime - baseline.get(plant_name, 0.0)
    stop_processes([p for n, p in processes.items() if n != plant_name])
    for stream in streams:
        stream.close()
    text = _read(logs[plant_name])
    found = re.search(r'timing at the plant: (\{.*\})', text)
    timing = json.loads(found.group(1)) if found else {}
    stamps = [float(m) for m in re.findall(
        r'\[(\d+\.\d+)\] \[plant\]: (?:\d+ state subscribers: run starts|lockstep run of)', text)]
    return timing, cpu, stamps, text


# What rclpy offers, tried at 1 kHz against the default (three processes, reliable,
# keep-last 10, EventsExecutor): (label, parameters, executor, composed)
VARIANTS = (('composed', (), 'events', True),
            ('best_effort', ('reliability=best_effort',), 'events', False),
            ('qos_depth 1', ('qos_depth=1',), 'events', False),
            ('SingleThreadedExecutor', (), 'single', False),
            ('composed best_effort', ('reliability=best_effort',), 'events', True))


def _ratio(value, floor):
    return f'{value / floor:.2f}' if floor else 'n/a'


def _timing_row(label, t, floor, cpu, duration):
    """A table row: each figure, then its ratio to the floor's figure of the same run."""
    if 'latency_p99_ms' not in t:
        return f'| {label} | no timing: see the plant log | | | | | | |'
    floor_cpu = sum(floor['cpu'].values()) / len(floor['cpu']) / duration
    shares = {n: seconds / duration for n, seconds in cpu.items()}
    return (f'| {label} | {t["period_mean_ms"]:.3f} ± {t["period_std_ms"]:.3f} '
            f'({t["period_max_ms"]:.1f}) | {_ratio(t["period_std_ms"], floor["period_std_ms"])} '
            f'| {t["latency_p50_ms"]:.3f} / {t["latency_p99_ms"]:.3f} / {t["latency_max_ms"]:.1f} '
            f'| ' + ' / '.join(_ratio(t[f'latency_{q}_ms'], floor[f'latency_{q}_ms'])
                               for q in ('p50', 'p99', 'max'))
            + f' | {t["late_fraction"]:.2%} ({_ratio(t["late_fraction"], floor["late_fraction"])})'
            f' | {t["unanswered_fraction"]:.2%} | '
            + ', '.join(f'{n} {share:.0%} ({_ratio(share, floor_cpu)})'
                        for n, share in sorted(shares.items())) + ' |')


# at 1 kHz, three processes (docs/benchmarks.md)
GOALS = {'p99 / floor': 1.5, 'p99 / floor of bytes': 1.5, 'p99 / floor, with the recorder': 1.5,
         'late': 0.01, 'late, with the recorder': 0.01, 'loop nodes, cores': 0.6,
         'recorder, cores': 0.15}


def _goals(floor, floor_raw, rows, duration):
    """The goal lines: each 1 kHz figure against its goal, met or not; the p99 also against
    the floor of serialized bytes, and with the recorder running."""
    if '1000 Hz' not in rows or 'latency_p99_ms' not in rows['1000 Hz'][0]:
        return ['Goals: no 1 kHz run with timing.']
    timing, cpu = rows['1000 Hz']
    recorder = rows.get('1000 Hz + recorder', ({}, {}))[1].get('recorder')
    with_recorder = rows.get('1000 Hz + recorder', ({}, {}))[0]
    found = {'p99 / floor': timing['latency_p99_ms'] / floor['latency_p99_ms'],
             'p99 / floor of bytes': timing['latency_p99_ms'] / floor_raw['latency_p99_ms'],
             'p99 / floor, with the recorder': with_recorder.get(
                 'latency_p99_ms', float('nan')) / floor['latency_p99_ms'],
             'late, with the recorder': with_recorder.get('late_fraction', float('nan')),
             'late': timing['late_fraction'],
             'loop nodes, cores': sum(cpu.values()) / duration,
             'recorder, cores': float('nan') if recorder is None else recorder / duration}
    lines = ['| goal, 1 kHz, three processes | measured | goal | met |', '|---|---:|---:|---|']
    for name, goal in GOALS.items():
        value = found[name]
        if name.startswith('late'):
            shown, limit, met = f'{value:.2%}', f'< {goal:.0%}', value < goal
        else:
            shown, limit, met = f'{value:.2f}', f'≤ {goal:g}', value <= goal
        lines.append(f'| {name} | {shown} | {limit} | {"yes" if met else "no"} |')
    return lines


def _bench_loop(args):
    env = _env()
    with tempfile.TemporaryDirectory() as work:
        floor = _floor(args.duration, env)
        floor_raw = _floor(args.duration, env, raw=True)
        rows = []
        for rate in args.rates:
            timing, cpu, _, _ = _loop_run(rate, args.duration, 'realtime', env, work)
            rows.append((f'{rate:g} Hz', timing, cpu))
        timing, cpu, _, _ = _loop_run(1000.0, args.duration, 'realtime', env, work,
                                      recorder=True)
        rows.append(('1000 Hz + recorder', timing, cpu))
        for label, overrides, executor, composed in VARIANTS:
            timing, cpu, _, _ = _loop_run(1000.0, args.duration, 'realtime',
                                          dict(env, NFTSMC_EXECUTOR=executor), work,
                                          composed=composed, overrides=overrides)
            rows.append((f'1000 Hz {label}', timing, cpu))
        lockstep = [(label, *_loop_run(1000.0, args.duration, 'lockstep', env, work,
                                       composed=composed)[2:])
                    for label, composed in (('processes', False), ('composed', True))]
    lines = [f'Floor: rclpy ping-pong between two processes, 1 kHz, {args.duration:g} s, the '
             "loop's QoS, message type, executor and niceness, timed like the plant times the "
             'loop (an echo is late if it comes after the next ping).', '',
             '| run | period ± std (max) ms | std / floor | latency p50 / p99 / max ms | '
             '/ floor | late (/ floor) | unanswered | CPU of one core (/ floor per process) |',
             '|---|---|---:|---|---|---|---:|---|']
    floor_cpu = {n: seconds for n, seconds in floor['cpu'].items()}
    lines.append(_timing_row('floor (ping-pong)', floor, floor, floor_cpu, args.duration))
    lines.append(_timing_row('floor, serialized bytes', floor_raw, floor,
                             floor_raw['cpu'], args.duration))
    for label, t, cpu in rows:
        lines.append(_timing_row(label, t, floor, cpu, args.duration))
    lines += ['', *_goals(floor, floor_raw, dict((label, (t, cpu)) for label, t, cpu in rows),
                          args.duration), '']
    for label, stamps, text in lockstep:
        steps = re.search(r'lockstep run of .* done \((\d+) steps\)', text)
        if steps and len(stamps) == 2:
            wall = stamps[1] - stamps[0]             # 'run starts' to 'done'
            n = int(steps.group(1))
            lines.append(f'Lockstep, 1 kHz, {args.duration:g} s simulated, {label}: {n} steps '
                         f'in {wall:.2f} s wall = {n / wall:.0f} steps/s, '
                         f'{n / 1000 / wall:.2f}x real time.')
        else:
            lines.append(f'Lockstep, {label}: the run did not complete (see its log).')
    print('\n'.join(lines))
    return 0


def _bench_soak(args):
    """A realtime run of ``minutes`` at ``rate``: RSS of each node every 10 s, the plant's
    samples per minute (rate drift) and its latency summary."""
    env = _env()
    samples = {}                  # node -> [(s since start, RSS MiB)]
    start = time.monotonic()
    last = [0.0]

    def sample(processes):
        now = time.monotonic() - start
        if now - last[0] >= 10.0:
            last[0] = now
            for name, process in processes.items():
                rss = _rss_mib(process.pid)
                if rss is not None:
                    samples.setdefault(name, []).append((now, rss))
    with tempfile.TemporaryDirectory() as work:
        timing, cpu, _, _ = _loop_run(args.rate, args.minutes * 60.0, 'realtime', env, work,
                                      sample)
    lines = [f'Soak: {args.minutes:g} min realtime at {args.rate:g} Hz, Example 1.', '',
             '| node | RSS at 30 s MiB | RSS at the end MiB | growth MiB | CPU |',
             '|---|---:|---:|---:|---:|']
    for name, rows in samples.items():
        settled = [rss for t, rss in rows if t >= 30.0] or [rows[-1][1]]
        lines.append(f'| {name} | {settled[0]:.1f} | {settled[-1]:.1f} | '
                     f'{settled[-1] - settled[0]:+.1f} | '
                     f'{cpu.get(name, float("nan")) / (args.minutes * 60):.0%} |')
    per_minute = timing.get('samples_per_minute', [])
    lines += ['', f'Samples per whole minute: {per_minute} (nominal {args.rate * 60:.0f}).',
              f'Period {timing.get("period_mean_ms", float("nan")):.4f} ± '
              f'{timing.get("period_std_ms", float("nan")):.3f} ms, latency at the plant p50 '
              f'{timing.get("latency_p50_ms", float("nan")):.3f} / p99 '
              f'{timing.get("latency_p99_ms", float("nan")):.3f} / max '
              f'{timing.get("latency_max_ms", float("nan")):.1f} ms, late '
              f'{timing.get("late_fraction", float("nan")):.2%}, unanswered '
              f'{timing.get("unanswered_fraction", float("nan")):.2%}.']
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    _pingpong(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), raw=sys.argv[4:] == ['raw'])
