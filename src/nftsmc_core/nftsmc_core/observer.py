"""Terminal-sliding-mode disturbance observer, Eqs. 13-15, as printed.

    s_o = z - x3                                                      (Eq. 13)
    z'  = -k s_o - β sgn(s_o) - ε sig(s_o)^(p0/q0) - |f| sgn(s_o) + b u (Eq. 14)
    d̂   = -k s_o - β sgn(s_o) - ε sig(s_o)^(p0/q0) - |f| sgn(s_o) - f   (Eq. 15)

The raw d̂ switches with amplitude about β + |f| in sliding mode, so the
observer also keeps a first-order low-pass d̂_f (time constant τ_d) and its
rate d̂_f' = (d̂ - d̂_f) / τ_d, which is what the controller uses.

Discrete time (one sample Ts, DESIGN §5): :meth:`TSMObserver.estimate` on
x_k returns d̂_k, d̂_f,k, d̂_f',k and steps the filter; :meth:`TSMObserver.update`
on the command u_k steps z_(k+1) = z_k + Ts z'_k.
"""
from dataclasses import dataclass

import numpy as np

from .functions import sig, switch

__all__ = ['ObserverEstimate', 'TSMObserver', 'observer_injection']


def observer_injection(s_o, f, params):
    """The common part of Eqs. 14 and 15: -k s_o - β sgn - ε sig^(p0/q0) - |f| sgn.

    With Φ_o > 0 the sgn of both switching terms becomes sat(s_o/Φ_o) (Eq. 32).
    """
    switching = switch(s_o, params['phi_o'])
    return (-params['k'] * s_o - params['beta'] * switching
            - params['epsilon'] * sig(s_o, params['p0'] / params['q0'])
            - np.abs(f) * switching)


@dataclass(frozen=True)
class ObserverEstimate:
    """What the observer publishes for sample k."""

    s_o: object
    d_hat: object
    d_hat_f: object
    d_hat_f_dot: object


class TSMObserver:
    """Eqs. 13-15 with a filtered estimate; explicit state (z, d̂_f), no I/O.

    ``params`` is a validated mapping (see :mod:`nftsmc_core.params`); it may be
    replaced between samples (live tuning) and is read once per call.
    """

    def __init__(self, plant, params):
        self.plant = plant
        self.params = params
        self.z = None
        self.d_hat_f = None
        self._pending = None   # (s_o, d̂, f, b) of the last estimate, for update()

    def reset(self, x3):
        """z(0) = x3(0), d̂_f(0) = 0."""
        self.z = np.array(x3, dtype=float)
        self.d_hat_f = np.zeros_like(self.z)
        self._pending = None

    def estimate(self, t, x, dt):
        """d̂_k from (z_k, x_k) (Eqs. 13, 15); then d̂_f,(k+1) = d̂_f,k + dt (d̂_k - d̂_f,k)/τ_d."""
        if self.z is None:
            self.reset(x[2])
        p = self.params
        f = self.plant.f(x, t)
        s_o = self.z - x[2]                                      # Eq. 13
        d_hat = observer_injection(s_o, f, p) - f                # Eq. 15
        d_hat_f = self.d_hat_f
        d_hat_f_dot = (d_hat - d_hat_f) / p['tau_d']
        self.d_hat_f = d_hat_f + dt * d_hat_f_dot
        self._pending = (d_hat, f, self.plant.b(x, t))
        return ObserverEstimate(s_o, d_hat, d_hat_f, d_hat_f_dot)

    def update(self, u, dt):
        """z_(k+1) = z_k + dt z'_k with z'_k = d̂_k + f_k + b_k u_k (Eq. 14 = Eq. 15 + f + b u)."""
        if self._pending is None:
            raise RuntimeError('update() needs an estimate() of the same sample first')
        d_hat, f, b = self._pending
        self.z = self.z + dt * (d_hat + f + b * u)
        self._pending = None
