"""What a Foxglove client costs the main job, and what it gets.

    bash scripts/bench.sh foxglove [--rate HZ] [--duration S] [--runs N] [--sets N]

Runs ``nftsmc run --foxglove --foxglove-port 0`` (recorder, plant, observer, controller and
the bridge as processes, Example 1) with one Foxglove WebSocket client (:class:`Probe`: the
protocol's own client, ``@foxglove/ws-protocol`` under Node.js,
tests/foxglove_bridge/client) subscribed to every channel, and prints per run: the share of
the bag's ``state`` samples (between the first and the last the client got) that reached the
client, decoded; the plant's unanswered share; the bridge's CPU share of one core over the
run (``nftsmc run``'s own figure) and the client's (it decodes every message, as the app
would); and the round trip of ``--sets`` parameter sets of ``/controller.kappa`` (client ->
node -> client) p50 / p95. Figures for docs/benchmarks.md, not a test.
"""
import json
import os
import queue
import re
import shutil
import subprocess
import tempfile
import threading
import time

from nftsmc_bringup.api.loop import REALTIME_RATE_HZ
from nftsmc_bringup.api.processes import cpu_seconds, executable_argv
from nftsmc_recorder.bag import open_bag
from nftsmc_ros import interface

from .common import add_duration, add_rate, bench_environment, machine, parser, positive_int, run
from .starts import start_figures

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLIENT_DIR = os.path.join(ROOT, 'tests', 'foxglove_bridge', 'client')
WAIT = 20.0               # s: the longest an event may take on a loaded host
STATE = '/' + interface.STATE        # the channel's name: the topic's full name


class ProbeError(RuntimeError):
    pass


class Probe:
    """tests/foxglove_bridge/client/probe.mjs connected to ``url``: :meth:`send` a command, and
    :meth:`wait` for an event it prints (each a dict; see probe.mjs)."""

    def __init__(self, url):
        node = shutil.which('node')
        if node is None or not os.path.isdir(os.path.join(CLIENT_DIR, 'node_modules')):
            raise ProbeError('the Foxglove client needs Node.js and tests/foxglove_bridge/client/'
                             'node_modules (npm ci there: scripts/test.sh does)')
        self.process = subprocess.Popen([node, 'probe.mjs', url], cwd=CLIENT_DIR,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True, bufsize=1)
        self.events = queue.Queue()
        self.seen = []            # every event so far, in order
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.cpu = []             # (monotonic s, CPU s of the client) twice a second
        threading.Thread(target=self._read_cpu, daemon=True).start()

    def _read_cpu(self):
        while self.process.poll() is None:
            seconds = cpu_seconds(self.process.pid)
            if seconds is not None:
                self.cpu.append((time.monotonic(), seconds))
            time.sleep(0.5)

    def cpu_share(self, since=0.0):
        """The client's CPU share of one core from monotonic time ``since`` on."""
        kept = [reading for reading in self.cpu if reading[0] >= since]
        if len(kept) < 2:
            return float('nan')
        (t0, c0), (t1, c1) = kept[0], kept[-1]
        return (c1 - c0) / (t1 - t0)

    def _read(self):
        for line in self.process.stdout:
            try:
                self.events.put(json.loads(line))
            except ValueError:
                self.events.put({'event': 'unreadable', 'line': line[:200]})
        self.events.put({'event': 'exit'})

    def send(self, op, **fields):
        self.process.stdin.write(json.dumps({'op': op, **fields}) + '\n')
        self.process.stdin.flush()

    def wait(self, predicate, timeout=WAIT, what='an event'):
        """The first event, from the ones seen so far on, for which ``predicate`` holds."""
        for event in self.seen:
            if predicate(event):
                return event
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            try:
                event = self.events.get(timeout=max(left, 0.0))
            except queue.Empty:
                last = [e['event'] for e in self.seen[-5:]]
                raise ProbeError(f'no {what} within {timeout:g} s (the last events: '
                                 f'{", ".join(last) or "none"})') from None
            self.seen.append(event)
            if predicate(event):
                return event
            if event['event'] == 'exit':
                raise ProbeError(f'the client ended before {what}: '
                                 f'{self.process.stderr.read().strip()}')

    def take(self, predicate):
        """Forget the events seen so far for which ``predicate`` holds (so a later
        :meth:`wait` finds the next one)."""
        self.seen = [event for event in self.seen if not predicate(event)]

    def close(self):
        if self.process.poll() is None:
            try:
                self.process.stdin.close()
                self.process.wait(5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.process.kill()
                self.process.wait()


def bag_stamps(bag, topic=STATE):
    """The header stamps (ns) of ``topic``'s messages in ``bag``."""
    reader = open_bag(bag)
    try:
        connections = [c for c in reader.connections if c.topic == topic]
        return [interface.decode(raw)[0]
                for _, _, raw in reader.messages(connections=connections)]
    finally:
        reader.close()


def main(argv=None):
    cmd = parser('foxglove', 'the main job with a Foxglove client subscribed to every channel')
    add_rate(cmd, default=REALTIME_RATE_HZ)
    add_duration(cmd, 20.0, 'seconds of each run')
    cmd.add_argument('--runs', type=positive_int, default=3, help='runs (default 3)')
    cmd.add_argument('--sets', type=positive_int, default=50,
                     help='parameter sets timed in each run (default 50)')
    run(cmd, _bench, argv)


def _percentile(values, share):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(share * len(ordered)))] if ordered else float('nan')


def _one_run(args, env, out):
    nftsmc = executable_argv('nftsmc_bringup', 'nftsmc')
    job = subprocess.Popen([*nftsmc, 'run', '--foxglove', '--foxglove-port', '0', '--out', out,
                            '--rate', f'{args.rate:g}', '--duration', f'{args.duration:g}'],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe, lines, trips = None, [], []
    try:
        for line in job.stdout:
            lines.append(line)
            found = re.search(r'foxglove: (ws://\S+)', line)
            if found:
                break
        else:
            raise ProbeError('nftsmc run printed no foxglove URL: ' + ''.join(lines[-5:]))
        threading.Thread(target=lambda: lines.extend(job.stdout), daemon=True).start()
        probe = Probe(found.group(1))
        probe.send('subscribe', stamps=[STATE])
        probe.wait(lambda e: e['event'] == 'subscribed' and e['topic'] == STATE)
        probe.wait(lambda e: e['event'] == 'advertiseService', what='the services')
        subscribed = time.monotonic()
        for i in range(args.sets):    # kappa between 1.0 and 1.5: within its range
            request_id = f'kappa-{i}'
            sent = time.monotonic()
            probe.send('set', id=request_id, parameters=[
                {'name': '/controller.kappa', 'value': 1.0 + 0.5 * (i % 2),
                 'type': 'float64'}])
            probe.wait(lambda e: e['event'] == 'parameterValues' and e['id'] == request_id)
            trips.append(time.monotonic() - sent)
            time.sleep(0.05)
        report = probe.wait(lambda e: e['event'] == 'report',
                            timeout=args.duration + 120, what='the end of the run')
    finally:
        job.wait()
        if probe is not None:
            probe.close()
    with open(os.path.join(out, 'metrics.json')) as stream:
        document = json.load(stream)
    got = sorted({int(s) for s in report['topics'][STATE]['stamps']})
    recorded = [s for s in bag_stamps(os.path.join(out, 'bag')) if got and got[0] <= s <= got[-1]]
    reached = len(set(recorded) & set(got)) / len(recorded) if recorded else float('nan')
    return {'reached': reached, 'client_cpu': probe.cpu_share(subscribed),
            'failures': sum(t['failures'] for t in report['topics'].values()),
            'unanswered': start_figures(document)['unanswered'],
            'bridge_cpu': document['cpu']['foxglove']['share_of_one_core_during_run'],
            'trip_p50': _percentile(trips, 0.5), 'trip_p95': _percentile(trips, 0.95)}


def _bench(args):
    env = bench_environment()
    print(f'nftsmc run --foxglove --foxglove-port 0 --rate {args.rate:g} '
          f'--duration {args.duration:g} (Example 1, realtime), one client subscribed to '
          f'every channel. {machine()}.\n')
    print('| run | state samples that reached the client | undecodable | unanswered '
          '| bridge CPU of one core | client CPU | set round trip p50 / p95 ms |')
    print('|---:|---:|---:|---:|---:|---:|---:|')
    with tempfile.TemporaryDirectory() as work:
        for i in range(1, args.runs + 1):
            f = _one_run(args, env, os.path.join(work, f'run-{i}'))
            print(f'| {i} | {f["reached"]:.2%} | {f["failures"]} | {f["unanswered"]:.2%} | '
                  f'{f["bridge_cpu"]:.1%} | {f["client_cpu"]:.1%} | {1e3 * f["trip_p50"]:.1f} / '
                  f'{1e3 * f["trip_p95"]:.1f} |', flush=True)
    return 0


if __name__ == '__main__':
    main()
