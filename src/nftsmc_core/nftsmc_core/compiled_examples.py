"""The paper's two examples in the compilable form of the batch kernel (nftsmc_core.kernel):
the formulas of nftsmc_core.plants, per run, with the phase of d0 in the coefficients
``c = (a, b)`` (d0 expanded as a sin + b cos, as there) and the functions of t alone in the
time terms ``tt``, computed once per instant for the batch.  Imported by the kernel only.

A user plant is written the same way (docs/theory.md §8).
"""
import math

from .kernel import jit
from .plants import LURE_P

__all__ = ['EXAMPLE1', 'EXAMPLE2']


@jit
def _unit_gain(t, x1, x2, x3, c, tt):
    return 1.0


@jit
def _zero_gradient(t, x1, x2, x3, c, tt):
    return 0.0, 0.0, 0.0, 0.0


@jit
def _f1(t, x1, x2, x3, c, tt):
    return -3.0 * x3 - 4.0 * x2 - 2.0 * x1 + x1 * x2


@jit
def _grad_f1(t, x1, x2, x3, c, tt):
    return -2.0 + x2, -4.0 + x1, -3.0, 0.0


@jit
def _time_terms1(t):
    return math.sqrt(t), math.sin(10.0 * t), math.cos(10.0 * t)


@jit
def _d1(t, x1, x2, x3, u, c, tt):
    # Δf = 0.39 sin(x1 x2 + x3 √t), d0 = 0.6 sin(10 t + φ) = a sin(10 t) + b cos(10 t)
    return 0.39 * math.sin(x1 * x2 + x3 * tt[0]) + (c[0] * tt[1] + c[1] * tt[2])


@jit
def _f2(t, x1, x2, x3, c, tt):
    lure = LURE_P * x1              # X(x1) of Eq. 35 is clip(P x1, -1, 1)
    return -6.8 * x1 - 3.9 * x2 - x3 + 12.0 * (-1.0 if lure < -1.0 else
                                               1.0 if lure > 1.0 else lure)


@jit
def _grad_f2(t, x1, x2, x3, c, tt):
    inside = 1.0 if abs(x1) < 1.0 / LURE_P else 0.0
    return -6.8 + 12.0 * LURE_P * inside, -3.9, -1.0, 0.0


@jit
def _time_terms2(t):
    return math.cos(5.0 * t), math.sin(5.0 * t)


@jit
def _d2(t, x1, x2, x3, u, c, tt):
    # d0 = -0.8 cos(5 t + φ) = a cos(5 t) + b sin(5 t)
    return c[0] * tt[0] + c[1] * tt[1]


#: (f, b, grad_f, grad_b, d, time_terms) of Example 1 (Eq. 33) and Example 2 (Eqs. 34-35).
EXAMPLE1 = (_f1, _unit_gain, _grad_f1, _zero_gradient, _d1, _time_terms1)
EXAMPLE2 = (_f2, _unit_gain, _grad_f2, _zero_gradient, _d2, _time_terms2)
