"""Earthquake sway: a building mode on Kanai–Tajimi ground motion drives the cable (docs/model §12).

The bedrock acceleration is white noise; a soil layer (ω_g = 15.6 rad/s, ζ_g = 0.6, firm soil)
filters it into the Kanai–Tajimi ground acceleration, which shakes the building's first mode at
the paper's f_b = 0.105 Hz (ζ_b = 5 %); the top of the building (relative to the ground) is the
sway v₀ at the top of the cable. The intensity is scaled so that the stationary σ[v₀] equals the
paper's sway, A₀/√2 = 0.0707 m. The car runs the paper's trip (58.66 m down at 2.5 m/s for 80 s)
with the physical model (``formulation="consistent"``, two modes).

The script prints and plots

- the two-sided spectra of v₀ for this model and for the paper's narrow-band filter,
- the moment solution (equivalent linearization, exact here for the linear filter part) and its
  Monte Carlo check: the largest |ΔE|/SE and the variance ratios at a few times,

and writes psd.png and moments.png to ``--out`` (default: a new temporary folder; nothing is
written into the repository).

    python examples/seismic.py
    python examples/seismic.py --paths 20000 --out /tmp/seismic
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import cablers
from cablers.excitation import KanaiTajimiBuilding, PaperFilter, psd_figure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: a temp dir)"
    )
    parser.add_argument("--paths", type=int, default=4000, help="Monte Carlo paths (default 4000)")
    args = parser.parse_args()
    out = Path(tempfile.mkdtemp(prefix="cablers-seismic-")) if args.out is None else args.out
    out.mkdir(parents=True, exist_ok=True)

    target = 0.5 * 0.1**2  # A₀²/2 [m²]
    quake = KanaiTajimiBuilding(
        ground_frequency_rad_per_s=15.6,
        ground_damping_ratio=0.6,
        ground_intensity_m2_per_s3=1e-3,
        building_frequency_hz=0.105,
        building_damping_ratio=0.05,
    ).scaled_to_mean_square(target)
    paper = PaperFilter.from_params(cablers.Params(filter_damping_ratio=0.01))
    print(
        f"Kanai–Tajimi ground (ω_g = 15.6 rad/s, ζ_g = 0.6) through a building mode at 0.105 Hz "
        f"(ζ_b = 0.05): S_g = {quake.ground_intensity_m2_per_s3:.4g} m²/s³ gives "
        f"σ[v₀] = {math.sqrt(quake.stationary_variance_m2):.4f} m; filter states "
        f"{', '.join(quake.to_linear_filter().labels)}"
    )
    fig = psd_figure({"Kanai–Tajimi building": quake, "paper's filter (ζ_f = 0.01)": paper})
    fig.savefig(out / "psd.png", dpi=110)

    params = cablers.Params(sway_filter=quake)
    t = np.arange(0.0, 80.0 + 1e-9, 0.5)
    t0 = time.perf_counter()
    mom = cablers.solve_moments(params, t_eval_s=t)
    t_mom = time.perf_counter() - t0
    t0 = time.perf_counter()
    mc = cablers.monte_carlo(params, n_paths=args.paths, seed=2020, t_eval_s=t)
    t_mc = time.perf_counter() - t0
    print(
        f"moments: {mom.mean.shape[1]} states, {t_mom * 1e3:.1f} ms ({mom.stats.n_accepted} "
        f"steps); Monte Carlo: {args.paths} paths in {t_mc:.2f} s"
    )
    print(f"{'':8}{'max σ (EL)':>12}{'at t [s]':>10}{'max |ΔE|/SE':>13}{'Var EL/MC at':>14}")
    checks = [10.0, 30.0, 50.0, 70.0]
    idx = [int(np.searchsorted(t, c)) for c in checks]
    for label in ("q1", "q2", "z_d", "v0"):
        i = mom.labels.index(label)
        k = int(np.argmax(mom.std[:, i]))
        late = t >= 5.0
        z = np.abs(mom.mean[late, i] - mc.mean[late, i]) / mc.mean_stderr[late, i]
        ratios = " ".join(f"{mom.cov[j, i, i] / mc.cov[j, i, i]:.3f}" for j in idx)
        print(f"{label:8}{mom.std[k, i]:12.4g}{t[k]:10.1f}{z.max():13.2f}   {ratios}")
    print(
        f"  (variance ratios at t = {', '.join(f'{c:g}' for c in checks)} s; their standard "
        f"error at {args.paths} paths is about {100 * math.sqrt(2 / args.paths):.1f} %)"
    )

    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, label, unit in zip(axes, ("q1", "z_d", "v0"), ("-", "m", "m"), strict=True):
        i = mom.labels.index(label)
        ax.plot(t, mom.std[:, i], label="equivalent linearization")
        ax.plot(t, mc.std[:, i], ".", markersize=3, label=f"Monte Carlo ({args.paths} paths)")
        ax.set_ylabel(f"σ[{label}] [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("time $t$ [s]")
    axes[0].set_title("paper's run under Kanai–Tajimi building sway (consistent model, N = 2)")
    fig.savefig(out / "moments.png", dpi=110)
    print(f"figures in {out}: psd.png, moments.png")


if __name__ == "__main__":
    main()
