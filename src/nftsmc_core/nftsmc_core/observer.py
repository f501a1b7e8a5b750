"""Terminal-sliding-mode disturbance observer, Eqs. 13-15, as printed.

    s_o = z - x3                                                      (Eq. 13)
    z'  = -k s_o - β sgn(s_o) - ε sig(s_o)^(p0/q0) - |f| sgn(s_o) + b u (Eq. 14)
    d̂   = -k s_o - β sgn(s_o) - ε sig(s_o)^(p0/q0) - |f| sgn(s_o) - f   (Eq. 15)

The raw d̂ switches with amplitude about β + |f| in sliding mode, so the
observer also keeps a first-order low-pass d̂_f (time constant τ_d) and its
rate d̂_f' = (d̂ - d̂_f) / τ_d, which is what the controller uses.

Discrete time (docs/theory.md §5): :meth:`TSMObserver.estimate` on sample x_k first
completes the previous step with the interval dt = t_k - t_(k-1),

    z_k = z_(k-1) + dt z'_(k-1),   d̂_f,k = d̂_f,(k-1) + dt (d̂_(k-1) - d̂_f,(k-1)) / τ_d,

then returns d̂_k, d̂_f,k and d̂_f',k.  :meth:`TSMObserver.update` records the
command u_k that z' of sample k uses.  With a fixed dt = Ts this is exactly
z_(k+1) = z_k + Ts z'_k; with a measured dt (realtime ROS mode) it integrates
over the interval that really passed.  One run (Python floats) is computed with
``math``, a batch with numpy, by the same code (:meth:`TSMObserver._compute`).
"""
from dataclasses import dataclass

import functools
import math

import numpy as np

from .functions import FLOATS, NUMPY, floats, floats_first
from .params import check_component

__all__ = ['ObserverEstimate', 'TSMObserver', 'observer_injection']


def observer_injection(s_o, f, params, ops=NUMPY):
    """The common part of Eqs. 14 and 15: -k s_o - β sgn - ε sig^(p0/q0) - |f| sgn.

    With Φ_o > 0 the sgn of both switching terms becomes sat(s_o/Φ_o) (Eq. 32).

    Parameters
    ----------
    s_o : float or numpy.ndarray
        The observer's sliding variable s_o = z - x3 (Eq. 13).
    f : float or numpy.ndarray
        The nominal drift f(t, x).
    params : mapping
        The observer's parameters (:data:`~.params.OBSERVER_PARAMS`); k, beta, epsilon, p0,
        q0 and phi_o are read.
    ops : types.SimpleNamespace, optional
        :data:`~.functions.NUMPY` (the default) or :data:`~.functions.FLOATS`.

    Returns
    -------
    float or numpy.ndarray
        -k s_o - β sgn(s_o) - ε sig(s_o)^(p0/q0) - |f| sgn(s_o).
    """
    switching = ops.switch(s_o, params['phi_o'])
    return (-params['k'] * s_o - params['beta'] * switching
            - params['epsilon'] * ops.sig(s_o, params['p0'] / params['q0'])
            - ops.abs(f) * switching)


def _finite(result):
    """Every value of a FLOATS sample finite (a NaN or inf anywhere makes the sum so)."""
    estimate, (z, d_hat_f, last) = result
    return math.isfinite(z + d_hat_f + sum(last) + estimate.d_hat_f_dot + estimate.s_o)


@dataclass(frozen=True)
class ObserverEstimate:
    """What the observer publishes for sample k.

    Parameters
    ----------
    s_o : float or numpy.ndarray
        s_o = z - x3 (Eq. 13).
    d_hat : float or numpy.ndarray
        The raw estimate d̂ (Eq. 15).
    d_hat_f : float or numpy.ndarray
        The low-pass filtered estimate d̂_f, which the controller uses.
    d_hat_f_dot : float or numpy.ndarray
        Its rate d̂_f' = (d̂ - d̂_f) / τ_d.
    """

    s_o: object
    d_hat: object
    d_hat_f: object
    d_hat_f_dot: object


class TSMObserver:
    """Eqs. 13-15 with a filtered estimate; explicit state (z, d̂_f), no I/O.

    Parameters
    ----------
    plant : Plant
        The nominal model: its f and b, and its ``scalar`` twin for one run.
    params : Parameters or mapping
        A validated set (:func:`~.params.validate`), whose observer part it takes, or
        exactly the observer's parameters, :data:`~.params.OBSERVER_PARAMS`.

    Attributes
    ----------
    params : mapping
        Its own parameters.  Read once per call; may be replaced between samples by
        another such mapping (live tuning).
    z, d_hat_f : float or numpy.ndarray or None
        The state (z, d̂_f) after the last estimate; None before the first sample of a run
        started without x3.

    Raises
    ------
    ValueError
        If ``params``, not a validated set, has any other name or lacks one.
    """

    def __init__(self, plant, params):
        self.plant = plant
        self.params = check_component('observer', params)
        self.z = None
        self.d_hat_f = None
        self._last = None   # (d̂, f, b, u) of the previous sample, completed by estimate()

    def reset(self, x3=None):
        """Start a run: z(0) = x3(0), d̂_f(0) = 0, no previous sample.

        Parameters
        ----------
        x3 : float or numpy.ndarray, optional
            x3(0): a scalar starts one run (on floats, :data:`~.functions.FLOATS` applies), an
            array a batch.  With ``x3`` None, the default, x3(0) is taken from the next sample's
            state.
        """
        self._last = None
        if x3 is None:
            self.z = self.d_hat_f = None
            return
        if np.ndim(x3) == 0:
            self.z, self.d_hat_f = float(x3), 0.0     # one run: floats, FLOATS applies
        else:
            self.z = np.array(x3, dtype=float)
            self.d_hat_f = np.zeros_like(self.z)

    def estimate(self, t, x, dt):
        """Advance (z, d̂_f) from the previous sample, then estimate at x_k (Eqs. 13, 15).

        At the first sample of a run started without x3, z(0) is the x3 of this sample.

        Parameters
        ----------
        t : float
            Model time of sample k (f and b are taken at it).
        x : tuple of float or tuple of numpy.ndarray
            The sampled state x_k = (x1, x2, x3).
        dt : float
            The interval t_k - t_(k-1) over which (z, d̂_f) advance; not used at the first
            sample of a run.

        Returns
        -------
        ObserverEstimate
            s_o, d̂, d̂_f and d̂_f' of sample k.

        Notes
        -----
        One run (Python floats) is computed with ``math`` and the plant's ``scalar`` twin; a
        sample that raises there or is not finite is computed again with numpy
        (:func:`~.functions.floats_first`), and the state stays on floats.
        """
        if self.z is None:
            self.reset(x[2])
        # the floats path needs the plant's scalar twin: a numpy model gives numpy scalars
        (estimate, state), ops = floats_first(
            functools.partial(self._compute, t, x, dt), _finite,
            self.plant.scalar is not None and floats(t, dt, self.z, *x) and (
                self._last is None or floats(*self._last)))
        if ops is NUMPY and isinstance(self.z, float):   # one run stays on floats
            state = (float(state[0]), float(state[1]), tuple(float(v) for v in state[2]))
        return self._commit(estimate, state)

    def _commit(self, estimate, state):
        self.z, self.d_hat_f, self._last = state
        return estimate

    def _compute(self, t, x, dt, ops):
        """(ObserverEstimate, new state (z, d̂_f, last)) of sample k; changes nothing."""
        p = self.params
        plant = self.plant.scalar if ops is FLOATS else self.plant
        z, d_hat_f = self.z, self.d_hat_f
        if self._last is not None:
            d_hat, f, b, u = self._last
            z = z + dt * (d_hat + f + b * u)                                # Eq. 14: z' = d̂ + f + b u
            d_hat_f = d_hat_f + dt * (d_hat - d_hat_f) / p['tau_d']
        f = plant.f(t, x)
        s_o = z - x[2]                                                    # Eq. 13
        d_hat = observer_injection(s_o, f, p, ops) - f                    # Eq. 15
        d_hat_f_dot = (d_hat - d_hat_f) / p['tau_d']
        last = (d_hat, f, plant.b(t, x), 0.0 * d_hat)
        return ObserverEstimate(s_o, d_hat, d_hat_f, d_hat_f_dot), (z, d_hat_f, last)

    def resume(self, z, d_hat_f, d_hat, f, b, u):
        """Continue another observer from its sample k-1.

        With the same parameters and interval, the next :meth:`estimate` is then the one that
        observer makes at sample k, to the last bit (docs/theory.md §6).

        Parameters
        ----------
        z, d_hat_f : float
            Its z and d̂_f after that sample's estimate.
        d_hat : float
            The raw d̂ it estimated at that sample.
        f, b : float
            f and b at that sample.
        u : float
            The command u_(k-1) (Eq. 14 integrates it).
        """
        self.z, self.d_hat_f = z, d_hat_f
        self._last = (d_hat, f, b, u)

    def update(self, u):
        """Record u_k, the command held after sample k, for z' of that sample (Eq. 14).

        Parameters
        ----------
        u : float or numpy.ndarray
            The command u_k.

        Raises
        ------
        RuntimeError
            If no :meth:`estimate` came first (since the construction or :meth:`reset`).
        """
        if self._last is None:
            raise RuntimeError('update() needs an estimate() first')
        self._last = self._last[:3] + (u,)
