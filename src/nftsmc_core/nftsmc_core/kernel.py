"""The batch closed loop compiled (numba): plant RK4 with ZOH and substeps, the observer
(Eqs. 13-15 and its filter), every control law, the actuator clip, and the tuner's metrics
accumulated in the loop.

It is :func:`nftsmc_core.sim.simulate` on a batch, written out per run in scalar float code
and compiled once per process: numpy pays its per-call overhead on every one of the
10 000 samples x 10 substeps of a run, however few lanes it has, the kernel does not.  No
fastmath: every operation is the numpy path's, in its order, so the two agree to
rounding (tests/core/test_kernel.py holds them to 1e-9); a non-finite value follows
IEEE as numpy's does (``error_model='numpy'``).

A plant runs here when it carries a :class:`~nftsmc_core.plants.CompiledModel`: its f, b,
their gradients and d as numba functions of ``(t, x1, x2, x3, c)`` (d also takes u before
``c``), where ``c`` is the run's row of coefficients (the examples keep the phase of d0
there: nftsmc_core.compiled_examples).  How a user writes one: docs/theory.md §8.  What
cannot run here (a plant without one, or no numba) runs on the numpy path of
:func:`~nftsmc_core.sim.simulate`; :attr:`BatchResult.compiled` says which ran.  Schedules
and controller outages are the offline simulator's only.
"""
from dataclasses import dataclass
import functools
import importlib
import math

import numpy as np

from .controller import pole_placement_gains
from .metrics import SETTLE_THRESHOLD, settle_time
from .plants import CompiledModel
from .sim import SIGNALS, Trace, simulate

__all__ = ['CompiledModel', 'BatchResult', 'simulate_batch', 'simulate_candidates',
           'available', 'LAW_CODES', 'STRUCTURE', 'jit', 'model_functions']

try:
    import numba
except ImportError:              # the kernel is optional: the numpy path stays
    numba = None

#: The laws as the kernel numbers them.
LAW_CODES = {'nftsmc': 0, 'ftsmc': 1, 'pole_placement': 2, 'smc': 3}
_OBSERVER = ('k', 'beta', 'epsilon', 'tau_d', 'phi_o')
_CONTROLLER = ('c1', 'c0', 'lambda', 'mu', 'eta', 'kappa', 'gamma', 'w_min', 'phi', 'u_max',
               'smc_gain')
# the kernel's params vector: the observer's, p0/q0, the controller's, then pole placement's k̄
(_K, _BETA, _EPS, _TAU, _PHI_O, _R, _C1, _C0, _LAM, _MU, _ETA, _KAPPA, _GAMMA, _WMIN, _PHI,
 _UMAX, _SMC, _K0, _K1, _K2) = range(20)


def available():
    """Whether the kernel can compile here.

    Returns
    -------
    bool
        True if numba is importable, so :func:`simulate_batch` can compile.
    """
    return numba is not None


def jit(function):
    """numba's ``njit`` as the kernel compiles: cached on disk, IEEE errors, no fastmath.

    A plant's :class:`CompiledModel` functions are written with it.

    Parameters
    ----------
    function : callable
        A function of floats (and arrays of floats).

    Returns
    -------
    callable
        Its numba dispatcher; without numba the function as it is (the plant then runs on
        the numpy path).
    """
    if numba is None:
        return function
    return numba.njit(cache=True, error_model='numpy')(function)


@dataclass
class BatchResult:
    """What :func:`simulate_batch` returns.

    Parameters
    ----------
    trace : Trace or None
        The recorded signals (shape (n + 1, N) each); None if none were asked for.
    settle : numpy.ndarray
        Each run's settle time (‖x‖ < 1e-2 and staying), NaN if not settled.
    peak_u : numpy.ndarray
        Each run's largest |u| (inf if a u was not finite).
    variation : numpy.ndarray
        Each run's Σ|u_k − u_(k−1)| (inf if a u was not finite).
    saturated : numpy.ndarray
        True for a run whose command was clipped at least once.
    compiled : bool
        True if the kernel ran, False if the numpy path did.
    """

    trace: object
    settle: np.ndarray
    peak_u: np.ndarray
    variation: np.ndarray
    saturated: np.ndarray
    compiled: bool


def model_functions(model):
    """The five numba functions of a compiled model.

    Parameters
    ----------
    model : CompiledModel
        The model; its ``functions`` imported where they are named as 'module:attribute'.

    Returns
    -------
    tuple
        (f, b, grad_f, grad_b, d).

    Raises
    ------
    ValueError
        If they cannot be imported, or are not five.
    """
    functions = model.functions
    if isinstance(functions, str):
        module_name, _, attribute = functions.partition(':')
        try:
            functions = getattr(importlib.import_module(module_name), attribute)
        except (ImportError, AttributeError, ValueError) as exc:
            raise ValueError(f'cannot load the compiled model {model.functions!r}: {exc}') \
                from None
    functions = tuple(functions)
    if len(functions) != 5:
        raise ValueError('a compiled model has five functions (f, b, grad_f, grad_b, d), '
                         f'got {len(functions)}')
    return functions


def _params_vector(params):
    vector = np.zeros(20)
    for index, name in enumerate(_OBSERVER):
        vector[index] = params[name]
    vector[_R] = params['p0'] / params['q0']
    for index, name in enumerate(_CONTROLLER, start=_C1):
        vector[index] = params[name]
    vector[_K0:_K2 + 1] = pole_placement_gains(params['pp_poles'])
    return vector


def _per_run(value, shape):
    # a writable C copy always: numba compiles anew for a read-only (broadcast) array
    return np.array(np.broadcast_to(np.asarray(value, dtype=float), shape), order='C')


def simulate_batch(plant, params, duration, x0, record=(), threshold=SETTLE_THRESHOLD):
    """A batch of closed loops, compiled where the plant allows it.

    Equal to :func:`~nftsmc_core.sim.simulate` of the same batch (which it calls where the
    kernel cannot run), with the tuner's per-run figures computed on the way.

    Parameters
    ----------
    plant : Plant
        The plant of the batch; its ``compiled`` form, if any, is what the kernel runs.
    params : mapping
        A validated parameter set.
    duration : float
        Seconds of model time.
    x0 : array_like
        The initial states, shape (3, N).
    record : tuple of str, optional
        The signals of :data:`~nftsmc_core.sim.SIGNALS` to keep; () by default (the figures
        only, nothing of size n kept).
    threshold : float, optional
        The settle bound on ‖x‖, 1e-2 by default.

    Returns
    -------
    BatchResult
        The figures of each run, the trace if asked for, and which path ran.

    Raises
    ------
    ValueError
        If ``duration`` is not > 0, ``x0`` is not of shape (3, N), a name of ``record``
        is not a signal, or the plant's coefficients are for another number of runs.
    """
    x0 = _checked(x0, duration, record)
    if numba is None or plant.compiled is None:
        return _numpy_batch(plant, params, duration, x0, record, threshold)
    return _compiled(plant, [params], duration, x0, record, threshold)[0]


#: What must be the same for parameter sets to share one kernel call.
STRUCTURE = ('law', 'derivative_mode', 'use_observer', 'substeps', 'rate_hz')


def simulate_candidates(plant, param_sets, duration, x0, threshold=SETTLE_THRESHOLD):
    """Several parameter sets, each on the same batch of runs, in one kernel call.

    The P sets x N runs are one batch of P N runs (a tuner's generation): the compilation
    and the per-call overhead are paid once.  Each result equals :func:`simulate_batch`
    of its set alone.

    Parameters
    ----------
    plant : Plant
        The plant of the N runs.
    param_sets : sequence of mapping
        Validated parameter sets.
    duration : float
        Seconds of model time.
    x0 : array_like
        The initial states of the N runs, shape (3, N).
    threshold : float, optional
        The settle bound on ‖x‖, 1e-2 by default.

    Returns
    -------
    list of BatchResult
        One per set, in order, without traces.

    Raises
    ------
    ValueError
        As :func:`simulate_batch`.
    """
    param_sets = list(param_sets)
    shared = {tuple(params[name] for name in STRUCTURE) for params in param_sets}
    if numba is None or plant.compiled is None or len(shared) > 1:
        return [simulate_batch(plant, params, duration, x0, (), threshold)
                for params in param_sets]
    x0 = _checked(x0, duration, ())
    return _compiled(plant, param_sets, duration, x0, (), threshold)


def _checked(x0, duration, record):
    x0 = np.array(x0, dtype=float)
    if x0.ndim != 2 or x0.shape[0] != 3:
        raise ValueError(f'x0 must have shape (3, N), got {x0.shape}')
    if not duration > 0:
        raise ValueError(f'duration must be > 0, got {duration}')
    unknown = set(record) - set(SIGNALS)
    if unknown:
        raise ValueError(f'not signals: {sorted(unknown)}')
    return x0


def _compiled(plant, param_sets, duration, x0, record, threshold):
    """The kernel over len(param_sets) x N runs; a BatchResult per set."""
    model = plant.compiled
    f, b, grad_f, grad_b, d = model_functions(model)
    params = param_sets[0]               # what STRUCTURE names is the same in every set
    runs, sets = x0.shape[1], len(param_sets)
    period = 1.0 / params['rate_hz']
    n = int(round(duration * params['rate_hz']))
    coefficients = np.atleast_1d(np.asarray(model.coefficients, dtype=float))
    if coefficients.ndim != 1 and coefficients.shape[0] != runs:
        raise ValueError(f'the compiled model has coefficients for {coefficients.shape[0]} '
                         f'runs, x0 for {runs}')
    coefficients = np.tile(_per_run(coefficients, (runs, coefficients.shape[-1])), (sets, 1))
    vectors = np.repeat(np.array([_params_vector(p) for p in param_sets]), runs, axis=0)
    recorded = np.empty((n + 1 if record else 1, len(SIGNALS), sets * runs))
    figures = np.empty((5, sets * runs))
    _run_batch(f, b, grad_f, grad_b, d, coefficients,
               np.tile(_per_run(model.delta_f, (runs,)), sets),
               np.tile(_per_run(model.delta_b, (runs,)), sets), np.tile(x0, (1, sets)),
               vectors, LAW_CODES[params['law']], params['derivative_mode'] == 'analytic',
               bool(params['use_observer']), n, period, int(params['substeps']), bool(record),
               threshold, recorded, figures)
    trace = None
    if record:
        t = np.arange(n + 1) * period
        signals = {name: recorded[:, SIGNALS.index(name), :] for name in record}
        for name in ('saturated', 'held'):
            if name in signals:
                signals[name] = signals[name] > 0.5
        trace = Trace(t, signals, {'plant': plant.name, 'example': plant.example,
                                   'duration': duration, 'params': dict(params)})
    last_outside = figures[0].astype(int)
    t_settle = np.minimum(last_outside + 1, n) * period
    settle = np.where(last_outside == n, np.nan, np.where(last_outside < 0, 0.0, t_settle))
    shares = [slice(i * runs, (i + 1) * runs) for i in range(sets)]
    return [BatchResult(trace, settle[share], figures[1, share], figures[2, share],
                        figures[3, share] > 0.5, True) for share in shares]


def _numpy_batch(plant, params, duration, x0, record, threshold):
    names = tuple(dict.fromkeys(('x1', 'x2', 'x3', 'u', 'saturated', *record)))
    with np.errstate(all='ignore'):
        trace = simulate(plant, params, duration=duration, x0=x0, record=names)
        norm = np.sqrt(np.sum(trace.x * trace.x, axis=1))
        settle = np.atleast_1d(settle_time(trace.t, norm, threshold)).astype(float)
        u = trace['u']
        finite = np.isfinite(u).all(axis=0)
        peak = np.where(finite, np.max(np.abs(np.nan_to_num(u, nan=np.inf)), axis=0), np.inf)
        variation = np.where(finite, np.sum(np.abs(np.diff(u, axis=0)), axis=0), np.inf)
    saturated = np.asarray(np.nansum(trace['saturated'], axis=0)) > 0
    kept = Trace(trace.t, {name: trace[name] for name in record}, trace.meta) if record \
        else None
    return BatchResult(kept, settle, peak, variation, saturated, False)


# --- the kernel ---------------------------------------------------------------------------
def _kernel(function, parallel=True):
    # compiled at the first call, for the plant functions it is given (numba does not cache
    # a function that takes functions on disk: paid once per process and plant)
    if numba is None:
        return function
    return numba.njit(parallel=parallel, error_model='numpy')(function)


# Scalar twins of functions.py's NUMPY ops, NaN passed through as numpy does.

@jit
def _sgn(a):
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    return 0.0 if a == a else a            # ±0 -> 0 (as np.sign), NaN -> NaN


@jit
def _switch(a, phi):
    if phi == 0.0:
        return _sgn(a)
    c = a / phi
    return -1.0 if c < -1.0 else 1.0 if c > 1.0 else c


@jit
def _sig(a, r):
    return abs(a) ** r * _sgn(a)


@jit
def _maximum(a, b):
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@jit
def _finite(a):
    return a - a == 0.0


@_kernel
def _run_batch(f, b, grad_f, grad_b, d, coefficients, delta_f, delta_b, x0, params, law,
               analytic, use_observer, n, period, substeps, record, threshold, out, figures):
    runs = x0.shape[1]
    for i in numba.prange(runs):
        p = params[i]                # this run's parameters: a candidate's, in a generation
        c = coefficients[i]
        df, db = delta_f[i], delta_b[i]
        x1, x2, x3 = x0[0, i], x0[1, i], x0[2, i]
        # observer: z, d̂_f and the last sample's (d̂, f, b, u); controller: u, v, (f, b)
        z, dhf = x3, 0.0
        last_dhat = last_f = last_b = last_u = 0.0
        u = 0.0
        v = 0.0
        prev_f = prev_b = 0.0
        last_outside = -1
        peak, variation, saturated_any = 0.0, 0.0, 0.0
        h = period / substeps
        for k in range(n + 1):
            t = k * period
            # the true d of the sample, with the u held from before (as the plant publishes)
            d_true = (d(t, x1, x2, x3, u, c) + df * f(t, x1, x2, x3, c)
                      + db * b(t, x1, x2, x3, c) * u)
            # --- observer: complete the last step, then estimate (Eqs. 13-15)
            if k > 0:
                z = z + period * (last_dhat + last_f + last_b * last_u)          # Eq. 14
                dhf = dhf + period * (last_dhat - dhf) / p[_TAU]
            fo = f(t, x1, x2, x3, c)
            s_o = z - x3                                                       # Eq. 13
            switching = _switch(s_o, p[_PHI_O])
            d_hat = (-p[_K] * s_o - p[_BETA] * switching - p[_EPS] * _sig(s_o, p[_R])
                     - abs(fo) * switching) - fo                               # Eq. 15
            dhf_dot = (d_hat - dhf) / p[_TAU]
            last_dhat, last_f, last_b = d_hat, fo, b(t, x1, x2, x3, c)
            # --- controller
            if use_observer:
                e, e_dot = dhf, dhf_dot
            else:
                e, e_dot = 0.0, 0.0
            u_prev = u
            fk = f(t, x1, x2, x3, c)
            bk = b(t, x1, x2, x3, c)
            x3_dot = fk + bk * u_prev + e
            s = x3 + p[_C1] * x2 + p[_C0] * x1
            s_dot = x3_dot + p[_C1] * x3 + p[_C0] * x2
            if analytic:
                g1, g2, g3, gt = grad_f(t, x1, x2, x3, c)
                f_dot = g1 * x2 + g2 * x3 + g3 * x3_dot + gt
                g1, g2, g3, gt = grad_b(t, x1, x2, x3, c)
                b_dot = g1 * x2 + g2 * x3 + g3 * x3_dot + gt
                prev_f, prev_b = fk, bk
            elif k == 0:
                f_dot, b_dot = 0.0 * fk, 0.0 * bk
                prev_f, prev_b = fk, bk
            else:
                f_dot = (fk - prev_f) / period
                b_dot = (bk - prev_b) / period
                # keep the last finite history, so one bad sample costs one held command
                prev_f = fk if _finite(fk) else prev_f
                prev_b = bk if _finite(bk) else prev_b
            compensation = (e + period * e_dot) / bk
            v_prev = u_prev + e / bk if k == 0 else v
            if law <= 1:
                s_ddot_free = f_dot + b_dot * u_prev + p[_C1] * x3_dot + p[_C0] * x3
                w = s_dot + p[_LAM] * s
                if law == 0:                                                   # Eqs. 26-27
                    sigma = s + _sig(w, 1.0 / p[_ETA]) / p[_MU]
                    factor = _maximum(abs(w), p[_WMIN]) ** (1.0 - 1.0 / p[_ETA])
                    reaching = (p[_KAPPA] * abs(sigma) ** p[_ETA] * _switch(sigma, p[_PHI])
                                + p[_GAMMA] * sigma)
                    w_dot = -p[_MU] * p[_ETA] * factor * (s_dot + reaching)
                    v_dot = (w_dot - p[_LAM] * s_dot - s_ddot_free) / bk
                else:                                                          # Eqs. 20-21
                    sigma = w + p[_MU] * _sig(s, p[_ETA])
                    singular = p[_MU] * p[_ETA] * abs(s) ** (p[_ETA] - 1.0)
                    reaching = (p[_KAPPA] * abs(sigma) ** p[_ETA] * _switch(sigma, p[_PHI])
                                + p[_GAMMA] * sigma)
                    s_ddot = -reaching - (p[_LAM] + singular) * s_dot
                    v_dot = (s_ddot - s_ddot_free) / bk
                u_raw = v_prev + period * (v_dot - e * b_dot / bk ** 2) - compensation
            else:
                if law == 2:                                                   # Eqs. 4-6
                    u_raw = (-fk - p[_K0] * x1 - p[_K1] * x2 - p[_K2] * x3 - e) / bk
                else:
                    u_raw = (-fk - e - p[_C1] * x3 - p[_C0] * x2 - p[_LAM] * s
                             - p[_SMC] * _switch(s, p[_PHI])) / bk
                w = s_dot + p[_LAM] * s
                sigma = s
            held = not _finite(u_raw)
            if held:
                u_raw = u_prev
            u_max = p[_UMAX]
            u = -u_max if u_raw < -u_max else u_max if u_raw > u_max else u_raw  # Eq. 32's clip
            saturated = abs(u_raw) > u_max
            if not (held or not _finite(compensation)):
                v = u + compensation
            else:
                v = v_prev
            last_u = u
            # --- the figures, and the record
            norm = math.sqrt(x1 * x1 + x2 * x2 + x3 * x3)
            if not norm < threshold:
                last_outside = k
            if _finite(u):
                if abs(u) > peak:
                    peak = abs(u)
                if k > 0:
                    variation += abs(u - u_prev)
            else:
                peak = variation = math.inf
            if saturated:
                saturated_any = 1.0
            if record:
                row = out[k]
                row[0, i], row[1, i], row[2, i] = x1, x2, x3
                row[3, i], row[4, i], row[5, i] = u, (u - u_prev) / period, d_true
                row[6, i], row[7, i], row[8, i], row[9, i] = d_hat, dhf, dhf_dot, s_o
                row[10, i], row[11, i], row[12, i], row[13, i] = s, s_dot, w, sigma
                row[14, i] = 1.0 if saturated else 0.0
                row[15, i] = 1.0 if held else 0.0
            # --- the plant over [t_k, t_(k+1)) with u held: RK4 substeps (sim._rk4)
            if k < n:
                for j in range(substeps):
                    ti = t + j * h
                    a3 = _acceleration(f, b, d, c, df, db, ti, x1, x2, x3, u)
                    b1, b2 = x2 + h / 2 * x3, x3 + h / 2 * a3
                    b3 = _acceleration(f, b, d, c, df, db, ti + h / 2, x1 + h / 2 * x2, b1, b2,
                                       u)
                    c1, c2 = x2 + h / 2 * b2, x3 + h / 2 * b3
                    c3 = _acceleration(f, b, d, c, df, db, ti + h / 2, x1 + h / 2 * b1, c1, c2,
                                       u)
                    d1, d2 = x2 + h * c2, x3 + h * c3
                    d3 = _acceleration(f, b, d, c, df, db, ti + h, x1 + h * c1, d1, d2, u)
                    x1, x2, x3 = (x1 + h / 6 * (x2 + 2 * b1 + 2 * c1 + d1),
                                  x2 + h / 6 * (x3 + 2 * b2 + 2 * c2 + d2),
                                  x3 + h / 6 * (a3 + 2 * b3 + 2 * c3 + d3))
        figures[0, i] = last_outside
        figures[1, i] = peak
        figures[2, i] = variation
        figures[3, i] = saturated_any
        figures[4, i] = 0.0


@functools.partial(_kernel, parallel=False)
def _acceleration(f, b, d, c, df, db, t, x1, x2, x3, u):
    """x3' = f + b u + d of the true plant (Plant.acceleration)."""
    fk = f(t, x1, x2, x3, c)
    bk = b(t, x1, x2, x3, c)
    return fk + bk * u + (d(t, x1, x2, x3, u, c) + df * fk + db * bk * u)
