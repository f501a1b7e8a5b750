"""The loop's timing against the floor rclpy sets on this machine.

    bash scripts/bench.sh loop [--rates 250 500 1000] [--duration 10]

In one run of ``loop``: (1) the floor, a bare rclpy ping-pong between two processes at
1 kHz with the loop's QoS, message type, executor and niceness, timed as the plant times
the loop (:mod:`.pingpong`); (2) the three nodes in realtime at each rate, timed by the
plant itself (``timing_stats``): period jitter, state-to-command latency, commands that
came after the next state, CPU per node; (3) at 1 kHz with the recorder, and the variants
rclpy offers (composed mode, best-effort, keep-last 1, SingleThreadedExecutor); (4)
lockstep throughput at 1 kHz, three processes and composed.  Every figure is also given
as a ratio to the floor's.  Figures for docs/benchmarks.md, not a test.
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

from nftsmc_bringup.api.arguments import positive
from nftsmc_bringup.api.loop import LoopProcesses
from nftsmc_bringup.api.scenario import resolve_params, write_node_params

from .common import add_duration, bench_environment, parser, run


def main(argv=None):
    cmd = parser('loop', 'loop timing against an rclpy ping-pong floor')
    cmd.add_argument('--rates', type=positive(float), nargs='+',
                     default=[250.0, 500.0, 1000.0])
    add_duration(cmd, 10.0, 'seconds of each realtime run and of the ping-pong')
    run(cmd, _bench_loop, argv)


def _floor(duration, env, raw=False):
    """The ping's timing summary (PlantTiming: the plant's own figures) and CPU per side."""
    me = [sys.executable, '-m', 'benchmarks.pingpong']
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


def loop_run(rate, duration, mode, env, work, on_poll=None, composed=False, overrides=(),
              recorder=False):
    """One run of the three nodes; the plant's timing summary, CPU per node, wall time.

    ``composed``: the three in one process (its CPU is reported as ``loop``).
    ``recorder``: the recorder too, started first as in the main job, into ``work``.
    ``on_poll(processes)`` is called about every 10 ms while the run lasts."""
    values = resolve_params(1, None, None, None, rate, [
        f'mode={mode}', f'duration={duration}', 'timing_stats=true', *overrides])
    name = f'{mode}{rate:g}{"_composed" if composed else ""}'
    params = write_node_params(values, os.path.join(work, f'{name}.yaml'))
    loop = LoopProcesses(env, work, params, composed, prefix=f'{name}_')
    if recorder:
        loop.start('recorder', '-p', f'output:={os.path.join(work, name + "_bag")}')
    loop.start_loop()
    plant_name = 'loop' if composed else 'plant'    # the process the plant runs in
    baseline = loop.cpu_seconds()                   # from the run's start
    deadline = time.monotonic() + duration * (1 if mode == 'realtime' else 20) + 60
    while plant_name not in loop.ended() and time.monotonic() < deadline:
        if on_poll is not None:
            on_poll(dict(loop.started))
        time.sleep(0.01)
    cpu = {n: (seconds or 0.0) - (baseline.get(n) or 0.0)
           for n, seconds in loop.cpu_seconds().items()}
    loop.stop()
    text = loop.log(plant_name)
    found = re.search(r'timing at the plant: (\{.*\})', text)
    timing = json.loads(found.group(1)) if found else {}
    stamps = [float(m) for m in re.findall(
        r'\[(\d+\.\d+)\] \[plant\]: (?:\d+ state subscribers, loop closed: run starts|lockstep run of)', text)]
    return timing, cpu, stamps, text


# What rclpy offers, tried at 1 kHz against the default (three processes, best-effort
# inputs, keep-last 10, EventsExecutor, SCHED_FIFO 50): (label, parameters, executor, composed)
VARIANTS = (('SCHED_FIFO off', ('thread_priority=0',), 'events', False),
            ('composed', (), 'events', True),
            ('reliable', ('reliability=reliable',), 'events', False),
            ('qos_depth 1', ('qos_depth=1',), 'events', False),
            ('SingleThreadedExecutor', (), 'single', False),
            ('composed reliable', ('reliability=reliable',), 'events', True))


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
GOALS = {'p99 / floor': 2.0, 'p99 / floor, with the recorder': 2.0,
         'late': 0.01, 'late, with the recorder': 0.01, 'loop nodes, cores': 1.0,
         'recorder, cores': 0.25, 'controller per sample, observer frozen / quiet': 1.1}


def _freeze_observer(duration, seconds=2.0):
    """An on_poll that SIGSTOPs the observer for ``seconds`` in the middle of the run (its
    first poll is at the run's start)."""
    state = {'stopped': False, 'done': False, 'start': None}

    def poll(processes):
        if state['start'] is None:
            state['start'] = time.monotonic()
        elapsed = time.monotonic() - state['start']
        observer = processes.get('observer')
        if observer is None or state['done']:
            return
        if not state['stopped'] and elapsed >= (duration - seconds) / 2:
            os.kill(observer.pid, signal.SIGSTOP)
            state['stopped'] = True
        elif state['stopped'] and elapsed >= (duration + seconds) / 2:
            os.kill(observer.pid, signal.SIGCONT)
            state['done'] = True
    return poll


def _goals(floor, floor_raw, rows, duration):
    """The goal lines: each 1 kHz figure against its goal, met or not; the p99 also against
    the floor of serialized bytes, and with the recorder running."""
    if '1000 Hz' not in rows or 'latency_p99_ms' not in rows['1000 Hz'][0]:
        return ['Goals: no 1 kHz run with timing.']
    timing, cpu = rows['1000 Hz']
    recorder = rows.get('1000 Hz + recorder', ({}, {}))[1].get('recorder')
    with_recorder = rows.get('1000 Hz + recorder', ({}, {}))[0]
    frozen = rows.get('1000 Hz, observer frozen 2 s')
    found = {'p99 / floor': timing['latency_p99_ms'] / floor['latency_p99_ms'],
             'controller per sample, observer frozen / quiet':
                 float('nan') if frozen is None or not frozen[0].get('answered') else
                 (frozen[1]['controller'] / frozen[0]['answered'])
                 / (cpu['controller'] / timing['answered']),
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
    env = bench_environment()
    with tempfile.TemporaryDirectory() as work:
        floor = _floor(args.duration, env)
        floor_raw = _floor(args.duration, env, raw=True)
        rows = []
        for rate in args.rates:
            timing, cpu, _, _ = loop_run(rate, args.duration, 'realtime', env, work)
            rows.append((f'{rate:g} Hz', timing, cpu))
        timing, cpu, _, _ = loop_run(1000.0, args.duration, 'realtime', env, work,
                                      recorder=True)
        rows.append(('1000 Hz + recorder', timing, cpu))
        timing, cpu, _, _ = loop_run(1000.0, args.duration, 'realtime', env, work,
                                      on_poll=_freeze_observer(args.duration))
        rows.append(('1000 Hz, observer frozen 2 s', timing, cpu))
        for label, overrides, executor, composed in VARIANTS:
            timing, cpu, _, _ = loop_run(1000.0, args.duration, 'realtime',
                                          dict(env, NFTSMC_EXECUTOR=executor), work,
                                          composed=composed, overrides=overrides)
            rows.append((f'1000 Hz {label}', timing, cpu))
        lockstep = [(label, *loop_run(1000.0, args.duration, 'lockstep', env, work,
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


if __name__ == '__main__':
    main()
