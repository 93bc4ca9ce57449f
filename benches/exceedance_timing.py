"""Timing of cablers.exceedance: 50 levels on a 1601-point moment solution (target < 20 ms).

Run: PYTHONPATH=python python benches/exceedance_timing.py
"""

from __future__ import annotations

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


def main() -> None:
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


if __name__ == "__main__":
    main()
