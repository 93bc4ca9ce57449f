"""Wall-clock comparison of cablers with the plain NumPy/SciPy reference of the same model.

Cases (one process, default parameters unless ``--quick``):

* ``deterministic``: ``cablers.solve_deterministic`` (rtol 1e-8, atol 1e-10) against
  ``scipy.integrate.solve_ivp(reference.deterministic_rhs, method="RK45")`` at the same tolerances;
* ``moments``: ``cablers.solve_moments`` at its defaults (rtol 1e-8, atol 1e-13) against
  ``reference.solve_moments_scipy`` (RK45, same tolerances);
* ``monte_carlo``: ``cablers.monte_carlo`` (2000 paths, seed 1, h = 5 ms, output every 0.1 s, all
  cores) against the vectorised single-threaded ``reference.monte_carlo_numpy`` with the same
  paths, step and output times (different random streams, so only the statistics agree); a
  single-threaded cablers run is listed as well.

Then (unless ``--no-targets``) the targets that have no SciPy counterpart: Monte Carlo with
20 000 paths (2000 with ``--quick``) on all cores and on one, batches of 64 moment and
deterministic solves on all cores and on one, and the Python share of a moment solve (the
median call's time outside ``stats.core_time_s``: argument checks, conversion to NumPy, result
objects), with every accepted step reported and on the ``cablers paper`` run's 0.05 s grid.

Each cablers call is timed as the best of ``--repeats`` runs; each baseline runs once (with the
reference's modal-coefficient cache cleared first). Step counts are accepted/rejected steps; for
SciPy's RK45 they are recovered from ``nfev = 2 + 6 (accepted + rejected)`` and ``len(t) - 1``.

Usage::

    python benches/compare_scipy.py [--quick] [--repeats N] [--json PATH] [--no-targets]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy

import cablers
from cablers import config

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import reference

QUICK_DURATION_S = 20.0
DET_RTOL, DET_ATOL = 1e-8, 1e-10
MOM_RTOL, MOM_ATOL = cablers.DEFAULT_MOMENT_RTOL, cablers.DEFAULT_MOMENT_ATOL
MC_PATHS, MC_SEED, MC_STEP_S, MC_OUTPUT_S = 2000, 1, 5e-3, 0.1


def machine() -> dict[str, Any]:
    """CPU count (as ``nproc``: the CPUs this process may run on), CPU model and versions."""
    model = "unknown"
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
    return {
        "nproc": nproc,
        "cpu_model": model,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cablers": cablers.__version__,
    }


def loadavg() -> str:
    """The 1-, 5- and 15-minute load averages (other work on the machine skews the timings)."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def best_of(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Smallest wall time of ``repeats`` calls, and the last result."""
    best = math.inf
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def once(fn: Callable[[], Any]) -> tuple[float, Any]:
    """Wall time of one call (after clearing the reference's coefficient cache), and its result."""
    reference._modal_closed_cached.cache_clear()
    t0 = time.perf_counter()
    result = fn()
    return time.perf_counter() - t0, result


def scipy_steps(res: Any) -> tuple[int, int]:
    """(accepted, rejected) of a ``solve_ivp(method="RK45", t_eval=None)`` result.

    RK45 spends one evaluation on f(t0, y0), one in ``select_initial_step`` and six per step
    attempt (FSAL), and reports t0 plus every accepted step.
    """
    attempts, rest = divmod(int(res.nfev) - 2, 6)
    if rest != 0:
        raise RuntimeError(f"unexpected RK45 nfev = {res.nfev}")
    accepted = len(res.t) - 1
    return accepted, attempts - accepted


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def case_deterministic(duration_s: float, repeats: int) -> dict[str, Any]:
    params = cablers.Params(duration_s=duration_s)
    p = reference.P(duration_s=duration_s)
    t_c, sol = best_of(
        lambda: cablers.solve_deterministic(params, rtol=DET_RTOL, atol=DET_ATOL), repeats
    )
    t_b, res = once(
        lambda: reference.solve_deterministic_scipy(
            p, None, method="RK45", rtol=DET_RTOL, atol=DET_ATOL
        )
    )
    if not res.success:
        raise RuntimeError(f"SciPy deterministic solve failed: {res.message}")
    acc_b, rej_b = scipy_steps(res)
    umin_c, umin_b = float(sol.u_M.min()), float(res.y[4].min())
    return {
        "case": "deterministic",
        "detail": f"RK45 rtol={DET_RTOL:g} atol={DET_ATOL:g}",
        "cablers_s": t_c,
        "baseline_s": t_b,
        "cablers_steps": [sol.stats.n_accepted, sol.stats.n_rejected],
        "baseline_steps": [acc_b, rej_b],
        "cablers_rhs_evals": sol.stats.n_rhs_evals,
        "baseline_rhs_evals": int(res.nfev),
        "check": f"min u_M rel diff {rel(umin_c, umin_b):.1e}",
    }


def case_moments(duration_s: float, repeats: int) -> dict[str, Any]:
    params = cablers.Params(duration_s=duration_s)
    p = reference.P(duration_s=duration_s)
    t_c, sol = best_of(lambda: cablers.solve_moments(params), repeats)
    t_b, (res, _means, covs) = once(
        lambda: reference.solve_moments_scipy(
            p, t_eval=None, method="RK45", rtol=MOM_RTOL, atol=MOM_ATOL
        )
    )
    if not res.success:
        raise RuntimeError(f"SciPy moment solve failed: {res.message}")
    acc_b, rej_b = scipy_steps(res)
    std_c, std_b = math.sqrt(sol.cov[-1, 0, 0]), math.sqrt(covs[-1, 0, 0])
    return {
        "case": "moments",
        "detail": f"RK45 rtol={MOM_RTOL:g} atol={MOM_ATOL:g}",
        "cablers_s": t_c,
        "baseline_s": t_b,
        "cablers_steps": [sol.stats.n_accepted, sol.stats.n_rejected],
        "baseline_steps": [acc_b, rej_b],
        "cablers_rhs_evals": sol.stats.n_rhs_evals,
        "baseline_rhs_evals": int(res.nfev),
        "check": f"final std q rel diff {rel(std_c, std_b):.1e}",
    }


def case_moments_n4(duration_s: float, repeats: int) -> dict[str, Any]:
    """Four Galerkin modes (docs/model §9) against the NumPy N-mode transcription."""
    from reference import multimode as reference_multimode

    params = cablers.Params(duration_s=duration_s, mode_count=4)
    t_c, sol = best_of(lambda: cablers.solve_moments(params), repeats)
    t_b, res = once(
        lambda: reference_multimode.solve_moments_scipy(
            params, method="RK45", rtol=MOM_RTOL, atol=MOM_ATOL
        )
    )
    if not res.success:
        raise RuntimeError(f"SciPy N-mode moment solve failed: {res.message}")
    acc_b, rej_b = scipy_steps(res)
    var_b = res.y[15, -1]  # first packed covariance entry: Var[q1]
    return {
        "case": "moments_N4",
        "detail": f"4 modes, RK45 rtol={MOM_RTOL:g} atol={MOM_ATOL:g}",
        "cablers_s": t_c,
        "baseline_s": t_b,
        "cablers_steps": [sol.stats.n_accepted, sol.stats.n_rejected],
        "baseline_steps": [acc_b, rej_b],
        "cablers_rhs_evals": sol.stats.n_rhs_evals,
        "baseline_rhs_evals": int(res.nfev),
        "check": f"final var q1 rel diff {rel(float(sol.cov[-1, 0, 0]), float(var_b)):.1e}",
    }


def mc_times(duration_s: float) -> np.ndarray:
    """Output times every 0.1 s on the step grid (as ``cablers.monte_carlo``'s default)."""
    stride = max(1, round(MC_OUTPUT_S / MC_STEP_S))
    count = math.floor(duration_s / (stride * MC_STEP_S) + 1e-9)
    return np.arange(count + 1) * (stride * MC_STEP_S)


def case_monte_carlo(duration_s: float, repeats: int, nproc: int) -> list[dict[str, Any]]:
    params = cablers.Params(duration_s=duration_s)
    p = reference.P(duration_s=duration_s)
    t_eval = mc_times(duration_s)
    n_steps = round(t_eval[-1] / MC_STEP_S)

    def run(threads: int | None) -> tuple[float, Any]:
        return best_of(
            lambda: cablers.monte_carlo(
                params, MC_PATHS, MC_SEED, t_eval, MC_STEP_S, threads=threads
            ),
            repeats,
        )

    t_all, mc = run(None)
    t_one, _ = run(1)
    t_b, (_means, covs) = once(
        lambda: reference.monte_carlo_numpy(p, MC_PATHS, MC_SEED, t_eval, step_s=MC_STEP_S)
    )
    std_c, std_b = math.sqrt(mc.cov[-1, 0, 0]), math.sqrt(covs[-1, 0, 0])
    # Two independent estimates of a standard deviation from n paths each differ by about
    # 1/sqrt(n - 1) relative (1 sigma, Gaussian paths), so only that agreement is expected.
    check = (
        f"final std q rel diff {rel(std_c, std_b):.1e} "
        f"(1σ sampling {1.0 / math.sqrt(MC_PATHS - 1):.0e})"
    )
    common = {
        "baseline_s": t_b,
        "cablers_steps": [n_steps, 0],
        "baseline_steps": [n_steps, 0],
        "cablers_rhs_evals": None,
        "baseline_rhs_evals": None,
    }
    detail = f"{MC_PATHS} paths, RK4 h={MC_STEP_S:g}"
    return [
        {
            "case": "monte_carlo",
            "detail": f"{detail}, {nproc} threads vs NumPy (1 thread)",
            "cablers_s": t_all,
            **common,
            "check": check,
        },
        {
            "case": "monte_carlo_1thread",
            "detail": f"{detail}, 1 thread vs NumPy (1 thread)",
            "cablers_s": t_one,
            **common,
            "check": "",
        },
    ]


TARGET_MC_PATHS = 20_000
BATCH_CONFIGS = 64


def batch_params(duration_s: float) -> list[cablers.Params]:
    """64 TMD designs around the default (damping × stiffness, 8 × 8)."""
    base = cablers.Params(duration_s=duration_s)
    return [
        base.replace(
            tmd_stiffness_n_per_m=base.tmd_stiffness_n_per_m * k,
            tmd_damping_n_s_per_m=base.tmd_damping_n_s_per_m * c,
        )
        for k in np.linspace(0.8, 1.2, 8)
        for c in np.linspace(0.5, 2.0, 8)
    ]


def targets(duration_s: float, repeats: int, nproc: int, mc_paths: int) -> list[dict[str, Any]]:
    """The issue's non-SciPy targets: Monte Carlo wall time and thread scaling, batch scaling,
    and the Python share of a moment solve (total call time minus ``stats.core_time_s``)."""
    rows: list[dict[str, Any]] = []
    params = cablers.Params(duration_s=duration_s)
    t_eval = mc_times(duration_s)
    t_all, _ = once(
        lambda: cablers.monte_carlo(params, mc_paths, MC_SEED, t_eval, MC_STEP_S, threads=None)
    )
    t_one, _ = once(
        lambda: cablers.monte_carlo(params, mc_paths, MC_SEED, t_eval, MC_STEP_S, threads=1)
    )
    rows.append(
        {
            "target": f"Monte Carlo {mc_paths} paths, h={MC_STEP_S:g} s",
            "value": f"{fmt_time(t_all)} on {nproc} threads, {fmt_time(t_one)} on 1",
            "ratio": t_one / t_all,
        }
    )
    items = batch_params(duration_s)
    for name, fn in (
        ("moments", cablers.solve_moments_batch),
        ("deterministic", cablers.solve_deterministic_batch),
    ):
        t_b1, _ = best_of(lambda fn=fn: fn(items, threads=1), repeats)
        t_bn, _ = best_of(lambda fn=fn: fn(items, threads=None), repeats)
        rows.append(
            {
                "target": f"batch of {BATCH_CONFIGS} {name} solves",
                "value": f"{fmt_time(t_bn)} on {nproc} threads, {fmt_time(t_b1)} on 1",
                "ratio": t_b1 / t_bn,
            }
        )
    # The `cablers paper` run's output grid (0.05 s), and every accepted step.
    step = config.PAPER_RUN.output_step_s
    grid = np.linspace(0.0, duration_s, round(duration_s / step) + 1)
    for label, t_eval_s in (("every accepted step", None), (f"{step:g} s grid", grid)):
        samples = []
        for _ in range(max(10, 4 * repeats)):
            start = time.perf_counter()
            sol = cablers.solve_moments(params, t_eval_s)
            total = time.perf_counter() - start
            samples.append((total, total - sol.stats.core_time_s))
        samples.sort()
        total, outside = samples[len(samples) // 2]  # the median call
        rows.append(
            {
                "target": f"Python share of a moment solve, {label} ({len(sol.t_s)} outputs)",
                "value": f"{fmt_time(outside)} of {fmt_time(total)}",
                "ratio": outside / total,
            }
        )
    return rows


def print_targets(rows: list[dict[str, Any]]) -> None:
    width = max(len(r["target"]) for r in rows)
    print(f"{'target':<{width}}  measured")
    print("-" * (width + 40))
    for r in rows:
        share = r["target"].startswith("Python share")
        ratio = f"{100 * r['ratio']:.1f} %" if share else f"{r['ratio']:.2f}x"
        print(f"{r['target']:<{width}}  {r['value']}  ({ratio})")


def fmt_time(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.0f} µs"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def print_table(rows: list[dict[str, Any]]) -> None:
    head = ["case", "cablers", "baseline", "ratio", "steps cablers", "steps baseline", "check"]
    body = []
    for r in rows:
        body.append(
            [
                r["case"],
                fmt_time(r["cablers_s"]),
                fmt_time(r["baseline_s"]),
                f"{r['ratio']:.0f}x" if r["ratio"] >= 10 else f"{r['ratio']:.1f}x",
                "{}/{}".format(*r["cablers_steps"]),
                "{}/{}".format(*r["baseline_steps"]),
                r["check"],
            ]
        )
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body, strict=True)]
    line = "  ".join(f"{h:<{w}}" for h, w in zip(head, widths, strict=True)).rstrip()
    print(line)
    print("-" * len(line))
    for b in body:
        print("  ".join(f"{x:<{w}}" for x, w in zip(b, widths, strict=True)).rstrip())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--quick",
        action="store_true",
        help=f"shorten duration_s to {QUICK_DURATION_S:g} s for every case (both sides)",
    )
    ap.add_argument("--repeats", type=int, default=5, help="timed cablers runs per case (best)")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    ap.add_argument(
        "--no-targets",
        action="store_true",
        help="skip the Monte Carlo (20 000 paths), batch and Python-share measurements",
    )
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")

    duration_s = QUICK_DURATION_S if args.quick else cablers.Params.paper().duration_s
    info = machine()
    info["loadavg_start"] = loadavg()
    print(f"machine: nproc={info['nproc']}, CPU: {info['cpu_model']}")
    print(
        f"python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
        f"cablers {info['cablers']}"
    )
    print(
        f"duration_s = {duration_s:g} s{' (--quick)' if args.quick else ''}; cablers: best of "
        f"{args.repeats}; baseline: one run; ratio = baseline / cablers"
    )
    print("steps = accepted/rejected (Monte Carlo: fixed RK4 steps)")
    print()

    rows: list[dict[str, Any]] = []
    cases: list[tuple[str, Callable[[], list[dict[str, Any]]]]] = [
        ("deterministic", lambda: [case_deterministic(duration_s, args.repeats)]),
        ("moments", lambda: [case_moments(duration_s, args.repeats)]),
        ("moments_N4", lambda: [case_moments_n4(min(duration_s, 20.0), args.repeats)]),
        ("monte_carlo", lambda: case_monte_carlo(duration_s, args.repeats, info["nproc"])),
    ]
    for name, fn in cases:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        rows.extend(fn())
    for r in rows:
        r["ratio"] = r["baseline_s"] / r["cablers_s"]

    target_rows: list[dict[str, Any]] = []
    if not args.no_targets:
        print("running targets ...", file=sys.stderr, flush=True)
        mc_paths = MC_PATHS if args.quick else TARGET_MC_PATHS
        target_rows = targets(duration_s, args.repeats, info["nproc"], mc_paths)
    info["loadavg_end"] = loadavg()
    print_table(rows)
    for r in rows:
        print(f"  {r['case']}: {r['detail']}")
    if target_rows:
        print()
        print_targets(target_rows)
    print(
        f"load average (1/5/15 min): {info['loadavg_start']} at start, {info['loadavg_end']} at end"
    )

    if args.json is not None:
        out = {
            "machine": info,
            "duration_s": duration_s,
            "quick": args.quick,
            "repeats": args.repeats,
            "results": rows,
            "targets": target_rows,
        }
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
