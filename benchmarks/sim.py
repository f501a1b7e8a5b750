"""Simulated seconds per wall second of the offline simulator, and µs per sample.

    bash scripts/bench.sh sim [--runs N] [--duration S] [--seed SEED] [--ivp-duration S]

Three paths run on Example 1 in the same process, one after the other:

single
    One run of :func:`nftsmc_core.sim.simulate` (ZOH, RK4 substeps) from the
    paper's x(0).
batch
    N Monte-Carlo runs at once (vectorised ``simulate``): each component of
    x(0) is the paper's value plus U(-0.5, 0.5), and the phase of d0 is
    U(0, 2π), both drawn from ``numpy.random.default_rng(seed)`` (x(0) first).
compiled
    The same batch on the compiled kernel (:func:`nftsmc_core.kernel.simulate_batch`,
    the tuner's figures only), after its compilation, which is timed apart: from an
    empty cache in a process of its own, and loaded from the disk cache here (on one
    run of one sample); its settle times are checked against the vectorised batch's.
solve_ivp
    The same closed loop, the same observer and controller classes called in
    the same order (``simulate`` with the :class:`IvpZoh` integrator), but the plant
    is integrated between samples by ``scipy.integrate.solve_ivp`` (RK45,
    rtol 1e-8, atol 1e-10) with u_k held.  It starts from the paper's x(0), so
    its trajectory is also an accuracy cross-check of the single run.

per sample
    The cost of one sample in a ROS node, for each example: the controller's
    ``step``, the observer's ``estimate`` + ``update`` and the plant's RK4 substeps,
    best of 7 ``timeit`` repeats, on Python floats (the nodes' path) and, for
    comparison, on 0-d numpy arrays (the batch path on one run).

The output is a markdown block (tables, cross-checks, machine) for
docs/benchmarks.md.  Wall times are single measurements on whatever else the
machine is doing; they are figures for the docs, not a timed test.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import timeit
import time

import numpy as np
import scipy.integrate  # imported before the clocks start: no path pays it

from nftsmc_core.controller import Controller
from nftsmc_core.kernel import simulate_batch
from nftsmc_core.metrics import SETTLE_THRESHOLD, settle_time
from nftsmc_core.observer import TSMObserver
from nftsmc_core.params import controller_params, for_example, observer_params
from nftsmc_core.plants import EXAMPLES, example1
from nftsmc_core.sim import rk4_zoh, simulate

from .common import add_duration, machine, parser, positive_int, run

SPEEDUP_GOAL = 100.0
COMPILED_GOAL = 500.0     # the compiled batch / solve_ivp, in sim-s per wall-s
WALL_GOALS = {64: 1.0, 1000: 10.0}   # runs of 10 s -> wall s of the compiled batch
# µs per sample on this project's reference machine (docs/benchmarks.md)
SAMPLE_GOALS_US = {'controller': 20.0, 'plant': 40.0}
IVP_OPTIONS = {'method': 'RK45', 'rtol': 1e-8, 'atol': 1e-10}
X0_SPREAD = 0.5   # half-width of the uniform box around the paper's x(0)
EXAMPLE = 1


def main(argv=None):
    cmd = parser('sim', 'simulated seconds per wall second: single, batch and solve_ivp paths')
    cmd.add_argument('--runs', type=positive_int, default=1000,
                     help='Monte-Carlo runs of the batch path (default 1000)')
    add_duration(cmd, 10.0, 'simulated seconds of the single and batch paths', _seconds)
    cmd.add_argument('--seed', type=int, default=0,
                     help='seed of the random x(0) and disturbance phases (default 0)')
    cmd.add_argument('--ivp-duration', type=_seconds, default=None, metavar='S',
                     help='simulated seconds of the solve_ivp path (default: --duration)')
    run(cmd, _bench, argv)


def _seconds(text):
    """A duration of at least one sample period (else there is nothing to time)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    period = 1.0 / _params()['rate_hz']
    if not np.isfinite(value) or value < period:
        raise argparse.ArgumentTypeError(
            f'must be a finite number >= one sample period ({period:g} s), got {text}')
    return value


def _params():
    return for_example(EXAMPLE)


def _bench(args):
    """Run the three paths and print the markdown report; returns the exit status 0."""
    params = _params()
    ivp_duration = args.duration if args.ivp_duration is None else args.ivp_duration
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan')
    states = ('x1', 'x2', 'x3')

    # Only the simulations are timed: drawing the inputs and the settle times are not.
    single, wall_single = _timed(simulate, example1(), params, duration=args.duration,
                                 record=states)
    plant, x0 = _monte_carlo(args.runs, args.seed)
    batch, wall_batch = _timed(simulate, plant, params, duration=args.duration, x0=x0,
                               record=states)
    settle = _settle_times(batch)
    del batch   # the largest buffers of the run; free them before path C
    wall_cold = _cold_compile()
    _, wall_compile = _timed(simulate_batch, example1(phase=np.zeros(1)), params,
                             1.0 / params['rate_hz'], x0[:, :1])
    compiled, wall_compiled = _timed(simulate_batch, plant, params, args.duration, x0)
    settle_gap = float(np.nanmax(np.abs(compiled.settle - settle), initial=0.0))
    same_settled = bool(np.array_equal(np.isfinite(compiled.settle), np.isfinite(settle)))
    integrator = IvpZoh()
    ivp, wall_ivp = _timed(simulate, example1(), params, duration=ivp_duration, record=states,
                           integrator=integrator)

    span = float(single.t[-1])
    rows = [
        ('single: RK4 ZOH', 1, span, wall_single),
        ('batch: RK4 ZOH, vectorised', args.runs, args.runs * span, wall_batch),
        ('batch: compiled kernel', args.runs, args.runs * span, wall_compiled),
        ('solve_ivp: RK45 between samples', 1, float(ivp.t[-1]), wall_ivp),
    ]
    rate_ivp = float(ivp.t[-1]) / wall_ivp
    speedup = (args.runs * span / wall_batch) / rate_ivp
    compiled_speedup = (args.runs * span / wall_compiled) / rate_ivp
    # The ZOH trajectories share the sample instants, so compare them sample by sample.
    common = min(single.t.size, ivp.t.size)
    deviation = float(np.max(np.abs(ivp.x[:common] - single.x[:common])))
    nfev_per_sample = integrator.nfev / max(ivp.t.size - 1, 1)
    print(_report(params, rows, rate_ivp, speedup, deviation, common, settle, nfev_per_sample,
                  args, load))
    verdict = 'met' if compiled_speedup >= COMPILED_GOAL else 'NOT met'
    wall_goal = WALL_GOALS.get(args.runs) if args.duration == 10.0 else None
    wall_verdict = '' if wall_goal is None else (
        f' (goal for {args.runs} runs of 10 s: <= {wall_goal:g} s: '
        f'{"met" if wall_compiled <= wall_goal else "NOT met"})')
    print(f'\nCompiled batch: {wall_compiled:.3f} s{wall_verdict}; / solve_ivp: '
          f'**{_figure(compiled_speedup)}x** (goal >= {COMPILED_GOAL:g}x: {verdict}). '
          f'Apart: its compilation from an empty cache {wall_cold:.1f} s (a process of its '
          f'own), loading it from the disk cache {wall_compile:.2f} s (this process). '
          f'Settle times against the vectorised batch: max |Δ| {settle_gap:.1e} s, '
          f'{"the same" if same_settled else "NOT the same"} runs settled.')
    print()
    print(_per_sample_report())
    return 0


def _per_sample_us(example, as_arrays, number=2000):
    """{part: µs per sample} of one run of ``example`` at a mid-transient state."""
    params, plant = for_example(example), EXAMPLES[example]()
    cast = np.asarray if as_arrays else float
    x = tuple(cast(v) for v in (0.1, -0.2, 0.3))
    t, dt, u = cast(0.5), cast(1.0 / params['rate_hz']), cast(0.2)
    controller = Controller(plant, controller_params(params))
    observer = TSMObserver(plant, observer_params(params))
    observer.reset(x[2])

    def observe():
        observer.estimate(t, x, dt)
        observer.update(u)

    parts = {
        'controller': lambda: controller.step(t, x, cast(0.1), cast(0.01), dt),
        'observer': observe,
        'plant': lambda: rk4_zoh(plant, t, x, u, dt, params['substeps']),
    }
    return {name: 1e6 * min(timeit.repeat(call, number=number, repeat=7)) / number
            for name, call in parts.items()}


def _per_sample_report():
    """The per-sample table: floats (the nodes) and numpy (0-d arrays), with the goals."""
    lines = ['### Per sample, one run (µs, best of 7 timeit repeats)', '',
             '| example | part | floats (nodes) | numpy 0-d | goal |', '|---|---|---:|---:|---:|']
    verdicts = []
    for example in (1, 2):
        fast, numpy_path = _per_sample_us(example, False), _per_sample_us(example, True)
        for name, us in fast.items():
            goal = SAMPLE_GOALS_US.get(name)
            lines.append(f'| {example} | {name} | {us:.1f} | {numpy_path[name]:.1f} | '
                         + (f'≤ {goal:g}' if goal else '') + ' |')
            if goal:
                verdicts.append(us <= goal)
    params = for_example(1)
    lines += ['', f'Plant: {params["substeps"]} RK4 substeps per sample. Goals '
              + ('met.' if all(verdicts) else 'NOT met.')]
    return '\n'.join(lines)


def _cold_compile():
    """Seconds a fresh process takes to compile the kernel for Example 1 with an empty
    cache (its own temporary NFTSMC_KERNEL_CACHE), on one run of one sample."""
    script = ('import time, numpy as np\n'
              'from nftsmc_core import kernel, params\n'
              'from nftsmc_core.plants import example1\n'
              'p = params.for_example(1)\n'
              'start = time.perf_counter()\n'
              'kernel.simulate_batch(example1(np.zeros(1)), p, 1 / p["rate_hz"],\n'
              '                      np.array(p["x0"])[:, None])\n'
              'print(time.perf_counter() - start)\n')
    with tempfile.TemporaryDirectory() as folder:
        env = {**os.environ, 'NFTSMC_KERNEL_CACHE': folder, 'NUMBA_CACHE_DIR': folder,
               'PYTHONPATH': os.pathsep.join(sys.path)}
        done = subprocess.run([sys.executable, '-c', script], env=env, check=True,
                              capture_output=True, text=True)
    return float(done.stdout.split()[-1])


def _timed(function, *args, **kwargs):
    """``(function(*args, **kwargs), wall seconds)``, timed with :func:`time.perf_counter`."""
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - start


def _monte_carlo(runs, seed):
    """The batch of path B: Example 1 with per-run d0 phases, and x(0) of shape (3, runs).

    x(0) = paper x(0) + U(-X0_SPREAD, X0_SPREAD) per component, then the phases
    U(0, 2π), drawn in that order from ``numpy.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    x0 = np.asarray(example1().x0)[:, None] + rng.uniform(-X0_SPREAD, X0_SPREAD, (3, runs))
    phase = rng.uniform(0.0, 2.0 * np.pi, runs)
    return example1(phase=phase), x0


def _settle_times(trace):
    """Settle time of each run of a batch trace (NaN: not settled).

    ‖x‖ is built in the x1 buffer, in place, so no (n, 3, N) copy is made on
    top of the three recorded buffers; the trace's x1 is overwritten.
    """
    norm = trace['x1']
    norm *= norm
    norm += trace['x2'] ** 2
    norm += trace['x3'] ** 2
    np.sqrt(norm, out=norm)
    return settle_time(trace.t, norm)


class IvpZoh:
    """An integrator for :func:`~nftsmc_core.sim.simulate`: ``solve_ivp`` over one sample.

    The closed loop, its objects and its call order stay those of ``simulate``;
    only the plant's motion between t_k and t_(k+1) (u_k held) is computed by
    ``scipy.integrate.solve_ivp`` with :data:`IVP_OPTIONS`.  ``nfev`` counts the
    right-hand-side evaluations.
    """

    def __init__(self):
        self._solve = scipy.integrate.solve_ivp
        self.nfev = 0

    def __call__(self, plant, t, x, u, period, substeps):
        solution = self._solve(_plant_rhs, (t, t + period), np.asarray(x, dtype=float),
                               args=(plant, u), **IVP_OPTIONS)
        if not solution.success:
            raise RuntimeError(f'solve_ivp failed at t = {t:g} s: {solution.message}')
        self.nfev += solution.nfev
        return tuple(solution.y[:, -1])


def _plant_rhs(t, y, plant, u):
    # solve_ivp wants an array; Plant.rhs returns a tuple.
    return np.array(plant.rhs(t, y, u), dtype=float)


def _report(params, rows, rate_ivp, speedup, deviation, common, settle, nfev_per_sample, args,
            load):
    """The markdown block printed by ``bench``."""
    period = 1.0 / params['rate_hz']
    settled = np.isfinite(settle)
    max_settle = f'{np.max(settle[settled]):.3f} s' if settled.any() else 'n/a'
    lines = [
        f'### Example {EXAMPLE}, {params["rate_hz"]:g} Hz, ZOH, '
        f'{params["substeps"]} RK4 substeps per sample, law {params["law"]}',
        '',
        '| path | runs | simulated s | wall s | sim-s per wall-s | ratio to solve_ivp |',
        '|---|---:|---:|---:|---:|---:|',
    ]
    for name, runs, simulated, wall in rows:
        rate = simulated / wall
        lines.append(f'| {name} | {runs} | {simulated:g} | {wall:.3f} | {_figure(rate)} | '
                     f'{_figure(rate / rate_ivp)}x |')
    verdict = 'met' if speedup >= SPEEDUP_GOAL else 'NOT met'
    lines += [
        '',
        f'Batch / solve_ivp: **{_figure(speedup)}x** in sim-s per wall-s '
        f'(goal >= {SPEEDUP_GOAL:g}x: {verdict}).',
        '',
        'Cross-checks:',
        '',
        f'- solve_ivp ({IVP_OPTIONS["method"]}, rtol {_tolerance(IVP_OPTIONS["rtol"])}, '
        f'atol {_tolerance(IVP_OPTIONS["atol"])}) vs single RK4 run, same closed loop: '
        f'max |Δx| = {deviation:.2e} over {(common - 1) * period:g} s ({common} samples).',
        # Explains the solve_ivp rate: RK4 ZOH costs 4 evaluations per substep.
        f'- plant right-hand-side evaluations per sample: solve_ivp '
        f'{nfev_per_sample:.1f}, RK4 ZOH {4 * params["substeps"]}.',
        f'- batch: x(0) = paper x(0) + U(-{X0_SPREAD:g}, {X0_SPREAD:g}) per component, '
        f'd0 phase U(0, 2π), seed {args.seed}; '
        f'{int(settled.sum())}/{settle.size} runs settled (‖x‖ < {SETTLE_THRESHOLD:g} '
        f'and staying) within {args.duration:g} s, max settle time {max_settle}.',
        '',
        'Machine: ' + machine() + f'; load average (1 min) at start {load:.2f}.',
    ]
    return '\n'.join(lines)


def _figure(value):
    """A rate for the table: three significant figures, no exponent."""
    if value >= 100:
        return f'{value:,.0f}'
    return f'{value:.3g}'


def _tolerance(value):
    """1e-08 -> '1e-8'."""
    mantissa, exponent = f'{value:.0e}'.split('e')
    return f'{mantissa}e{int(exponent)}'


if __name__ == '__main__':
    main()
