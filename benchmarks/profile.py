"""Where a sample goes in each process of the main job: py-spy on every node while it runs.

    bash scripts/bench.sh profile [--rate 1000] [--duration 12] [--seconds 6] [--top 12]

Starts the main job's four processes as ``nftsmc run`` does (recorder, observer, controller,
plant, the parameter file of Example 1) at ``--rate``, and once the run is under way samples
each process with ``py-spy record --native`` (100 Hz, ``--seconds``) at once: Python frames
and the native ones below them (rclpy's executor, Fast DDS), whose time is most of a loop
node's.  py-spy runs at SCHED_FIFO above the loop nodes where permitted, so it samples them
at any moment, not only when they let it run.  Prints, per process, its CPU share over
those seconds and the ``--top`` functions by the share of its busy samples spent in them and
below (inclusive) and in them alone (self), so the next person can see where a sample goes
(a thread waiting for work is not sampled).  Figures for docs/benchmarks.md.
"""
import collections
import os
import shutil
import subprocess
import sys
import tempfile
import time

from nftsmc_bringup.api import CliError
from nftsmc_bringup.api.loop import LoopProcesses
from nftsmc_bringup.api.scenario import resolve_params, write_node_params

from .common import (add_duration, add_rate, bench_environment, machine, parser, positive_int,
                     run)

NODES = ('plant', 'observer', 'controller', 'recorder')
SAMPLE_RATE = 100         # py-spy samples a second


def main(argv=None):
    cmd = parser('profile', "py-spy's top frames of each node of the main job")
    add_rate(cmd)
    add_duration(cmd, 12.0, 'seconds of the run')
    cmd.add_argument('--seconds', type=positive_int, default=6,
                     help='seconds each node is sampled, from 2 s into the run (default 6)')
    cmd.add_argument('--top', type=positive_int, default=12, help='frames shown per node')
    run(cmd, _profile, argv)


def _profile(args):
    # the venv's, beside this Python, else one on PATH
    spy = shutil.which('py-spy', path=os.pathsep.join((os.path.dirname(sys.executable),
                                                       os.environ.get('PATH', ''))))
    if spy is None:
        raise CliError('py-spy is not installed (it is in requirements.txt: '
                       'scripts/bootstrap.sh installs it)')
    if args.seconds + 2.0 > args.duration:
        raise CliError(f'--seconds {args.seconds:g} needs a --duration of at least '
                       f'{args.seconds + 2.0:g}')
    env = bench_environment()
    work = tempfile.mkdtemp(prefix='nftsmc-profile-')
    values = resolve_params(1, None, None, None, args.rate, [
        f'duration={args.duration}', 'wait_for_subscribers=3'])
    params = write_node_params(values, os.path.join(work, 'params.yaml'))
    loop = LoopProcesses(env, work, params)
    print(machine())
    print(f'main job at {args.rate:g} Hz, each node sampled {args.seconds:g} s at '
          f'{SAMPLE_RATE} Hz by py-spy ({work})')
    try:
        loop.start('recorder', '-p', f'output:={os.path.join(work, "bag")}')
        loop.start_loop()
        time.sleep(2.0)                      # past the run's start
        cpu_before = loop.cpu_seconds()
        seconds = args.seconds
        spies = {name: subprocess.Popen(
            [spy, 'record', '--native', '--format', 'raw', '--rate', str(SAMPLE_RATE),
             '--duration', str(seconds), '--pid', str(loop.process(name).pid),
             '--output', os.path.join(work, f'{name}.txt')],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            preexec_fn=_above_the_loop) for name in NODES}
        errors = {name: spy_process.communicate(timeout=args.seconds + 60)[1]
                  for name, spy_process in spies.items()}
        cpu_after = loop.cpu_seconds()
    finally:
        loop.stop()
    for name in NODES:
        path = os.path.join(work, f'{name}.txt')
        if not os.path.exists(path):
            print(f'\n{name}: py-spy recorded nothing: {errors[name].strip()[-300:]}')
            continue
        share = (cpu_after[name] - cpu_before[name]) / args.seconds
        print(f'\n{name}: {share:.0%} of one core')
        print(table(read_collapsed(path), args.top))
    return 0


def _above_the_loop():
    """In py-spy's process: SCHED_FIFO above the loop nodes' 50, where permitted."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(60))
    except PermissionError:
        pass


def read_collapsed(path):
    """[(frames root first, count)] of a py-spy ``--format raw`` (collapsed stacks) file."""
    stacks = []
    with open(path) as stream:
        for line in stream:
            line = line.rstrip('\n')
            if not line:
                continue
            stack, _, count = line.rpartition(' ')
            stacks.append((stack.split(';'), int(count)))
    return stacks


IDLE = ('pthread_cond_timedwait', 'pthread_cond_wait', 'epoll_wait', 'poll', 'select',
        'futex_wait', 'sem_timedwait', 'nanosleep', 'clock_nanosleep')


def table(stacks, top):
    """The ``top`` frames by self share of the busy samples (those not waiting), with their
    inclusive share, as text; native frames without a symbol count as their library."""
    inclusive, alone = collections.Counter(), collections.Counter()
    idle = busy = 0
    for frames, count in stacks:
        names = [_short(frame) for frame in frames]
        if any(name.split(' (')[0] in IDLE for name in names[-3:]):   # in a wait, or below
            idle += count
            continue
        busy += count
        for name in set(names):
            inclusive[name] += count
        alone[names[-1]] += count
    total = busy or 1
    rows = [f'  busy {busy / max(busy + idle, 1):.0%} of the samples (the rest wait for work)',
            f'  {"self":>6} {"incl":>6}  frame']
    for name, count in sorted(alone.items(), key=lambda item: (-item[1], item[0]))[:top]:
        rows.append(f'  {count / total:6.1%} {inclusive[name] / total:6.1%}  {name}')
    return '\n'.join(rows)


def _short(frame):
    """``function (file.py:line)`` -> ``function (file.py)``: one row per function; a native
    frame without a symbol (``0x7f.. (libx.so)``) -> ``[libx.so]``."""
    function, _, where = frame.partition(' (')
    place = os.path.basename(where.split(':')[0].rstrip(')')) if where else ''
    if function.startswith('0x'):
        return f'[{place}]'
    return f'{function} ({place})' if place else function


if __name__ == '__main__':
    main()
