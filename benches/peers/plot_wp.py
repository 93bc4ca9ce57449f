"""The work–precision plot of the peer baselines from ``results.json`` (written by run.py).

Kept free of the peers' own imports (numba, JAX) so that ``docs/generate.py`` can draw the plot
from the committed measurement::

    python benches/peers/plot_wp.py [results.json] [out.png]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent


def plot(results: dict[str, Any], path: Path) -> None:
    """Time against error for every solver, the deterministic and the moment solve side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, kind in zip(axes, ("deterministic", "moments"), strict=True):
        for name, pts in results["wp"][kind]["points"].items():
            errs = [e for _, e, _ in pts]
            times = [t * 1e3 for _, _, t in pts]
            main = name == "cablers"
            ax.loglog(errs, times, "o-" if main else ".--", label=name, lw=2.0 if main else 1.0)
        ax.set_xlabel("error (largest over the 1 s grid, relative to each component's peak)")
        ax.set_ylabel("time [ms] (best of the repeats)")
        ax.set_title(f"{kind} solve, paper case, 0–{results['duration_s']:g} s")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str]) -> int:
    src = Path(argv[0]) if argv else HERE / "results.json"
    out = (
        Path(argv[1])
        if len(argv) > 1
        else HERE.parent.parent / "docs" / "generated" / "peers_work_precision.png"
    )
    plot(json.loads(src.read_text()), out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
