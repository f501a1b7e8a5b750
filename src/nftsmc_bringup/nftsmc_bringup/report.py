"""Run outputs shared by every verb that produces a run: trace CSV, metrics.json, figures.

The figures follow the paper's Figures 1-6: for Example 1, Figure 1 (states),
Figure 2 (control u) and Figure 3 (s and σ); for Example 2, Figures 4-6.
A fourth figure shows the observer: true d, raw d̂ and filtered d̂_f.
"""
import json
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import numpy as np  # noqa: E402

from nftsmc_core.metrics import compute_metrics  # noqa: E402

__all__ = ['figure_names', 'write_figures', 'write_run', 'write_json']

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


def write_figures(trace, out_dir):
    """Write the states, control, surfaces and observer figures; return their paths."""
    example = trace.meta.get('example')
    names = figure_names(example)
    first = _FIRST_FIGURE.get(example)
    t = trace.t
    paths = []

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, colour in zip((1, 2, 3), ('C0', 'C1', 'C2')):
        ax.plot(t, trace[f'x{i}'], colour, label=f'$x_{i}$')
    ax.set(xlabel='time t [s]', ylabel='state', title=_title(trace, 'state trajectories', first))
    ax.grid(True, alpha=0.3)
    ax.legend()
    paths.append(_save(fig, out_dir, names['states']))

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, trace['u'], 'C3', label='$u$')
    ax.set(xlabel='time t [s]', ylabel='control u',
           title=_title(trace, 'control input u', first and first + 1))
    ax.grid(True, alpha=0.3)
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
    top.set_title(_title(trace, 'TSM disturbance observer', None))
    paths.append(_save(fig, out_dir, names['observer']))
    return paths


def _save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_run(trace, out_dir):
    """Write trace.csv, metrics.json and the figures of one run into ``out_dir``.

    Returns the metrics dict (the content of metrics.json's ``metrics`` key).
    """
    os.makedirs(out_dir, exist_ok=True)
    trace.to_csv(os.path.join(out_dir, 'trace.csv'))
    metrics = compute_metrics(trace)
    write_json(os.path.join(out_dir, 'metrics.json'), {'metrics': metrics, 'run': trace.meta})
    write_figures(trace, out_dir)
    return metrics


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

