"""Pin today's results of the public solvers, so a refactor of the core can be checked against them.

Run from the repository root with the package importable (takes a few seconds)::

    python tests/data/make_pins.py [--commit SHA]

It writes ``tests/data/pins/``:

- ``deterministic.npz``: :func:`cablers.solve_deterministic` (default tolerances), every 0.5 s
  over the default 80 s run: ``t_s``, ``state``, ``v0``, ``length_m``, step counts;
- ``moments.npz``: :func:`cablers.solve_moments` (default tolerances, ``filter_damping_ratio =
  0.01``), every 1 s over the default 80 s run: ``t_s``, ``mean``, full ``cov``, ``std``, step
  counts;
- ``monte_carlo.npz``: :func:`cablers.monte_carlo`, 256 paths, seed 20260611, ``duration_s = 10``,
  the default step, every 1 s: ``t_s``, ``mean``, ``cov``, ``mean_stderr``, ``n_paths`` (computed
  with ``threads=1`` and ``threads=2``; the script stops unless the two are bitwise identical);
- ``manifest.json``: the commit, the full ``Params`` of every case (``Params.to_dict()``), the
  overrides they were made from, the solver arguments actually used (the defaults, read from the
  signatures), the state labels, and ``ulp_sensitivity``: the deviation (in the test's norm, see
  :func:`relative_deviation`) that moving ``car_mass_kg`` by one ulp causes in each pinned array,
  and, for the two adaptive solvers, moving ``rtol`` by one ulp. It is the floating-point noise
  floor of each pin: a change of operation order in the core perturbs results at this level.

Each of the three is made for ``mode_count`` N = 1, 2, 4 and ``formulation`` "paper" and
"consistent"; the keys of an ``.npz`` are ``"<case>.<field>"`` with case ``"n<N>_<formulation>"``.
Only the public Python API is used. ``tests/test_equivalence_pins.py`` recomputes and compares.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

import cablers

PINS = Path(__file__).resolve().parent / "pins"
MODE_COUNTS = (1, 2, 4)
FORMULATIONS = ("paper", "consistent")  # today's names of Params.formulation

DETERMINISTIC_STEP_S = 0.5
MOMENT_STEP_S = 1.0
MOMENT_FILTER_DAMPING_RATIO = 0.01
MC_N_PATHS = 256
MC_SEED = 20260611
MC_DURATION_S = 10.0
MC_OUTPUT_STEP_S = 1.0


def relative_deviation(new: np.ndarray, pin: np.ndarray) -> float:
    """max over grid points and components of |new − pin| / max_t |pin| (the component's largest
    magnitude over the time grid, axis 0); a component that is zero all along counts as inf if
    ``new`` differs from it at all. The same norm as tests/test_equivalence_pins.py."""
    scale = np.abs(pin).max(axis=0)
    err = np.abs(np.asarray(new, dtype=np.float64) - pin).max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(scale > 0, err / scale, np.where(err > 0, np.inf, 0.0))
    return float(ratio.max())


def _defaults(function: Any, *names: str) -> dict[str, Any]:
    parameters = inspect.signature(function).parameters
    return {name: parameters[name].default for name in names}


def _grid(duration_s: float, step_s: float) -> np.ndarray:
    count = round(duration_s / step_s)
    assert abs(count * step_s - duration_s) < 1e-12
    return np.arange(count + 1, dtype=np.float64) * step_s


def _case(n: int, formulation: str) -> str:
    return f"n{n}_{formulation}"


def _git_head() -> str:
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=False
    )
    return out.stdout.strip() or "unknown"


def _sha256(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _ulp_sensitivity(
    cases: dict[str, dict[str, Any]],
    det: dict[str, np.ndarray],
    mom: dict[str, np.ndarray],
    mc: dict[str, np.ndarray],
    det_kw: dict[str, Any],
    mom_kw: dict[str, Any],
    mc_kw: dict[str, Any],
) -> dict[str, dict[str, dict[str, float]]]:
    """The deviation of each pin under a one-ulp change of car_mass_kg (and of rtol)."""
    out: dict[str, dict[str, dict[str, float]]] = {"deterministic": {}, "moments": {}}
    out["monte_carlo"] = {}
    for case, spec in cases["deterministic"].items():
        p = cablers.Params(**spec["params"])
        t = det[f"{case}.t_s"]
        pin = det[f"{case}.state"]
        heavier = p.replace(car_mass_kg=np.nextafter(p.car_mass_kg, np.inf))
        out["deterministic"][case] = {
            "state (car_mass_kg + 1 ulp)": relative_deviation(
                cablers.solve_deterministic(heavier, t_eval_s=t, **det_kw).state, pin
            ),
            "state (rtol + 1 ulp)": relative_deviation(
                cablers.solve_deterministic(
                    p, t_eval_s=t, rtol=np.nextafter(det_kw["rtol"], 1.0), atol=det_kw["atol"]
                ).state,
                pin,
            ),
        }
    for case, spec in cases["moments"].items():
        p = cablers.Params(**spec["params"])
        t = mom[f"{case}.t_s"]
        heavier = p.replace(car_mass_kg=np.nextafter(p.car_mass_kg, np.inf))
        a = cablers.solve_moments(heavier, t_eval_s=t, **mom_kw)
        b = cablers.solve_moments(
            p, t_eval_s=t, rtol=np.nextafter(mom_kw["rtol"], 1.0), atol=mom_kw["atol"]
        )
        out["moments"][case] = {
            f"{field} ({what} + 1 ulp)": relative_deviation(
                getattr(sol, field), mom[f"{case}.{field}"]
            )
            for what, sol in (("car_mass_kg", a), ("rtol", b))
            for field in ("mean", "cov")
        }
    for case, spec in cases["monte_carlo"].items():
        p = cablers.Params(**spec["params"])
        heavier = p.replace(car_mass_kg=np.nextafter(p.car_mass_kg, np.inf))
        r = cablers.monte_carlo(
            heavier,
            spec["solver"]["n_paths"],
            spec["solver"]["seed"],
            t_eval_s=mc[f"{case}.t_s"],
            step_s=mc_kw["step_s"],
        )
        out["monte_carlo"][case] = {
            f"{field} (car_mass_kg + 1 ulp)": relative_deviation(
                getattr(r, field), mc[f"{case}.{field}"]
            )
            for field in ("mean", "cov")
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commit", default=None, help="commit of the core (default: git HEAD)")
    parser.add_argument("--out", type=Path, default=PINS, help="output directory")
    args = parser.parse_args(argv)
    start = time.perf_counter()

    det_kw = _defaults(cablers.solve_deterministic, "rtol", "atol")
    mom_kw = {"rtol": cablers.DEFAULT_MOMENT_RTOL, "atol": cablers.DEFAULT_MOMENT_ATOL}
    mc_kw = _defaults(cablers.monte_carlo, "step_s")

    det: dict[str, np.ndarray] = {}
    mom: dict[str, np.ndarray] = {}
    mc: dict[str, np.ndarray] = {}
    cases: dict[str, dict[str, Any]] = {"deterministic": {}, "moments": {}, "monte_carlo": {}}

    for n in MODE_COUNTS:
        for formulation in FORMULATIONS:
            case = _case(n, formulation)

            overrides: dict[str, Any] = {"mode_count": n, "formulation": formulation}
            p = cablers.Params(**overrides)
            t = _grid(p.duration_s, DETERMINISTIC_STEP_S)
            sol = cablers.solve_deterministic(p, t_eval_s=t)
            det |= {
                f"{case}.t_s": sol.t_s,
                f"{case}.state": sol.state,
                f"{case}.v0": sol.v0,
                f"{case}.length_m": sol.length_m,
                f"{case}.steps": np.array([sol.stats.n_accepted, sol.stats.n_rejected]),
                f"{case}.n_rhs_evals": np.array(sol.stats.n_rhs_evals),
            }
            cases["deterministic"][case] = {
                "overrides": overrides,
                "params": p.to_dict(),
                "solver": det_kw,
                "labels": list(sol.labels),
            }

            overrides = {
                "mode_count": n,
                "formulation": formulation,
                "filter_damping_ratio": MOMENT_FILTER_DAMPING_RATIO,
            }
            p = cablers.Params(**overrides)
            t = _grid(p.duration_s, MOMENT_STEP_S)
            msol = cablers.solve_moments(p, t_eval_s=t)
            mom |= {
                f"{case}.t_s": msol.t_s,
                f"{case}.mean": msol.mean,
                f"{case}.cov": msol.cov,
                f"{case}.std": msol.std,
                f"{case}.steps": np.array([msol.stats.n_accepted, msol.stats.n_rejected]),
                f"{case}.n_rhs_evals": np.array(msol.stats.n_rhs_evals),
            }
            cases["moments"][case] = {
                "overrides": overrides,
                "params": p.to_dict(),
                "solver": mom_kw,
                "labels": list(msol.labels),
            }

            overrides = {"mode_count": n, "formulation": formulation, "duration_s": MC_DURATION_S}
            p = cablers.Params(**overrides)
            t = _grid(p.duration_s, MC_OUTPUT_STEP_S)
            runs = [
                cablers.monte_carlo(p, MC_N_PATHS, MC_SEED, t_eval_s=t, threads=k) for k in (1, 2)
            ]
            for field in ("t_s", "mean", "cov", "mean_stderr", "std"):
                a, b = (getattr(r, field) for r in runs)
                if not np.array_equal(a, b):
                    sys.exit(f"{case}: Monte Carlo {field} differs between threads=1 and threads=2")
            r = runs[0]
            mc |= {
                f"{case}.t_s": r.t_s,
                f"{case}.mean": r.mean,
                f"{case}.cov": r.cov,
                f"{case}.mean_stderr": r.mean_stderr,
                f"{case}.n_paths": np.array(r.n_paths),
            }
            cases["monte_carlo"][case] = {
                "overrides": overrides,
                "params": p.to_dict(),
                "solver": mc_kw | {"n_paths": MC_N_PATHS, "seed": MC_SEED},
                "labels": list(r.labels),
                "threads_compared": [1, 2],
            }

    sensitivity = _ulp_sensitivity(cases, det, mom, mc, det_kw, mom_kw, mc_kw)

    args.out.mkdir(parents=True, exist_ok=True)
    for name, arrays in (("deterministic", det), ("moments", mom), ("monte_carlo", mc)):
        for key, value in arrays.items():
            assert value.dtype in (np.float64, np.int64), (key, value.dtype)
        np.savez_compressed(args.out / f"{name}.npz", **cast(dict[str, Any], arrays))
    manifest = {
        "made_by": "tests/data/make_pins.py",
        "commit": args.commit or _git_head(),
        "cablers_version": getattr(cablers, "__version__", None),
        "core_sha256": _sha256(cablers._core.__file__),
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "mode_counts": list(MODE_COUNTS),
        "formulations": list(FORMULATIONS),
        "cases": cases,
        "ulp_sensitivity": sensitivity,
    }
    (args.out / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    elapsed = time.perf_counter() - start
    for f in sorted(args.out.iterdir()):
        print(f"{f.name:20s} {f.stat().st_size / 1e3:8.1f} kB")
    print(f"pinned {len(MODE_COUNTS) * len(FORMULATIONS)} cases in {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
