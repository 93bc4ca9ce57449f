"""A/B timing of two builds of the Rust core through their raw ``_core`` functions.

Each build is a directory holding ``cablers/_core.abi3.so`` (and an empty ``__init__.py``), e.g.
the wheel of an earlier commit unpacked next to today's; a build of today's core needs the whole
package there (its core reads the travel and sway models off a ``cablers.Params``), e.g. a copy of
the installed ``site-packages/cablers``. The cases run in one process per build,
interleaved build by build and repeated; the best of the repeats is reported (the machine is
shared and noisy), with the ratio B / A:

    python benches/ab_core.py OLD_DIR NEW_DIR [--repeats 7]

Only the core is timed (the Python API is bypassed), so both builds see the same arguments.
Formulation names are those each build knows: the old build's "consistent" is the new "frozen".
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
from pathlib import Path

CASES = textwrap.dedent(
    """
    import json, math, sys, time, types
    import numpy as np
    from cablers import _core

    new = hasattr(_core, "state_layout")
    FIELDS = dict(
        rope_count=6, rope_mass_per_length_kg_per_m=2.18, rope_axial_stiffness_n=22.889e6,
        car_mass_kg=6768.0, speed_m_per_s=2.5, acceleration_m_per_s2=0.0, gravity_m_per_s2=9.81,
        building_height_m=261.86, initial_length_m=58.66, guide_stiffness_n_per_m=2800.0,
        sway_frequency_hz=0.105, sway_amplitude_m=0.1, cable_damping_ratio=0.01,
        tmd_mass_kg=382.85, tmd_stiffness_n_per_m=150.20, tmd_damping_n_s_per_m=61.04, mode=1,
        mode_count=1, duration_s=80.0, filter_damping_ratio=0.001,
        noise_intensity_m2_per_s3=0.9, formulation="paper",
    )

    def params(**kw):
        d = dict(FIELDS)
        d.update(kw)
        if d["formulation"] == "frozen" and not new:
            d["formulation"] = "consistent"
        if hasattr(_core, "crossing_rows"):
            # Today's core reads the travel and sway models off a real Params (the build's
            # directory must then hold the whole package, e.g. a copy of site-packages/cablers).
            import cablers
            return cablers.Params(**d)
        return types.SimpleNamespace(**d)

    def moments(p):
        return lambda: _core.solve_moments(p, None, 1e-8, 1e-13, None, None, 1_000_000, None, math.inf)

    def deterministic(p):
        return lambda: _core.solve_deterministic(p, None, 1e-8, 1e-10, 1_000_000, None, math.inf)

    def mc(p, paths):
        t = np.arange(0.0, p.duration_s + 1e-9, 0.5)
        return lambda: _core.monte_carlo(p, paths, 1, t, 5e-3, 1)

    cases = {
        "deterministic N=1 paper 80 s": deterministic(params()),
        "moments N=1 paper 80 s": moments(params()),
        "moments N=1 frozen 20 s": moments(params(formulation="frozen", duration_s=20.0)),
        "moments N=2 frozen 20 s": moments(params(formulation="frozen", mode_count=2, duration_s=20.0)),
        "moments N=4 frozen 20 s": moments(params(formulation="frozen", mode_count=4, duration_s=20.0)),
        "moments N=8 frozen 20 s": moments(params(formulation="frozen", mode_count=8, duration_s=20.0)),
        "Monte Carlo N=1 256 paths 10 s 1 thread": mc(params(duration_s=10.0), 256),
        "Monte Carlo N=2 256 paths 10 s 1 thread": mc(params(mode_count=2, duration_s=10.0), 256),
    }
    if new:
        cases["moments N=2 consistent 80 s"] = moments(params(formulation="consistent", mode_count=2))
    repeats = int(sys.argv[1])
    out = {}
    for name, f in cases.items():
        f()
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t0)
        out[name] = best
    print(json.dumps(out))
    """
)


def run(build: Path, repeats: int) -> dict[str, float]:
    proc = subprocess.run(
        [sys.executable, "-c", CASES, str(repeats)],
        env={"PYTHONPATH": str(build), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, float] = json.loads(proc.stdout)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3, help="alternations A, B, A, B, …")
    args = parser.parse_args()
    best: dict[str, dict[str, float]] = {"old": {}, "new": {}}
    for _ in range(args.rounds):
        for key, build in (("old", args.old), ("new", args.new)):
            for name, t in run(build, args.repeats).items():
                best[key][name] = min(t, best[key].get(name, float("inf")))
    print(f"| case | {args.old} | {args.new} | new / old |")
    print("|---|---|---|---|")
    for name, t_new in best["new"].items():
        t_old = best["old"].get(name)
        old = f"{t_old * 1e3:.2f} ms" if t_old is not None else "-"
        ratio = f"{t_new / t_old:.2f}" if t_old is not None else "-"
        print(f"| {name} | {old} | {t_new * 1e3:.2f} ms | {ratio} |")


if __name__ == "__main__":
    main()
