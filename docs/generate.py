"""Generate the parts of the documentation that come from running cablers (not committed).

Writes into ``docs/generated/`` (git-ignored): the ``--help`` text of every ``cablers``
subcommand, the default run file (``cablers params``), the gallery figures of ``cablers paper``
and ``cablers convergence``, the peers' work–precision plot (from the committed
``benches/peers/results.json``) and the spectra of the stochastic sway presets
(``sway_spectra.png`` with its table ``sway_spectra.txt``). ``make docs`` runs it before
``mkdocs build``; it needs an importable ``cablers`` (``make build-dev`` or ``make install``).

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
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cablers.excitation import StochasticSway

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
    _sway_spectra(out / "sway_spectra.png", out / "sway_spectra.txt")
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


#: The presets of docs/guide/sway-models.md: (name, parameters as text).
SWAY_PRESETS = (
    ("PaperFilter", "ζ_f = 0.001 (the default), matched to A₀ = 0.1 m at f₀ = 0.105 Hz"),
    ("KanaiTajimiBuilding", "ω_g = 15.6 rad/s, ζ_g = 0.6; f_b = 0.105 Hz, ζ_b = 0.05"),
    ("CloughPenzienBuilding", "as Kanai–Tajimi, with ω_f = 1.56 rad/s, ζ_f = 0.6"),
    ("WindBuilding", "f_b = 0.105 Hz, ζ_b = 0.02; ω_w = 0.3 rad/s"),
)


def _sway_presets() -> dict[str, StochasticSway]:
    """Every stochastic sway preset with the parameters of :data:`SWAY_PRESETS`, each scaled to
    the stationary mean square A₀²/2 = 0.005 m² of the paper's harmonic (A₀ = 0.1 m)."""
    import cablers
    from cablers.excitation import (
        CloughPenzienBuilding,
        KanaiTajimiBuilding,
        PaperFilter,
        WindBuilding,
    )

    target = 0.5 * 0.1**2
    models: dict[str, StochasticSway] = {
        "PaperFilter": PaperFilter.from_params(cablers.Params()),
        "KanaiTajimiBuilding": KanaiTajimiBuilding(15.6, 0.6, 1e-3, 0.105, 0.05),
        "CloughPenzienBuilding": CloughPenzienBuilding(15.6, 0.6, 1e-3, 1.56, 0.6, 0.105, 0.05),
        "WindBuilding": WindBuilding(0.105, 0.02, 0.3, 1e-3),
    }
    assert list(models) == [name for name, _ in SWAY_PRESETS]
    return {
        name: m if name == "PaperFilter" else m.scaled_to_mean_square(target)
        for name, m in models.items()
    }


def _trapezoid_grid(model: StochasticSway) -> np.ndarray:
    """ω [rad/s]: a log grid from 1e-7 to 1e4 rad/s, refined ±40 half-widths around each
    lightly damped pole of the filter."""
    lf = model.to_linear_filter()
    grids = [np.geomspace(1e-7, 1e4, 400_001)]
    for pole in np.linalg.eigvals(lf.a):
        if pole.imag > 0.0:
            half = abs(pole.real)
            grids.append(np.linspace(pole.imag - 40 * half, pole.imag + 40 * half, 40_001))
    w = np.unique(np.concatenate(grids))
    return np.asarray(w[w > 0.0])


def _sway_spectra(figure: Path, table: Path) -> None:
    """The two-sided spectra of the presets on one log–log plot, and a Markdown table of their
    Lyapunov variances against the areas under their spectra: ∫_{−∞}^{∞} S dω = 2 ∫_0^∞ S dω by
    the trapezoid rule on :func:`_trapezoid_grid` (the tail below 1e-7 rad/s taken as
    S(1e-7) · 1e-7; above 1e4 rad/s S falls at least as ω⁻⁶), an independent check of the
    Lyapunov variance (docs/model §12), and the shares of the variance below 0.1 rad/s and
    within ±10 % of Ω₀ = 2π · 0.105 Hz."""
    import matplotlib

    matplotlib.use("Agg")
    from cablers.excitation import psd_figure

    models = _sway_presets()
    fig = psd_figure(models)
    fig.set_size_inches(9, 5)
    fig.savefig(figure, dpi=110)
    omega0 = 2.0 * np.pi * 0.105
    header = (
        "| preset | parameters | Var[v₀], Lyapunov [m²] | ∫S_v₀ dω, trapezoid [m²] | relative "
        "difference | share below 0.1 rad/s | share within ±10 % of Ω₀ |"
    )
    rows = [header, "|---|---|---|---|---|---|---|"]
    for name, text in SWAY_PRESETS:
        model = models[name]
        variance = model.stationary_variance_m2
        w = _trapezoid_grid(model)
        s = model.psd(w)
        area = float(2.0 * (np.trapezoid(s, w) + s[0] * w[0]))

        def share(
            lo: float, hi: float, w: np.ndarray = w, s: np.ndarray = s, total: float = variance
        ) -> float:
            k = (w >= lo) & (w <= hi)
            return float(2.0 * np.trapezoid(s[k], w[k]) / total)

        rows.append(
            f"| `{name}` | {text} | {variance:.6g} | {area:.6g} | {abs(area / variance - 1):.1e} "
            f"| {share(0.0, 0.1):.0%} | {share(0.9 * omega0, 1.1 * omega0):.0%} |"
        )
    table.write_text("\n".join(rows) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
