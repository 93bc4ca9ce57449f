"""Generate the parts of the documentation that come from running cablers (not committed).

Writes into ``docs/generated/`` (git-ignored): the ``--help`` text of every ``cablers``
subcommand, the default run file (``cablers params``), the gallery figures of ``cablers paper``
and ``cablers convergence``, and the peers' work–precision plot (from the committed
``benches/peers/results.json``). ``make docs`` runs it before ``mkdocs build``; it needs an
importable ``cablers`` (``make build-dev`` or ``make install``).

    python docs/generate.py [--out docs/generated]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = ("paper", "run", "params", "convergence", "sweep", "optimize", "exceedance")
#: The figures of `cablers paper` that the gallery shows (fig2.png is committed in docs/).
PAPER_FIGURES = ("fig2", "fig3", "fig4", "modal", "mc")


def _cablers(*args: str) -> str:
    env = dict(os.environ, COLUMNS="100", MPLBACKEND="Agg")
    done = subprocess.run(
        [sys.executable, "-m", "cablers", *args],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    )
    return done.stdout


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "generated")
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    try:
        import cablers
    except ImportError as exc:
        print(
            f"docs/generate.py: cannot import cablers ({exc}); run `make build-dev` first",
            file=sys.stderr,
        )
        return 1
    t0 = time.perf_counter()
    (out / "help.txt").write_text("$ cablers --help\n" + _cablers("--help"))
    for command in COMMANDS:
        (out / f"help-{command}.txt").write_text(
            f"$ cablers {command} --help\n" + _cablers(command, "--help")
        )
    (out / "params.toml").write_text(_cablers("params"))
    (out / "version.txt").write_text(cablers.__version__ + "\n")
    with tempfile.TemporaryDirectory() as tmp:
        paper_dir = Path(tmp) / "paper"
        _cablers("paper", "--quiet", "--out", str(paper_dir))
        for stem in PAPER_FIGURES:
            shutil.copyfile(paper_dir / f"{stem}.png", out / f"{stem}.png")
        conv_dir = Path(tmp) / "convergence"
        table = _cablers("convergence", "--max-modes", "4", "--out", str(conv_dir))
        # drop the first line, which names the temporary directory
        (out / "convergence.txt").write_text(table.split("\n", 2)[2])
        shutil.copyfile(conv_dir / "convergence.png", out / "convergence.png")
    _moving_cable_figure(out / "moving_cable.png")
    _peers_figure(out / "peers_work_precision.png")
    print(f"docs/generate.py: wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def _peers_figure(path: Path) -> None:
    """The work–precision plot of the peer baselines (docs/benchmarks.md), redrawn from the
    committed measurement benches/peers/results.json (written by benches/peers/run.py)."""
    peers = Path(__file__).resolve().parent.parent / "benches" / "peers"
    sys.path.insert(0, str(peers))
    try:
        import plot_wp

        plot_wp.plot(json.loads((peers / "results.json").read_text()), path)
    finally:
        sys.path.remove(str(peers))


def _moving_cable_figure(path: Path) -> None:
    """docs/model §10.5: v̄_M and z_d over the paper's run from the PDE reference (stored in
    tests/data/pde) and the three formulations (EA = 0, ζ_r = 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import cablers

    with np.load(Path(__file__).parents[1] / "tests/data/pde/paper_down.npz") as z:
        t, vbar, zd = z["t"], z["vbar_M"], z["z_d"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, layout="constrained")
    axes[0].plot(t, vbar, color="k", lw=2.5, label="PDE (finite elements)")
    axes[1].plot(t, zd, color="k", lw=2.5, label="PDE (finite elements)")
    for formulation, n, style in (
        ("consistent", 4, "-"),
        ("frozen", 4, "--"),
        ("paper", 1, ":"),
    ):
        p = cablers.Params(
            formulation=formulation,  # type: ignore[arg-type]
            mode_count=n,
            rope_axial_stiffness_n=0.0,
            cable_damping_ratio=0.0,
        )
        sol = cablers.solve_deterministic(p, t_eval_s=t)
        label = f'"{formulation}", N = {n}'
        axes[0].plot(t, sol.v_bar_M, style, label=label)
        axes[1].plot(t, sol.state[:, sol.labels.index("z_d")], style, label=label)
    axes[0].set_ylabel("car deflection v̄_M [m]")
    axes[1].set_ylabel("TMD displacement z_d [m]")
    axes[1].set_xlabel("t [s] (L from 58.66 m at 2.5 m/s)")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
