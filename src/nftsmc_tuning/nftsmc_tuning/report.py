"""The tuning report: DIR/report.md, DIR/tuning.json and the figures beside them.

    convergence.png   every trial's objective value, and the best so far
    pareto.png        with several objectives: the feasible trials, the Pareto front
    paper_case.png    ‖x‖ and u of the paper's case (x(0), nominal plant) with both gain sets
    fresh_cases.png   the settle-time distribution over fresh Monte-Carlo runs, both gain sets
"""
import os

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import numpy as np  # noqa: E402

from nftsmc_analysis.report import write_json  # noqa: E402
from nftsmc_core.metrics import compute_metrics  # noqa: E402

from .objective import OBJECTIVES  # noqa: E402

__all__ = ['write_report']


def _label(name):
    label, unit = OBJECTIVES[name]
    return f'{label} [{unit}]' if unit else label


def _save(fig, out, name):
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)
    return name


def convergence_figure(trials, objectives, out):
    """Each trial's objective values (infeasible ones marked) and the best feasible so far."""
    fig, axes = plt.subplots(len(objectives), 1, figsize=(8, 2.5 + 2 * len(objectives)),
                             squeeze=False, sharex=True)
    for ax, name in zip(axes[:, 0], objectives):
        numbers = np.array([t.number for t in trials])
        values = np.array([t.user_attrs['objective_values'][name] for t in trials])
        feasible = np.array([bool(t.user_attrs.get('feasible')) for t in trials])
        shown = np.isfinite(values) & (values < 1e299)
        ax.plot(numbers[feasible & shown], values[feasible & shown], 'o', ms=4, color='C0',
                label='feasible trial')
        ax.plot(numbers[~feasible & shown], values[~feasible & shown], 'x', ms=4, color='C3',
                label='infeasible trial')
        best = np.minimum.accumulate(np.where(feasible, values, np.inf))
        ax.step(numbers, np.where(np.isfinite(best), best, np.nan), 'k-', where='post',
                label='best feasible so far')
        ax.set(ylabel=_label(name))
        if np.any(shown) and np.nanmax(values[shown]) > 20 * max(np.nanmin(values[shown]), 1e-9):
            ax.set_yscale('log')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[-1, 0].set_xlabel('trial')
    axes[0, 0].set_title('convergence of the search')
    return _save(fig, out, 'convergence.png')


def pareto_figure(trials, front, objectives, out):
    """The feasible trials and the front on the first two objectives."""
    if len(objectives) < 2:
        return None
    a, b = objectives[:2]
    feasible = [t for t in trials if t.user_attrs.get('feasible')]
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ax.plot([t.values[0] for t in feasible], [t.values[1] for t in feasible], 'o', ms=4,
            color='0.6', label='feasible trial')
    front = sorted(front, key=lambda t: t.values[0])
    ax.plot([t.values[0] for t in front], [t.values[1] for t in front], 'o-', color='C3',
            label='Pareto front')
    for t in front:
        ax.annotate(f'#{t.number}', (t.values[0], t.values[1]), fontsize=7,
                    xytext=(3, 3), textcoords='offset points')
    ax.set(xlabel=_label(a), ylabel=_label(b), title='Pareto front (feasible trials)')
    ax.grid(True, alpha=0.3)
    ax.legend()
    return _save(fig, out, 'pareto.png')


def paper_case_figure(traces, out):
    """‖x‖ (log) and u over time of the paper's case, one line per gain set."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (label, trace) in enumerate(traces.items()):
        norm = np.linalg.norm(trace.x, axis=1)
        top.semilogy(trace.t, norm, f'C{i}', label=label)
        bottom.plot(trace.t, trace['u'], f'C{i}', lw=0.8, label=label)
    top.axhline(1e-2, color='0.4', ls=':', lw=1, label='settle threshold')
    top.set(ylabel=r'$\|x\|$', title="the paper's case: its x(0), nominal plant")
    bottom.set(xlabel='time t [s]', ylabel='control u')
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    return _save(fig, out, 'paper_case.png')


def fresh_cases_figure(fresh, duration, out):
    """Empirical CDF of the settle time over the fresh runs, one line per gain set."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (label, result) in enumerate(fresh.items()):
        times = np.sort([v if v is not None else np.inf for v in result['settle_runs']])
        share = np.arange(1, times.size + 1) / times.size
        ax.step(np.minimum(times, duration), share, f'C{i}', where='post',
                label=f'{label}: p95 {result["settle"]:.3g} s, '
                      f'{result["converged"]:.0%} settle')
    ax.axhline(0.95, color='0.4', ls=':', lw=1)
    ax.set(xlabel='settle time [s]', ylabel='share of runs settled',
           title=f'fresh Monte-Carlo runs ({len(next(iter(fresh.values()))["settle_runs"])} '
                 'the search never saw)', xlim=(0, duration), ylim=(0, 1.02))
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower right', fontsize=8)
    return _save(fig, out, 'fresh_cases.png')


def _fmt(value, spec='.4g'):
    if value is None:
        return '—'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float) and not np.isfinite(value):
        return '—'
    return format(value, spec) if isinstance(value, (int, float)) else str(value)


def write_report(out, summary, trials, front, paper, tuned, paper_traces, fresh, names):
    """Write report.md, tuning.json and the figures into ``out``; return the report's path.

    ``summary``: what was tuned and how (dict of plain values, see :func:`.tuner.tune`);
    ``trials``: the finished Optuna trials; ``front``: the best trial(s); ``paper`` and
    ``tuned``: the two gain sets; ``paper_traces``: {label: Trace} of the paper's case;
    ``fresh``: {label: evaluation with settle_runs} on fresh runs; ``names``: the tuned gains.
    """
    objectives = summary['objectives']
    figures = [convergence_figure(trials, objectives, out),
               pareto_figure(trials, front, objectives, out),
               paper_case_figure(paper_traces, out),
               fresh_cases_figure(fresh, summary['duration'], out)]
    paper_metrics = {label: _case_metrics(trace) for label, trace in paper_traces.items()}
    lines = [f'# Tuned gains: {summary["plant"]}, law {summary["law"]}', '',
             f'Objective{"s" if len(objectives) > 1 else ""}: '
             + ', '.join(_label(n) for n in objectives) + ' over the batch, minimised, subject '
             f'to every run settling (‖x‖ < 1e-2 and staying) within {summary["duration"]:g} s '
             f'and |u| <= u_max = {summary["u_max"]:g} in every run without clipping.', '',
             '## The search', '',
             f'* sampler: {summary["sampler"]}, population {summary["population"]}, '
             f'seed {summary["seed"]}',
             f'* trials: {len(trials)} finished, {sum(bool(t.user_attrs.get("feasible")) for t in trials)} feasible',
             f'* evaluated on: {summary["executor"]}; workers that ran trials: '
             + ', '.join(f'`{w}`' for w in summary['workers_used']),
             f'* evaluation: {summary["runs"]} closed loops per candidate, '
             f'{summary["duration"]:g} s at {summary["rate_hz"]:g} Hz, '
             f'mean {summary["seconds_per_trial"]:.2f} s per candidate',
             f'* uncertainty set: x(0) = paper x(0) + U(±{summary["uncertainty"]["x0_spread"]:g}) '
             'per component; disturbance phase '
             + ('U(0, 2π)' if summary['phase_drawn'] else 'fixed (the plant takes no phase)')
             + f'; true f = (1 + δf) f, δf ~ U(±{summary["uncertainty"]["f_scale"]:g}); '
             f'true b = (1 + δb) b, δb ~ U(±{summary["uncertainty"]["b_scale"]:g})', '',
             '## Gains', '',
             '| gain | bounds | paper | tuned |', '|---|---|---|---|']
    for name in names:
        lines.append(f'| `{name}` | {summary["bounds"][name]} | {_fmt(paper[name])} | '
                     f'{_fmt(tuned[name])} |')
    lines += ['', "## The paper's case", '',
              "x(0) and disturbance phase of the paper, the nominal plant (δf = δb = 0).", '',
              '| gains | settle [s] | ‖x(T)‖ | max \\|u\\| | ∫\\|u̇\\| dt |', '|---|---|---|---|---|']
    for label, m in paper_metrics.items():
        lines.append(f'| {label} | {_fmt(m["settle_time"])} | {_fmt(m["x_final_norm"], ".2e")} | '
                     f'{_fmt(m["max_abs_u"])} | {_fmt(m["tv_u"])} |')
    some = next(iter(fresh.values()))
    lines += ['', '## Fresh Monte-Carlo cases', '',
              f'{some["runs"]} runs drawn from the same uncertainty set with another seed: '
              'cases the search never saw.', '',
              '| gains | settle p50 [s] | settle p95 [s] | settle max [s] | settled | '
              'peak \\|u\\| | ∫\\|u̇\\| dt p95 | feasible |', '|---|---|---|---|---|---|---|---|']
    for label, r in fresh.items():
        lines.append(f'| {label} | {_fmt(r["settle_p50"])} | {_fmt(r["settle"])} | '
                     f'{_fmt(r["settle_max"])} | {r["converged"]:.0%} | {_fmt(r["peak_u"])} | '
                     f'{_fmt(r["chattering"])} | {_fmt(r["feasible"])} |')
    if len(objectives) > 1:
        lines += ['', '## Pareto front', '',
                  'params.yaml holds the front\'s trial with the lowest '
                  f'{_label(objectives[0])}; `pareto/` has a parameter file for each.', '',
                  '| trial | ' + ' | '.join(_label(n) for n in objectives) + ' | file |',
                  '|---|' + '---|' * (len(objectives) + 1)]
        for t in front:
            lines.append(f'| {t.number} | ' + ' | '.join(_fmt(v) for v in t.values)
                         + f' | `pareto/trial_{t.number}.yaml` |')
    lines += ['', '## Figures', '']
    lines += [f'![{name}]({name})' for name in figures if name]
    lines += ['', '## Use', '',
              '    nftsmc simulate --params params.yaml',
              '    nftsmc run --params params.yaml',
              '    ros2 run nftsmc_controller controller_node --ros-args --params-file params.yaml',
              '', f'Command: `{summary["command"]}`', '']
    path = os.path.join(out, 'report.md')
    with open(path, 'w') as stream:
        stream.write('\n'.join(lines))
    write_json(os.path.join(out, 'tuning.json'), {
        **summary, 'paper_gains': paper, 'tuned_gains': tuned,
        'best_trials': [{'number': t.number, 'values': list(t.values), 'params': t.params}
                        for t in front],
        'paper_case': paper_metrics,
        'fresh_cases': {label: {k: v for k, v in r.items() if k != 'settle_runs'}
                        for label, r in fresh.items()}})
    return path


def _case_metrics(trace):
    return compute_metrics(trace)
