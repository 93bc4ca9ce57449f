"""A numba ``prange`` Monte Carlo of the nonlinear SDE (docs/model §8), the Monte Carlo peer.

The scheme of ``cablers.monte_carlo`` (``rust/src/monte_carlo.rs``), written from
``tests/reference/singlemode.py``: the filter (v0, v0', X) is sampled exactly on the half-step
grid (Φ = expm(F h/2) and Van Loan's covariance, factored once); the six mechanical states are
advanced by classical RK4 with step h, reading the filter at t, t + h/2 and t + h; the modal
coefficients are computed once per half step (warm-started roots) and shared by all paths;
the mechanical right-hand side is :func:`model.mechanical_tuple`'s, with the lane-invariant
reciprocals hoisted out of the lane loop.
Paths run in blocks of 8 lanes (structure of arrays, so the RK4 arithmetic can vectorise), the
blocks in a ``prange``; every path has its own xoshiro256++ stream (seeded by SplitMix64 from
the seed and the path index) and its normals come from a 256-layer ziggurat (Marsaglia & Tsang
2000, Doornik's ZIGNOR form, one 64-bit draw on the fast path). Statistics: Welford updates into
per-thread accumulators at each output time, merged at the end (Chan et al.).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import scipy.linalg
from model import (
    C_C,
    C_CT,
    C_E0,
    C_E1,
    C_E2,
    C_KT,
    C_L,
    C_MR,
    C_SQQ,
    C_SQV,
    C_SVV,
    C_UL,
    C_W,
    C_WL,
    N_COEF,
    P_A0,
    P_ALPHA,
    P_CD,
    P_EA,
    P_KD,
    P_MCAR,
    P_MD,
    P_OM,
    P_S0,
    P_ZF,
    coefficients,
)

LANES = 8
ZIG_LAYERS = 256
ZIG_R = 3.654152885361009
ZIG_V = 4.92867323399e-3
_TRI = 45


def ziggurat_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Layer edges x (257), ratios x[i+1]/x[i] (256) and densities f(x[i]) (257)."""
    x = np.zeros(ZIG_LAYERS + 1)

    def f(v: float) -> float:
        return math.exp(-0.5 * v * v)

    x[0] = ZIG_V / f(ZIG_R)
    x[1] = ZIG_R
    for i in range(2, ZIG_LAYERS):
        x[i] = math.sqrt(-2.0 * math.log(ZIG_V / x[i - 1] + f(x[i - 1])))
    x[ZIG_LAYERS] = 0.0
    ratio = x[1:] / x[:-1]
    dens = np.exp(-0.5 * x * x)
    return x, ratio, dens


@nb.njit(cache=True, inline="always")
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@nb.njit(cache=True)
def _splitmix(x: np.uint64) -> tuple[np.uint64, np.uint64]:
    x = x + np.uint64(0x9E3779B97F4A7C15)
    z = x
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x, z ^ (z >> np.uint64(31))


@nb.njit(cache=True)
def seed_stream(s: np.ndarray, lane: int, seed: np.uint64, stream: np.uint64) -> None:
    """xoshiro256++ state of ``stream`` for ``seed`` into s[lane] (SplitMix64)."""
    _a, za = _splitmix(seed)
    _b, zb = _splitmix(stream ^ np.uint64(0x5851F42D4C957F2D))
    x = za ^ _rotl(zb, 17)
    for i in range(4):
        x, v = _splitmix(x)
        s[lane, i] = v
    if s[lane, 0] == 0 and s[lane, 1] == 0 and s[lane, 2] == 0 and s[lane, 3] == 0:
        s[lane, 0] = np.uint64(1)


@nb.njit(cache=True, inline="always")
def next_u64(s: np.ndarray, lane: int) -> np.uint64:
    """xoshiro256++ (Blackman & Vigna 2019)."""
    s0 = s[lane, 0]
    s1 = s[lane, 1]
    s2 = s[lane, 2]
    s3 = s[lane, 3]
    result = _rotl(s0 + s3, 23) + s0
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[lane, 0] = s0
    s[lane, 1] = s1
    s[lane, 2] = s2
    s[lane, 3] = s3
    return result


_INV53 = 1.0 / 9007199254740992.0


@nb.njit(cache=True)
def _normal_slow(
    s: np.ndarray, lane: int, u: float, i: int, zx: np.ndarray, zr: np.ndarray, zf: np.ndarray
) -> float:
    while True:
        if abs(u) < zr[i]:
            return u * zx[i]
        if i == 0:
            while True:
                x = -math.log((float(next_u64(s, lane) >> np.uint64(11)) + 0.5) * _INV53) / ZIG_R
                y = -math.log((float(next_u64(s, lane) >> np.uint64(11)) + 0.5) * _INV53)
                if 2.0 * y >= x * x:
                    return ZIG_R + x if u > 0.0 else -ZIG_R - x
        x = u * zx[i]
        f_in = zf[i + 1]
        f_out = zf[i]
        uni = float(next_u64(s, lane) >> np.uint64(11)) * _INV53
        if f_in + uni * (f_out - f_in) < math.exp(-0.5 * x * x):
            return x
        bits = next_u64(s, lane)
        u = 2.0 * (float(bits >> np.uint64(11)) + 0.5) * _INV53 - 1.0
        i = int(bits & np.uint64(ZIG_LAYERS - 1))


@nb.njit(cache=True, inline="always")
def normal(s: np.ndarray, lane: int, zx: np.ndarray, zr: np.ndarray, zf: np.ndarray) -> float:
    """A standard normal variate by the ziggurat (fast path: one 64-bit draw)."""
    bits = next_u64(s, lane)
    u = 2.0 * (float(bits >> np.uint64(11)) + 0.5) * _INV53 - 1.0
    i = int(bits & np.uint64(ZIG_LAYERS - 1))
    if abs(u) < zr[i]:
        return u * zx[i]
    return _normal_slow(s, lane, u, i, zx, zr, zf)


@nb.njit(cache=True)
def coefficient_table(p: np.ndarray, h: float, n_steps: int) -> np.ndarray:
    """The coefficients (docs/model §3-§4) at every half step t_j = j h/2, j = 0..2 n_steps."""
    table = np.empty((2 * n_steps + 1, N_COEF))
    guess = np.zeros(1)
    for j in range(2 * n_steps + 1):
        coefficients(p, 0.5 * h * j, guess, table[j])
    return table


@nb.njit(parallel=True)
def _simulate(
    p: np.ndarray,
    table: np.ndarray,
    phi: np.ndarray,
    gf: np.ndarray,
    n_paths: int,
    seed: np.uint64,
    n_steps: int,
    h: float,
    out_every: int,
    zx: np.ndarray,
    zr: np.ndarray,
    zf: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_out = n_steps // out_every + 1
    nt = nb.get_num_threads()
    counts = np.zeros(nt, dtype=np.int64)
    means = np.zeros((nt, n_out, 9))
    m2s = np.zeros((nt, n_out, _TRI))
    n_blocks = (n_paths + LANES - 1) // LANES
    om = p[P_OM]
    om2 = om * om
    two_zf_om = 2.0 * p[P_ZF] * om
    kd = p[P_KD]
    cd = p[P_CD]
    ea = p[P_EA]
    inv_md = 1.0 / p[P_MD]
    inv_mt = 1.0 / (p[P_MCAR] + p[P_MD])
    for b in nb.prange(n_blocks):
        tid = nb.get_thread_id()
        npl = min(LANES, n_paths - b * LANES)
        s = np.zeros((LANES, 4), dtype=np.uint64)
        for lane in range(LANES):
            seed_stream(s, lane, seed, np.uint64(b * LANES + lane))
        y = np.zeros((9, LANES))
        for lane in range(LANES):
            y[7, lane] = p[P_A0] * om
        fm = np.empty((3, LANES))
        f1 = np.empty((3, LANES))
        xi = np.empty((6, LANES))
        k = np.zeros((4, 6, LANES))
        before = counts[tid]
        mean = means[tid]
        m2 = m2s[tid]
        delta = np.empty(9)
        for step in range(n_steps + 1):
            if step % out_every == 0:
                j = step // out_every
                for lane in range(npl):
                    cnt = before + lane + 1
                    for a in range(9):
                        delta[a] = y[a, lane] - mean[j, a]
                        mean[j, a] += delta[a] / cnt
                    t = 0
                    for a in range(9):
                        for c2 in range(a, 9):
                            m2[j, t] += delta[a] * (y[c2, lane] - mean[j, c2])
                            t += 1
            if step == n_steps:
                break
            for lane in range(LANES):
                for r in range(6):
                    xi[r, lane] = normal(s, lane, zx, zr, zf)
            # Exact filter half steps.
            for lane in range(LANES):
                for r in range(3):
                    fm[r, lane] = (
                        phi[r, 0] * y[6, lane]
                        + phi[r, 1] * y[7, lane]
                        + phi[r, 2] * y[8, lane]
                        + gf[r, 0] * xi[0, lane]
                        + gf[r, 1] * xi[1, lane]
                        + gf[r, 2] * xi[2, lane]
                    )
                for r in range(3):
                    f1[r, lane] = (
                        phi[r, 0] * fm[0, lane]
                        + phi[r, 1] * fm[1, lane]
                        + phi[r, 2] * fm[2, lane]
                        + gf[r, 0] * xi[3, lane]
                        + gf[r, 1] * xi[4, lane]
                        + gf[r, 2] * xi[5, lane]
                    )
            # RK4 on the mechanical states; per stage the lane-invariant coefficients first,
            # then a branch-free loop over the lanes.
            for stg in range(4):
                if stg == 0:
                    cc = table[2 * step]
                    fsrc = y[6:9]
                    w = 0.0
                    kp = k[0]
                elif stg == 3:
                    cc = table[2 * step + 2]
                    fsrc = f1[0:3]
                    w = h
                    kp = k[2]
                else:
                    cc = table[2 * step + 1]
                    fsrc = fm[0:3]
                    w = 0.5 * h
                    kp = k[stg - 1]
                inv_l = 1.0 / cc[C_L]
                ul = cc[C_UL]
                inv_mr = 1.0 / cc[C_MR]
                ct = cc[C_CT]
                kt = cc[C_KT]
                cq = cc[C_C]
                wul = cc[C_W] * ul
                wl = cc[C_WL]
                hsqq = 0.5 * cc[C_SQQ]
                sqv = cc[C_SQV]
                hsvv = 0.5 * cc[C_SVV]
                e0 = cc[C_E0]
                e1 = cc[C_E1]
                e2 = cc[C_E2]
                kst = k[stg]
                for lane in range(LANES):
                    v0 = fsrc[0, lane]
                    v0d = fsrc[1, lane]
                    v0dd = fsrc[2, lane] - two_zf_om * v0d - om2 * v0
                    q = y[0, lane] + w * kp[0, lane]
                    qd = y[1, lane] + w * kp[1, lane]
                    zd = y[2, lane] + w * kp[2, lane]
                    zdd = y[3, lane] + w * kp[3, lane]
                    u = y[4, lane] + w * kp[4, lane]
                    ud = y[5, lane] + w * kp[5, lane]
                    eps = u * inv_l + hsqq * q * q + sqv * q * v0 + hsvv * v0 * v0
                    fd = kd * (zd - ul * q) + cd * (zdd - ul * qd)
                    kst[0, lane] = qd
                    kst[1, lane] = (
                        -ct * qd
                        - kt * q
                        + ul * fd
                        + ea * eps * (cq * q - wul * v0)
                        + e0 * v0
                        + e1 * v0d
                        + e2 * v0dd
                    ) * inv_mr
                    kst[2, lane] = zdd
                    kst[3, lane] = (-fd + kd * wl * v0 + cd * wl * v0d) * inv_md
                    kst[4, lane] = ud
                    kst[5, lane] = -ea * eps * inv_mt
            h6 = h / 6.0
            for lane in range(LANES):
                for r in range(6):
                    y[r, lane] += h6 * (
                        k[0, r, lane] + 2.0 * k[1, r, lane] + 2.0 * k[2, r, lane] + k[3, r, lane]
                    )
                for r in range(3):
                    y[6 + r, lane] = f1[r, lane]
        counts[tid] += npl
    return counts, means, m2s


def filter_transition(pvec: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Φ = expm(F dt) and a factor G G^T = Q_d (Van Loan) of the filter (docs/model §6, §8)."""
    om, zf, alpha = pvec[P_OM], pvec[P_ZF], pvec[P_ALPHA]
    F = np.array([[0.0, 1.0, 0.0], [-om * om, -2.0 * zf * om, 1.0], [0.0, 0.0, -alpha]])
    g = np.array([0.0, 0.0, alpha * math.sqrt(2.0 * math.pi * pvec[P_S0])])
    M = np.zeros((6, 6))
    M[:3, :3] = -F
    M[:3, 3:] = np.outer(g, g)
    M[3:, 3:] = F.T
    E = scipy.linalg.expm(M * dt)
    phi = E[3:, 3:].T
    qd = phi @ E[:3, 3:]
    qd = 0.5 * (qd + qd.T)
    try:
        gfac = np.linalg.cholesky(qd)
    except np.linalg.LinAlgError:
        vals, vecs = np.linalg.eigh(qd)
        gfac = vecs * np.sqrt(np.clip(vals, 0.0, None))
    return np.ascontiguousarray(phi), np.ascontiguousarray(gfac)


_ZIG = ziggurat_tables()


def monte_carlo(
    pvec: np.ndarray,
    n_paths: int,
    seed: int,
    duration_s: float,
    step_s: float = 5e-3,
    output_s: float = 0.1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, sample means (n_out, 9), sample covariances (n_out, 9, 9), ddof = 1)."""
    n_steps = round(duration_s / step_s)
    out_every = max(1, round(output_s / step_s))
    table = coefficient_table(pvec, step_s, n_steps)
    phi, gfac = filter_transition(pvec, 0.5 * step_s)
    counts, means, m2s = _simulate(
        pvec, table, phi, gfac, n_paths, np.uint64(seed), n_steps, step_s, out_every, *_ZIG
    )
    # Chan et al. merge of the per-thread accumulators, in thread order.
    n = 0
    mean = np.zeros(means.shape[1:])
    m2 = np.zeros(m2s.shape[1:])
    for c, mu, mm in zip(counts, means, m2s, strict=True):
        if c == 0:
            continue
        if n == 0:
            n, mean, m2 = int(c), mu.copy(), mm.copy()
            continue
        tot = n + int(c)
        d = mu - mean
        outer = d[:, :, None] * d[:, None, :]
        iu = np.triu_indices(9)
        m2 = m2 + mm + outer[:, iu[0], iu[1]] * (n * c / tot)
        mean = mean + d * (c / tot)
        n = tot
    iu = np.triu_indices(9)
    cov = np.zeros((mean.shape[0], 9, 9))
    cov[:, iu[0], iu[1]] = m2 / (n - 1)
    cov[:, iu[1], iu[0]] = m2 / (n - 1)
    t = np.arange(mean.shape[0]) * out_every * step_s
    return t, mean, cov
