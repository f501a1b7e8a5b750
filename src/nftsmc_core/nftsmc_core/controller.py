"""Control laws on the state switching curve, and the discrete controller.

Every law acts on the state surface of docs/theory.md §4, not on the observer's s_o where the
printed paper puts it (§3 says why):

    s  = x3 + c1 x2 + c0 x1
    ṡ  = f + b u + d̂_f + c1 x3 + c0 x2

Tracking a reference r(t) (docs/theory.md §9), the laws act on the error
e = (x1 - r, x2 - r', x3 - r'') in place of x and on f - r''' in place of f (so ḟ - r'''' in
s̈); f and b stay the plant's, at x.  Without a reference the regulator's code runs unchanged.

Laws that command u̇ (NFTSMC Eqs. 26-27 corrected, FTSMC Eqs. 20-21) are integrated,
u_k = u_(k-1) + Ts u̇_k, so u is continuous; laws that command u (pole placement Eqs. 4-6,
classic sgn-SMC) set u_k and report u̇_k = (u_k - u_(k-1)) / Ts.  The clip to ±u_max is the
anti-windup: the integrator state is u itself, so it is held at the limit while saturated.
A non-finite command is never output: u_(k-1) is held and the sample flagged.

One run (Python floats) is computed with float arithmetic (:data:`~.functions.FLOATS`), a batch
with numpy, by the same code, :meth:`Controller._compute`.
"""
from dataclasses import dataclass
import functools
import math

import numpy as np

from .functions import FLOATS, NUMPY, floats, floats_first
from .params import check_component

__all__ = ['ControlOutput', 'Controller', 'nftsmc_udot', 'ftsmc_udot', 'pole_placement_u',
           'smc_u', 'pole_placement_gains', 'state_surface']


def state_surface(x, c1, c0):
    """The state surface s = x3 + c1 x2 + c0 x1 (docs/theory.md §4).

    Parameters
    ----------
    x : sequence of float or sequence of numpy.ndarray
        The state (x1, x2, x3).
    c1, c0 : float
        The surface gains; λ² + c1 λ + c0 is Hurwitz for c1, c0 > 0.

    Returns
    -------
    float or numpy.ndarray
        s.
    """
    return x[2] + c1 * x[1] + c0 * x[0]


def _reaching(sigma, p, ops):
    """κ sig(σ)^η + γ σ, the reaching law of Eqs. 21, 27 (sgn -> sat with Φ > 0, Eq. 32)."""
    return p['kappa'] * ops.abs(sigma) ** p['eta'] * ops.switch(sigma, p['phi']) + p['gamma'] * sigma


def nftsmc_udot(s, s_dot, s_ddot_free, b, p, ops=NUMPY):
    """u̇ of the corrected NFTSMC (Eqs. 26-27, docs/theory.md §4).

    Parameters
    ----------
    s, s_dot : float or numpy.ndarray
        The state surface s (:func:`state_surface`) and ṡ.
    s_ddot_free : float or numpy.ndarray
        s̈ less b u̇: ḟ + ḃ u + d̂_f' + c1 ẋ3 + c0 x3.
    b : float or numpy.ndarray
        The input gain.
    p : mapping
        The law's parameters: eta, mu, lambda, w_min, kappa, gamma, phi.
    ops : types.SimpleNamespace, optional
        :data:`~.functions.NUMPY` (default) or :data:`~.functions.FLOATS`.

    Returns
    -------
    u_dot : float or numpy.ndarray
        u̇.
    w : float or numpy.ndarray
        w = ṡ + λ s.
    sigma : float or numpy.ndarray
        σ (Eq. 26).

    Notes
    -----
    ::

        σ = s + (1/μ) sig(w)^(1/η), w = ṡ + λ s                          (Eq. 26)
        ẇ = -μ η max(|w|, w_min)^(1-1/η) (ṡ + κ sig(σ)^η + γ σ)         (Eq. 27 corrected)
        b u̇ = ẇ - λ ṡ - (ḟ + ḃ u + d̂_f' + c1 ẋ3 + c0 x3)

    gives σ' = -κ sig(σ)^η - γ σ (Eq. 31) wherever |w| >= w_min; the floor w_min bounds the
    factor |w|^(1-1/η), singular at w = 0 for η < 1.
    """
    eta, mu = p['eta'], p['mu']
    w = s_dot + p['lambda'] * s
    sigma = s + ops.sig(w, 1.0 / eta) / mu                              # Eq. 26
    factor = ops.maximum(ops.abs(w), p['w_min']) ** (1.0 - 1.0 / eta)  # Eq. 27 corrected
    w_dot = -mu * eta * factor * (s_dot + _reaching(sigma, p, ops))
    return (w_dot - p['lambda'] * s_dot - s_ddot_free) / b, w, sigma


def ftsmc_udot(s, s_dot, s_ddot_free, b, p, ops=NUMPY):
    """u̇ of the FTSMC, Eqs. 20-21, on the state surface, unbounded as printed.

    Parameters
    ----------
    s, s_dot : float or numpy.ndarray
        The state surface s (:func:`state_surface`) and ṡ.
    s_ddot_free : float or numpy.ndarray
        s̈ less b u̇: ḟ + ḃ u + d̂_f' + c1 ẋ3 + c0 x3.
    b : float or numpy.ndarray
        The input gain.
    p : mapping
        The law's parameters: eta, mu, lambda, kappa, gamma, phi.
    ops : types.SimpleNamespace, optional
        :data:`~.functions.NUMPY` (default) or :data:`~.functions.FLOATS`.

    Returns
    -------
    u_dot : float or numpy.ndarray
        u̇.
    w : float or numpy.ndarray
        w = ṡ + λ s, for comparison.
    sigma : float or numpy.ndarray
        σ (Eq. 20).

    Notes
    -----
    ::

        σ = ṡ + λ s + μ sig(s)^η                                          (Eq. 20)
        s̈ = -κ sig(σ)^η - γ σ - (λ + μ η |s|^(η-1)) ṡ                    (Eq. 21)

    |s|^(η-1) is infinite at s = 0: the singularity the NFTSMC removes.
    """
    eta = p['eta']
    w = s_dot + p['lambda'] * s
    sigma = w + p['mu'] * ops.sig(s, eta)                               # Eq. 20
    with ops.errors():
        singular = p['mu'] * eta * ops.abs(s) ** (eta - 1.0)           # Eq. 21
        s_ddot = -_reaching(sigma, p, ops) - (p['lambda'] + singular) * s_dot
        return (s_ddot - s_ddot_free) / b, w, sigma


def pole_placement_gains(poles):
    """k̄ = (k̄0, k̄1, k̄2) with s³ + k̄2 s² + k̄1 s + k̄0 = Π (s - p_i) (Eq. 4).

    Parameters
    ----------
    poles : sequence of float
        The three closed-loop poles p_i.

    Returns
    -------
    tuple of float
        (k̄0, k̄1, k̄2), the real parts of the coefficients.
    """
    return _characteristic_coefficients(tuple(poles))


@functools.lru_cache(maxsize=16)
def _characteristic_coefficients(poles):
    # cached: np.poly costs more than the rest of a sample; a live pp_poles change is a new key
    coefficients = np.real(np.poly(poles))
    return float(coefficients[3]), float(coefficients[2]), float(coefficients[1])


def pole_placement_u(x, f, b, d_hat_f, p):
    """u = b⁻¹ (-f - k̄ x - d̂_f), the paper's Section 2 law (Eqs. 4-6) with the estimate.

    Parameters
    ----------
    x : sequence of float or sequence of numpy.ndarray
        The state (x1, x2, x3).
    f, b, d_hat_f : float or numpy.ndarray
        The nominal drift and input gain, and the estimate d̂_f.
    p : mapping
        The law's parameters; pp_poles gives k̄ (:func:`pole_placement_gains`).

    Returns
    -------
    float or numpy.ndarray
        u.
    """
    k0, k1, k2 = pole_placement_gains(p['pp_poles'])
    return (-f - k0 * x[0] - k1 * x[1] - k2 * x[2] - d_hat_f) / b


def smc_u(x, s, f, b, d_hat_f, p, ops=NUMPY):
    """Classic SMC: u = b⁻¹ (-f - d̂_f - c1 x3 - c0 x2 - λ s - K sgn(s)); chatters by design.

    Parameters
    ----------
    x : sequence of float or sequence of numpy.ndarray
        The state (x1, x2, x3).
    s : float or numpy.ndarray
        The state surface s (:func:`state_surface`).
    f, b, d_hat_f : float or numpy.ndarray
        The nominal drift and input gain, and the estimate d̂_f.
    p : mapping
        The law's parameters: c1, c0, lambda, smc_gain (K), phi (Φ > 0: sgn -> sat(s/Φ),
        Eq. 32).
    ops : types.SimpleNamespace, optional
        :data:`~.functions.NUMPY` (default) or :data:`~.functions.FLOATS`.

    Returns
    -------
    float or numpy.ndarray
        u.
    """
    return (-f - d_hat_f - p['c1'] * x[2] - p['c0'] * x[1] - p['lambda'] * s
            - p['smc_gain'] * ops.switch(s, p['phi'])) / b


def _finite(result):
    """Every value of a FLOATS sample finite (a NaN or inf anywhere makes the sum so)."""
    output, (u, v, (f, b)) = result
    return math.isfinite(u + v + f + b + output.u_dot + output.s + output.s_dot + output.w
                         + output.sigma)


@dataclass(frozen=True)
class ControlOutput:
    """What the controller publishes for sample k.

    Parameters
    ----------
    u : float or numpy.ndarray
        The command u_k, clipped to ±u_max.
    u_dot : float or numpy.ndarray
        u̇_k = (u_k - u_(k-1)) / dt.
    s, s_dot, w : float or numpy.ndarray
        The state surface s, ṡ and w = ṡ + λ s.
    sigma : float or numpy.ndarray
        σ of the law (Eq. 26 or 20); s for pole placement and the classic SMC.
    saturated : bool or numpy.ndarray
        The law's u was beyond ±u_max and was clipped.
    held : bool or numpy.ndarray
        The law's u was not finite: u_(k-1) was held.
    """

    u: object
    u_dot: object
    s: object
    s_dot: object
    w: object
    sigma: object
    saturated: object
    held: object


class Controller:
    """The discrete controller of docs/theory.md §5; explicit state u_(k-1), f_(k-1), b_(k-1).

    Parameters
    ----------
    plant : Plant
        Supplies only the nominal f, b (and their gradients).
    params : Parameters or mapping
        A validated set (:func:`~.params.validate`), of which it takes the controller part,
        or exactly the law's parameters, :data:`~.params.CONTROLLER_PARAMS`.

    Attributes
    ----------
    params : mapping
        Its own parameters, read once per step; replaceable between steps (live tuning).
    u : float or numpy.ndarray
        u_(k-1), the last command.

    Raises
    ------
    ValueError
        If ``params``, not a validated set, has any other name or lacks one.
    """

    def __init__(self, plant, params):
        self.plant = plant
        self.params = check_component('controller', params)
        self.reset()

    def reset(self, shape=()):
        """u(0^-) = 0 and no derivative history.

        Parameters
        ----------
        shape : tuple of int, optional
            () (the default) is one run (floats); else the shape of a batch of u.
        """
        self.u = 0.0 if shape == () else np.zeros(shape)
        self.v = None           # integrator of the smooth part of u̇ (see _compute)
        self._previous = None   # (f, b) of the last sample, for Remark 3

    @property
    def sample_model(self):
        """(f, b) of the last sample (None before the first): what the observer's Eq. 14
        integrated over the interval since (docs/theory.md §6)."""
        return self._previous

    def step(self, t, x, d_hat_f, d_hat_f_dot, dt, reference=None):
        """u_k from (x_k, d̂_f,k, d̂_f',k, u_(k-1)), tracking r_k if given; moves the state
        (u, its integrator, the (f, b) history) on to sample k.

        Parameters
        ----------
        t : float
            The controller's model time of sample k.
        x : tuple of float or tuple of numpy.ndarray
            The sampled state x_k = (x1, x2, x3).
        d_hat_f, d_hat_f_dot : float or numpy.ndarray
            The estimate d̂_f,k and its rate d̂_f',k (both 0 with ``use_observer`` false).
        dt : float
            The sample interval.
        reference : tuple of float or None, optional
            (r, r', r'', r''', r'''') of sample k (nftsmc_core.reference); None: regulate to 0.

        Returns
        -------
        ControlOutput
            The output of sample k.
        """
        # the floats path needs the plant's scalar twin: a numpy model gives numpy scalars
        (output, state), ops = floats_first(
            functools.partial(self._compute, t, x, d_hat_f, d_hat_f_dot, dt, reference),
            _finite,
            self.plant.scalar is not None and floats(t, dt, d_hat_f, d_hat_f_dot, self.u, *x))
        if ops is NUMPY and isinstance(self.u, float):   # one run stays on floats
            state = (float(state[0]), float(state[1]),
                     tuple(float(g) for g in state[2]) if state[2] is not None else None)
        return self._commit(output, state)

    def _commit(self, output, state):
        self.u, self.v, self._previous = state
        return output

    def _compute(self, t, x, d_hat_f, d_hat_f_dot, dt, reference, ops):
        """(ControlOutput, new state (u, v, (f, b))) of sample k; changes nothing."""
        p = self.params
        plant = self.plant.scalar if ops is FLOATS else self.plant
        if not p['use_observer']:
            d_hat_f = d_hat_dot = 0.0
        else:
            d_hat_dot = d_hat_f_dot
        u_prev = self.u
        f = plant.f(t, x)
        b = plant.b(t, x)
        x3_dot = f + b * u_prev + d_hat_f              # model of x3' with the estimate
        f_dot, b_dot, previous = self._derivatives(plant, t, x, f, b, x3_dot, dt, ops)
        if reference is not None:      # the error system (docs/theory.md §9)
            r, r1, r2, r3, r4 = reference
            x = (x[0] - r, x[1] - r1, x[2] - r2)
            f, f_dot, x3_dot = f - r3, f_dot - r4, x3_dot - r3
        s = state_surface(x, p['c1'], p['c0'])
        s_dot = x3_dot + p['c1'] * x[2] + p['c0'] * x[1]
        # The estimate's share of u̇, -d̂_f'/b, enters as its integral -d̂_f/b, predicted one
        # sample ahead: equal to u_k = u_(k-1) + dt u̇_k for a uniform dt, and free of the random
        # walk integrating it over jittered, measured intervals would add (docs/theory.md §5).
        compensation = (d_hat_f + dt * d_hat_dot) / b
        v_prev = u_prev + d_hat_f / b if self.v is None else self.v
        law = p['law']
        if law in ('nftsmc', 'ftsmc'):
            s_ddot_free = f_dot + b_dot * u_prev + p['c1'] * x3_dot + p['c0'] * x[2]
            udot_law = nftsmc_udot if law == 'nftsmc' else ftsmc_udot
            v_dot, w, sigma = udot_law(s, s_dot, s_ddot_free, b, p, ops)
            # d/dt(d̂_f/b) = d̂_f'/b - d̂_f ḃ/b²: the part of -d̂_f'/b that is not in the integral
            u_raw = v_prev + dt * (v_dot - d_hat_f * b_dot / b ** 2) - compensation
        else:
            u_raw = (pole_placement_u(x, f, b, d_hat_f, p) if law == 'pole_placement'
                     else smc_u(x, s, f, b, d_hat_f, p, ops))
            w = s_dot + p['lambda'] * s
            sigma = s
        if ops is FLOATS:   # finite here, or step() recomputes the sample with numpy
            u = ops.clip(u_raw, -p['u_max'], p['u_max'])
            output = ControlOutput(u, (u - u_prev) / dt, s, s_dot, w, sigma,
                                   abs(u_raw) > p['u_max'], False)
            return output, (u, u + compensation, previous)
        held = ~np.isfinite(u_raw)
        u_raw = np.where(held, u_prev, u_raw)
        u = np.clip(u_raw, -p['u_max'], p['u_max'])
        saturated = np.abs(u_raw) > p['u_max']
        # back-calculated from the clipped u, so no windup
        v = np.where(held | ~np.isfinite(compensation), v_prev, u + compensation)
        return ControlOutput(u, (u - u_prev) / dt, s, s_dot, w, sigma, saturated, held), \
            (u, v, previous)

    def _derivatives(self, plant, t, x, f, b, x3_dot, dt, ops):
        """(ḟ, ḃ, history): analytic along the model, or Remark 3's delayed difference
        (g(t) - g(t-h))/h with the new (f, b) history."""
        if self.params['derivative_mode'] == 'analytic':
            return (plant.time_derivative('f', t, x, x3_dot),
                    plant.time_derivative('b', t, x, x3_dot), (f, b))
        if self._previous is None:
            return 0.0 * f, 0.0 * b, (f, b)
        f_dot = (f - self._previous[0]) / dt
        b_dot = (b - self._previous[1]) / dt
        if ops is NUMPY:
            # keep the last finite history, so one bad sample costs one held command
            f = np.where(np.isfinite(f), f, self._previous[0])
            b = np.where(np.isfinite(b), b, self._previous[1])
        return f_dot, b_dot, (f, b)
