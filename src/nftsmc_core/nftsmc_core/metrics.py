"""Performance figures of a run, computed from a :class:`~nftsmc_core.sim.Trace`."""
import numpy as np

__all__ = ['SETTLE_THRESHOLD', 'settle_time', 'settle_time_after', 'compute_metrics']

SETTLE_THRESHOLD = 1e-2


def settle_time(t, norm, threshold=SETTLE_THRESHOLD):
    """First time after which ‖x‖ < threshold for the rest of the record, or None.

    Works on batches: ``norm`` of shape (n, N) gives N values (NaN where not settled).

    Parameters
    ----------
    t : numpy.ndarray
        The sample times, shape (n,).
    norm : numpy.ndarray
        ‖x‖ of each sample, shape (n,) for one run or (n, N) for a batch of N runs.  A NaN
        (a lost or blown-up sample) is not settled.
    threshold : float, optional
        The bound on ‖x‖, :data:`SETTLE_THRESHOLD` (1e-2) by default.

    Returns
    -------
    float or None or numpy.ndarray
        One run: the time of the first sample from which every sample is settled, or None
        if the last one is not.  A batch: the N times, NaN where not settled.
    """
    outside = ~(norm < threshold)        # NaN (a lost or blown-up sample) is not settled
    if outside.ndim == 1:
        if outside[-1]:
            return None
        last = np.flatnonzero(outside)
        return float(t[last[-1] + 1]) if last.size else float(t[0])
    last_outside = np.where(outside.any(axis=0),
                            outside.shape[0] - 1 - np.argmax(outside[::-1], axis=0), -1)
    return settle_time_after(t, last_outside)


def settle_time_after(t, last_outside):
    """The settle times of a batch from the index of each run's last unsettled sample.

    Parameters
    ----------
    t : numpy.ndarray
        The sample times, shape (n,).
    last_outside : numpy.ndarray
        Per run, the index of its last sample with ‖x‖ not below the threshold, -1 if none
        (the compiled batch counts it in its loop, nftsmc_core.kernel).

    Returns
    -------
    numpy.ndarray
        The time of the sample after it (t[0] if none), NaN where it is the last sample.
    """
    last_outside = np.asarray(last_outside, dtype=int)
    times = t[np.minimum(last_outside + 1, t.size - 1)]
    return np.where(last_outside == t.size - 1, np.nan, times)


# np.trapezoid from NumPy 2.0 on; np.trapz before (Ubuntu Noble's python3-numpy is 1.26)
_trapezoid = getattr(np, 'trapezoid', None) or np.trapz


def _integral(t, y):
    return float(_trapezoid(y, t))


def compute_metrics(trace, transient=1.0):
    """The metrics.json figures of one run.

    Parameters
    ----------
    trace : Trace
        The run (:class:`~nftsmc_core.sim.Trace`): its x1, x2, x3, u, udot, d, d_hat and
        d_hat_f signals, and ``saturated`` and ``held`` where it has them.
    transient : float, optional
        Seconds after which the observer errors are taken, 1.0 by default.

    Returns
    -------
    dict
        ``settle_time``: time to ‖e‖ < 1e-2 and staying there (None if never), e the
        tracking error x - (r, r', r'') (x without a reference), with ``settle_threshold``;
        ``x_final_norm``: ‖x(T)‖; ``max_abs_u``; ``max_abs_udot``; ``ise_x`` = ∫‖x‖² dt;
        ``ise_u`` = ∫u² dt; ``tv_u`` = Σ|u_k - u_(k-1)| (chattering index);
        ``rms_observer_error_filtered`` and ``rms_observer_error_raw``: the rms observer
        errors of d̂_f and raw d̂ against the true d after ``transient`` seconds
        (``observer_transient``); ``saturated_samples`` and ``held_samples`` (0 without the
        signal); ``samples`` and ``samples_without_command``; ``tracking_error_max`` and
        ``tracking_error_rms``: max |e1| and the rms of e1 = x1 - r from the settle time on
        (None if not settled).

    Notes
    -----
    A trace rebuilt from recorded messages may lack some samples (NaN): samples without a
    command (u NaN) are left out of the u figures, samples whose d̂_f or d is not finite
    out of the observer errors, and samples without r out of the settle time and the
    tracking errors.  A maximum or rms of no samples is None.
    """
    t = trace.t
    norm = np.linalg.norm(trace.x, axis=1)
    # ‖e‖ (‖x‖ without a reference), of the samples whose r is known: a recorded run lacks r
    # where the controller's reference_state did not come, which says nothing of e there
    tracked = np.isfinite(trace['r']) if 'r' in trace.signals else np.ones(t.size, bool)
    error = np.linalg.norm(trace.error, axis=1)[tracked]
    settled = settle_time(t[tracked], error) if tracked.any() else None
    u, udot = trace['u'], trace['udot']
    # A trace rebuilt from recorded messages may lack some samples (NaN): skip them.
    known = np.isfinite(u)
    after = (t >= transient) & np.isfinite(trace['d_hat_f']) & np.isfinite(trace['d'])
    error_f = trace['d_hat_f'][after] - trace['d'][after]
    error_raw = trace['d_hat'][after] - trace['d'][after]
    return {
        'settle_time': settled,
        'settle_threshold': SETTLE_THRESHOLD,
        'x_final_norm': float(norm[-1]),
        'max_abs_u': _max_abs(u[known]),
        'max_abs_udot': _max_abs(udot[np.isfinite(udot)]),
        'ise_x': _integral(t, norm ** 2),
        'ise_u': _integral(t[known], u[known] ** 2),
        'tv_u': float(np.sum(np.abs(np.diff(u[known])))),
        'observer_transient': transient,
        'rms_observer_error_filtered': _rms(error_f),
        'rms_observer_error_raw': _rms(error_raw),
        'saturated_samples': int(np.nansum(trace['saturated'])) if 'saturated' in trace.signals else 0,
        'held_samples': int(np.nansum(trace['held'])) if 'held' in trace.signals else 0,
        'samples': int(t.size),
        'samples_without_command': int(np.sum(~known)),
        **_tracking(t, trace, settled),
    }


def _tracking(t, trace, settled):
    """max and rms of e1 = x1 - r from the settle time on (None if never settled)."""
    e1 = trace['e1'] if 'e1' in trace.signals else trace['x1']
    after = e1[(t >= settled) & np.isfinite(e1)] if settled is not None else e1[:0]
    return {'tracking_error_max': _max_abs(after), 'tracking_error_rms': _rms(after)}


def _max_abs(values):
    return float(np.max(np.abs(values))) if values.size else None


def _rms(values):
    return float(np.sqrt(np.mean(values ** 2))) if values.size else None
