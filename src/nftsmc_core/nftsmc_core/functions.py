"""Elementary nonlinearities of the paper, for a batch (numpy) and for one run (floats).

All functions are odd and elementwise.  The laws are written once against an
*ops* namespace: :data:`NUMPY` works on arrays and on scalars alike (a batch of
runs), :data:`FLOATS` on Python floats with builtins, about ten times cheaper per
call for the one run of a ROS node.  The two agree on finite values; where an
intermediate value is not finite, float arithmetic (or ``math`` in the plants'
scalar twins) may raise or ``min``/``max`` may order a NaN differently, so the
callers recompute such a sample with :data:`NUMPY`, whose IEEE semantics define
the result.
"""
from contextlib import nullcontext
import math
from types import SimpleNamespace

import numpy as np

__all__ = ['sgn', 'sat', 'sig', 'switch', 'NUMPY', 'FLOATS', 'FLOAT_ERRORS', 'floats',
           'floats_first', 'bounded']


def sgn(a):
    """Signum with sgn(0) = 0 (the paper's sgn in Eqs. 14, 15, 21, 27).

    Parameters
    ----------
    a : float or numpy.ndarray
        The argument; elementwise.

    Returns
    -------
    float or numpy.ndarray
        -1, 0 or 1 for each element (``numpy.sign``).
    """
    return np.sign(a)


def sat(a, phi):
    """Saturation of Eq. 32: sgn(a) outside the layer |a| > phi, a / phi inside.

    Parameters
    ----------
    a : float or numpy.ndarray
        The argument; elementwise.
    phi : float
        Width of the boundary layer; must be positive: use :func:`switch` to select sgn
        for phi == 0.

    Returns
    -------
    float or numpy.ndarray
        a / phi clipped to [-1, 1], as floats.
    """
    return np.clip(np.asarray(a, dtype=float) / phi, -1.0, 1.0)


def switch(a, phi):
    """The switching function of the laws: sgn(a) if phi == 0, else sat(a / phi) (Eq. 32).

    Parameters
    ----------
    a : float or numpy.ndarray
        The argument; elementwise.
    phi : float
        Boundary layer: 0 selects :func:`sgn`, > 0 :func:`sat`.

    Returns
    -------
    float or numpy.ndarray
        sgn(a) or sat(a / phi) of each element.
    """
    return sgn(a) if phi == 0.0 else sat(a, phi)


def sig(a, r):
    """Signed power sig(a)^r = |a|^r sgn(a): the real odd root the paper writes a^(p/q).

    Parameters
    ----------
    a : float or numpy.ndarray
        The argument; elementwise.
    r : float
        The exponent.

    Returns
    -------
    float or numpy.ndarray
        |a|^r sgn(a) of each element.
    """
    return np.abs(a) ** r * np.sign(a)


def _sgn1(a):
    return float((a > 0.0) - (a < 0.0))


def _clip1(a, low, high):
    return low if a < low else high if a > high else a


def _switch1(a, phi):
    return _sgn1(a) if phi == 0.0 else _clip1(a / phi, -1.0, 1.0)


def _sig1(a, r):
    return abs(a) ** r * _sgn1(a)


NUMPY = SimpleNamespace(abs=np.abs, sig=sig, switch=switch, maximum=np.maximum, clip=np.clip,
                        errors=lambda: np.errstate(all='ignore'))
FLOATS = SimpleNamespace(abs=abs, sig=_sig1, switch=_switch1, maximum=max, clip=_clip1,
                         errors=nullcontext)

# What FLOATS raises where NUMPY returns inf or NaN (0.0 ** -1, 1e200 ** 2, math.sin(inf)).
FLOAT_ERRORS = (ArithmeticError, ValueError)


def floats_first(compute, finite, eligible=True):
    """Compute with :data:`FLOATS` where it applies, else with :data:`NUMPY`.

    ``compute(FLOATS)`` is tried if ``eligible`` (one run, on floats); its result is taken if
    it raises none of :data:`FLOAT_ERRORS` and ``finite(result)`` holds.  Otherwise
    ``compute(NUMPY)`` is returned, computed with numpy's warnings off: numpy defines the
    result of a batch and of a wild sample.

    Parameters
    ----------
    compute : callable
        ``compute(ops)``, with ``ops`` :data:`FLOATS` or :data:`NUMPY`.
    finite : callable
        ``finite(result)``: True if the FLOATS result is finite throughout.
    eligible : bool, optional
        True (the default) if FLOATS applies: one run, on floats.

    Returns
    -------
    result : object
        What ``compute`` returned.
    ops : types.SimpleNamespace
        The namespace it was computed with, :data:`FLOATS` or :data:`NUMPY`.
    """
    if eligible:
        try:
            result = compute(FLOATS)
        except FLOAT_ERRORS:
            result = None
        if result is not None and finite(result):
            return result, FLOATS
    with NUMPY.errors():
        return compute(NUMPY), NUMPY


def floats(*values):
    """True if every value is a Python float: one run, :data:`FLOATS` applies.

    Not np.float64, whose operators are numpy's.

    Parameters
    ----------
    *values : object
        The values to test.

    Returns
    -------
    bool
        True if the type of each value is exactly ``float``.
    """
    for value in values:
        if type(value) is not float:
            return False
    return True


def bounded(*values, limit=math.inf):
    """Whether all values are finite and within ±``limit``: the rule every input of the loop
    is held to (the nodes' messages, a setpoint).

    Parameters
    ----------
    *values : float
        The values.
    limit : float, optional
        The bound on their magnitude; infinite by default.

    Returns
    -------
    bool
        True if so.
    """
    return all(math.isfinite(v) and abs(v) <= limit for v in values)
