"""Make the stored PDE reference series tests/data/pde/paper_{down,up}.npz (docs/model §10.1).

For the paper's run going down (V = +2.5 m/s from L₀ = 58.66 m) and its mirror going up
(V = −2.5 m/s from L₀ = 258.66 m), both 0–80 s, harmonic sway A₀ = 0.1 m at f₀ = 0.105 Hz, no
structural damping, EA = 0, from the modal models' initial state (``initial="building"``):

1. the finite-element solution of ``reference.pde`` on three uniform meshes n, 2n, 4n
   (default 128, 256, 512 elements; DOP853, rtol 1e-10, atol 1e-12) on a 0.05 s grid;
2. the stored series is the Richardson extrapolation R(2n, 4n) of v̄_M and z_d, and the stored
   peaks the extrapolated peaks;
3. its stated accuracy is max over t of |R(n, 2n) − R(2n, 4n)| / peak, an estimate of the error
   of R(n, 2n) and so a conservative bound for R(2n, 4n) (the extrapolated series converge
   faster than h², see tests/test_reference_pde.py);
4. the coarse CI check (``reference.pde.paper_run_extrapolated`` with ``CI_MESHES``) is run once
   and its max deviation from the stored series recorded, so that the test can hold it to that.

Run: ``PYTHONPATH=python:tests python tests/data/make_pde_reference.py`` (about 2–3 minutes on
one core). The files are deterministic up to the time integration's round-off.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from reference import pde

RTOL, ATOL = 1e-10, 1e-12


def make(direction: str, meshes: tuple[int, int, int], out_dir: Path) -> dict[str, object]:
    t = np.linspace(0.0, 80.0, 1601)
    sols = {}
    for n in meshes:
        start = time.perf_counter()
        sols[n] = pde.paper_run(direction, n, t_eval=t, rtol=RTOL, atol=ATOL, with_energy=False)
        print(
            f"{direction} n = {n}: peaks {sols[n].peak_vbar_M.value:.9f} "
            f"{sols[n].peak_z_d.value:.9f}, {sols[n].n_steps} steps, "
            f"{time.perf_counter() - start:.1f} s",
            flush=True,
        )
    n1, n2, n3 = meshes
    lo = pde.extrapolate(sols[n1], sols[n2])
    hi = pde.extrapolate(sols[n2], sols[n3])
    pv, pz = hi.peak_vbar_M, hi.peak_z_d
    acc_v = float(np.abs(lo.vbar_M - hi.vbar_M).max() / pv)
    acc_z = float(np.abs(lo.z_d - hi.z_d).max() / pz)
    start = time.perf_counter()
    ci = pde.paper_run_extrapolated(direction)
    ci_wall = time.perf_counter() - start
    if not np.array_equal(ci.t, t):
        raise RuntimeError("the CI run's grid differs from the stored grid")
    ci_v = float(np.abs(ci.vbar_M - hi.vbar_M).max() / pv)
    ci_z = float(np.abs(ci.z_d - hi.z_d).max() / pz)
    params = dataclasses.asdict(pde.paper_params(direction))
    out_dir.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        out_dir / f"paper_{direction}.npz",
        t=t,
        vbar_M=hi.vbar_M,
        z_d=hi.z_d,
        peak_vbar_M=pv,
        peak_z_d=pz,
        accuracy_vbar_M=acc_v,
        accuracy_z_d=acc_z,
        coarse_meshes=np.array(ci.meshes),
        coarse_error_vbar_M=ci_v,
        coarse_error_z_d=ci_z,
        meta_meshes=np.array(meshes),
        meta_peak_accuracy_vbar_M=abs(lo.peak_vbar_M - pv) / pv,
        meta_peak_accuracy_z_d=abs(lo.peak_z_d - pz) / pz,
        meta_peak_time_vbar_M=sols[n3].peak_vbar_M.time_s,
        meta_peak_time_z_d=sols[n3].peak_z_d.time_s,
        meta_rtol=RTOL,
        meta_atol=ATOL,
        meta_initial="building",
        meta_params=json.dumps(params, sort_keys=True),
        meta_coarse_tolerances=json.dumps(pde.CI_TOLERANCES, sort_keys=True),
        meta_description=(
            "Finite-element solution of the moving-boundary PDE (docs/model §10.1), EA = 0, "
            "no structural damping; Richardson R(2n, 4n) of uniform meshes n, 2n, 4n; "
            "accuracy = max|R(n, 2n) - R(2n, 4n)| / peak; made by "
            "tests/data/make_pde_reference.py"
        ),
    )
    summary = {
        "peak_vbar_M": pv,
        "peak_z_d": pz,
        "accuracy_vbar_M": acc_v,
        "accuracy_z_d": acc_z,
        "peak_accuracy_vbar_M": abs(lo.peak_vbar_M - pv) / pv,
        "peak_accuracy_z_d": abs(lo.peak_z_d - pz) / pz,
        "ci_meshes": ci.meshes,
        "ci_error_vbar_M": ci_v,
        "ci_error_z_d": ci_z,
        "ci_wall_s": ci_wall,
    }
    print(direction, json.dumps(summary), flush=True)
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", type=int, nargs=3, default=(128, 256, 512))
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "pde")
    ap.add_argument("--direction", choices=("down", "up", "both"), default="both")
    args = ap.parse_args()
    dirs = ("down", "up") if args.direction == "both" else (args.direction,)
    for d in dirs:
        make(d, tuple(args.meshes), args.out)


if __name__ == "__main__":
    main()
