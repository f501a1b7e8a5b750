"""A recorded run, reported like the simulator (``nftsmc analyze`` / ``compare``).

A bag (ours or ``ros2 bag record``'s) is read with rosbags; the stamped loop
topics are decoded and joined by stamp exactly as the main job's monitor does
(:mod:`.alignment`).  The scenario comes from the nodes' latched ``/config``
messages; a node publishes its config again with the first sample it computes after a
change, naming that sample's stamp, which places the change (a recording from before that
places it at the first state recorded after its ``/parameter_events`` event).  A bag that
holds several runs of the plant (x0 set from the dashboard, say) is split into them.  The
offline simulator then runs each run's scenario with the same changes at the same samples,
as the reference overlay.
"""
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import parameter_value_to_python
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import ReaderError
from std_msgs.msg import String

from nftsmc_core import params as schema
from nftsmc_core.metrics import compute_metrics
from nftsmc_core.plants import EXAMPLES, load_plant
from nftsmc_core.sim import ControllerOutage, simulate
from nftsmc_recorder.bag import REINDEX_HINT, BagError, open_bag
from nftsmc_ros import documents, interface
from nftsmc_ros.diagnostics import LATE_LIMIT, read_diagnostic

from . import RecordingError
from .alignment import (decode_records, loop_timing, state_stamps, timing_series,
                        trace_from_records)
from .report import tracking_lines, write_comparison, write_run

__all__ = ['RecordedRun', 'load_run', 'load_runs', 'write_analysis', 'reference_trace',
           'run_timing',
           'compare_runs', 'summary_lines', 'diagnostics_summary', 'diagnostics_lines',
           'EXPECTED_TOPICS']

LOOP_NODES = ('plant', 'observer', 'controller')
# what a complete recording holds, and what is lost without each
EXPECTED_TOPICS = {
    interface.STATE: 'nothing can be analysed',
    interface.DISTURBANCE: 'the true d and the observer error are unknown',
    interface.ESTIMATE: 'the observer signals are empty',
    interface.CONTROLLER_STATE: 'u, s, sigma and the loop timing are empty',
    interface.CONFIG: 'the scenario is assumed (schema defaults of the example)',
    'parameter_events': 'tuning changes are not marked',
    interface.PLANT_STATUS: "the plant's safe-command periods are unknown",
    'diagnostics': "the nodes' own counts of late, unanswered and refused samples are unknown",
}
# topics of older recordings, (name, type) -> today's name (docs/recording.md); a real
# diagnostic_msgs/DiagnosticArray on /diagnostics is someone else's and stays as it is
RENAMED_TOPICS = {('diagnostics', 'geometry_msgs/msg/TwistStamped'): interface.CONTROLLER_STATE}


@dataclass
class RecordedRun:
    path: str
    params: dict
    records: dict
    changes: list            # [{'t', 'k', 'node', 'parameters'}], in time order
    counts: dict             # topic -> messages in the bag
    missing: list            # expected topics with no message
    notes: list = field(default_factory=list)
    custom_data: dict = field(default_factory=dict)
    trace: object = None
    statuses: list = field(default_factory=list)   # the plant's plant_status documents
    diagnostics: dict = field(default_factory=dict)  # node -> its /diagnostics, in order
    transitions: list = field(default_factory=list)  # [{'t', 'k', 'node', 'transition',
    #                                                   'state'}] within the run, in order
    run_id: str = None       # the plant's id of the run, where plant_status says it
    first_stamp: int = None  # the stamp of its first sample, where plant_status says it

    @property
    def example(self):
        return {f'example{n}': n for n in EXAMPLES}.get(self.params['model'])


def _topic(connection):
    topic = connection.topic.lstrip('/')
    return RENAMED_TOPICS.get((topic, connection.msgtype), topic)


def load_run(path, example=None):
    """The one run of the bag at ``path`` as a :class:`RecordedRun`; RecordingError on a bad
    bag or one that holds several runs (:func:`load_runs`)."""
    runs = load_runs(path, example)
    if len(runs) > 1:
        raise RecordingError(f'{path} holds {len(runs)} runs of the plant; each is analysed '
                             'on its own (nftsmc analyze writes one report per run)')
    return runs[0]


def load_runs(path, example=None):
    """Every run of the plant recorded in the bag at ``path``, in order, as
    :class:`RecordedRun` s; RecordingError on a bad bag.

    A plant announces each run it starts on ``plant_status`` (``run starts``, with its first
    stamp); stamps never repeat across runs, so each run is the samples from its first stamp
    to the next run's.  Each has its own scenario: the nodes' first configs with every change
    that applied before its first sample (its x0 among them); the changes that applied within
    it are its marks.
    """
    try:
        reader = open_bag(path)
    except BagError as exc:
        raise RecordingError(str(exc)) from None
    raw = {topic: [] for topic in interface.FIELDS}
    configs, events, statuses, counts, diagnostics = [], [], [], {}, {}
    lifecycles = []
    try:
        custom = dict(reader.storage.metadata.custom or {})
        recorded = {_topic(connection) for connection in reader.connections}
        for connection, received, data in reader.messages():
            topic = _topic(connection)
            counts[topic] = counts.get(topic, 0) + 1
            if topic in raw:
                raw[topic].append((received, bytes(data)))
            elif topic == interface.CONFIG:
                configs.append(_decode(data, String, topic).data)
            elif topic == 'parameter_events':
                events.append((received, _decode(data, ParameterEvent, topic)))
            elif topic == interface.PLANT_STATUS:
                statuses.append(documents.read_plant_status(   # None: a foreign publisher's
                    _decode(data, String, topic).data, default=None))
            elif topic == interface.LIFECYCLE:
                lifecycles.append(documents.read_lifecycle(_decode(data, String, topic).data,
                                                             default=None))
            elif topic == 'diagnostics' and connection.msgtype.endswith('DiagnosticArray'):
                for status in _decode(data, DiagnosticArray, topic).status:
                    node, _, task = status.name.partition(': ')
                    if task == 'loop' and node in LOOP_NODES:
                        diagnostics.setdefault(node, []).append(read_diagnostic(status))
    except (ReaderError, OSError, ValueError, KeyError) as exc:
        raise RecordingError(f'{path}: the storage file is damaged ({str(exc).splitlines()[0]}); '
                       + REINDEX_HINT.format(path=path)) from None
    finally:
        reader.close()
    # /parameter_events may be silent (no change made), /diagnostics of a short run too
    quiet = ('parameter_events', 'diagnostics')
    missing = [topic for topic in EXPECTED_TOPICS
               if topic not in recorded or (topic not in quiet and not counts.get(topic))]
    if interface.STATE in missing:
        raise RecordingError(f'{path} holds no /state message: nothing to analyse '
                       f'(topics: {", ".join(sorted(counts)) or "none"})')
    notes = [f'no /{topic} in the bag: {EXPECTED_TOPICS[topic]}' for topic in missing]
    configs = _read_configs(configs, notes)
    try:
        records = decode_records(raw)
    except Exception as exc:        # rclpy raises its own types for undecodable CDR
        raise RecordingError(f'{path}: a loop message cannot be decoded ({type(exc).__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else ""})') from None
    statuses = [s for s in statuses if s is not None]
    starts = _run_starts(statuses)
    stamped = any(c.applies_from is not None for c in configs)
    runs = []
    for i, (run_id, first) in enumerate(starts):
        # the first run also takes what came before its announcement (a late recorder)
        low = None if i == 0 else first
        high = starts[i + 1][1] if i + 1 < len(starts) else None
        part = {topic: [row for row in rows if (low is None or row[0] >= low)
                        and (high is None or row[0] < high)] for topic, rows in records.items()}
        if not part[interface.STATE]:
            continue                # announced, but no state of it recorded
        run_notes = list(notes)
        params = _scenario(configs, example, run_notes, until=first)
        run = RecordedRun(str(path), params, part, [], counts, missing, run_notes, custom,
                          run_id=run_id, first_stamp=first)
        run.trace = trace_from_records(part, params, {
            'plant': params['model'], 'example': run.example, 'mode': params['mode'],
            'params': dict(params), 'bag': str(path), 'run': run_id})
        if stamped:
            run.changes = _changes(configs, run.trace, part, params['rate_hz'], first, high)
        else:               # a bag from before configs said where a change applies
            run.changes = _changes_by_arrival(events, part[interface.STATE], run.trace,
                                              params['rate_hz'])
        run.statuses = [s for s in statuses if run_id is None or s.get('run') in (run_id, None)]
        run.transitions = _transitions(lifecycles, part, run.trace, first, high)
        run.diagnostics = diagnostics
        lost = _lost_states(run.statuses, run.trace.t.size)
        if lost:
            run_notes.append(f'the bag holds {lost[1] - lost[0]} of the {lost[1]} states the '
                             f'plant published in this run: {lost[0]} lost by the recording '
                             '(a reader that lagged or joined late loses what DDS cannot keep '
                             'for it; the loop does not wait for it)')
        if params['reference'] != 'none' and not part[interface.REFERENCE_STATE]:
            run_notes.append(f'no /{interface.REFERENCE_STATE} in the bag: r and the tracking '
                             'error of this run are unknown')
        safe = [s for s in run.statuses if s['state'] == 'safe']
        if safe:
            run_notes.append(f'the plant applied its safe command {len(safe)} time(s), at t = '
                             + ', '.join(f'{s.get("t", float("nan")):.3f}' for s in safe)
                             + ' s')
        runs.append(run)
    if not runs:
        raise RecordingError(f'{path} holds no /state message of any run it announces')
    return runs


def _lost_states(statuses, recorded):
    """(lost, published) states of a run whose ``ended`` status counts what the plant
    published, if the bag holds fewer than ``recorded`` (its trace's rows); else None."""
    counts = [s['samples'] for s in statuses if s['state'] == 'ended'
              and isinstance(s.get('samples'), int) and not isinstance(s['samples'], bool)]
    if not counts:
        return None
    return (counts[-1] - recorded, counts[-1]) if recorded < counts[-1] else None


def _run_starts(statuses):
    """[(run id, first stamp)] of the runs plant_status announced, in stamp order; one run
    of unknown bounds, [(None, None)], where it announced none (an older recording)."""
    starts = {}
    for status in statuses:
        first = status.get('first_stamp')
        if status.get('reason') == documents.RUN_STARTS and isinstance(first, int) \
                and not isinstance(first, bool):
            starts.setdefault(first, status.get('run'))
    return sorted(((run, first) for first, run in starts.items()), key=lambda s: s[1]) \
        or [(None, None)]


def _transitions(announced, records, trace, first, high):
    """The transitions of the loop nodes within a run, each at the first state sample
    stamped after it: the first it acted on (the node's ROS time, as the stamps)."""
    stamps = state_stamps(records)          # one per row of the trace
    found = []
    for document in announced:
        if document is None or document['transition'] is None or document.get('refused'):
            continue
        stamp = document['stamp']
        if (first is not None and stamp < first) or (high is not None and stamp >= high):
            continue
        k = int(np.searchsorted(stamps, stamp, side='right'))
        if k < stamps.size:
            found.append({'t': float(trace.t[k]), 'k': k, 'node': document['node'],
                          'transition': document['transition'], 'state': document['state']})
    return sorted(found, key=lambda item: item['k'])


def _decode(data, kind, topic):
    try:
        return deserialize_message(bytes(data), kind)
    except Exception:                # rclpy raises its own types for undecodable CDR
        raise RecordingError(f'a /{topic} message cannot be decoded as {kind.__name__}') from None


def _read_configs(texts, notes):
    """The loop nodes' configs (documents.Config), in the order recorded."""
    configs = []
    for text in texts:
        try:
            config = documents.read_config(text)
        except ValueError:
            notes.append('a /config message could not be read; ignored')
            continue
        if config.node in LOOP_NODES:
            configs.append(config)
    return configs


def _scenario(configs, example, notes, until=None):
    """A run's parameters: the schema defaults, under the first /config of each loop node,
    under each change that applied from a stamp up to ``until`` (the run's first sample)."""
    values = schema.defaults()
    first = {}
    for config in configs:
        if config.applies_from is None:
            first.setdefault(config.node, config.parameters)
    if not first:
        chosen = example or 1
        values.update(schema.EXAMPLE_PARAMS[chosen], model=f'example{chosen}')
        notes.append(f'scenario assumed: Example {chosen} with the paper\'s gains')
    elif example is not None:
        notes.append('--example ignored: the bag says its scenario')
    layers = [first.get(node, {}) for node in LOOP_NODES]
    if until is not None:
        layers += [c.parameters for c in sorted(
            (c for c in configs if c.applies_from is not None and c.applies_from <= until),
            key=lambda c: c.applies_from)]
    for layer in layers:
        for name, value in layer.items():
            if name in values:
                values[name] = schema.coerce(name, value)
    if 'x0' not in first.get('plant', {}):
        # a bag from before x0 was a parameter: the plant started from its model's own
        try:
            values['x0'] = tuple(load_plant(values['model']).x0)
        except ValueError:
            pass            # a model that cannot be loaded is reported where it is used
    absent = [node for node in LOOP_NODES if node not in first]
    if first and absent:
        notes.append(f'no /config of {", ".join(absent)}: its parameters are the defaults')
    try:
        return schema.validate(values)
    except ValueError as exc:
        raise RecordingError(f'the scenario in the bag is not valid: {exc}') from None


def _change(node, parameters, t, rate_hz):
    return {'t': t, 'k': int(round(t * rate_hz)), 'node': node,
            'parameters': {k: list(v) if isinstance(v, (list, tuple)) else v
                           for k, v in parameters.items()}}


def _changes(configs, trace, records, rate_hz, first, high):
    """The tuning changes within a run, each at the sample it applied from: the
    parameters a node's config changed, at its ``applies_from`` stamp, between the run's
    first stamp (its scenario) and ``high`` (the next run's)."""
    names = {spec.name for spec in schema.SCHEMA}
    stamps = sorted({stamp for stamp, _, _ in records[interface.STATE]})
    start_ns = stamps[0] - round(float(trace.t[0]) * 1e9)      # the stamp of t = 0
    known, changes = {}, []
    for config in configs:          # each node's start (the unstamped ones after it only
        if config.applies_from is None:     # announce a change its stamped one places)
            known.setdefault(config.node, config.parameters)
    for config in sorted((c for c in configs if c.applies_from is not None),
                         key=lambda c: c.applies_from):
        before, known[config.node] = known.get(config.node), config.parameters
        if before is None or (first is not None and config.applies_from <= first) or \
                (high is not None and config.applies_from >= high):
            continue
        changed = {name: value for name, value in config.parameters.items()
                   if name in names and before.get(name) != value}
        if changed:
            changes.append(_change(config.node, changed,
                                   (config.applies_from - start_ns) / 1e9, rate_hz))
    return changes


def _changes_by_arrival(events, states, trace, rate_hz):
    """Tuning changes of a recording whose configs do not say where they applied: each at
    the first state recorded after its ``/parameter_events`` event (give or take the sample
    in flight, and later where the recorder lagged)."""
    names = {spec.name for spec in schema.SCHEMA}
    by_arrival = sorted(states, key=lambda row: row[1])
    arrival = np.array([received for _, received, _ in by_arrival], dtype=np.int64)
    t_of = dict(zip(sorted({stamp for stamp, _, _ in states}), trace.t))
    changes = []
    for received, event in sorted(events, key=lambda item: item[0]):
        node = event.node.rsplit('/', 1)[-1]
        parameters = {p.name: parameter_value_to_python(p.value)
                      for p in event.changed_parameters if p.name in names}
        i = int(np.searchsorted(arrival, received))
        if node not in LOOP_NODES or not parameters or i >= arrival.size:
            continue                 # not ours, nothing of the schema, or after the run
        changes.append(_change(node, parameters, float(t_of[by_arrival[i][0]]), rate_hz))
    return changes


def reference_trace(run):
    """The offline simulator on the run's scenario, with its changes at the same samples, and
    each time the controller was deactivated replayed (the plant's safe command from its
    ``controller inactive`` status, a fresh controller from its ``commands back``)."""
    plant = load_plant(run.params['model'])
    duration = max(run.trace.t[-1], 1.0 / run.params['rate_hz'])
    schedule = {}
    for change in run.changes:
        schedule.setdefault(change['k'], {}).update(
            {k: tuple(v) if isinstance(v, list) else v for k, v in change['parameters'].items()})
    return simulate(plant, run.params, duration=duration, schedule=schedule,
                    outages=_stops(run.statuses, run.params['rate_hz']),
                    setpoints={s['k']: s['level'] for s in setpoints(run)})


def setpoints(run):
    """The setpoints the controller applied (``reference`` = topic), each at the sample it
    applied from: where the level of its ``reference_state`` changed."""
    if run.params['reference'] != 'topic':
        return []
    t_of = dict(zip(state_stamps(run.records), run.trace.t))
    found, level = [], run.params['reference_offset']
    for stamp, _, values in sorted(run.records.get(interface.REFERENCE_STATE, [])):
        if stamp in t_of and values[5] != level:
            level = values[5]
            t = float(t_of[stamp])
            found.append({'t': t, 'k': int(round(t * run.params['rate_hz'])), 'level': level})
    return found


def _stops(statuses, rate_hz):
    """ControllerOutage of each stop on purpose that plant_status tells, in samples."""
    stops, start = [], None
    for status in statuses:
        t = status.get('t')
        if not isinstance(t, (int, float)):
            continue
        if status['state'] == 'safe' and status.get('reason') == documents.CONTROLLER_INACTIVE:
            start = round(t * rate_hz)
        elif start is not None and status.get('reason') == documents.COMMANDS_BACK:
            stops.append(ControllerOutage(start, round(t * rate_hz), stopped=True))
            start = None
    if start is not None:
        stops.append(ControllerOutage(start, None, stopped=True))
    return stops


def write_analysis(run, out, reference=True):
    """trace.csv, metrics.json and the figures of a recorded run into ``out``."""
    ref = reference_trace(run) if reference else None
    taken = setpoints(run)
    marks = [(c['t'], ', '.join(f'{k}={v}' for k, v in c['parameters'].items()))
             for c in run.changes] + [(c['t'], f'{c["node"]} {c["transition"]}')
                                      for c in run.transitions] + [
        (c['t'], f'setpoint {c["level"]:g}') for c in taken]
    timing = run_timing(run)
    extra = {'bag': {'path': run.path, 'messages': run.counts, 'missing_topics':
                     ['/' + t for t in run.missing], 'notes': run.notes,
                     'recorder': run.custom_data},
             'parameter_changes': run.changes, 'lifecycle_transitions': run.transitions,
             'setpoints': taken,
             'loop': timing, 'plant_status': run.statuses,
             'diagnostics': diagnostics_summary(run)}
    if ref is not None:
        n = min(ref.t.size, run.trace.t.size)
        deviation = np.sqrt(sum((run.trace[f'x{i}'][:n] - ref[f'x{i}'][:n]) ** 2
                                for i in (1, 2, 3)))
        extra['reference'] = {'metrics': compute_metrics(ref),
                              'max_state_deviation': float(np.nanmax(deviation))}
    series = timing_series(run.records) if run.params['mode'] == 'realtime' else None
    metrics = write_run(run.trace, out, reference=ref, marks=marks, extra=extra,
                        timing=series)
    return metrics, timing, extra


def diagnostics_summary(run):
    """{node: {'worst': level, 'last': its last status}} of the nodes' /diagnostics, and for
    the plant the worst second's share of samples late or unanswered."""
    order = {'OK': 0, 'WARN': 1, 'ERROR': 2}
    summary = {}
    for node, statuses in run.diagnostics.items():
        worst = max(statuses, key=lambda s: order.get(s['level'], 3))
        summary[node] = {'worst': worst['level'], 'worst_message': worst['message'],
                         'last': statuses[-1]}
        if node == 'plant' and 'unanswered' in statuses[-1]:
            shares = [s['unanswered'] / s['samples'] for s in statuses if s.get('samples')]
            summary[node]['worst_late_share'] = max(shares, default=0.0)
    return summary


def diagnostics_lines(summary, rate_hz):
    """The lines ``run`` prints of the nodes' /diagnostics (:func:`diagnostics_summary`)."""
    if not summary:
        return []
    lines = ['  diagnostics: ' + ', '.join(
        f'{node} {entry["last"]["level"]}' + (f' (worst {entry["worst"]}: '
                                              f'{entry["worst_message"]})'
                                              if entry['worst'] != entry['last']['level']
                                              else '')
        for node, entry in sorted(summary.items()))]
    plant = summary.get('plant', {}).get('last', {})
    if 'unanswered_total' in plant and plant.get('samples_total'):
        share = plant['unanswered_total'] / plant['samples_total']
        lines.append(f'  at the plant: {plant["unanswered_total"]} of {plant["samples_total"]} '
                     f'samples not answered before the next ({share:.2%}; '
                     f'{plant["late_total"]} commands came after it), '
                     f'{plant["timeouts_total"]} safe command(s)')
    share = summary.get('plant', {}).get('worst_late_share', 0.0)
    if share > LATE_LIMIT:
        lines.append(f'  the loop did not hold {rate_hz:g} Hz on this machine: up to '
                     f'{share:.1%} of a second\'s samples not answered before the next, '
                     f'{rate_hz * (1.0 - share):.0f} answered in time in that second '
                     '(--rate sets another; docs/benchmarks.md)')
    return lines


def run_timing(run):
    if run.params['mode'] == 'realtime':
        timing = loop_timing(run.records, run.params['rate_hz'])
        timing['measured_at'] = ('the recorder callback (wall clock): latency includes the '
                                 "recorder's own wake-up delay")
        return timing
    states = run.records[interface.STATE]
    timing = {'samples': len(states)}
    if len(states) > 1:
        received = [r for _, r, _ in states]
        wall = (max(received) - min(received)) / 1e9
        if wall > 0:
            steps = len(states) - 1
            timing.update(steps_per_second=steps / wall,
                          real_time_factor=steps / run.params['rate_hz'] / wall)
    return timing


def compare_runs(paths, out):
    """The recorded runs at ``paths`` side by side into ``out`` (compare.md, compare.json,
    compare_states.png); returns the markdown table.  The tunings are the parameters whose
    value differs between the runs."""
    runs = [load_run(path) for path in paths]
    differing = [name for name in runs[0].params
                 if len({repr(run.params[name]) for run in runs}) > 1]
    rows = []
    for run in runs:
        metrics = compute_metrics(run.trace)
        timing = run_timing(run)
        rows.append({'bag': run.path, 'law': run.params['law'], 'mode': run.params['mode'],
                     'changes': len(run.changes), **{k: metrics[k] for k in (
                         'settle_time', 'x_final_norm', 'max_abs_u',
                         'rms_observer_error_filtered')},
                     'latency_p99_ms': timing.get('latency_p99_ms'),
                     'late_fraction': timing.get('late_fraction'),
                     'parameters': {name: run.params[name] for name in differing}})
    return write_comparison(runs, rows, out, differing)


def summary_lines(metrics, timing, values):
    """The lines ``run`` and ``analyze`` print about a run."""
    settle = metrics['settle_time']
    lines = [f'{values["model"]}, law {values["law"]}, {values["mode"]}, '
             f'{values["rate_hz"]:g} Hz: {timing["samples"]} samples',
             f'  settle ({"|x|" if values["reference"] == "none" else "|e|"} < 1e-2 and '
             'staying): ' + (f'{settle:.3f} s' if settle is not None else 'not settled'),
             f'  |x(T)| = {metrics["x_final_norm"]:.3e}   max|u| = '
             + (f'{metrics["max_abs_u"]:.4f}' if metrics['max_abs_u'] is not None
                else 'none (no command recorded)'), *tracking_lines(metrics, values)]
    if 'latency_p50_ms' in timing:
        lines.append(f'  period {timing["period_mean_ms"]:.3f} ± {timing["period_std_ms"]:.3f} ms'
                     f'   as the recorder received them: state->command latency p50 '
                     f'{timing["latency_p50_ms"]:.3f} / p99 '
                     f'{timing["latency_p99_ms"]:.3f} / max {timing["latency_max_ms"]:.3f} ms'
                     f'   late {timing["late_commands"]}, missing {timing["missing_commands"]}')
    if timing.get('longest_gap_periods'):
        lines.append('  longest gap, in periods: ' + ', '.join(
            f'{topic} {gap:.1f}' for topic, gap in timing['longest_gap_periods'].items()))
    if 'steps_per_second' in timing:
        lines.append(f'  lockstep: {timing["steps_per_second"]:.0f} steps/s '
                     f'({timing["real_time_factor"]:.2f}x real time)')
    return lines
