"""Timing of cablers.exceedance: 50 levels on a 1601-point moment solution (target < 20 ms),
and of Monte Carlo with crossing counting against without (target ≤ 1.3×), side by side.

Run: python benches/exceedance_timing.py [--mc-paths N] [--repeats R] [--threads T]
(with the installed cablers; ``PYTHONPATH=python`` for an in-place build).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cablers


def best_of(fn, repeats: int = 100) -> str:  # type: ignore[no-untyped-def]
    """Best wall time and best CPU time of the process (the machine may be shared)."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return f"{min(wall) * 1e3:.2f} ms wall, {min(cpu) * 1e3:.2f} ms CPU"


def best_seconds(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    """Best wall time [s] of ``repeats`` calls (no warm-up call: each is long)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def monte_carlo_overhead(n_paths: int, repeats: int, threads: int | None) -> None:
    """The paper trip (80 s, h = 5 ms, 16 000 steps): Monte Carlo without counting, with two
    responses × 3 levels and with 4 responses × 50 levels, best of ``repeats``, alternating."""
    params = cablers.Params(filter_damping_ratio=0.01)
    t = np.linspace(0.0, params.duration_s, 161)
    few = {"tmd_stroke": [0.1, 0.2, 0.3], "v_bar_M": [0.1, 0.2, 0.3]}
    many = {
        "tmd_stroke": np.linspace(0.0, 0.5, 50),
        "v_bar_M": np.linspace(0.0, 0.5, 50),
        "car_lateral": np.linspace(0.0, 0.5, 50),
        "rope": {"response": "rope", "depth_m": 50.0, "levels_m": np.linspace(0.0, 0.5, 50)},
    }
    cases = {"without counting": None, "2 responses x 3 levels": few, "4 x 50 levels": many}
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(repeats):
        for name, crossings in cases.items():
            dt = best_seconds(
                lambda c=crossings: cablers.monte_carlo(
                    params, n_paths, 1, t, 5e-3, threads=threads, crossings=c
                ),
                1,
            )
            best[name] = min(best[name], dt)
    base = best["without counting"]
    for name, dt in best.items():
        print(f"monte_carlo({n_paths} paths, 80 s, h = 5 ms) {name}: {dt:.3f} s ({dt / base:.3f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--mc-paths", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    params = cablers.Params(filter_damping_ratio=0.01)
    sol = cablers.solve_moments(params, np.linspace(0.0, params.duration_s, 1601))
    levels = np.linspace(0.0, 0.5, 50)
    for response, kwargs in (
        ("v_bar_M", {}),
        ("tmd_stroke", {}),
        ("rope", {"depth_m": 50.0}),
        ("tmd_stroke", {"clumping": "vanmarcke"}),
        ("tmd_stroke", {"two_sided": False}),
    ):
        dt = best_of(lambda r=response, k=kwargs: cablers.exceedance(sol, r, levels, **k))
        print(f"exceedance({response!r}, 50 levels, 1601 times, {kwargs}): {dt}")
    res = cablers.exceedance(sol, "tmd_stroke", levels)
    dt = best_of(lambda: res.design_level(0.01), repeats=5)
    print(f"design_level(0.01): {dt}")
    p4 = params.replace(mode_count=4)
    sol4 = cablers.solve_moments(p4, np.linspace(0.0, params.duration_s, 1601))
    dt = best_of(lambda: cablers.exceedance(sol4, "v_bar_M", levels))
    print(f"exceedance('v_bar_M', N = 4 modes): {dt}")
    monte_carlo_overhead(args.mc_paths, args.repeats, args.threads)


if __name__ == "__main__":
    main()
