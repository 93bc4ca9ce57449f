"""A 50 × 50 TMD design sweep under the stochastic sway, with the optimum marked.

For each formulation ("paper": the printed equations; "consistent": docs/model §5) this sweeps the
TMD stiffness k_d over 50–400 N/m and damping c_d over 5–200 N s/m around the paper's values,
evaluates the peak over the run (0–80 s, through resonance) of the standard deviation of the
modal coordinate q by equivalent linearization, and runs ``cablers.optimize_tmd`` in the same box.
The heat maps mark the optimum, the classic tuning (docs/model §5.4, at L = 161 m, μ = 0.05) and
the printed TMD (382.85 kg, 150.20 N/m, 61.04 N s/m). Times and numbers are printed.

    python examples/tmd_sweep.py                  # writes docs/tmd_sweep.png
    python examples/tmd_sweep.py --n 20 --out /tmp/tmd.png --formulation consistent
    python examples/tmd_sweep.py --dask 2         # the sweep on a local Dask cluster (2 workers)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import cablers
from cablers.design import sweep_figure

K, C = "tmd_stiffness_n_per_m", "tmd_damping_n_s_per_m"
K_RANGE, C_RANGE = (50.0, 400.0), (5.0, 200.0)
DOCS = Path(__file__).resolve().parent.parent / "docs"


def study(formulation: str, n: int, executor: Any) -> tuple[Any, cablers.TmdOptimum, float]:
    params = cablers.Params(formulation=formulation)  # type: ignore[arg-type]
    grid = {K: np.linspace(*K_RANGE, n), C: np.linspace(*C_RANGE, n)}
    t0 = time.perf_counter()
    result = cablers.sweep(params, grid, "peak_std", "q", executor=executor, as_xarray=False)
    t_sweep = time.perf_counter() - t0
    opt = cablers.optimize_tmd(params, ("peak_std", "q"), bounds={K: K_RANGE, C: C_RANGE})
    return result, opt, t_sweep


def report(formulation: str, result: Any, opt: cablers.TmdOptimum, t_sweep: float) -> None:
    n_conf = result.values.size
    ct = opt.classic_tuning
    best = result.argmin()
    print(f"\nformulation {formulation!r}")
    print(
        f"  sweep: {' x '.join(map(str, result.shape))} = {n_conf} configurations in "
        f"{t_sweep:.1f} s ({1e3 * t_sweep / n_conf:.1f} ms each)"
    )
    print(
        f"  grid minimum   k_d = {best[K]:7.2f} N/m, c_d = {best[C]:7.2f} N s/m: "
        f"{np.nanmin(result.values):.5g}"
    )
    print(
        f"  optimum        k_d = {opt.stiffness_n_per_m:7.2f} N/m, c_d = "
        f"{opt.damping_n_s_per_m:7.2f} N s/m: {opt.objective:.5g}  "
        f"({opt.n_evaluations} evaluations, {opt.elapsed_s:.1f} s)"
        + (f"  on the bounds: {', '.join(opt.at_bounds)}" if opt.at_bounds else "")
    )
    print(
        f"  classic tuning k_d = {ct.stiffness_n_per_m:7.2f} N/m, c_d = "
        f"{ct.damping_n_s_per_m:7.2f} N s/m, m_d = {ct.mass_kg:.2f} kg: {opt.classic_objective:.5g}"
    )
    print(f"  printed TMD    k_d =  150.20 N/m, c_d =   61.04 N s/m: {opt.printed_objective:.5g}")
    print(
        f"  improvement {opt.improvement_percent:+.2f} % vs the classic tuning, "
        f"{opt.improvement_vs_printed_percent:+.2f} % vs the printed TMD"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50, help="grid points per axis (default 50)")
    ap.add_argument("--formulation", choices=("both", "paper", "consistent"), default="both")
    ap.add_argument("--out", type=Path, default=DOCS / "tmd_sweep.png")
    ap.add_argument("--dask", type=int, default=0, metavar="WORKERS", help="use a Dask cluster")
    args = ap.parse_args()
    forms = ("paper", "consistent") if args.formulation == "both" else (args.formulation,)

    client = cluster = None
    executor = None
    if args.dask:
        from dask.distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=args.dask, threads_per_worker=1, processes=True)
        client = Client(cluster)
        executor = client.get_executor()
    t_all = time.perf_counter()
    fig = Figure(figsize=(6.2 * len(forms), 5.0), layout="constrained")
    axes = fig.subplots(1, len(forms), squeeze=False)[0]
    try:
        for ax, form in zip(axes, forms, strict=True):
            result, opt, t_sweep = study(form, args.n, executor)
            report(form, result, opt, t_sweep)
            ct = opt.classic_tuning
            markers = {
                f"optimum ({opt.stiffness_n_per_m:.1f}, {opt.damping_n_s_per_m:.1f}): "
                f"{opt.objective:.4g}": opt.optimum,
                f"classic tuning ({ct.stiffness_n_per_m:.1f}, {ct.damping_n_s_per_m:.1f}): "
                f"{opt.classic_objective:.4g}": {K: ct.stiffness_n_per_m, C: ct.damping_n_s_per_m},
                f"printed TMD (150.2, 61.0): {opt.printed_objective:.4g}": {K: 150.20, C: 61.04},
            }
            sweep_figure(
                result,
                markers=markers,
                ax=ax,
                mark_minimum=False,
                title=f"formulation {form!r}: optimum {opt.improvement_percent:+.1f} % vs classic"
                + (" (on a bound)" if opt.at_bounds else ""),
            )
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    fig.suptitle(
        f"peak σ[q] over 0–80 s (equivalent linearization, ζ_f = 0.001), {args.n} × {args.n} grid",
        fontsize="medium",
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=84)
    print(
        f"\nwrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB); total "
        f"{time.perf_counter() - t_all:.1f} s"
    )


if __name__ == "__main__":
    main()
