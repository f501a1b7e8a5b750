"""A long realtime run: the RSS of each node every 10 s and the samples per minute.

    bash scripts/bench.sh soak [--minutes M] [--rate HZ]
"""
import tempfile
import time

from nftsmc_bringup.api.arguments import positive

from .common import add_rate, bench_environment, parser, run
from .loop import loop_run


def main(argv=None):
    cmd = parser('soak', 'a long realtime run: memory and rate drift')
    cmd.add_argument('--minutes', type=positive(float), default=10.0)
    add_rate(cmd)
    run(cmd, _bench_soak, argv)


# --- the benchmark --------------------------------------------------------------------
def _rss_mib(pid):
    try:
        with open(f'/proc/{pid}/status') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def _bench_soak(args):
    """A realtime run of ``minutes`` at ``rate``: RSS of each node every 10 s, the plant's
    samples per minute (rate drift) and its latency summary."""
    env = bench_environment()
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
        timing, cpu, _, _ = loop_run(args.rate, args.minutes * 60.0, 'realtime', env, work,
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
    main()
