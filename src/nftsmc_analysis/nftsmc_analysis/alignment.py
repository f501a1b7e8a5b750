"""Turn the loop's stamped messages into a :class:`~nftsmc_core.sim.Trace`, and time the loop.

Samples are identified by the stamp of the state they come from; every other
topic is joined to the state of the same stamp.  A sample whose estimate,
controller_state or disturbance is missing gets NaN there, never a neighbour's value.
"""
import numpy as np
from rclpy.serialization import deserialize_message

from nftsmc_core.sim import SIGNALS, Trace
from nftsmc_ros.interface import FIELDS, REFERENCE_STATE, stamp_ns, unpack

__all__ = ['decode_records', 'trace_from_records', 'timing_series', 'loop_timing',
           'longest_gaps', 'GAP_TOPICS']



def state_stamps(records, topic='state'):
    """The distinct stamps (ns) of ``records[topic]``, in order: one per row of a Trace."""
    return np.array(sorted({stamp for stamp, _, _ in records.get(topic, [])}), dtype=np.int64)


def trace_from_records(records, params, meta=None):
    """Build a Trace from ``records[topic] = [(stamp_ns, received_ns, values), ...]``.

    ``values`` are in the order of :data:`nftsmc_ros.interface.FIELDS`.

    ``params`` gives λ (for ṡ = w - λ s) and ``reference``: a run that tracked none has
    r = 0 without ``reference_state``, one that did NaN where a sample of it is missing.
    t is the time since the plant's run start, as its own model time (``disturbance``)
    tells it: a run the plant paused goes on after the pause at the t it had
    (docs/nodes.md).
    """
    if not records.get('state'):
        raise ValueError('no state samples')
    stamps = state_stamps(records)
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
    if not records.get(REFERENCE_STATE) and params.get('reference', 'none') == 'none':
        for name in ('r', 'r_dot', 'r_ddot'):     # regulation: the controller tracked 0
            columns[name] = np.zeros(stamps.size)
    columns['e1'] = columns['x1'] - columns['r']
    t = (stamps - _run_starts(records, stamps)) / 1e9
    return Trace(t, {name: columns[name] for name in SIGNALS}, dict(meta or {}))


def _run_starts(records, stamps):
    """Per sample, the stamp of the plant's t = 0: its own model time (disturbance.z) says
    it, even if a late recorder missed the first samples; a sample without it takes that of
    the sample before (the first: of the first after); without any, the first stamp."""
    starts = {stamp: stamp - round(values[2] * 1e9) for stamp, _, values in
              records.get('disturbance', []) if np.isfinite(values[2])}
    if not starts:
        return np.full(stamps.size, int(stamps[0]))
    known = np.array([stamp in starts for stamp in stamps])
    where = np.maximum.accumulate(np.where(known, np.arange(stamps.size), -1))
    where[where < 0] = np.argmax(known)
    return np.array([starts[int(stamps[i])] for i in where])


def decode_records(raw):
    """``raw[topic] = [(received_ns, cdr_bytes), ...]`` of the stamped loop topics ->
    ``{topic: [(stamp_ns, received_ns, values), ...]}`` (values in FIELDS order)."""
    decoded = {}
    for topic, (kind, _) in FIELDS.items():
        rows = decoded[topic] = []
        for received, data in raw.get(topic, ()):
            msg = deserialize_message(data, kind)
            rows.append((stamp_ns(msg), received, unpack(msg)))
    return decoded


def timing_series(records):
    """Per state sample: stamp (ns), period to the previous stamp and state-to-command
    latency (ms, NaN where no controller_state came), and whether the command was late.

    Latency is the controller_state's arrival (where the records were taken) minus the
    stamp of its state sample; a command is late if it arrived after the next
    state's stamp.
    """
    stamps = state_stamps(records)
    arrival = {stamp: received for stamp, received, _ in records.get('controller_state', [])}
    received = np.array([arrival.get(stamp, -1) for stamp in stamps], dtype=np.int64)
    answered = received >= 0
    latency = np.where(answered, (received - stamps) / 1e6, np.nan)
    period = np.concatenate(([np.nan], np.diff(stamps) / 1e6))
    late = np.zeros(stamps.size, dtype=bool)
    late[:-1] = answered[:-1] & (received[:-1] > stamps[1:])
    return stamps, period, latency, late


GAP_TOPICS = ('state', 'estimate', 'controller_state')


def longest_gaps(records, rate_hz, topics=GAP_TOPICS):
    """{topic: the longest step between consecutive stamps, in nominal periods} of each loop
    stream with two samples or more: 1 when no sample is missing (a paused run counts its
    pause).  The worst case of a real-time loop, as cyclictest's max is."""
    gaps = {}
    for topic in topics:
        stamps = state_stamps(records, topic)
        if stamps.size > 1:
            gaps[topic] = float(np.diff(stamps).max() * rate_hz / 1e9)
    return gaps


def loop_timing(records, rate_hz):
    """Loop statistics from receive times: period jitter, state-to-command latency, misses
    (see :func:`timing_series`).  All times in milliseconds."""
    stamps, period, latency, late = timing_series(records)
    result = {'samples': int(stamps.size), 'nominal_period_ms': 1e3 / rate_hz}
    if stamps.size < 2:
        return result
    periods = period[1:]
    # a sample the plant skipped or the record lost looks the same here: a long period
    result.update(period_mean_ms=float(periods.mean()), period_std_ms=float(periods.std()),
                  period_max_ms=float(periods.max()),
                  long_periods=int(np.sum(periods > 1.5 * result['nominal_period_ms'])))
    result['longest_gap_periods'] = longest_gaps(records, rate_hz)
    answered = latency[np.isfinite(latency)]
    result['commands'] = int(answered.size)
    result['missing_commands'] = int(stamps.size - answered.size)
    if answered.size:
        result.update(latency_p50_ms=float(np.percentile(answered, 50)),
                      latency_p99_ms=float(np.percentile(answered, 99)),
                      latency_max_ms=float(answered.max()),
                      late_commands=int(late.sum()), late_fraction=float(late.sum()) / stamps.size)
    return result
