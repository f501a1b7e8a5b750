"""The batch closed loop compiled (numba): plant RK4 with ZOH and substeps, the observer
(Eqs. 13-15 and its filter), every control law, the actuator clip, and the tuner's metrics
accumulated in the loop.

It is :func:`nftsmc_core.sim.simulate` on a batch, written out per run in scalar float code
(the loop: nftsmc_core/_batch_loop.py) and compiled once per plant model, cached on disk
(:func:`kernel_for`): numpy pays its per-call overhead on every one of the 10 000 samples x
10 substeps of a run, however few lanes it has, the kernel does not.  No fastmath: every
operation is the numpy path's, in its order, so the two agree to rounding
(tests/core/test_kernel.py holds them to 1e-9); a non-finite value follows IEEE as numpy's
does (``error_model='numpy'``).

A plant runs here when it carries a :class:`~nftsmc_core.plants.CompiledModel`: its f, b,
their gradients and d as numba functions of ``(t, x1, x2, x3, c, tt)`` (d also takes u
before ``c``), where ``c`` is the run's row of coefficients (the examples keep the phase of
d0 there: nftsmc_core.compiled_examples) and ``tt`` what the model's ``time_terms(t)``
gives at that t, computed once per instant for the whole batch (the examples' sin(10 t),
cos(10 t), √t: most of a sample's cost, were they computed per run).  How a user writes
one: docs/theory.md §8.  What cannot run here (a plant without one, or no numba) runs on
the numpy path of :func:`~nftsmc_core.sim.simulate`; :attr:`BatchResult.compiled` says
which ran.  Schedules and controller outages are the offline simulator's only.
"""
from dataclasses import dataclass
import hashlib
import importlib
import importlib.util
import inspect
import math
import os
import pathlib
import sys
import tempfile
import types

import numpy as np

from .controller import pole_placement_gains
from .metrics import SETTLE_THRESHOLD, settle_time, settle_time_after
from .params import REFERENCE_PARAMS
from .plants import CompiledModel
from .reference import make_reference
from .sim import SIGNALS, Trace, simulate

__all__ = ['CompiledModel', 'BatchResult', 'simulate_batch', 'simulate_candidates',
           'available', 'LAW_CODES', 'STRUCTURE', 'jit', 'model_functions', 'kernel_for',
           'cache_folder', 'set_threads']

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


def set_threads(count):
    """Run the kernel on at most ``count`` threads from this thread on (numba's threads;
    all cores by default, ``NUMBA_NUM_THREADS``).

    Parameters
    ----------
    count : int
        The threads, at least 1; more than numba started are its number.
    """
    if numba is not None:
        numba.set_num_threads(max(1, min(int(count), numba.config.NUMBA_NUM_THREADS)))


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
    try:
        return numba.njit(cache=True, error_model='numpy')(function)
    except RuntimeError:        # no folder numba can cache in: compiled in each process
        return numba.njit(error_model='numpy')(function)


@dataclass
class BatchResult:
    """What :func:`simulate_batch` returns.

    Parameters
    ----------
    trace : Trace or None
        The recorded signals (shape (n + 1, N) each); None if none were asked for.
    settle : numpy.ndarray
        Each run's settle time (‖e‖ < 1e-2 and staying: ‖x‖ without a reference), NaN
        if not settled.
    peak_u : numpy.ndarray
        Each run's largest |u| (inf if a u was not finite).
    variation : numpy.ndarray
        Each run's Σ|u_k − u_(k−1)| (inf if a u was not finite).
    saturated : numpy.ndarray
        True for a run whose command was clipped at least once.
    compiled : bool
        True if the kernel ran, False if the numpy path did.
    tracking_rms : numpy.ndarray
        Each run's rms of e1 = x1 - r over the second half of its samples (of x1 without
        a reference; NaN if one was not finite).
    """

    trace: object
    settle: np.ndarray
    peak_u: np.ndarray
    variation: np.ndarray
    saturated: np.ndarray
    compiled: bool
    tracking_rms: np.ndarray


def model_functions(model):
    """The numba functions of a compiled model.

    Parameters
    ----------
    model : CompiledModel
        The model; its ``functions`` imported where they are named as 'module:attribute'.

    Returns
    -------
    tuple
        (f, b, grad_f, grad_b, d, time_terms); time_terms gives (0.0,) where the model
        has none.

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
    if len(functions) not in (5, 6):
        raise ValueError('a compiled model has five functions (f, b, grad_f, grad_b, d) and '
                         f'optionally time_terms, got {len(functions)}')
    return functions if len(functions) == 6 else functions + (_no_time_terms,)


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
        The settle bound on ‖e‖ (‖x‖ without a reference), 1e-2 by default.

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
STRUCTURE = ('law', 'derivative_mode', 'use_observer', 'substeps', 'rate_hz',
             *REFERENCE_PARAMS)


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
        The settle bound on ‖e‖ (‖x‖ without a reference), 1e-2 by default.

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
    functions = model_functions(model)
    params = param_sets[0]               # what STRUCTURE names is the same in every set
    runs, sets = x0.shape[1], len(param_sets)
    period = 1.0 / params['rate_hz']
    n = int(round(duration * params['rate_hz']))
    coefficients = np.atleast_1d(np.asarray(model.coefficients, dtype=float))
    if coefficients.ndim != 1 and coefficients.shape[0] not in (1, runs):
        raise ValueError(f'the compiled model has coefficients for {coefficients.shape[0]} '
                         f'runs, x0 for {runs}')
    coefficients = np.tile(_per_run(coefficients, (runs, coefficients.shape[-1])), (sets, 1))
    vectors = np.repeat(np.array([_params_vector(p) for p in param_sets]), runs, axis=0)
    record = tuple(record)
    slots = np.array([record.index(name) if name in record else -1 for name in SIGNALS])
    recorded = np.empty((n + 1 if record else 1, max(len(record), 1), sets * runs))
    figures = np.empty((5, sets * runs))
    run_batch, time_table = kernel_for(functions)
    terms = time_table(n, period, int(params['substeps']), len(functions[-1](0.0)))
    reference = make_reference(params)
    # r at each sample, once for all runs: the expressions of sim.simulate, so the same floats
    table = np.zeros((n + 1, 5)) if reference is None else \
        np.array([reference.at(k * period) for k in range(n + 1)])
    run_batch(terms, coefficients,
               np.tile(_per_run(model.delta_f, (runs,)), sets),
               np.tile(_per_run(model.delta_b, (runs,)), sets), np.tile(x0, (1, sets)),
               vectors, LAW_CODES[params['law']], params['derivative_mode'] == 'analytic',
               bool(params['use_observer']), table, reference is not None, _track_from(n),
               n, period, int(params['substeps']), bool(record), slots, threshold, recorded,
               figures)
    t = np.arange(n + 1) * period
    trace = None
    if record:
        signals = {name: recorded[:, slot, :] for slot, name in enumerate(record)}
        trace = Trace(t, signals, {'plant': plant.name, 'example': plant.example,
                                   'duration': duration, 'params': dict(params)})
    settle = settle_time_after(t, figures[0])
    shares = [slice(i * runs, (i + 1) * runs) for i in range(sets)]
    return [BatchResult(trace, settle[share], figures[1, share], figures[2, share],
                        figures[3, share] > 0.5, True, figures[4, share]) for share in shares]


def _track_from(n):
    """The first sample of the tracking figure: the second half of samples 0 .. n."""
    return (n + 1) // 2


def _numpy_batch(plant, params, duration, x0, record, threshold):
    names = tuple(dict.fromkeys(('x1', 'x2', 'x3', 'u', 'saturated', 'r', 'r_dot', 'r_ddot',
                                 'e1', *record)))
    with np.errstate(all='ignore'):
        trace = simulate(plant, params, duration=duration, x0=x0, record=names)
        error = trace.error
        norm = np.sqrt(np.sum(error * error, axis=1))
        settle = np.atleast_1d(settle_time(trace.t, norm, threshold)).astype(float)
        u = trace['u']
        finite = np.isfinite(u).all(axis=0)
        peak = np.where(finite, np.max(np.abs(np.nan_to_num(u, nan=np.inf)), axis=0), np.inf)
        variation = np.where(finite, np.sum(np.abs(np.diff(u, axis=0)), axis=0), np.inf)
        e1 = trace['e1'][_track_from(trace.t.size - 1):]
        tracking = np.sqrt(np.mean(e1 * e1, axis=0))
    saturated = np.asarray(np.nansum(trace['saturated'], axis=0)) > 0
    kept = Trace(trace.t, {name: trace[name] for name in record}, trace.meta) if record \
        else None
    return BatchResult(kept, settle, peak, variation, saturated, False,
                       np.atleast_1d(tracking))


# --- the kernel ---------------------------------------------------------------------------
_TEMPLATE = pathlib.Path(__file__).with_name('_batch_loop.py')
_NAMES = ('f', 'b', 'grad_f', 'grad_b', 'd', 'time_terms')
_LOOPS = {}         # the model's functions -> (run_batch, time_table), compiled


def cache_folder():
    """Where the kernels of the plant models and numba's cache of them go:
    ``$NFTSMC_KERNEL_CACHE``, else ``$XDG_CACHE_HOME/nftsmc/kernels`` (~/.cache by default).

    Returns
    -------
    pathlib.Path
        The folder (not created here).
    """
    if os.environ.get('NFTSMC_KERNEL_CACHE'):
        return pathlib.Path(os.environ['NFTSMC_KERNEL_CACHE'])
    base = os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache')
    return pathlib.Path(base) / 'nftsmc' / 'kernels'


def kernel_for(functions):
    """The compiled loop for a model's six functions: ``(run_batch, time_table)``.

    The loop's text (nftsmc_core/_batch_loop.py) becomes a module with the functions
    bound to its names.  Where each is importable by its module and name (the examples,
    a user's plant module), that module is a file in :func:`cache_folder` named by a hash
    of the loop's text, numba's version and the functions' sources, which numba caches
    the compiled loop next to: a process compiles only what no process compiled before
    (a changed plant is another file).  Otherwise it lives in memory and is compiled once
    per process.

    Parameters
    ----------
    functions : tuple
        (f, b, grad_f, grad_b, d, time_terms), numba functions (:func:`model_functions`).

    Returns
    -------
    tuple
        The numba dispatchers ``run_batch`` and ``time_table``, compiled at their first
        call.
    """
    key = tuple(functions)
    if key in _LOOPS:
        return _LOOPS[key]
    text = _TEMPLATE.read_text()
    origins = [_origin(function) for function in functions]
    # what the compiled loop depends on: its text, this package (the helpers and the
    # layout of the params vector are compiled into it, the examples' constants too),
    # numba, and the whole source file of each function
    package = sorted(pathlib.Path(__file__).parent.glob('*.py'))
    digest = hashlib.sha256('\0'.join(
        [text, numba.__version__] + [path.read_text() for path in package]
        + [f'{module}:{name}:{source}' for module, name, source in origins]).encode())
    name = f'nftsmc_kernel_{digest.hexdigest()[:20]}'
    loop = None
    if all(module is not None for module, _, _ in origins):
        loop = _cached_module(name, text, origins)
    cached = loop is not None
    if loop is None:                         # not importable by name, or nowhere to write
        loop = types.ModuleType(name)
        loop.__dict__.update(zip(_NAMES, functions))
        exec(compile(text, f'<{name}>', 'exec'), loop.__dict__)     # noqa: S102 (our text)
    options = {'cache': cached, 'error_model': 'numpy'}
    loop._acceleration = numba.njit(**options)(loop._acceleration)
    loop.time_table = numba.njit(**options)(loop.time_table)
    _LOOPS[key] = (numba.njit(parallel=True, **options)(loop.run_batch), loop.time_table)
    return _LOOPS[key]


def _cached_module(name, text, origins):
    """The loop as the module ``name`` of a file in :func:`cache_folder`, importing the
    functions by name; None if the folder cannot be written."""
    folder = cache_folder()
    path = folder / f'{name}.py'
    prologue = ''.join(f'from {module} import {function} as {local}\n'
                       for (module, function, _), local in zip(origins, _NAMES))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not path.exists():
            with tempfile.NamedTemporaryFile('w', dir=folder, suffix='.tmp',
                                             delete=False) as scratch:
                scratch.write(prologue + text)
            os.replace(scratch.name, path)       # whole, for another process writing it too
    except OSError:
        return None
    spec = importlib.util.spec_from_file_location(name, path)
    loop = importlib.util.module_from_spec(spec)
    sys.modules[name] = loop                     # numba finds it by name in its cache
    spec.loader.exec_module(loop)
    return loop


def _origin(function):
    """(module, name, source) of a numba function, the source its module's whole file;
    module None where it cannot be imported by that name (a closure, __main__, a lambda)."""
    python = getattr(function, 'py_func', function)
    module, name = getattr(python, '__module__', None), getattr(python, '__qualname__', '')
    try:
        source = pathlib.Path(inspect.getsourcefile(python)).read_text()
    except (OSError, TypeError):
        source = repr(python)
    try:
        importable = (module not in (None, '__main__') and '.' not in name
                      and getattr(importlib.import_module(module), name, None) is function)
    except ImportError:
        importable = False
    return (module if importable else None), name, source


# Scalar twins of functions.py's NUMPY ops, NaN passed through as numpy does.

@jit
def _no_time_terms(t):
    return (0.0,)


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


