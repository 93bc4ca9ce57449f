"""JAX + diffrax peers (``Dopri5``, ``Tsit5``; ``vmap`` for the batch), on the CPU in float64.

The same equations as :mod:`model` (ported from ``tests/reference/singlemode.py``), written in
``jax.numpy``: the root of the frequency equation by a safeguarded Newton iteration from a cold
start (a pure function cannot carry the previous root), the deterministic right-hand side of
docs/model §4 and the moment equations of §7 on the same packed 54-component state.
``diffrax.PIDController`` with its defaults is the elementary controller of the other peers
(safety 0.9, factors in [0.2, 10]) and the same RMS error norm; the first step is Hairer's.
Compilation is done by :func:`compiled` and timed separately by the caller.
"""

from __future__ import annotations

import math
from typing import Any

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_platforms", "cpu")

import diffrax
import jax.numpy as jnp
import numpy as np
from model import (
    P_A0,
    P_ACC,
    P_ALPHA,
    P_CD,
    P_EA,
    P_G,
    P_KD,
    P_KG,
    P_L0,
    P_M_LEN,
    P_MCAR,
    P_MD,
    P_OM,
    P_S0,
    P_T,
    P_V,
    P_Z0,
    P_ZETA,
    P_ZF,
)

_EPS = 2.220446049250313e-16
_IU = np.triu_indices(9)


def _root_z(a: Any, beta: Any) -> Any:
    """First root of g(z) = (a − βz²) sinc z + cos z in (0, π) (docs/model §3, mode 1).

    Started from the small-z expansion z² ≈ (a + 1)/(β + a/6 + 1/2), Newton's method with
    bisection on the shrinking bracket, to a step below 4 ε z.
    """

    def g_dg(z: Any) -> tuple[Any, Any]:
        s, c = jnp.sin(z), jnp.cos(z)
        amp = a - beta * z * z
        sc = s / z
        dsc = (c - sc) / z
        return amp * sc + c, -2.0 * beta * z * sc + amp * dsc - s

    z0 = jnp.clip(jnp.sqrt((a + 1.0) / (beta + a / 6.0 + 0.5)), 1e-6, math.pi - 1e-6)

    def cond(state: Any) -> Any:
        _, _, _, step, it = state
        return (jnp.abs(step) > 4.0 * _EPS * state[0]) & (it < 60)

    def body(state: Any) -> Any:
        z, lo, hi, _, it = state
        g, dg = g_dg(z)
        lo = jnp.where(g > 0.0, z, lo)
        hi = jnp.where(g > 0.0, hi, z)
        zn = z - g / dg
        zn = jnp.where((zn > lo) & (zn < hi), zn, 0.5 * (lo + hi))
        return zn, lo, hi, z - zn, it + 1

    z, *_ = jax.lax.while_loop(cond, body, (z0, 1e-9, math.pi, jnp.inf, 0))
    return z


def _coefficients(p: Any, t: Any) -> dict[str, Any]:
    """Mode-1 coefficients of docs/model §3-§4 at L(t) (as :func:`model.coefficients`)."""
    L = p[P_L0] + p[P_V] * t + 0.5 * p[P_ACC] * t * t
    m, M, g, acc, T = p[P_M_LEN], p[P_MCAR], p[P_G], p[P_ACC], p[P_T]
    z = _root_z(p[P_KG] * L / T, M / (m * L))
    lam = z / L
    s2z, c2z, sz, cz = jnp.sin(2.0 * z), jnp.cos(2.0 * z), jnp.sin(z), jnp.cos(z)
    S = L / 2.0 - s2z / (4.0 * lam)
    kappa = lam * lam * (L / 2.0 + s2z / (4.0 * lam))
    gamma = -lam * lam * S
    wrr = sz * sz / 2.0
    H = -lam * lam * (L * L / 4.0 - L * s2z / (4.0 * lam) - (c2z - 1.0) / (8.0 * lam * lam))
    UL, dUL = sz, lam * cz
    mr = m * S + M * UL * UL
    kt = mr * lam * lam * T / m + m * (g * wrr + (g - acc) * (H - L * gamma))
    eta = (p[P_Z0] - L) / p[P_Z0]
    WL = 3.0 * eta**2 - 2.0 * eta**3
    wv = (WL - 1.0) / L
    # Mode 1: (−1)^r − 1 = −2, (−1)^r W_L − 1 = −W_L − 1.
    return {
        "L": L,
        "UL": UL,
        "mr": mr,
        "kt": kt,
        "ct": 2.0 * mr * p[P_ZETA] * jnp.sqrt(kt / mr),
        "C": gamma - dUL * UL,
        "w": wv,
        "WL": WL,
        "sqq": kappa / L,
        "sqv": wv * UL,
        "svv": wv * wv,
        "e0": (2.0 * g / math.pi) * wv * -2.0,
        "e1": (4.0 * p[P_V] / math.pi) * wv * -2.0,
        "e2": (2.0 / math.pi) * (-WL - 1.0),
    }


def det_rhs(t: Any, y: Any, p: Any) -> Any:
    """Deterministic right-hand side (docs/model §4) under v0 = A0 sin(Ω0 t)."""
    c = _coefficients(p, t)
    om = p[P_OM]
    v0 = p[P_A0] * jnp.sin(om * t)
    v0d = p[P_A0] * om * jnp.cos(om * t)
    v0dd = -om * om * v0
    q, qd, zd, zdd, u, ud = y[0], y[1], y[2], y[3], y[4], y[5]
    UL, kd, cd, EA = c["UL"], p[P_KD], p[P_CD], p[P_EA]
    eps = u / c["L"] + 0.5 * (c["sqq"] * q * q + 2.0 * c["sqv"] * q * v0 + c["svv"] * v0 * v0)
    fd = kd * (zd - UL * q) + cd * (zdd - UL * qd)
    force = c["e0"] * v0 + c["e1"] * v0d + c["e2"] * v0dd
    qdd = (
        -c["ct"] * qd - c["kt"] * q + UL * fd + EA * eps * (c["C"] * q - c["w"] * UL * v0) + force
    ) / c["mr"]
    zddd = (-fd + kd * c["WL"] * v0 + cd * c["WL"] * v0d) / p[P_MD]
    udd = -EA * eps / (p[P_MCAR] + p[P_MD])
    return jnp.stack([qd, qdd, zdd, zddd, ud, udd])


def moment_rhs(t: Any, y: Any, p: Any) -> Any:
    """Moment equations of docs/model §7 on the packed 54-state (as :func:`model.moment_rhs`)."""
    c = _coefficients(p, t)
    mean = y[:9]
    sig = jnp.zeros((9, 9)).at[_IU].set(y[9:])
    sig = sig + sig.T - jnp.diag(jnp.diag(sig))
    UL, mr, L = c["UL"], c["mr"], c["L"]
    kd, cd, md, EA = p[P_KD], p[P_CD], p[P_MD], p[P_EA]
    mt = p[P_MCAR] + md
    om, zf, WL = p[P_OM], p[P_ZF], c["WL"]
    e0, e1, e2 = c["e0"], c["e1"], c["e2"]
    sqq, sqv, svv = c["sqq"], c["sqv"], c["svv"]
    gq, gv = c["C"], -c["w"] * UL
    z = jnp.zeros(())
    one = jnp.ones(())
    rows = [
        [z, one, z, z, z, z, z, z, z],
        [
            (-c["kt"] - kd * UL * UL) / mr,
            (-c["ct"] - cd * UL * UL) / mr,
            kd * UL / mr,
            cd * UL / mr,
            z,
            z,
            (e0 - e2 * om * om) / mr,
            (e1 - 2.0 * e2 * zf * om) / mr,
            e2 / mr,
        ],
        [z, z, z, one, z, z, z, z, z],
        [kd * UL / md, cd * UL / md, -kd / md, -cd / md, z, z, kd * WL / md, cd * WL / md, z],
        [z, z, z, z, z, one, z, z, z],
        [z] * 9,
        [z, z, z, z, z, z, z, one, z],
        [z, z, z, z, z, z, -om * om, -2.0 * zf * om, one],
        [z, z, z, z, z, z, z, z, -p[P_ALPHA]],
    ]
    B = jnp.stack([jnp.stack(r) for r in rows])
    dmean = B @ mean
    mq, mu, mv = mean[0], mean[4], mean[6]
    pqq, pqv, pvv, pqu, pvu = sig[0, 0], sig[0, 6], sig[6, 6], sig[0, 4], sig[6, 4]
    ee = mu / L + 0.5 * sqq * (mq * mq + pqq) + sqv * (mq * mv + pqv) + 0.5 * svv * (mv * mv + pvv)
    eg = gq * mq + gv * mv
    deq = sqq * mq + sqv * mv
    dev = sqv * mq + svv * mv
    deu = 1.0 / L
    cov_ge = gq * (pqq * deq + pqv * dev + pqu * deu) + gv * (pqv * deq + pvv * dev + pvu * deu)
    dmean = dmean.at[1].add(EA / mr * (ee * eg + cov_ge))
    dmean = dmean.at[5].set(-EA / mt * ee)
    a1, a5 = EA / mr, -EA / mt
    B = B.at[1, 4].add(a1 * eg / L)
    B = B.at[1, 0].add(
        a1 * (eg * deq + gq * (pqq * sqq + pqv * sqv) + gv * (pqv * sqq + pvv * sqv) + gq * ee)
    )
    B = B.at[1, 6].add(
        a1 * (eg * dev + gq * (pqq * sqv + pqv * svv) + gv * (pqv * sqv + pvv * svv) + gv * ee)
    )
    B = B.at[5, 4].add(a5 / L)
    B = B.at[5, 0].add(a5 * deq)
    B = B.at[5, 6].add(a5 * dev)
    bx = p[P_ALPHA] * jnp.sqrt(2.0 * math.pi * p[P_S0])
    bs = B @ sig
    dsig = bs + bs.T
    dsig = dsig.at[8, 8].add(bx * bx)
    return jnp.concatenate([dmean, dsig[_IU]])


def _solver(method: str) -> Any:
    return {"Dopri5": diffrax.Dopri5, "Tsit5": diffrax.Tsit5}[method]()


def make(method: str, kind: str, batch: bool = False) -> Any:
    """A jitted ``f(pvec, y0, t_eval, rtol, atol) -> ys`` (``vmap`` over pvec if ``batch``)."""
    rhs = det_rhs if kind == "deterministic" else moment_rhs
    term = diffrax.ODETerm(lambda t, y, p: rhs(t, y, p))
    solver = _solver(method)

    def one(pvec: Any, y0: Any, t_eval: Any, rtol: Any, atol: Any) -> Any:
        sol = diffrax.diffeqsolve(
            term,
            solver,
            t0=t_eval[0],
            t1=t_eval[-1],
            dt0=None,
            y0=y0,
            args=pvec,
            saveat=diffrax.SaveAt(ts=t_eval),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
            max_steps=1_000_000,
        )
        return sol.ys

    if batch:
        return jax.jit(jax.vmap(one, in_axes=(0, None, None, None, None)))
    return jax.jit(one)


def call(f: Any, *args: Any) -> np.ndarray:
    """Runs a jitted peer to completion and returns NumPy."""
    return np.asarray(jax.block_until_ready(f(*(jnp.asarray(a) for a in args))))
