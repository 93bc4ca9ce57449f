"""cablers against compiled peers on the same equations, at equal accuracy (issue 19).

The paper's case (``cablers.Params.paper()``: one mode, the printed equations), solved by:

* ``cablers``: ``solve_deterministic``, ``solve_moments`` (RK45, the default, and
  ``cablers DOP853``: ``method="DOP853"``), their ``_batch`` forms and ``monte_carlo`` (all
  threads);
* ``numba port``: :mod:`dopri5`, an ``@njit`` port of cablers' Dormand–Prince 5(4) stepper (same
  error norm and step control) on the right-hand sides of :mod:`model`, ported from the NumPy
  reference ``tests/reference/singlemode.py``; its ``prange`` batches (:mod:`batch`);
* ``numbalsoda dop853`` / ``numbalsoda lsoda``: numbalsoda's solvers on numba ``cfunc``
  right-hand sides (:mod:`lsoda`);
* ``diffrax Dopri5`` / ``diffrax Tsit5``: JAX + diffrax on the CPU in float64, ``vmap`` for the
  batch (:mod:`jax_peer`); compilation is excluded from the times and listed separately;
* ``numba Monte Carlo``: :mod:`mc`, a ``prange`` Monte Carlo with its own xoshiro256++ and
  ziggurat, the same half-step exact filter and RK4 step as cablers.

First every peer is checked against cablers (the same answer to the tolerance), then timed
against cablers side by side: every repeat runs each solver once in turn (interleaved), and the
best (smallest) time of ``--repeats`` counts, as the machine is shared. Accuracy: the largest
error over the output grid (every 1 s) of each component, relative to that component's peak,
against cablers at rtol 1e-12 (the work–precision table). "Time to reach the same error" is the
peer's time interpolated (log–log) on its work–precision curve at the error cablers reaches at
each tolerance, divided by cablers' time there. A peer that is not installed is skipped with a
note.

Usage::

    python benches/peers/run.py [--quick] [--repeats N] [--mc-paths N]
                                [--skip wp,batches,mc,modes] [--out PATH] [--json PATH] [--plot PATH]

(``--skip wp`` leaves out the work–precision runs, and with them the ``--json`` points and the
plot: ``--skip wp,batches,modes`` times Monte Carlo alone.)

(``make bench-peers PEERS_ARGS=--quick`` passes the arguments through.)

Writes the Markdown table to ``--out`` (default ``benches/peers/RESULTS.md``), the work–precision
points to ``--json`` (default ``benches/peers/results.json``, from which ``docs/generate.py``
redraws the plot) and the plot to ``--plot`` (default
``docs/generated/peers_work_precision.png``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))

import cablers

DET_ATOL_PER_RTOL = 1e-2  # cablers' defaults: rtol 1e-8, atol 1e-10
MOM_ATOL_PER_RTOL = 1e-5  # cablers' defaults: rtol 1e-8, atol 1e-13
REF_RTOL = 1e-12
#: The check: at rtol CHECK_RTOL every peer must agree with cablers to CHECK_LIMIT (scaled error).
CHECK_RTOL, CHECK_LIMIT = 1e-10, 1e-4
BATCH = 64
MC_SEED, MC_STEP_S = 1, 5e-3


# ------------------------------------------------------------------------------------------
# Peers that are installed
# ------------------------------------------------------------------------------------------


def available() -> tuple[dict[str, Any], list[str]]:
    """The peer modules that import, and notes on those that do not."""
    mods: dict[str, Any] = {}
    notes: list[str] = []
    try:
        import batch
        import dopri5
        import mc
        import model

        mods.update(model=model, dopri5=dopri5, batch=batch, mc=mc)
    except Exception as exc:  # noqa: BLE001 (numba missing or broken: skipped, not fatal)
        notes.append(f"numba peers skipped: {type(exc).__name__}: {exc}")
        return mods, notes
    try:
        import lsoda
        import numbalsoda  # noqa: F401

        mods["lsoda"] = lsoda
    except Exception as exc:  # noqa: BLE001 (a broken peer is skipped, not fatal)
        notes.append(f"numbalsoda peers skipped: {type(exc).__name__}: {exc}")
    try:
        import jax_peer

        mods["jax"] = jax_peer
    except Exception as exc:  # noqa: BLE001 (a broken peer is skipped, not fatal)
        notes.append(f"JAX + diffrax peers skipped: {type(exc).__name__}: {exc}")
    return mods, notes


# ------------------------------------------------------------------------------------------
# Solvers: each a function (rtol) -> states on the grid, (n_t, d)
# ------------------------------------------------------------------------------------------


#: The name of cablers with ``method="DOP853"`` in the tables.
DOP853 = "cablers DOP853"


def atol_for(kind: str, rtol: float) -> float:
    return rtol * (DET_ATOL_PER_RTOL if kind == "deterministic" else MOM_ATOL_PER_RTOL)


def pack(mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(n, 9), (n, 9, 9) -> packed (n, 54): means then the upper triangle row-major."""
    iu = np.triu_indices(9)
    return np.concatenate([mean, cov[:, iu[0], iu[1]]], axis=1)


def cablers_solver(
    kind: str, params: Any, grid: np.ndarray, method: str = "RK45"
) -> Callable[[float], np.ndarray]:
    def run(rtol: float) -> np.ndarray:
        atol = atol_for(kind, rtol)
        if kind == "deterministic":
            return np.asarray(
                cablers.solve_deterministic(params, grid, rtol, atol, method=method).state
            )
        sol = cablers.solve_moments(params, grid, rtol, atol, method=method)
        return pack(np.asarray(sol.mean), np.asarray(sol.cov))

    return run


def peer_solvers(
    mods: dict[str, Any], kind: str, params: Any, grid: np.ndarray
) -> tuple[dict[str, Callable[[float], np.ndarray]], dict[str, float]]:
    """The peers' solvers of ``kind`` and the JAX compile times [s] (first call minus a run)."""
    solvers: dict[str, Callable[[float], np.ndarray]] = {}
    compile_s: dict[str, float] = {}
    if "model" not in mods:
        return solvers, compile_s
    model, dopri5 = mods["model"], mods["dopri5"]
    pvec = model.param_vector(params)
    if kind == "deterministic":
        y0 = np.zeros(model.N_DET)
        rhs = model.det_rhs
    else:
        y0 = model.moment_initial_state(params)
        rhs = model.moment_rhs

    def numba_port(rtol: float) -> np.ndarray:
        ys, stats = dopri5.solve(rhs, pvec, y0, grid[0], grid[-1], rtol, atol_for(kind, rtol), grid)
        if stats[3]:
            raise RuntimeError("numba port failed")
        return np.asarray(ys)

    solvers["numba port"] = numba_port
    if "lsoda" in mods:
        for method in ("dop853", "lsoda"):

            def nbl(rtol: float, method: str = method) -> np.ndarray:
                return np.asarray(
                    mods["lsoda"].solve(method, kind, pvec, y0, grid, rtol, atol_for(kind, rtol))
                )

            solvers[f"numbalsoda {method}"] = nbl
    if "jax" in mods:
        jp = mods["jax"]
        for method in ("Dopri5", "Tsit5"):
            try:
                f = jp.make(method, kind)
                t0 = time.perf_counter()
                jp.call(f, pvec, y0, grid, 1e-8, atol_for(kind, 1e-8))
                first = time.perf_counter() - t0
                t0 = time.perf_counter()
                jp.call(f, pvec, y0, grid, 1e-8, atol_for(kind, 1e-8))
                compile_s[f"diffrax {method}"] = max(0.0, first - (time.perf_counter() - t0))

                def jx(rtol: float, f: Any = f) -> np.ndarray:
                    return jp.call(f, pvec, y0, grid, rtol, atol_for(kind, rtol))

                solvers[f"diffrax {method}"] = jx
            except Exception as exc:  # noqa: BLE001 (a broken peer is skipped, not fatal)
                print(f"  diffrax {method} {kind} skipped: {exc}", file=sys.stderr)
    return solvers, compile_s


def scaled_error(y: np.ndarray, ref: np.ndarray) -> float:
    """max over components of (max_t |y − ref|) / (max_t |ref|) (components with ref ≢ 0)."""
    peak = np.max(np.abs(ref), axis=0)
    keep = peak > 0.0
    return float(np.max(np.max(np.abs(y - ref), axis=0)[keep] / peak[keep]))


def warm(fn: Callable[[], Any]) -> None:
    """One untimed call (numba compiles, caches fill)."""
    fn()


def interleaved(
    calls: dict[str, Callable[[], Any]], repeats: int
) -> tuple[dict[str, float], dict[str, Any]]:
    """Best wall time of ``repeats`` rounds, each round running every call once in turn."""
    best = dict.fromkeys(calls, math.inf)
    last: dict[str, Any] = {}
    for _ in range(repeats):
        for name, fn in calls.items():
            t0 = time.perf_counter()
            last[name] = fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best, last


# ------------------------------------------------------------------------------------------
# Work–precision
# ------------------------------------------------------------------------------------------


def time_at_error(curve: list[tuple[float, float]], err: float) -> float:
    """A peer's time at ``err`` by log–log interpolation of its (error, time) points; nan
    outside their range."""
    pts = sorted((e, t) for e, t in curve if e > 0 and math.isfinite(e) and math.isfinite(t))
    if len(pts) < 2 or not (pts[0][0] <= err <= pts[-1][0]):
        return math.nan
    le = np.log([e for e, _ in pts])
    lt = np.log([t for _, t in pts])
    # The curve may not be monotone at the ends (round-off): interpolate on the sorted errors.
    return float(np.exp(np.interp(math.log(err), le, lt)))


def work_precision(
    mods: dict[str, Any],
    kind: str,
    params: Any,
    grid: np.ndarray,
    ladder: list[float],
    repeats: int,
) -> dict[str, Any]:
    print(f"[{kind}] reference: cablers at rtol {REF_RTOL:g}", flush=True)
    csolve = cablers_solver(kind, params, grid)
    ref = csolve(REF_RTOL)
    peers, compile_s = peer_solvers(mods, kind, params, grid)
    solvers = {"cablers": csolve, DOP853: cablers_solver(kind, params, grid, "DOP853"), **peers}
    # Check: every peer gives cablers' answer to the tolerance (rtol 1e-10): its difference from
    # cablers at the same tolerance, and its error against the reference.
    check: dict[str, float] = {}
    diff: dict[str, float] = {}
    at_check = csolve(CHECK_RTOL)
    for name, fn in solvers.items():
        y = fn(CHECK_RTOL)
        check[name] = scaled_error(y, ref)
        diff[name] = scaled_error(y, at_check)
        if not diff[name] <= CHECK_LIMIT:
            raise RuntimeError(
                f"{name} does not solve the same {kind} problem: differs from cablers by "
                f"{diff[name]:.1e} at rtol {CHECK_RTOL:g} (limit {CHECK_LIMIT:g})"
            )
    print(
        f"[{kind}] check at rtol {CHECK_RTOL:g} (difference from cablers / error vs reference): "
        + ", ".join(f"{k} {diff[k]:.1e} / {check[k]:.1e}" for k in check),
        flush=True,
    )
    points: dict[str, list[tuple[float, float, float]]] = {name: [] for name in solvers}
    failures: list[str] = []
    for rtol in ladder:
        calls = {}
        for name, fn in solvers.items():
            call = lambda fn=fn, rtol=rtol: fn(rtol)
            try:
                warm(call)
            except Exception as exc:  # noqa: BLE001 (a solver that fails at a tolerance is noted)
                failures.append(f"{name} at rtol {rtol:g}: {type(exc).__name__}: {exc}")
                print(f"[{kind}] {failures[-1]}", file=sys.stderr)
                continue
            calls[name] = call
        best, last = interleaved(calls, repeats)
        for name in solvers:
            if name in calls:
                points[name].append((rtol, scaled_error(last[name], ref), best[name]))
            else:
                points[name].append((rtol, math.nan, math.nan))
        print(
            f"[{kind}] rtol {rtol:g}: " + ", ".join(f"{n} {best[n] * 1e3:.2f} ms" for n in calls),
            flush=True,
        )
    return {
        "points": points,
        "check": check,
        "diff": diff,
        "compile_s": compile_s,
        "failures": failures,
    }


def ratios(wp: dict[str, Any], base: str = "cablers") -> dict[str, dict[str, Any]]:
    """Per peer: time ratios to ``base`` (cablers RK45, or cablers DOP853) at equal error (over
    the base's ladder points) and at the same tolerance."""
    pts = wp["points"]
    out: dict[str, dict[str, Any]] = {}
    for name, curve in pts.items():
        if name == base:
            continue
        peer_curve = [(e, t) for _, e, t in curve]
        same_err = []
        for _, e_c, t_c in pts[base]:
            t_p = time_at_error(peer_curve, e_c) if math.isfinite(e_c) else math.nan
            if math.isfinite(t_p):
                same_err.append(t_p / t_c)
        same_tol = [
            t_p / t_c
            for (_, _, t_c), (_, _, t_p) in zip(pts[base], curve, strict=True)
            if math.isfinite(t_p / t_c)
        ]
        out[name] = {"same_error": same_err, "same_tol": same_tol}
    return out


def fmt_range(xs: list[float]) -> str:
    if not xs:
        return "n/a (error ranges do not overlap)"
    lo, hi = min(xs), max(xs)
    return f"{lo:.2f}×" if abs(hi - lo) < 0.005 else f"{lo:.2f}–{hi:.2f}×"


# ------------------------------------------------------------------------------------------
# Batches, Monte Carlo, N = 4
# ------------------------------------------------------------------------------------------


def batch_params(duration_s: float) -> list[Any]:
    """64 TMD designs around the paper's (stiffness × damping, 8 × 8), as benches/compare_scipy."""
    base = cablers.Params.paper(duration_s=duration_s)
    return [
        base.replace(
            tmd_stiffness_n_per_m=base.tmd_stiffness_n_per_m * k,
            tmd_damping_n_s_per_m=base.tmd_damping_n_s_per_m * c,
        )
        for k in np.linspace(0.8, 1.2, 8)
        for c in np.linspace(0.5, 2.0, 8)
    ]


def batches(
    mods: dict[str, Any], duration_s: float, grid: np.ndarray, repeats: int
) -> list[dict[str, Any]]:
    """64 solves at cablers' default tolerances: cablers' _batch against the numba prange
    batch and the diffrax vmap batch (Dopri5), with the largest error over the batch against
    cablers' batch at rtol 1e-12."""
    items = batch_params(duration_s)
    rows = []
    for kind in ("deterministic", "moments"):
        rtol = 1e-8
        atol = atol_for(kind, rtol)
        if kind == "deterministic":

            def cb(rtol: float = rtol, atol: float = atol) -> np.ndarray:
                sols = cablers.solve_deterministic_batch(items, grid, rtol, atol)
                return np.stack([np.asarray(s.state) for s in sols])
        else:

            def cb(rtol: float = rtol, atol: float = atol) -> np.ndarray:
                sols = cablers.solve_moments_batch(items, grid, rtol, atol)
                return np.stack([pack(np.asarray(s.mean), np.asarray(s.cov)) for s in sols])

        ref = cb(REF_RTOL, atol_for(kind, REF_RTOL))
        calls: dict[str, Callable[[], Any]] = {"cablers": cb}
        compile_s = math.nan
        if "model" in mods:
            model, bt = mods["model"], mods["batch"]
            pmat = np.stack([model.param_vector(p) for p in items])
            if kind == "deterministic":
                y0 = np.zeros(model.N_DET)
                run_batch = bt.det_batch
            else:
                y0 = model.moment_initial_state(items[0])
                run_batch = bt.mom_batch

            def nb_batch(
                run_batch: Any = run_batch,
                pmat: np.ndarray = pmat,
                y0: np.ndarray = y0,
                rtol: float = rtol,
                atol: float = atol,
            ) -> Any:
                return run_batch(pmat, y0, rtol, atol, grid)

            calls["numba prange"] = nb_batch
            if "jax" in mods:
                jp = mods["jax"]
                try:
                    f = jp.make("Dopri5", kind, batch=True)
                    t0 = time.perf_counter()
                    jp.call(f, pmat, y0, grid, rtol, atol)
                    compile_s = time.perf_counter() - t0

                    def jx(
                        f: Any = f,
                        y0: np.ndarray = y0,
                        pmat: np.ndarray = pmat,
                        jp: Any = jp,
                        rtol: float = rtol,
                        atol: float = atol,
                    ) -> Any:
                        return jp.call(f, pmat, y0, grid, rtol, atol)

                    calls["diffrax Dopri5 vmap"] = jx
                except Exception as exc:  # noqa: BLE001 (a broken peer is skipped, not fatal)
                    print(f"  diffrax batch skipped: {exc}", file=sys.stderr)
        for fn in calls.values():
            warm(fn)
        best, last = interleaved(calls, repeats)
        if math.isfinite(compile_s):
            compile_s = max(0.0, compile_s - best["diffrax Dopri5 vmap"])
        errs = {n: max(scaled_error(last[n][i], ref[i]) for i in range(len(items))) for n in calls}
        rows.append({"kind": kind, "best": best, "errors": errs, "compile_s": compile_s})
        print(
            f"[batch {kind}] "
            + ", ".join(f"{n} {best[n]:.3f} s (err {errs[n]:.1e})" for n in calls),
            flush=True,
        )
    return rows


def monte_carlo(
    mods: dict[str, Any], duration_s: float, n_paths: int, repeats: int
) -> dict[str, Any]:
    """cablers.monte_carlo (all threads) against the numba prange Monte Carlo; the check compares
    their means and variances of q with the linearization's (statistically)."""
    params = cablers.Params.paper(duration_s=duration_s)
    n_steps = round(duration_s / MC_STEP_S)
    t_eval = np.arange(0, n_steps + 1, 20) * MC_STEP_S
    calls: dict[str, Callable[[], Any]] = {
        "cablers": lambda: cablers.monte_carlo(params, n_paths, MC_SEED, t_eval, MC_STEP_S)
    }
    if "mc" in mods:
        pvec = mods["model"].param_vector(params)
        calls["numba prange"] = lambda: mods["mc"].monte_carlo(
            pvec, n_paths, MC_SEED, duration_s, MC_STEP_S, 0.1
        )
        mods["mc"].monte_carlo(pvec, 16, 0, 0.2, MC_STEP_S, 0.1)  # compile
    best, last = interleaved(calls, repeats)
    check = {}
    c = last["cablers"]
    var_c = np.asarray(c.cov)[:, 0, 0]
    if "numba prange" in last:
        _t, mean_n, cov_n = last["numba prange"]
        var_n = cov_n[:, 0, 0]
        # Time-averaged relative difference of Var[q] over the second half, and the largest
        # difference of the means of q in units of their standard errors.
        half = len(var_c) // 2
        check["var_q_rel"] = float(np.mean(np.abs(var_n[half:] / var_c[half:] - 1.0)))
        se = np.sqrt((var_c + var_n) / n_paths)
        ok = se > 0
        check["mean_q_max_z"] = float(
            np.max(np.abs(np.asarray(c.mean)[ok, 0] - mean_n[ok, 0]) / se[ok])
        )
    print(
        f"[monte carlo {n_paths} paths × {duration_s:g} s] "
        + ", ".join(f"{n} {best[n]:.3f} s" for n in calls)
        + f" check {check}",
        flush=True,
    )
    return {"best": best, "check": check, "n_paths": n_paths, "duration_s": duration_s}


def modes_scaling(duration_s: float, repeats: int) -> dict[str, float]:
    """cablers' moment solve at N = 4 against N = 1 (default tolerances, every accepted step)."""
    p1 = cablers.Params.paper(duration_s=duration_s)
    p4 = cablers.Params.paper(duration_s=duration_s, mode_count=4)
    calls = {"N = 1": lambda: cablers.solve_moments(p1), "N = 4": lambda: cablers.solve_moments(p4)}
    for fn in calls.values():
        warm(fn)
    best, last = interleaved(calls, repeats)
    out = {k: v for k, v in best.items()}
    out["steps N = 1"] = float(last["N = 1"].stats.n_accepted)
    out["steps N = 4"] = float(last["N = 4"].stats.n_accepted)
    print(f"[modes] N=1 {best['N = 1'] * 1e3:.2f} ms, N=4 {best['N = 4'] * 1e3:.2f} ms", flush=True)
    return out


# ------------------------------------------------------------------------------------------
# Report
# ------------------------------------------------------------------------------------------


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:
        nproc = os.cpu_count() or 1
    try:
        load = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        load = "unknown"
    return f"{model}, {nproc} CPUs, load average {load}, {platform.platform()}"


def versions() -> str:
    out = [
        f"Python {platform.python_version()}",
        f"cablers {cablers.__version__}",
        f"numpy {np.__version__}",
    ]
    from importlib import metadata

    for name in ("numba", "numbalsoda", "jax", "diffrax"):
        try:
            out.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            out.append(f"{name} not installed")
    return ", ".join(out)


def write_markdown(path: Path, argv: list[str], res: dict[str, Any], notes: list[str]) -> None:
    lines = [
        "# Peer baselines: cablers against compiled peers on the same equations",
        "",
        "Generated by `benches/peers/run.py` (issue 19); do not edit by hand.",
        "",
        f"- Command: `python benches/peers/run.py {' '.join(argv)}`".rstrip() + "",
        f"- Date: {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- Machine: {machine()}",
        f"- Versions: {versions()}",
        (
            f'- Case: `cablers.Params.paper()` (N = 1, formulation "paper"), {res["duration_s"]:g} s;'
            f" best of {res['repeats']} interleaved repeats; times are wall-clock."
        ),
        (
            "- Error: the largest error over the 1 s output grid of each component relative to its "
            f"peak, against cablers at rtol {REF_RTOL:g}; atol = {DET_ATOL_PER_RTOL:g}·rtol "
            f"(deterministic), {MOM_ATOL_PER_RTOL:g}·rtol (moments)."
        ),
        "",
    ]
    for note in notes:
        lines.append(f"- Note: {note}")
    if notes:
        lines.append("")
    for kind in res["wp"]:
        wp = res["wp"][kind]
        pts = wp["points"]
        names = list(pts)
        lines += [f"## {kind.capitalize()} solve: work–precision", ""]
        lines.append("| rtol | " + " | ".join(names) + " |")
        lines.append("|---" * (len(names) + 1) + "|")
        for i, rtol in enumerate(res["ladder"]):
            cells = [
                f"{pts[n][i][2] * 1e3:.2f} ms ({pts[n][i][1]:.1e})"
                if math.isfinite(pts[n][i][2])
                else "failed"
                for n in names
            ]
            lines.append(f"| {rtol:g} | " + " | ".join(cells) + " |")
        lines += [
            "",
            (
                "Each cell: best time (error). Ratios peer time / cablers time (cablers = RK45, the "
                f'default; {DOP853} = `method="DOP853"`):'
            ),
            "",
        ]
        lines.append(
            "| peer | at the same error | at the same rtol "
            f"| / {DOP853} at the same error "
            f"| check at rtol {CHECK_RTOL:g}: difference from cablers / error |"
        )
        lines.append("|---|---|---|---|---|")
        vs_dop853 = ratios(wp, DOP853) if DOP853 in pts else {}
        for name, r in ratios(wp).items():
            extra = ""
            if name in wp["compile_s"]:
                extra = f" (compile {wp['compile_s'][name]:.1f} s, excluded)"
            d = fmt_range(vs_dop853[name]["same_error"]) if name in vs_dop853 else "1"
            lines.append(
                f"| {name}{extra} | {fmt_range(r['same_error'])} | {fmt_range(r['same_tol'])} "
                f"| {d} | {wp['diff'][name]:.1e} / {wp['check'][name]:.1e} |"
            )
        d = fmt_range(vs_dop853["cablers"]["same_error"]) if "cablers" in vs_dop853 else "n/a"
        lines.append(f"| cablers | 1 | 1 | {d} | 0 / {wp['check']['cablers']:.1e} |")
        lines.append("")
        for failure in wp["failures"]:
            lines.append(f"- Failed: {failure}")
        if wp["failures"]:
            lines.append("")
    if res.get("batches"):
        lines += [f"## Batches of {BATCH} configurations (rtol 1e-8, all threads)", ""]
        lines.append("| solve | solver | time | peer / cablers | largest error |")
        lines.append("|---|---|---|---|---|")
        for row in res["batches"]:
            tc = row["best"]["cablers"]
            for name, t in row["best"].items():
                extra = ""
                if name.startswith("diffrax") and math.isfinite(row["compile_s"]):
                    extra = f" (compile {row['compile_s']:.1f} s, excluded)"
                lines.append(
                    f"| {row['kind']} | {name}{extra} | {t * 1e3:.1f} ms | {t / tc:.2f}× "
                    f"| {row['errors'][name]:.1e} |"
                )
        lines.append("")
    if res.get("mc"):
        mcr = res["mc"]
        lines += [
            (
                f"## Monte Carlo, {mcr['n_paths']} paths × {mcr['duration_s']:g} s "
                f"(h = {MC_STEP_S:g} s, statistics every 0.1 s, all threads)"
            ),
            "",
            "| solver | time | peer / cablers |",
            "|---|---|---|",
        ]
        tc = mcr["best"]["cablers"]
        for name, t in mcr["best"].items():
            lines.append(f"| {name} | {t:.2f} s | {t / tc:.2f}× |")
        if mcr["check"]:
            lines += [
                "",
                (
                    f"Check: mean |Var_numba[q]/Var_cablers[q] − 1| over the second half "
                    f"{mcr['check']['var_q_rel']:.3f}; largest |Δ mean q| / standard error "
                    f"{mcr['check']['mean_q_max_z']:.2f} (independent random streams)."
                ),
            ]
        lines.append("")
    if res.get("modes"):
        m = res["modes"]
        lines += [
            "## cablers: moment solve with N = 4 modes against N = 1 (default tolerances)",
            "",
            (
                f"N = 1: {m['N = 1'] * 1e3:.2f} ms ({m['steps N = 1']:.0f} steps); N = 4: "
                f"{m['N = 4'] * 1e3:.2f} ms ({m['steps N = 4']:.0f} steps); ratio "
                f"{m['N = 4'] / m['N = 1']:.2f}×."
            ),
            "",
        ]
    path.write_text("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="20 s instead of 80 s, a shorter ladder, 2000 Monte Carlo paths",
    )
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats (best counts)")
    parser.add_argument("--mc-paths", type=int, default=None, help="Monte Carlo paths (20000)")
    parser.add_argument("--out", type=Path, default=HERE / "RESULTS.md")
    parser.add_argument("--json", type=Path, default=HERE / "results.json")
    parser.add_argument(
        "--plot", type=Path, default=ROOT / "docs" / "generated" / "peers_work_precision.png"
    )
    parser.add_argument("--skip", default="", help="comma list of: wp,batches,mc,modes")
    args = parser.parse_args(argv)
    raw_argv = sys.argv[1:] if argv is None else argv
    duration = 20.0 if args.quick else 80.0
    ladder = [1e-6, 1e-8, 1e-10] if args.quick else [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
    mc_paths = args.mc_paths or (2000 if args.quick else 20_000)
    skip = {s for s in args.skip.split(",") if s}
    mods, notes = available()
    for note in notes:
        print(note, file=sys.stderr)
    params = cablers.Params.paper(duration_s=duration)
    grid = np.linspace(0.0, duration, round(duration) + 1)
    res: dict[str, Any] = {
        "duration_s": duration,
        "repeats": args.repeats,
        "ladder": ladder,
        "wp": {},
    }
    if "wp" not in skip:
        for kind in ("deterministic", "moments"):
            res["wp"][kind] = work_precision(mods, kind, params, grid, ladder, args.repeats)
    for name, fn in (
        ("batches", lambda: batches(mods, duration, grid, max(1, min(args.repeats, 3)))),
        ("mc", lambda: monte_carlo(mods, duration, mc_paths, max(1, min(args.repeats, 3)))),
        ("modes", lambda: modes_scaling(duration, args.repeats * 4)),
    ):
        if name in skip:
            continue
        try:
            res[name] = fn()
        except Exception:  # noqa: BLE001 (reported, the rest goes on)
            traceback.print_exc()
            notes.append(f"{name} failed (see the log)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_markdown(args.out, raw_argv, res, notes)
    print(f"wrote {args.out}")
    if not res["wp"]:
        return 0
    saved = {
        "duration_s": duration,
        "repeats": args.repeats,
        "ladder": ladder,
        "wp": {kind: {"points": res["wp"][kind]["points"]} for kind in res["wp"]},
    }
    args.json.write_text(json.dumps(saved, indent=1))
    print(f"wrote {args.json}")
    try:
        import plot_wp

        plot_wp.plot(saved, args.plot)
        print(f"wrote {args.plot}")
    except Exception as exc:  # noqa: BLE001 (a broken peer is skipped, not fatal)
        print(f"plot skipped: {exc}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
