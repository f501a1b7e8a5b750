"""Elementary nonlinearities of the paper, vectorised over numpy arrays.

All functions are odd and elementwise, so they work unchanged on one run
(scalars) and on a batch of runs (arrays).
"""
import numpy as np

__all__ = ['sgn', 'sat', 'sig', 'switch']


def sgn(a):
    """Signum with sgn(0) = 0 (the paper's sgn in Eqs. 14, 15, 21, 27)."""
    return np.sign(a)


def sat(a, phi):
    """Saturation of Eq. 32: sgn(a) outside the layer |a| > phi, a / phi inside.

    ``phi`` must be positive; use :func:`switch` to select sgn for phi == 0.
    """
    return np.clip(np.asarray(a, dtype=float) / phi, -1.0, 1.0)


def switch(a, phi):
    """The switching function of the laws: sgn(a) if phi == 0, else sat(a / phi) (Eq. 32)."""
    return sgn(a) if phi == 0.0 else sat(a, phi)


def sig(a, r):
    """Signed power sig(a)^r = |a|^r sgn(a): the real odd root the paper writes a^(p/q)."""
    return np.abs(a) ** r * np.sign(a)
