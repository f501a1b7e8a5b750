"""Plant models of the class of Eq. 2 and the paper's two examples.

    x1' = x2,   x2' = x3,   x3' = f(t, x) + b(t, x) u + d(t, x, u)

``f`` and ``b`` are the nominal model, known to observer and controller; ``d``
is the lumped uncertainty Δf + Δb u + d0, known only to the simulator.

Every function of a plant takes time first, then the state, then the input, as
python-control's ``updfcn(t, x, u, params)`` does: ``f(t, x)``, ``b(t, x)``,
``d(t, x, u)``, ``grad_f(t, x)``, ``grad_b(t, x)``, and the methods
``rhs(t, x, u)``, ``acceleration(t, x, u)``, ``gradient(which, t, x)``,
``time_derivative(which, t, x, x3_dot)``.  Nothing checks the order: a function
written as ``f(x, t)`` receives the time as its state.

``x`` is a sequence (x1, x2, x3) whose items are scalars or equally shaped
arrays (a batch of runs), so one definition serves both.  A plant may also
carry a ``scalar`` twin, the same model in Python floats and ``math``, which
one run (a ROS node, a single simulation) uses instead: on a scalar, numpy's
per-call overhead costs more than the arithmetic.

A user-defined plant is a :class:`Plant` built from plain functions and loaded
with ``load_plant('package.module:attribute')``.
"""
from dataclasses import dataclass, field
import importlib
import math
from typing import Callable

import numpy as np

__all__ = ['Plant', 'CompiledModel', 'example1', 'example2', 'EXAMPLES', 'load_plant', 'plant_target']


def _zero_gradient(t, x):
    zero = np.zeros_like(np.asarray(x[0], dtype=float))
    return zero, zero, zero, zero


_ZERO_GRADIENT = (0.0, 0.0, 0.0, 0.0)
_sin, _cos, _sqrt = math.sin, math.cos, math.sqrt   # the scalar twins' hot path


def _zero_gradient_scalar(t, x):
    return _ZERO_GRADIENT


@dataclass(frozen=True)
class CompiledModel:
    """A plant's compilable form, which the batch kernel runs (nftsmc_core.kernel).

    Parameters
    ----------
    functions : str or tuple
        (f, b, grad_f, grad_b, d[, time_terms]) as numba functions
        (``nftsmc_core.kernel.jit``) of ``(t, x1, x2, x3, c, tt)``, d of
        ``(t, x1, x2, x3, u, c, tt)``, grad_* returning (∂/∂x1, ∂/∂x2, ∂/∂x3, ∂/∂t), and
        ``time_terms(t)`` a tuple of floats of t alone, computed once per instant for all
        runs and given to the others as ``tt`` ((0.0,) without it); or 'module:attribute'
        naming that tuple, imported only by the kernel (so a plant costs no numba import
        where nothing compiles).
    coefficients : array_like
        ``c``: shape (m,) or (1, m) for every run alike, or (N, m), row i for run i; ()
        by default.
    delta_f, delta_b : float or numpy.ndarray, optional
        The true d grown by delta_f f + delta_b b u (per run); 0.0 by default.
    """

    functions: object
    coefficients: object = ()
    delta_f: object = 0.0
    delta_b: object = 0.0

    def perturbed(self, delta_f, delta_b):
        """The same model with the true d grown by delta_f f + delta_b b u.

        Parameters
        ----------
        delta_f, delta_b : float or numpy.ndarray
            The relative errors of f and b (per run).

        Returns
        -------
        CompiledModel
            A new model; this one is unchanged.
        """
        return CompiledModel(self.functions, self.coefficients, delta_f, delta_b)


@dataclass(frozen=True)
class Plant:
    """A third-order plant in the form of Eq. 2.

    Every callable takes the time first, then the state (and the input):
    ``(t, x)`` or ``(t, x, u)``, as in python-control.

    Parameters
    ----------
    name : str
        Label used in traces and figures.
    f, b : callable (t, x) -> value
        Nominal drift and input gain (|b| >= δ > 0).
    d : callable (t, x, u) -> value
        Lumped uncertainty, seen only by the plant simulator.
    x0 : tuple of float
        Default initial state (x1, x2, x3): 3 floats.
    grad_f, grad_b : callable (t, x) -> (∂/∂x1, ∂/∂x2, ∂/∂x3, ∂/∂t), optional
        Analytic partial derivatives for the analytic ḟ, ḃ of the controller.
        If omitted (None, the default), central differences of ``f``/``b`` are used.
    example : int or None, optional
        Paper example number (1 or 2), or None (the default) for a user plant.
    info : dict, optional
        Free-form notes on the model; empty by default.  Nothing in nftsmc_core reads it.
    scalar : Plant, optional
        The same model for one run: functions of Python floats, equal to these
        on finite values, which may raise where numpy returns inf or NaN (the
        callers then fall back to these).  None, the default: one run uses these.
    compiled : CompiledModel, optional
        The same model for the compiled batch kernel; None, the default: a batch runs on
        numpy.

    Raises
    ------
    ValueError
        If ``x0`` does not have 3 values.
    """

    name: str
    f: Callable
    b: Callable
    d: Callable
    x0: tuple
    grad_f: Callable | None = None
    grad_b: Callable | None = None
    example: int | None = None
    info: dict = field(default_factory=dict)
    scalar: 'Plant | None' = None
    compiled: CompiledModel | None = None

    def __post_init__(self):
        if len(self.x0) != 3:
            raise ValueError(f'x0 needs 3 values, got {len(self.x0)}')

    def rhs(self, t, x, u):
        """Time derivative of the true state (Eq. 2) with input ``u`` held.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time.
        x : sequence of float or sequence of numpy.ndarray
            The state (x1, x2, x3).
        u : float or numpy.ndarray
            The input.

        Returns
        -------
        tuple
            (x2, x3, x3'), x3' by :meth:`acceleration`.
        """
        return (x[1], x[2], self.acceleration(t, x, u))

    def acceleration(self, t, x, u):
        """x3' = f + b u + d (Eq. 2), the one derivative of the chain that is not a state.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time.
        x : sequence of float or sequence of numpy.ndarray
            The state (x1, x2, x3).
        u : float or numpy.ndarray
            The input.

        Returns
        -------
        float or numpy.ndarray
            x3'.
        """
        return self.f(t, x) + self.b(t, x) * u + self.d(t, x, u)

    def gradient(self, which, t, x):
        """Partial derivatives of ``f`` or ``b``.

        ``grad_f`` or ``grad_b`` where given, else central differences (forward in t, since f
        may need t >= 0).

        Parameters
        ----------
        which : {'f', 'b'}
            The function; anything but 'f' selects ``b``.
        t : float or numpy.ndarray
            Time.
        x : sequence of float or sequence of numpy.ndarray
            The state (x1, x2, x3).

        Returns
        -------
        tuple
            (∂/∂x1, ∂/∂x2, ∂/∂x3, ∂/∂t).
        """
        grad = self.grad_f if which == 'f' else self.grad_b
        if grad is not None:
            return grad(t, x)
        return _central_difference(self.f if which == 'f' else self.b, t, x)

    def time_derivative(self, which, t, x, x3_dot):
        """Analytic d/dt of ``f`` or ``b`` along x' = (x2, x3, x3_dot).

        The chain rule on the partial derivatives of :meth:`gradient`.

        Parameters
        ----------
        which : {'f', 'b'}
            The function; anything but 'f' selects ``b``.
        t : float or numpy.ndarray
            Time.
        x : sequence of float or sequence of numpy.ndarray
            The state (x1, x2, x3).
        x3_dot : float or numpy.ndarray
            x3' (the controller gives its model of it, with the estimate).

        Returns
        -------
        float or numpy.ndarray
            ḟ or ḃ.
        """
        g1, g2, g3, gt = self.gradient(which, t, x)
        return g1 * x[1] + g2 * x[2] + g3 * x3_dot + gt


def _central_difference(fun, t, x, h=1e-6):
    """Numerical (∂/∂x1, ∂/∂x2, ∂/∂x3, ∂/∂t); forward in t, since f may need t >= 0."""
    x = [np.asarray(xi, dtype=float) for xi in x]
    grads = []
    for i in range(3):
        hi, lo = list(x), list(x)
        hi[i] = x[i] + h
        lo[i] = x[i] - h
        grads.append((fun(t, hi) - fun(t, lo)) / (2.0 * h))
    grads.append((fun(t + h, x) - fun(t, x)) / h)
    return tuple(grads)


def example1(phase=0.0):
    """Example 1, Eq. 33: a nonlinear third-order system with Δf and d0.

    Parameters
    ----------
    phase : float or numpy.ndarray, optional
        Shifts d0 (scalar or per-run array) for Monte-Carlo batches; 0.0 by default.

    Returns
    -------
    Plant
        The model, with its ``scalar`` twin for a scalar ``phase``.

    Notes
    -----
    f = -3 x3 - 4 x2 - 2 x1 + x1 x2, b = 1,
    Δf = 0.39 sin(x1 x2 + x3 √t), d0 = 0.6 sin(10 t + phase), x(0) = (-1, 1.5, 1).
    """
    def f(t, x):
        return -3.0 * x[2] - 4.0 * x[1] - 2.0 * x[0] + x[0] * x[1]

    def grad_f(t, x):
        ones = np.ones_like(np.asarray(x[0], dtype=float))
        return -2.0 + x[1], -4.0 + x[0], -3.0 * ones, 0.0 * ones

    # sin(10t + φ) expanded, so a batch of phases costs no array sin per evaluation
    a, b = 0.6 * np.cos(phase), 0.6 * np.sin(phase)
    if np.ndim(phase) == 0:
        a, b = float(a), float(b)

    def d(t, x, u):
        return (0.39 * np.sin(x[0] * x[1] + x[2] * np.sqrt(t))
                + (a * np.sin(10.0 * t) + b * np.cos(10.0 * t)))

    def grad_f_scalar(t, x):
        return -2.0 + x[1], -4.0 + x[0], -3.0, 0.0

    def d_scalar(t, x, u):
        return 0.39 * _sin(x[0] * x[1] + x[2] * _sqrt(t)) + (a * _sin(10.0 * t)
                                                              + b * _cos(10.0 * t))

    x0 = (-1.0, 1.5, 1.0)
    scalar = (Plant('example1', f, _unit_gain, d_scalar, x0, grad_f_scalar,
                    _zero_gradient_scalar, example=1) if np.ndim(phase) == 0 else None)
    compiled = CompiledModel('nftsmc_core.compiled_examples:EXAMPLE1', np.stack([a, b], -1))
    return Plant('example1', f, _unit_gain, d, x0, grad_f, _zero_gradient, example=1,
                 scalar=scalar, compiled=compiled)


LURE_P = 1.5


def example2(phase=0.0):
    """Example 2, Eqs. 34-35: the Lur'e-like chaotic system.

    Parameters
    ----------
    phase : float or numpy.ndarray, optional
        Shifts d0 (scalar or per-run array) for Monte-Carlo batches; 0.0 by default.

    Returns
    -------
    Plant
        The model, with its ``scalar`` twin for a scalar ``phase``.

    Notes
    -----
    f = -6.8 x1 - 3.9 x2 - x3 + 12 X(x1), X(x1) = P x1 if |x1| < 1/P else sgn(x1),
    P = 1.5, b = 1, d0 = -0.8 cos(5 t + phase), x(0) = (0.5, 1, 1).
    """
    def f(t, x):
        # X(x1) of Eq. 35 is exactly clip(P x1, -1, 1).
        return -6.8 * x[0] - 3.9 * x[1] - x[2] + 12.0 * np.clip(LURE_P * x[0], -1.0, 1.0)

    def grad_f(t, x):
        inside = np.abs(x[0]) < 1.0 / LURE_P
        ones = np.ones_like(np.asarray(x[0], dtype=float))
        return -6.8 + 12.0 * LURE_P * inside, -3.9 * ones, -1.0 * ones, 0.0 * ones

    a, b = -0.8 * np.cos(phase), 0.8 * np.sin(phase)   # -0.8 cos(5t + φ), expanded

    def d(t, x, u):
        return a * np.cos(5.0 * t) + b * np.sin(5.0 * t)

    def f_scalar(t, x):
        lure = LURE_P * x[0]
        return -6.8 * x[0] - 3.9 * x[1] - x[2] + 12.0 * (-1.0 if lure < -1.0 else
                                                         1.0 if lure > 1.0 else lure)

    def grad_f_scalar(t, x):
        inside = abs(x[0]) < 1.0 / LURE_P
        return -6.8 + 12.0 * LURE_P * inside, -3.9, -1.0, 0.0

    def d_scalar(t, x, u):
        return a * _cos(5.0 * t) + b * _sin(5.0 * t)

    x0 = (0.5, 1.0, 1.0)
    scalar = None
    if np.ndim(phase) == 0:
        a, b = float(a), float(b)
        scalar = Plant('example2', f_scalar, _unit_gain, d_scalar, x0, grad_f_scalar,
                       _zero_gradient_scalar, example=2)
    compiled = CompiledModel('nftsmc_core.compiled_examples:EXAMPLE2', np.stack([a, b], -1))
    return Plant('example2', f, _unit_gain, d, x0, grad_f, _zero_gradient, example=2,
                 scalar=scalar, compiled=compiled)


def _unit_gain(t, x):
    return 1.0   # broadcasts against a batch; no per-call array


EXAMPLES = {1: example1, 2: example2}


def plant_target(spec):
    """What ``'example1'``, ``'example2'`` or ``'package.module:attribute'`` names.

    Parameters
    ----------
    spec : str
        ``'example1'`` or ``'example2'`` (or ``'1'``, ``'2'``), or
        ``'package.module:attribute'``.

    Returns
    -------
    callable or Plant
        An example's factory, or the attribute (a :class:`Plant` or a callable returning
        one); what the attribute is is not checked here.

    Raises
    ------
    ValueError
        With the reason if ``spec`` is not of that form or cannot be imported.
    """
    for number, factory in EXAMPLES.items():
        if spec in (f'example{number}', str(number)):
            return factory
    module_name, sep, attribute = spec.partition(':')
    if not sep or not module_name or not attribute:
        raise ValueError(f"plant must be example1, example2 or 'module:attribute', got {spec!r}")
    try:
        return getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'cannot load plant {spec!r}: {exc}') from None


def load_plant(spec):
    """Resolve ``'example1'``, ``'example2'`` or ``'package.module:attribute'`` to a Plant.

    The attribute may be a :class:`Plant` or a callable returning one.

    Parameters
    ----------
    spec : str
        What :func:`plant_target` takes.

    Returns
    -------
    Plant
        The plant; a factory or callable is called without arguments.

    Raises
    ------
    ValueError
        With the reason if the spec cannot be loaded, or does not give a Plant.
    """
    target = plant_target(spec)
    plant = target() if callable(target) and not isinstance(target, Plant) else target
    if not isinstance(plant, Plant):
        raise ValueError(f'{spec!r} is not a nftsmc_core.plants.Plant')
    return plant
