"""Run outputs shared by every verb that produces a run: trace CSV, metrics.json, figures.

The figures follow the paper's Figures 1-6: for Example 1, Figure 1 (states),
Figure 2 (control u) and Figure 3 (s and σ); for Example 2, Figures 4-6.
A fourth figure shows the observer: true d, raw d̂ and filtered d̂_f.  A recorded
run (``nftsmc analyze``) adds the offline reference (dashed), its tuning changes
(vertical lines) and a loop-timing figure.
"""
import json
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import numpy as np  # noqa: E402

from nftsmc_core.metrics import compute_metrics  # noqa: E402

__all__ = ['figure_names', 'write_figures', 'write_run', 'write_json', 'write_comparison',
           'tracking_lines']

_FIRST_FIGURE = {1: 1, 2: 4}


def figure_names(example):
    """File names of the states, control, surfaces and observer figures (paper numbering if known)."""
    first = _FIRST_FIGURE.get(example)
    kinds = ('states', 'control', 'surfaces')
    if first is None:
        return {kind: f'{kind}.png' for kind in kinds + ('observer',)}
    names = {kind: f'fig{first + i}_{kind}.png' for i, kind in enumerate(kinds)}
    return {**names, 'observer': f'observer_ex{example}.png'}


def _title(trace, text, number):
    example = trace.meta.get('example')
    law = trace.meta.get('params', {}).get('law', '')
    head = f'Figure {number}: ' if number else ''
    where = f'Example {example}' if example else trace.meta.get('plant', '')
    return f'{head}{text} — {where}, {law}'


def _mark(axes, marks):
    """Vertical lines at the tuning changes ``marks`` = [(t, label), ...]."""
    for ax in axes:
        for t, label in marks:
            ax.axvline(t, color='0.3', ls=':', lw=1)
    if marks:
        top = axes[0]
        for t, label in marks:
            top.annotate(label, (t, 1.0), xycoords=('data', 'axes fraction'), rotation=90,
                         va='top', ha='right', fontsize=7, color='0.3')


def write_figures(trace, out_dir, reference=None, marks=(), timing=None):
    """Write the states, control, surfaces and observer figures; return their paths.

    ``reference`` (a Trace) is overlaid dashed on states and u; ``marks`` are
    [(t, label)] tuning changes; ``timing`` = (stamps, period, latency, late) of
    :func:`~.alignment.timing_series` adds the loop-timing figure.
    """
    example = trace.meta.get('example')
    names = figure_names(example)
    first = _FIRST_FIGURE.get(example)
    t = trace.t
    paths = []

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, colour in zip((1, 2, 3), ('C0', 'C1', 'C2')):
        ax.plot(t, trace[f'x{i}'], colour, label=f'$x_{i}$')
        if reference is not None:
            ax.plot(reference.t, reference[f'x{i}'], colour, ls='--', lw=0.8, alpha=0.7,
                    label=f'$x_{i}$ offline')
    if _tracked(trace):
        ax.plot(t, trace['r'], 'k', lw=1.0, ls=(0, (4, 2)), label='$r$ (tracked by $x_1$)')
    ax.set(xlabel='time t [s]', ylabel='state', title=_title(trace, 'state trajectories', first))
    ax.grid(True, alpha=0.3)
    _mark([ax], marks)
    ax.legend(ncol=2 if reference is not None else 1)
    paths.append(_save(fig, out_dir, names['states']))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, trace['u'], 'C3', label='$u$')
    if reference is not None:
        ax.plot(reference.t, reference['u'], 'k--', lw=0.8, alpha=0.7, label='$u$ offline')
    ax.set(xlabel='time t [s]', ylabel='control u',
           title=_title(trace, 'control input u', first and first + 1))
    ax.grid(True, alpha=0.3)
    _mark([ax], marks)
    ax.legend()
    paths.append(_save(fig, out_dir, names['control']))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(t, trace['s'], 'C0', label='$s = x_3 + c_1 x_2 + c_0 x_1$')
    top.set(ylabel='s')
    bottom.plot(t, trace['sigma'], 'C1', label=r'$\sigma$ (Eq. 26)')
    bottom.set(xlabel='time t [s]', ylabel=r'$\sigma$')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right')
    _mark([top, bottom], marks)
    top.set_title(_title(trace, r'sliding surfaces s and $\sigma$', first and first + 2))
    paths.append(_save(fig, out_dir, names['surfaces']))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(t, trace['d_hat'], color='0.75', lw=0.5, label=r'raw $\hat d$ (Eq. 15)')
    top.plot(t, trace['d'], 'C0', label='true lumped $d$')
    top.plot(t, trace['d_hat_f'], 'C3--', label=r'filtered $\hat d_f$')
    peak = np.nanmax(np.abs(trace['d'])) if np.isfinite(trace['d']).any() else 1.0
    spread = 2 * peak + 0.5          # raw d̂ switches far wider than d: keep d readable
    top.set(ylabel='disturbance', ylim=(-spread, spread))
    top.legend(loc='upper right')
    bottom.plot(t, trace['s_o'], 'C2', label='$s_o = z - x_3$ (Eq. 13)')
    bottom.set(xlabel='time t [s]', ylabel='$s_o$')
    bottom.legend(loc='upper right')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    _mark([top, bottom], marks)
    top.set_title(_title(trace, 'TSM disturbance observer', None))
    paths.append(_save(fig, out_dir, names['observer']))
    if timing is not None:
        paths.append(_timing_figure(trace, timing, out_dir, marks))
    return paths


def _tracked(trace):
    """True if the run tracked a reference other than 0."""
    return 'r' in trace.signals and bool(np.any(np.nan_to_num(trace['r']) != 0.0))


def _timing_figure(trace, timing, out_dir, marks):
    stamps, period, latency, late = timing
    t = trace.t[:stamps.size]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(t, period, 'C0', lw=0.6, label='inter-sample period')
    top.set(ylabel='period [ms]')
    bottom.plot(t, latency, 'C1', lw=0.6, label='state-to-command latency')
    bottom.plot(t[late], latency[late], 'r.', ms=3, label=f'late ({int(late.sum())})')
    bottom.set(xlabel='time t [s]', ylabel='latency [ms]', yscale='log')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right')
    _mark([top, bottom], marks)
    top.set_title(_title(trace, 'loop timing', None))
    return _save(fig, out_dir, 'loop_timing.png')


def _save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_run(trace, out_dir, reference=None, marks=(), extra=None, timing=None):
    """Write trace.csv, metrics.json and the figures of one run into ``out_dir``.

    ``extra`` adds keys to metrics.json; the rest goes to :func:`write_figures`.
    Returns the metrics dict (the content of metrics.json's ``metrics`` key).
    """
    os.makedirs(out_dir, exist_ok=True)
    trace.to_csv(os.path.join(out_dir, 'trace.csv'))
    metrics = compute_metrics(trace)
    write_json(os.path.join(out_dir, 'metrics.json'),
               {'metrics': metrics, 'run': trace.meta, **(extra or {})})
    write_figures(trace, out_dir, reference, marks, timing)
    return metrics


def tracking_lines(metrics, values):
    """The line ``simulate``, ``run`` and ``analyze`` print about what x1 tracked (none
    without a reference)."""
    if values.get('reference', 'none') == 'none':
        return []
    if metrics['tracking_error_max'] is None:
        return [f'  tracking r ({values["reference"]}): |e| never stayed below 1e-2']
    return [f'  tracking r ({values["reference"]}): after the settle time max |x1 - r| = '
            f'{metrics["tracking_error_max"]:.3e}, rms {metrics["tracking_error_rms"]:.3e}']


def write_comparison(runs, rows, out_dir, parameters=()):
    """compare.md / compare.json of recorded runs and one overlay figure; returns the table.

    ``parameters`` (the names that differ between the runs) get a column each.
    """
    os.makedirs(out_dir, exist_ok=True)
    rows_out = rows
    rows = [{**row, **row['parameters']} for row in rows]
    columns = [('bag', '{}'), *((name, '{}') for name in parameters), ('law', '{}'),
               ('mode', '{}'), ('changes', '{}'),
               ('settle_time', '{:.3f}'), ('x_final_norm', '{:.3e}'), ('max_abs_u', '{:.3f}'),
               ('rms_observer_error_filtered', '{:.4f}'), ('latency_p99_ms', '{:.3f}'),
               ('late_fraction', '{:.4f}')]
    lines = ['| ' + ' | '.join(name for name, _ in columns) + ' |',
             '|' + '---|' * len(columns)]
    for row in rows:
        cells = ['—' if row[name] is None else spec.format(row[name]) for name, spec in columns]
        lines.append('| ' + ' | '.join(cells) + ' |')
    table = '\n'.join(lines)
    with open(os.path.join(out_dir, 'compare.md'), 'w') as stream:
        stream.write(table + '\n')
    write_json(os.path.join(out_dir, 'compare.json'), {'runs': rows_out})
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, run in enumerate(runs):
        trace = run.trace
        norm = np.sqrt(trace['x1'] ** 2 + trace['x2'] ** 2 + trace['x3'] ** 2)
        label = os.path.basename(os.path.normpath(run.path))
        top.semilogy(trace.t, norm, f'C{i % 10}', label=label)
        bottom.plot(trace.t, trace['u'], f'C{i % 10}', lw=0.8, label=label)
    top.set(ylabel=r'$\|x\|$', title='recorded runs side by side')
    bottom.set(xlabel='time t [s]', ylabel='control u')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    _save(fig, out_dir, 'compare_states.png')
    return table


def write_json(path, document):
    """Strict JSON: a non-finite number (a diverged run) is written as null."""
    with open(path, 'w') as stream:
        json.dump(_finite_or_none(document), stream, indent=2, allow_nan=False)
        stream.write('\n')


def _finite_or_none(value):
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value

