"""The batch kernel's loop: a template, never imported as it is.

nftsmc_core.kernel makes a module of this text for each plant model, with the model's
functions bound to the names ``f``, ``b``, ``grad_f``, ``grad_b``, ``d`` and ``time_terms``
before it (imported by name, so that numba caches the compiled loop on disk next to that
module; nftsmc_core.kernel.kernel_for), and compiles ``run_batch``, ``_acceleration`` and
``time_table`` there.  Every operation is the numpy path's (nftsmc_core.sim,
nftsmc_core.observer, nftsmc_core.controller), in its order.
"""
import math

import numba
import numpy as np

from nftsmc_core.kernel import (_C0, _C1, _BETA, _EPS, _ETA, _GAMMA, _K, _K0, _K1, _K2,
                                _KAPPA, _LAM, _MU, _PHI, _PHI_O, _R, _SMC, _TAU, _UMAX,
                                _WMIN, _finite, _maximum, _sig, _switch)


def run_batch(terms, coefficients, delta_f, delta_b, x0, params, law, analytic, use_observer,
              reference, tracking, track_from, n, period, substeps, record, slots, threshold,
              out, figures):
    """The closed loop of each run (numba.prange over the runs), in the order of
    nftsmc_core.sim.simulate, tracking ``reference[k]`` = (r, r', r'', r''', r'''') if
    ``tracking``; the figures into ``figures`` (the rms of e1 from sample ``track_from``
    on the fifth), and if ``record`` signal j of SIGNALS into ``out[:, slots[j]]`` where
    ``slots[j]`` >= 0."""
    runs = x0.shape[1]
    for i in numba.prange(runs):
        p = params[i]                # this run's parameters: a candidate's, in a generation
        c = coefficients[i]
        df, db = delta_f[i], delta_b[i]
        x1, x2, x3 = x0[0, i], x0[1, i], x0[2, i]
        # observer: z, d̂_f and the last sample's (d̂, f, b, u); controller: u, v, (f, b)
        z, dhf = x3, 0.0
        last_dhat = last_f = last_b = last_u = 0.0
        u = 0.0
        v = 0.0
        prev_f = prev_b = 0.0
        last_outside = -1
        peak, variation, saturated_any = 0.0, 0.0, 0.0
        tracked_sq = 0.0
        h = period / substeps
        for k in range(n + 1):
            t = k * period
            # the true d of the sample, with the u held from before (as the plant publishes)
            tt = terms[k]
            fs, bs = f(t, x1, x2, x3, c, tt), b(t, x1, x2, x3, c, tt)   # nominal, at x_k
            d_true = d(t, x1, x2, x3, u, c, tt) + df * fs + db * bs * u
            # --- observer: complete the last step, then estimate (Eqs. 13-15)
            if k > 0:
                z = z + period * (last_dhat + last_f + last_b * last_u)          # Eq. 14
                dhf = dhf + period * (last_dhat - dhf) / p[_TAU]
            fo = fs
            s_o = z - x3                                                       # Eq. 13
            switching = _switch(s_o, p[_PHI_O])
            d_hat = (-p[_K] * s_o - p[_BETA] * switching - p[_EPS] * _sig(s_o, p[_R])
                     - abs(fo) * switching) - fo                               # Eq. 15
            dhf_dot = (d_hat - dhf) / p[_TAU]
            last_dhat, last_f, last_b = d_hat, fo, bs
            # --- controller
            if use_observer:
                e, e_dot = dhf, dhf_dot
            else:
                e, e_dot = 0.0, 0.0
            u_prev = u
            fk, bk = fs, bs
            x3_dot = fk + bk * u_prev + e
            if analytic:
                g1, g2, g3, gt = grad_f(t, x1, x2, x3, c, tt)
                f_dot = g1 * x2 + g2 * x3 + g3 * x3_dot + gt
                g1, g2, g3, gt = grad_b(t, x1, x2, x3, c, tt)
                b_dot = g1 * x2 + g2 * x3 + g3 * x3_dot + gt
                prev_f, prev_b = fk, bk
            elif k == 0:
                f_dot, b_dot = 0.0 * fk, 0.0 * bk
                prev_f, prev_b = fk, bk
            else:
                f_dot = (fk - prev_f) / period
                b_dot = (bk - prev_b) / period
                # keep the last finite history, so one bad sample costs one held command
                prev_f = fk if _finite(fk) else prev_f
                prev_b = bk if _finite(bk) else prev_b
            # the law's state: x, or the error system e = x - (r, r', r'') with f - r''' (§9)
            y1, y2, y3 = x1, x2, x3
            r0 = r1 = r2 = 0.0
            if tracking:
                r0, r1, r2 = reference[k, 0], reference[k, 1], reference[k, 2]
                y1, y2, y3 = x1 - r0, x2 - r1, x3 - r2
                fk, f_dot, x3_dot = (fk - reference[k, 3], f_dot - reference[k, 4],
                                     x3_dot - reference[k, 3])
            s = y3 + p[_C1] * y2 + p[_C0] * y1
            s_dot = x3_dot + p[_C1] * y3 + p[_C0] * y2
            compensation = (e + period * e_dot) / bk
            v_prev = u_prev + e / bk if k == 0 else v
            if law <= 1:
                s_ddot_free = f_dot + b_dot * u_prev + p[_C1] * x3_dot + p[_C0] * y3
                w = s_dot + p[_LAM] * s
                if law == 0:                                                   # Eqs. 26-27
                    sigma = s + _sig(w, 1.0 / p[_ETA]) / p[_MU]
                    factor = _maximum(abs(w), p[_WMIN]) ** (1.0 - 1.0 / p[_ETA])
                    reaching = (p[_KAPPA] * abs(sigma) ** p[_ETA] * _switch(sigma, p[_PHI])
                                + p[_GAMMA] * sigma)
                    w_dot = -p[_MU] * p[_ETA] * factor * (s_dot + reaching)
                    v_dot = (w_dot - p[_LAM] * s_dot - s_ddot_free) / bk
                else:                                                          # Eqs. 20-21
                    sigma = w + p[_MU] * _sig(s, p[_ETA])
                    singular = p[_MU] * p[_ETA] * abs(s) ** (p[_ETA] - 1.0)
                    reaching = (p[_KAPPA] * abs(sigma) ** p[_ETA] * _switch(sigma, p[_PHI])
                                + p[_GAMMA] * sigma)
                    s_ddot = -reaching - (p[_LAM] + singular) * s_dot
                    v_dot = (s_ddot - s_ddot_free) / bk
                u_raw = v_prev + period * (v_dot - e * b_dot / bk ** 2) - compensation
            else:
                if law == 2:                                                   # Eqs. 4-6
                    u_raw = (-fk - p[_K0] * y1 - p[_K1] * y2 - p[_K2] * y3 - e) / bk
                else:
                    u_raw = (-fk - e - p[_C1] * y3 - p[_C0] * y2 - p[_LAM] * s
                             - p[_SMC] * _switch(s, p[_PHI])) / bk
                w = s_dot + p[_LAM] * s
                sigma = s
            held = not _finite(u_raw)
            if held:
                u_raw = u_prev
            u_max = p[_UMAX]
            u = -u_max if u_raw < -u_max else u_max if u_raw > u_max else u_raw  # Eq. 32's clip
            saturated = abs(u_raw) > u_max
            if not (held or not _finite(compensation)):
                v = u + compensation
            else:
                v = v_prev
            last_u = u
            # --- the figures, and the record
            norm = math.sqrt(y1 * y1 + y2 * y2 + y3 * y3)
            if not norm < threshold:
                last_outside = k
            if _finite(u):
                if abs(u) > peak:
                    peak = abs(u)
                if k > 0:
                    variation += abs(u - u_prev)
            else:
                peak = variation = math.inf
            if saturated:
                saturated_any = 1.0
            if k >= track_from:
                tracked_sq += (x1 - r0) * (x1 - r0)
            if record:                   # in nftsmc_core.sim.SIGNALS order, those asked for
                values = (x1, x2, x3, u, (u - u_prev) / period, d_true, d_hat, dhf, dhf_dot,
                          s_o, s, s_dot, w, sigma, 1.0 if saturated else 0.0,
                          1.0 if held else 0.0, r0, r1, r2, x1 - r0)
                row = out[k]
                for j in range(20):
                    if slots[j] >= 0:
                        row[slots[j], i] = values[j]
            # --- the plant over [t_k, t_(k+1)) with u held: RK4 substeps (sim._rk4)
            if k < n:
                for j in range(substeps):
                    ti = t + j * h
                    row = n + 1 + 3 * (k * substeps + j)      # ti, ti + h/2, ti + h
                    a3 = _acceleration(c, df, db, ti, x1, x2, x3, u, terms[row])
                    b1, b2 = x2 + h / 2 * x3, x3 + h / 2 * a3
                    b3 = _acceleration(c, df, db, ti + h / 2, x1 + h / 2 * x2, b1, b2,
                                       u, terms[row + 1])
                    c1, c2 = x2 + h / 2 * b2, x3 + h / 2 * b3
                    c3 = _acceleration(c, df, db, ti + h / 2, x1 + h / 2 * b1, c1, c2,
                                       u, terms[row + 1])
                    d1, d2 = x2 + h * c2, x3 + h * c3
                    d3 = _acceleration(c, df, db, ti + h, x1 + h * c1, d1, d2, u,
                                       terms[row + 2])
                    x1, x2, x3 = (x1 + h / 6 * (x2 + 2 * b1 + 2 * c1 + d1),
                                  x2 + h / 6 * (x3 + 2 * b2 + 2 * c2 + d2),
                                  x3 + h / 6 * (a3 + 2 * b3 + 2 * c3 + d3))
        figures[0, i] = last_outside
        figures[1, i] = peak
        figures[2, i] = variation
        figures[3, i] = saturated_any
        figures[4, i] = math.sqrt(tracked_sq / (n + 1 - track_from))


def _acceleration(c, df, db, t, x1, x2, x3, u, tt):
    """x3' = f + b u + d of the true plant (Plant.acceleration)."""
    fk = f(t, x1, x2, x3, c, tt)
    bk = b(t, x1, x2, x3, c, tt)
    return fk + bk * u + (d(t, x1, x2, x3, u, c, tt) + df * fk + db * bk * u)


def time_table(n, period, substeps, width):
    """time_terms(t) of every instant the loop evaluates the plant at, once for all runs:
    the samples t_k, then per substep ti, ti + h/2, ti + h (the expressions of sim._rk4, so
    the same floats)."""
    table = np.empty((n + 1 + 3 * n * substeps, width))
    h = period / substeps
    for k in range(n + 1):
        t = k * period
        table[k, :] = np.asarray(time_terms(t))
        if k < n:
            for j in range(substeps):
                ti = t + j * h
                row = n + 1 + 3 * (k * substeps + j)
                table[row, :] = np.asarray(time_terms(ti))
                table[row + 1, :] = np.asarray(time_terms(ti + h / 2))
                table[row + 2, :] = np.asarray(time_terms(ti + h))
    return table
