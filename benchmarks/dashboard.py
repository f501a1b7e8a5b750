"""What the dashboard costs the loop: the loop alone, then with the dashboard and a page.

    bash scripts/bench.sh dashboard [--rate 1000] [--duration 10] [--repeats 1] [--niceness N]

Each run is the three nodes in realtime (``benchmarks.loop.loop_run``: timed by the plant
itself): first alone, then with the dashboard process and one websocket client in this
process that consumes every push, as an open page does (it reads the same messages; the
drawing is the browser's, on the page's own machine).  Prints state-to-command latency
p50/p99, the late fraction and CPU per process for both, and the pushes and rows per second
the client got.  Figures for docs/benchmarks.md, not a test.
"""
import asyncio
import json
import tempfile
import threading
import time

import aiohttp

from nftsmc_bringup.api.loop import LoopProcesses

from .common import (add_duration, add_rate, bench_environment, machine, parser, positive_int,
                     run)
from .loop import loop_run


def main(argv=None):
    cmd = parser('dashboard', "the loop's timing and CPU with and without the dashboard")
    add_rate(cmd)
    add_duration(cmd, 10.0, 'seconds of each realtime run')
    cmd.add_argument('--repeats', type=positive_int, default=1,
                     help='runs of each kind, alternating (default 1)')
    cmd.add_argument('--niceness', type=int, default=None,
                     help="the dashboard's niceness (default: the dashboard's default)")
    run(cmd, _bench, argv)


class PageClient:
    """A websocket client of the dashboard in a thread of its own: counts what it gets."""

    def __init__(self, url):
        self.url = url.rstrip('/') + '/ws'
        self.origin = url.rstrip('/')
        self.pushes = self.rows = 0
        self.first = self.last = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._read()), daemon=True)
        self._thread.start()

    async def _read(self):
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(self.url, headers={'Origin': self.origin}) as ws:
                while not self._stop.is_set():
                    try:
                        message = await ws.receive(timeout=0.2)
                    except asyncio.TimeoutError:
                        continue
                    if message.type != aiohttp.WSMsgType.TEXT:
                        break
                    document = json.loads(message.data)
                    if document['type'] == 'samples' and document['rows']:
                        now = time.monotonic()
                        self.pushes += 1
                        self.rows += len(document['rows'])
                        self.first = self.first or now
                        self.last = now

    def reset(self):
        self.pushes = self.rows = 0
        self.first = self.last = None

    def rates(self):
        span = (self.last - self.first) if self.first and self.last else 0.0
        return (self.pushes - 1) / span if span else 0.0, self.rows / span if span else 0.0

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


def _with_dashboard(args, env, work, index):
    dashboard = LoopProcesses(env, work, prefix=f'{index}_')
    dashboard.start('dashboard', args=['--port', '0'] + (
        ['--niceness', str(args.niceness)] if args.niceness is not None else []))
    client = None
    try:
        client = PageClient(dashboard.wait_for_line(
            'dashboard', r'dashboard: (http://\S+)').group(1))
        started = {}

        def on_poll(processes):
            if not started and 'plant' in processes and client.pushes:
                started['cpu'] = dashboard.cpu_seconds()['dashboard']
                client.reset()           # count over the run, not its start
        timing, cpu, _, _ = loop_run(args.rate, args.duration, 'realtime', env, work,
                                     on_poll=on_poll)
        if started:
            cpu['dashboard'] = (dashboard.cpu_seconds()['dashboard'] or 0.0) - started['cpu']
        pushes, rows = client.rates()
        return timing, cpu, pushes, rows
    finally:
        if client is not None:
            client.close()
        dashboard.stop(5.0)


def _row(label, timing, cpu, duration, pushes=None, rows=None):
    if 'latency_p99_ms' not in timing:
        return f'| {label} | no timing: see the plant log | | | |'
    shares = ', '.join(f'{name} {seconds / duration:.0%}' for name, seconds in sorted(cpu.items()))
    page = f'{pushes:.1f} / {rows:.0f}' if pushes is not None else '-'
    return (f'| {label} | {timing["latency_p50_ms"]:.3f} / {timing["latency_p99_ms"]:.3f} | '
            f'{timing["late_fraction"]:.2%} | {shares} | {page} |')


def _bench(args):
    env = bench_environment()
    lines = [f'Loop at {args.rate:g} Hz realtime, {args.duration:g} s a run, three processes; '
             f'{machine()}', '',
             '| run | latency p50 / p99 ms | late | CPU of one core | pushes / rows per s |',
             '|---|---|---:|---|---|']
    with tempfile.TemporaryDirectory() as work:
        for index in range(args.repeats):
            timing, cpu, _, _ = loop_run(args.rate, args.duration, 'realtime', env, work)
            lines.append(_row('loop alone', timing, cpu, args.duration))
            timing, cpu, pushes, rows = _with_dashboard(args, env, work, index)
            lines.append(_row('loop + dashboard + 1 page', timing, cpu, args.duration,
                              pushes, rows))
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    main()
