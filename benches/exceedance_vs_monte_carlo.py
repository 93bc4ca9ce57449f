"""The Poisson and Vanmarcke first-passage estimates (docs/model §13) against Monte Carlo
crossing counts on the paper's trip: the README's table.

Run: python benches/exceedance_vs_monte_carlo.py [--paths N] [--seed S]

The moments are those of the equivalent linearization on a 0.05 s grid (1601 times); Monte Carlo
counts the same crossings on every 5 ms step of every path of the nonlinear SDE, in Rust. Levels
at about 1, 2, 3 σ (the largest σ_y over the trip) above the largest |mean|, two-sided.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cablers
from cablers.exceedance import comparison_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--paths", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=20261215)
    parser.add_argument("--zeta", type=float, default=0.01, help="filter damping ratio ζ_f")
    args = parser.parse_args()
    params = cablers.Params.paper(filter_damping_ratio=args.zeta)
    t = np.linspace(0.0, params.duration_s, 1601)
    sol = cablers.solve_moments(params, t)
    levels = {}
    for name in ("tmd_stroke", "v_bar_M"):
        base = cablers.exceedance(sol, name, [0.0])
        peak, sigma = float(np.max(np.abs(base.mean_y))), float(np.max(base.std_y))
        levels[name] = np.round(peak + sigma * np.array([1.0, 2.0, 3.0]), 4)
    t0 = time.perf_counter()
    mc = cablers.monte_carlo(params, args.paths, args.seed, t, 5e-3, crossings=levels)
    elapsed = time.perf_counter() - t0
    print(
        f"Params.paper(filter_damping_ratio={args.zeta:g}), 80 s trip; Monte Carlo "
        f"{args.paths} paths (seed {args.seed}, {elapsed:.1f} s), 95 % Clopper–Pearson intervals"
    )
    for name, b in levels.items():
        results = [cablers.exceedance(sol, name, b, clumping=c) for c in ("poisson", "vanmarcke")]
        print(f"\n{name}:\n")
        print(comparison_table(results, mc.crossings[name]))


if __name__ == "__main__":
    main()
