"""Turn the loop's stamped messages into a :class:`~nftsmc_core.sim.Trace`, and time the loop.

Samples are identified by the stamp of the state they come from; every other
topic is joined to the state of the same stamp.  A sample whose estimate,
diagnostics or disturbance is missing gets NaN there, never a neighbour's value.
"""
import numpy as np

from nftsmc_core.sim import SIGNALS, Trace
from nftsmc_ros.interface import FIELDS

__all__ = ['trace_from_records', 'loop_timing']



def trace_from_records(records, params, meta=None):
    """Build a Trace from ``records[topic] = [(stamp_ns, received_ns, values), ...]``.

    ``values`` are in the order of :data:`nftsmc_ros.interface.FIELDS`.

    ``params`` gives λ (for ṡ = w - λ s) and the mode: in lockstep t is the
    stamp (sim time from 0), in realtime the time since the plant's run start.
    """
    states = records.get('state', [])
    if not states:
        raise ValueError('no state samples')
    stamps = np.array(sorted({stamp for stamp, _, _ in states}), dtype=np.int64)
    index = {stamp: i for i, stamp in enumerate(stamps)}
    columns = {}
    for topic, (_, names) in FIELDS.items():
        table = np.full((stamps.size, len(names)), np.nan)
        for stamp, _, values in records.get(topic, []):
            i = index.get(stamp)
            if i is not None:
                table[i] = values
        for j, name in enumerate(names):
            if name:
                columns[name] = table[:, j]
    flags = columns.pop('flags')
    columns['s_dot'] = columns['w'] - params['lambda'] * columns['s']
    known = np.isfinite(flags)
    flag_bits = np.where(known, flags, 0).astype(int)
    columns['saturated'] = np.where(known, (flag_bits & 1) != 0, np.nan)
    columns['held'] = np.where(known, (flag_bits & 2) != 0, np.nan)
    t = (stamps - _run_start(records, stamps, params)) / 1e9
    return Trace(t, {name: columns[name] for name in SIGNALS}, dict(meta or {}))


def _run_start(records, stamps, params):
    """Stamp of the plant's t = 0: sim time 0 in lockstep; in realtime the plant's own
    model time (disturbance.z) says it, even if a late recorder missed the first samples."""
    if params['mode'] == 'lockstep':
        return 0
    starts = [stamp - round(values[2] * 1e9) for stamp, _, values in
              records.get('disturbance', []) if np.isfinite(values[2])]
    return int(np.median(starts)) if starts else int(stamps[0])


def loop_timing(records, rate_hz):
    """Loop statistics from receive times: period jitter, state-to-command latency, misses.

    Latency is the diagnostics' arrival (where the records were taken) minus the
    stamp of its state sample; a command is late if it arrived after the next
    state's stamp.  All times in milliseconds.
    """
    states = sorted(records.get('state', []))
    stamps = np.array([stamp for stamp, _, _ in states], dtype=np.int64)
    result = {'samples': int(stamps.size), 'nominal_period_ms': 1e3 / rate_hz}
    if stamps.size < 2:
        return result
    periods = np.diff(stamps) / 1e6
    result.update(period_mean_ms=float(periods.mean()), period_std_ms=float(periods.std()),
                  period_max_ms=float(periods.max()))
    arrival = {stamp: received for stamp, received, _ in records.get('diagnostics', [])}
    latencies, late = [], 0
    next_stamp = dict(zip(stamps[:-1], stamps[1:]))
    for stamp in stamps:
        received = arrival.get(stamp)
        if received is None:
            continue
        latencies.append((received - stamp) / 1e6)
        if stamp in next_stamp and received > next_stamp[stamp]:
            late += 1
    result['commands'] = len(latencies)
    result['missing_commands'] = int(stamps.size - len(latencies))
    if latencies:
        latency = np.array(latencies)
        result.update(latency_p50_ms=float(np.percentile(latency, 50)),
                      latency_p99_ms=float(np.percentile(latency, 99)),
                      latency_max_ms=float(latency.max()),
                      late_commands=late, late_fraction=late / stamps.size)
    return result
