"""A whole lift trip through the resonance, and where to park during high wind (docs/model §11).

The car leaves L = 58.66 m at rest and travels down to 250 m with the limits of a fast lift
(v_max = 6 m/s, a_max = 1 m/s², j_max = 1.5 m/s³: the seven-phase jerk-limited S-curve), then
stands there; the cable's first mode passes through resonance with the building's sway on the
way. The script solves

- the deterministic response to the harmonic sway A₀ sin Ω₀t (v̄_M, the car's deflection
  relative to the building, and the TMD displacement z_d),
- the moments of the response to the paper's narrow-band sway (mean ± 2σ bands),
- the parking map: the stationary σ of v̄_M, z_d and the TMD stroke z_d − v_M with the car
  parked at 200 lengths (V = 0, EA = 0, a direct Lyapunov solve),

with the physical model (``formulation="consistent"``, two modes), prints the times and numbers
and writes three figures (trip.png, response.png, parking.png) to ``--out`` (default: a new
temporary folder; nothing is written into the repository).

    python examples/lift_trip.py
    python examples/lift_trip.py --out /tmp/lift --zeta 0.005
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import cablers
from cablers.travel import Trip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: a temp dir)"
    )
    parser.add_argument(
        "--zeta", type=float, default=0.01, help="filter damping ratio ζ_f (default: 0.01)"
    )
    args = parser.parse_args()
    out = Path(tempfile.mkdtemp(prefix="cablers-lift-")) if args.out is None else args.out
    out.mkdir(parents=True, exist_ok=True)

    trip = Trip(58.66, 250.0, 6.0, 1.0, 1.5, start_time_s=2.0)
    params = cablers.Params(
        travel=trip, duration_s=trip.end_time_s + 20.0, filter_damping_ratio=args.zeta
    )
    tj, ta, tv = trip.phase_times_s
    print(
        f"trip {trip.start_length_m} → {trip.end_length_m} m: {trip.duration_s:.2f} s "
        f"(jerk phases {tj:.2f} s, constant acceleration {ta:.2f} s, cruise {tv:.2f} s), "
        f"peak V = {trip.peak_speed_m_per_s:g} m/s; run 0–{params.duration_s:.1f} s"
    )
    resonance = cablers.resonance_length(params)
    t_res = float(
        np.interp(
            resonance,
            trip.length_m(np.linspace(2.0, trip.end_time_s, 2001)),
            np.linspace(2.0, trip.end_time_s, 2001),
        )
    )
    print(
        f"first-mode resonance ω̃₁ = Ω₀ at L = {resonance:.1f} m, passed at t ≈ {t_res:.1f} s "
        f"(V = {trip.speed_m_per_s(t_res):.2f} m/s)"
    )

    t = np.linspace(0.0, params.duration_s, 1201)
    t0 = time.perf_counter()
    det = cablers.solve_deterministic(params, t_eval_s=t)
    t_det = time.perf_counter() - t0
    t0 = time.perf_counter()
    mom = cablers.solve_moments(params, t_eval_s=t)
    t_mom = time.perf_counter() - t0
    lengths = np.linspace(58.66, 250.0, 200)
    t0 = time.perf_counter()
    park = cablers.parking_map(params, lengths)
    t_park = time.perf_counter() - t0

    z_d = det.state[:, det.labels.index("z_d")]
    i_v, i_z = int(np.argmax(np.abs(det.v_bar_M))), int(np.argmax(np.abs(z_d)))
    sigma_v = np.sqrt(mom.v_bar_M_variance)
    sigma_z = mom.std[:, mom.labels.index("z_d")]
    print(
        f"deterministic ({t_det * 1e3:.1f} ms, {det.stats.n_accepted} steps): "
        f"max |v̄_M| = {abs(det.v_bar_M[i_v]):.4f} m at t = {t[i_v]:.1f} s "
        f"(L = {det.length_m[i_v]:.1f} m), max |z_d| = {abs(z_d[i_z]):.4f} m at t = {t[i_z]:.1f} s"
    )
    print(
        f"moments, ζ_f = {args.zeta:g} ({t_mom * 1e3:.1f} ms, {mom.stats.n_accepted} steps): "
        f"max σ[v̄_M] = {sigma_v.max():.4f} m at t = {t[np.argmax(sigma_v)]:.1f} s, "
        f"max σ[z_d] = {sigma_z.max():.4f} m"
    )
    print(
        f"parking map ({lengths.size} lengths in {t_park * 1e3:.1f} ms): best L = "
        f"{park.best_length_m:.1f} m (σ[v̄_M] = {park.v_bar_M_std_m.min():.4f} m), worst L = "
        f"{park.worst_length_m:.1f} m (σ[v̄_M] = {park.v_bar_M_std_m.max():.4f} m); "
        f"TMD stroke σ up to {park.tmd_stroke_std_m.max():.4f} m at "
        f"L = {park.worst('tmd_stroke'):.1f} m"
    )

    trip.plot(params.duration_s).savefig(out / "trip.png", dpi=110)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax_l, ax_v, ax_z = fig.subplots(3, 1, sharex=True)
    ax_l.plot(t, det.length_m, color="0.3")
    ax_l.axhline(resonance, color="C3", linestyle=":", label="resonance length")
    ax_l.set_ylabel("$L$ [m]")
    ax_l.legend(loc="lower right")
    for ax, x, mean, sigma, name in (
        (ax_v, det.v_bar_M, mom.v_bar_M_mean, sigma_v, r"\bar v_M"),
        (ax_z, z_d, mom.mean[:, mom.labels.index("z_d")], sigma_z, "z_d"),
    ):
        ax.plot(t, x, color="C0", linewidth=0.8, label="harmonic sway")
        ax.fill_between(
            t, mean - 2 * sigma, mean + 2 * sigma, color="C1", alpha=0.3, label="E ± 2σ"
        )
        ax.set_ylabel(f"${name}$ [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    ax_z.set_xlabel("time $t$ [s]")
    ax_l.set_title("lift trip 58.66 → 250 m (6 m/s, 1 m/s², 1.5 m/s³), consistent model, N = 2")
    fig.savefig(out / "response.png", dpi=110)
    park.plot().savefig(out / "parking.png", dpi=110)
    print(f"figures in {out}: trip.png, response.png, parking.png")


if __name__ == "__main__":
    main()
