"""A numba ``@njit`` port of cablers' Dormand–Prince 5(4) stepper (issue 19's "numba port").

The same tableau, error weights, RMS error norm (scaled by atol + rtol max(|y|, |y_new|)),
elementary controller (safety 0.9, factors in [0.2, 10], no growth after a rejection), Hairer's
starting step and free 4th-order dense output as ``rust/src/ode/dopri5.rs`` (and SciPy's RK45),
so at the same tolerances it takes the same steps on the same equations. The right-hand side is
an ``@njit`` function with :func:`model.moment_rhs`'s signature.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from model import N_COEF, N_STOCH

A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
)
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
E1, E3, E4, E5, E6, E7 = (
    -71.0 / 57600.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
)
#: Dense-output coefficients (Shampine 1986, as SciPy's RK45): rows = stages, columns = θ¹..θ⁴.
PD = np.array(
    [
        [
            1.0,
            -8048581381.0 / 2820520608.0,
            8663915743.0 / 2820520608.0,
            -12715105075.0 / 11282082432.0,
        ],
        [0.0, 0.0, 0.0, 0.0],
        [
            0.0,
            131558114200.0 / 32700410799.0,
            -68118460800.0 / 10900136933.0,
            87487479700.0 / 32700410799.0,
        ],
        [
            0.0,
            -1754552775.0 / 470086768.0,
            14199869525.0 / 1410260304.0,
            -10690763975.0 / 1880347072.0,
        ],
        [
            0.0,
            127303824393.0 / 49829197408.0,
            -318862633887.0 / 49829197408.0,
            701980252875.0 / 199316789632.0,
        ],
        [
            0.0,
            -282668133.0 / 205662961.0,
            2019193451.0 / 616988883.0,
            -1453857185.0 / 822651844.0,
        ],
        [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
    ]
)


@nb.njit(cache=True)
def _rms_scaled(v: np.ndarray, scale: np.ndarray) -> float:
    s = 0.0
    for i in range(v.size):
        r = v[i] / scale[i]
        s += r * r
    return math.sqrt(s / v.size)


@nb.njit(cache=True)
def _next_up(t: float) -> float:
    return np.nextafter(t, math.inf)


@nb.njit(cache=True)
def solve(rhs, p, y0, t0, t_end, rtol, atol, t_eval, max_steps=1_000_000):  # type: ignore[no-untyped-def]
    """Integrate y' = rhs(t, y) from (t0, y0) to t_end; the states at the sorted ``t_eval``.

    Returns (ys (len(t_eval), n), stats [accepted, rejected, rhs evaluations, failed]).
    """
    n = y0.size
    guess = np.zeros(1)
    c = np.zeros(N_COEF)
    sig = np.zeros((N_STOCH, N_STOCH))
    bm = np.zeros((N_STOCH, N_STOCH))
    y = y0.copy()
    ynew = np.empty(n)
    stage = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    out = np.empty((t_eval.size, n))
    stats = np.zeros(4, dtype=np.int64)
    nout = 0
    while nout < t_eval.size and t_eval[nout] == t0:
        out[nout] = y0
        nout += 1
    rhs(t0, y, k1, p, guess, c, sig, bm)
    stats[2] = 1
    # Hairer's starting step (Hairer I, II.4; SciPy's select_initial_step).
    interval = t_end - t0
    scale = np.empty(n)
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _rms_scaled(y, scale)
    d1 = _rms_scaled(k1, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(n):
        stage[i] = y[i] + h0 * k1[i]
    rhs(t0 + h0, stage, k2, p, guess, c, sig, bm)
    stats[2] += 1
    for i in range(n):
        k3[i] = k2[i] - k1[i]
    d2 = _rms_scaled(k3, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(h0 * 1e-3, 1e-6)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h_abs = min(100.0 * h0, h1, interval)
    t = t0
    last_rejected = False
    while t < t_end:
        if stats[0] + stats[1] >= max_steps:
            stats[3] = 1
            break
        min_step = 10.0 * (_next_up(t) - t)
        h_abs = max(h_abs, min_step)
        t_new = min(t_end, t + h_abs)
        h = t_new - t
        for i in range(n):
            stage[i] = y[i] + h * A21 * k1[i]
        rhs(t + C2 * h, stage, k2, p, guess, c, sig, bm)
        for i in range(n):
            stage[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rhs(t + C3 * h, stage, k3, p, guess, c, sig, bm)
        for i in range(n):
            stage[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rhs(t + C4 * h, stage, k4, p, guess, c, sig, bm)
        for i in range(n):
            stage[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rhs(t + C5 * h, stage, k5, p, guess, c, sig, bm)
        for i in range(n):
            stage[i] = y[i] + h * (
                A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]
            )
        rhs(t_new, stage, k6, p, guess, c, sig, bm)
        for i in range(n):
            ynew[i] = y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
        rhs(t_new, ynew, k7, p, guess, c, sig, bm)
        stats[2] += 6
        s = 0.0
        for i in range(n):
            e = (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]) * h
            r = e / (atol + rtol * max(abs(y[i]), abs(ynew[i])))
            s += r * r
        err = math.sqrt(s / n)
        if err < 1.0:
            if err == 0.0:
                factor = 10.0
            else:
                factor = min(10.0, 0.9 * err ** (-0.2))
            if last_rejected:
                factor = min(factor, 1.0)
            stats[0] += 1
            # Dense output at the t_eval inside (t, t_new].
            while nout < t_eval.size and t_eval[nout] <= t_new:
                te = t_eval[nout]
                if te == t_new:
                    out[nout] = ynew
                else:
                    th = (te - t) / h
                    th2 = th * th
                    th3 = th2 * th
                    th4 = th3 * th
                    w1 = h * (PD[0, 0] * th + PD[0, 1] * th2 + PD[0, 2] * th3 + PD[0, 3] * th4)
                    w3 = h * (PD[2, 1] * th2 + PD[2, 2] * th3 + PD[2, 3] * th4)
                    w4 = h * (PD[3, 1] * th2 + PD[3, 2] * th3 + PD[3, 3] * th4)
                    w5 = h * (PD[4, 1] * th2 + PD[4, 2] * th3 + PD[4, 3] * th4)
                    w6 = h * (PD[5, 1] * th2 + PD[5, 2] * th3 + PD[5, 3] * th4)
                    w7 = h * (PD[6, 1] * th2 + PD[6, 2] * th3 + PD[6, 3] * th4)
                    for i in range(n):
                        out[nout, i] = (
                            y[i]
                            + w1 * k1[i]
                            + w3 * k3[i]
                            + w4 * k4[i]
                            + w5 * k5[i]
                            + w6 * k6[i]
                            + w7 * k7[i]
                        )
                nout += 1
            t = t_new
            y, ynew = ynew, y
            k1, k7 = k7, k1
            h_abs = h * factor
            last_rejected = False
        else:
            stats[1] += 1
            if math.isfinite(err):
                factor = max(0.2, 0.9 * err ** (-0.2))
            else:
                factor = 0.2
            h_abs = h * factor
            last_rejected = True
            if h_abs < 10.0 * (_next_up(t) - t):
                stats[3] = 1
                break
    return out, stats
