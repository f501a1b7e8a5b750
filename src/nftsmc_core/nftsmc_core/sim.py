"""Offline closed-loop simulator: plant + observer + controller, with the
discrete-time semantics of docs/theory.md §5.

At t_k = k Ts the plant state x_k is sampled; the observer estimates
(Eqs. 13, 15, filter), the controller computes u_k, the observer steps z with
u_k (Eq. 14), and the plant integrates [t_k, t_(k+1)) with u_k held (ZOH) by
RK4 substeps.  The same loop runs one scenario (scalars) or a batch (arrays of
shape (N,) per state, e.g. Monte-Carlo initial states and phases).  The ROS
lockstep mode drives the same classes in the same order, so it can match this
simulator sample for sample.
"""
from dataclasses import dataclass, field
import csv
import math

import numpy as np

from .controller import Controller
from .functions import FLOATS, floats, floats_first
from .observer import TSMObserver
from .params import REFERENCE_PARAMS, Parameters, validate
from .reference import make_reference, reconfigure
from .watchdog import CommandWatchdog

__all__ = ['SIGNALS', 'REFERENCE_SIGNALS', 'Trace', 'ControllerOutage', 'rk4_zoh', 'simulate',
           'closed_loop_step']

SIGNALS = ('x1', 'x2', 'x3', 'u', 'udot', 'd', 'd_hat', 'd_hat_f', 'd_hat_f_dot', 's_o', 's',
           's_dot', 'w', 'sigma', 'saturated', 'held', 'r', 'r_dot', 'r_ddot', 'e1')
#: What the loop tracks (0 without a reference) and the tracking error e1 = x1 - r.
REFERENCE_SIGNALS = ('r', 'r_dot', 'r_ddot', 'e1')


@dataclass
class Trace:
    """A sampled run: time ``t`` of shape (n,) and named signals of shape (n, ...).

    ``trace[name]`` is the signal ``name``.

    Parameters
    ----------
    t : numpy.ndarray
        The sample times, shape (n,); kept as a float array.
    signals : dict
        {name: array of shape (n, ...)}: (n,) for one run, (n, N) for a batch of N.
    meta : dict, optional
        What the run was (:func:`simulate`: plant, example, duration, params); empty by
        default.

    Raises
    ------
    ValueError
        If ``t`` is not 1-D or a signal does not have n samples.
    """

    t: np.ndarray
    signals: dict
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        if self.t.ndim != 1:
            raise ValueError(f't must be 1-D, got shape {self.t.shape}')
        for name, values in self.signals.items():
            if np.shape(values)[:1] != self.t.shape:
                raise ValueError(f'signal {name!r} has {np.shape(values)[0]} samples, '
                                 f't has {self.t.size}')

    def __getitem__(self, name):
        return self.signals[name]

    @property
    def x(self):
        """State samples, shape (n, 3, ...)."""
        return np.stack([self['x1'], self['x2'], self['x3']], axis=1)

    @property
    def error(self):
        """Tracking errors e = x - (r, r', r''), shape (n, 3, ...); x without a reference
        signal."""
        if 'r' not in self.signals:
            return self.x
        return self.x - np.stack([self['r'], self['r_dot'], self['r_ddot']], axis=1)

    def to_csv(self, path):
        """Write t and every signal as columns with a header (one run only).

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file, written anew.

        Raises
        ------
        ValueError
            If the trace is a batch.
        """
        names = list(self.signals)
        columns = [self.t] + [np.asarray(self.signals[n], dtype=float) for n in names]
        if any(c.ndim != 1 for c in columns):
            raise ValueError('to_csv writes one run; this trace is a batch')
        with open(path, 'w', newline='') as stream:
            writer = csv.writer(stream)
            writer.writerow(['t'] + names)
            writer.writerows(np.column_stack(columns).tolist())


def rk4_zoh(plant, t, x, u, period, substeps):
    """Integrate the plant over [t, t + period] with u held, by ``substeps`` RK4 steps.

    Written out per state: the chain x1' = x2, x2' = x3 is kept symbolic, so a
    batch pays numpy calls only for what the states really need.  One run (Python
    floats) uses the plant's ``scalar`` twin; a sample that leaves the finite floats
    there is integrated again by the numpy model, which defines the result.

    Parameters
    ----------
    plant : Plant
        The plant (its ``acceleration``).
    t : float
        The start of the interval.
    x : tuple of float or tuple of numpy.ndarray
        The state (x1, x2, x3) at ``t``.
    u : float or numpy.ndarray
        The input, held over the interval.
    period : float
        The length of the interval.
    substeps : int
        The number of RK4 steps.

    Returns
    -------
    tuple of float or tuple of numpy.ndarray
        The state (x1, x2, x3) at t + period; floats for one run on the scalar twin.
    """
    if plant.scalar is not None and floats(t, u, *x):
        x_next, ops = floats_first(
            lambda ops: _rk4(plant.scalar if ops is FLOATS else plant, t, x, u, period,
                             substeps),
            lambda x_next: math.isfinite(sum(x_next)))
        return x_next if ops is FLOATS else tuple(float(v) for v in x_next)
    return _rk4(plant, t, x, u, period, substeps)


def _rk4(plant, t, x, u, period, substeps):
    h = period / substeps
    x1, x2, x3 = x
    acceleration = plant.acceleration
    for i in range(substeps):
        ti = t + i * h
        a3 = acceleration(ti, (x1, x2, x3), u)
        b1, b2 = x2 + h / 2 * x3, x3 + h / 2 * a3
        b3 = acceleration(ti + h / 2, (x1 + h / 2 * x2, b1, b2), u)
        c1, c2 = x2 + h / 2 * b2, x3 + h / 2 * b3
        c3 = acceleration(ti + h / 2, (x1 + h / 2 * b1, c1, c2), u)
        d1, d2 = x2 + h * c2, x3 + h * c3
        d3 = acceleration(ti + h, (x1 + h * c1, d1, d2), u)
        # k1..k4 of x1 are (x2, b1, c1, d1) and of x2 are (x3, b2, c2, d2)
        x1, x2, x3 = (x1 + h / 6 * (x2 + 2 * b1 + 2 * c1 + d1),
                      x2 + h / 6 * (x3 + 2 * b2 + 2 * c2 + d2),
                      x3 + h / 6 * (a3 + 2 * b3 + 2 * c3 + d3))
    return x1, x2, x3


# the controller's signals of a sample it did not answer (a trace recorded from ROS has
# nothing there either)
_CONTROLLER_SIGNALS = ('u', 'udot', 's', 's_dot', 'w', 'sigma', 'saturated', 'held')


@dataclass(frozen=True)
class ControllerOutage:
    """No controller from sample ``start`` until sample ``end``, replayed offline.

    From ``end`` a fresh controller takes over, its clock starting at 0, as a restarted
    controller node.  Meanwhile the plant holds the last u and, once ``command_timeout``
    samples went out unanswered, applies ``safe_command``
    (:class:`~nftsmc_core.watchdog.CommandWatchdog`, the plant node's); the observer
    integrates the u the plant applies (the plant node announces the safe one on
    ``plant_status``).  The safe command acts from sample start + command_timeout, if a
    command came before ``start`` (the watchdog is armed by the first).

    Parameters
    ----------
    start : int
        The first sample without a command.
    end : int or None, optional
        The sample where the fresh controller takes over; None, the default: to the end of
        the run.
    stopped : bool, optional
        The controller was stopped on purpose, and the plant told so; False by default.
    """
    start: int
    end: int = None
    stopped: bool = False

    def covers(self, k):
        """True if sample ``k`` has no controller.

        Parameters
        ----------
        k : int
            The sample index.

        Returns
        -------
        bool
            start <= k, and k < end unless ``end`` is None.
        """
        return self.start <= k and (self.end is None or k < self.end)


def closed_loop_step(plant, observer, controller, t, x, period, t_controller=None,
                     u_held=None, reference=None):
    """The computations of sample k, in the order of docs/theory.md §5.

    The observer estimates, the controller computes u_k and the observer records it; the
    plant is not moved (the caller integrates the interval).

    Parameters
    ----------
    plant : Plant
        The plant; its true d is recorded.
    observer : TSMObserver
        The observer of the loop.
    controller : Controller
        The controller of the loop.
    t : float
        The plant's model time of sample k.
    x : tuple of float or tuple of numpy.ndarray
        The sampled state x_k.
    period : float
        The sample interval, the dt of observer and controller.
    t_controller : float, optional
        The controller's own time of the sample, if its clock started later than the
        plant's (default ``t``).
    u_held : float or numpy.ndarray, optional
        The u the plant holds, if not the controller's last (default ``controller.u``).
    reference : tuple of float or None, optional
        (r, r', r'', r''', r'''') the controller tracks at this sample; None, the default:
        regulation to 0.

    Returns
    -------
    dict
        The sample's signals, {name: value} for every name of :data:`SIGNALS`.  d is the
        true lumped disturbance at the sampling instant, with the input then held, u_(k-1)
        (the plant node publishes the same).
    """
    d = plant.d(t, x, controller.u if u_held is None else u_held)
    estimate = observer.estimate(t, x, period)
    control = controller.step(t if t_controller is None else t_controller, x,
                              estimate.d_hat_f, estimate.d_hat_f_dot, period, reference)
    observer.update(control.u)
    return {**_tracked(x, reference),
        'x1': x[0], 'x2': x[1], 'x3': x[2], 'u': control.u, 'udot': control.u_dot,
        'd': d, 'd_hat': estimate.d_hat, 'd_hat_f': estimate.d_hat_f,
        'd_hat_f_dot': estimate.d_hat_f_dot, 's_o': estimate.s_o, 's': control.s,
        's_dot': control.s_dot, 'w': control.w, 'sigma': control.sigma,
        'saturated': control.saturated, 'held': control.held,
    }


def simulate(plant, params, duration=10.0, x0=None, record=SIGNALS, integrator=rk4_zoh,
             schedule=None, outages=(), setpoints=None):
    """Run the closed loop for ``duration`` seconds; return a :class:`Trace`.

    Parameters
    ----------
    plant : Plant
        The plant, and the nominal model of observer and controller.
    params : Parameters or mapping
        The parameter set: a validated one (:func:`~.params.validate`) as it is, any other
        validated here, once; observer and controller take it.  The sample rate and the RK4
        substeps are ``params['rate_hz']`` and ``params['substeps']``; command_timeout and
        safe_command set the plant's watchdog.
    duration : float, optional
        Seconds of model time, 10.0 by default.
    x0 : sequence, optional
        The initial state; defaults to ``params['x0']`` (as the plant node starts), else
        the plant's.  Give an array of shape (3, N) for a batch of N runs.
    record : tuple of str, optional
        The signals kept (all of :data:`SIGNALS` by default).
    integrator : callable, optional
        ``integrator(plant, t, x, u, period, substeps) -> x`` moves the plant over one
        sample with u held (default :func:`rk4_zoh`).
    schedule : dict, optional
        Maps a sample index k to parameter overrides that take effect, all together, from
        sample k on (a live re-tuning, replayed offline); None by default.
    outages : sequence of ControllerOutage, optional
        The plant's watchdog and a restarted controller replayed; () by default.
    setpoints : dict, optional
        Maps a sample index k to the setpoint the controller took before it (``reference``
        = topic: the reference topic, replayed); None by default.

    Returns
    -------
    Trace
        Samples k = 0 .. n with t_n = duration, so the trace ends at x(T); ``meta`` holds
        plant, example, duration and the params (the last applied).

    Raises
    ------
    ValueError
        If ``duration`` is not > 0, ``params`` or an entry of ``schedule`` does not
        validate.
    """
    if not duration > 0:
        raise ValueError(f'duration must be > 0, got {duration}')
    if not isinstance(params, Parameters):
        params = validate(params)
    rate_hz, substeps = params['rate_hz'], params['substeps']
    period = 1.0 / rate_hz
    n = int(round(duration * rate_hz))
    if x0 is None:
        x0 = params.get('x0', plant.x0)
    x = tuple(np.asarray(v, dtype=float) for v in x0)
    if np.ndim(x[0]) == 0:
        x = tuple(float(v) for v in x)      # one run: floats, the math fast path
    observer = TSMObserver(plant, params)
    controller = Controller(plant, params)
    observer.reset(x[2])
    controller.reset(np.shape(x[0]))
    buffers = {name: np.empty((n + 1,) + np.shape(x[0])) for name in record}
    schedule = dict(schedule or {})
    applied = controller.u          # what the plant holds
    t_origin = 0.0                  # the controller's t = 0
    watchdog = CommandWatchdog(params['command_timeout'])     # the plant node's
    setpoints = dict(setpoints or {})
    setpoint = None                 # the last one taken
    reference = make_reference(params)
    for k in range(n + 1):
        t = k * period
        if k in setpoints:
            setpoint = setpoints[k]
            if reference is not None and reference.kind == 'topic':
                reference.set(t - t_origin, setpoint)
        if k in schedule:
            params = validate({**params, **schedule[k]})
            observer.params = params.part('observer')
            controller.params = params.part('controller')
            watchdog.timeout = params['command_timeout']
            if schedule[k].keys() & set(REFERENCE_PARAMS):
                reference = reconfigure(reference, params, t - t_origin,
                                        setpoint)
        if any(o.stopped and o.start == k for o in outages):
            watchdog.stop()
        if watchdog.send() and params['safe_command'] == 'zero':
            applied = 0.0 * applied
        if any(o.covers(k) for o in outages):
            sample = _unanswered_step(plant, observer, t, x, period, applied,
                                      tracking=reference is not None)
        else:
            watchdog.command()
            if any(o.end == k for o in outages):
                # a fresh controller, on its own clock
                controller = Controller(plant, params)
                controller.reset(np.shape(x[0]))
                t_origin = t
                reference = make_reference(params, 0.0, setpoint)
            sample = closed_loop_step(plant, observer, controller, t, x, period,
                                      t_controller=t - t_origin, u_held=applied,
                                      reference=None if reference is None
                                      else reference.at(t - t_origin))
            applied = controller.u
        for name, buffer in buffers.items():
            buffer[k] = sample[name]
        if k < n:
            x = integrator(plant, t, x, applied, period, substeps)
    meta = {'plant': plant.name, 'example': plant.example, 'duration': duration,
            'params': dict(params)}
    return Trace(np.arange(n + 1) * period, buffers, meta)


def _unanswered_step(plant, observer, t, x, period, applied, tracking):
    """Sample k without a controller: the observer runs on the u the plant holds; no r is
    known unless the loop regulates (r = 0), as a recorded run has none."""
    estimate = observer.estimate(t, x, period)
    observer.update(applied)
    nan = np.full(np.shape(x[0]), np.nan)
    tracked = {name: nan for name in REFERENCE_SIGNALS} if tracking else _tracked(x, None)
    return {**tracked, 'x1': x[0], 'x2': x[1], 'x3': x[2], 'd': plant.d(t, x, applied),
            'd_hat': estimate.d_hat, 'd_hat_f': estimate.d_hat_f,
            'd_hat_f_dot': estimate.d_hat_f_dot, 's_o': estimate.s_o,
            **{name: nan for name in _CONTROLLER_SIGNALS}}


def _tracked(x, reference):
    """The reference signals of a sample: r, r', r'' tracked and e1 = x1 - r."""
    if reference is None:
        return {'r': 0.0, 'r_dot': 0.0, 'r_ddot': 0.0, 'e1': x[0]}
    return {'r': reference[0], 'r_dot': reference[1], 'r_ddot': reference[2],
            'e1': x[0] - reference[0]}
