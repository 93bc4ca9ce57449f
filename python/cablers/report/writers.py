"""The files of a run: the figures, the CSV tables behind them, ``summary.json``, ``report.md``
and ``params.toml``, written into an :class:`~cablers.output.OutputDir`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from cablers.config import params_toml
from cablers.figures import paper as plot
from cablers.output import OutputDir
from cablers.report.compute import (
    MODAL_COLUMNS,
    MODAL_CURVE_EXTRA,
    RESPONSE,
    VARIANCE,
    RunResults,
    zkey,
)
from cablers.report.markdown import report_markdown
from cablers.results import (
    FloatArray,
)


def build_figures(res: RunResults) -> dict[str, Figure]:
    """The figures of a run, by file stem: fig2, fig3, fig4 (as relevant), modal, mc."""
    figs: dict[str, Figure] = {}
    if res.det is not None:
        figs["fig2"] = plot.fig2(res.det, res.moments)
        if res.moments:
            figs["fig3"] = plot.fig3(res.det, res.moments)
    if res.moments:
        figs["fig4"] = plot.fig4(res.moments)
    figs["modal"] = plot.modal_figure(
        res.params, res.modal_curve.length_m, tuning_length_m=res.tuning_length_m
    )
    if res.mc is not None and res.mc_moments is not None:
        figs["mc"] = plot.mc_figure(res.mc_moments, res.mc, zeta=res.mc_zeta)
    return figs


def _write_csv(out: OutputDir, name: str, columns: dict[str, FloatArray]) -> None:
    data = np.column_stack([np.asarray(v, dtype=np.float64) for v in columns.values()])
    with out.open(name, "w") as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")


def _csv_tables(res: RunResults) -> dict[str, dict[str, FloatArray]]:
    tables: dict[str, dict[str, FloatArray]] = {}
    zs = sorted(res.moments, reverse=True)
    if res.det is not None:
        d = res.det
        cols: dict[str, FloatArray] = {"t_s": d.t_s, "L_m": d.length_m, "v0_m": d.v0}
        for i, name, _u in RESPONSE.values():
            cols[name] = d.state[:, i]
        for z in zs:
            for i, name, _u in RESPONSE.values():
                cols[f"mean_{name}_zf{zkey(z)}"] = res.moments[z].mean[:, i]
        tables["fig2"] = cols
        if zs:
            cols = {"t_s": d.t_s}
            for z in zs:
                for key, (_i, name, _u) in RESPONSE.items():
                    base = name.removesuffix("_m")
                    cols[f"{base}_diff_pct_zf{zkey(z)}"] = plot.percentage_difference(
                        d, res.moments[z], key
                    )
            tables["fig3"] = cols
    if zs:
        cols = {"t_s": res.t_s}
        for z in zs:
            for i, name, _u in VARIANCE.values():
                cols[f"{name}_zf{zkey(z)}"] = res.moments[z].cov[:, i, i]
        tables["fig4"] = cols
    mp = res.modal_curve
    cols = {"L_m": np.asarray(mp.length_m)}
    for col, attr, _sym, _unit in MODAL_COLUMNS:
        cols[col] = np.asarray(getattr(mp, attr))
    for col, attr in MODAL_CURVE_EXTRA:
        cols[col] = np.asarray(getattr(mp, attr))
    tables["modal"] = cols
    if res.mc is not None and res.mc_moments is not None:
        mc, el = res.mc, res.mc_moments
        cols = {"t_s": mc.t_s}
        for i, name, _u in RESPONSE.values():
            cols[f"mean_{name}_el"] = el.mean[:, i]
            cols[f"mean_{name}_mc"] = mc.mean[:, i]
            cols[f"stderr_{name}_mc"] = mc.mean_stderr[:, i]
        for i, name, _u in VARIANCE.values():
            cols[f"{name}_el"] = el.cov[:, i, i]
            cols[f"{name}_mc"] = mc.cov[:, i, i]
        tables["mc"] = cols
    return tables


def write(
    res: RunResults,
    out_dir: str | Path | OutputDir,
    figures: dict[str, Figure],
    summary: dict[str, Any],
    *,
    svg: bool = False,
    dpi: int = 150,
) -> list[str]:
    """Write the figures, CSV files, ``summary.json``, ``report.md`` and ``params.toml``.

    ``out_dir`` is a folder (then the files are staged and moved into place here, see
    :class:`cablers.output.OutputDir`) or an ``OutputDir`` (then its owner commits them).
    Returns the names of the files written (relative to the folder).
    """
    if not isinstance(out_dir, OutputDir):
        with OutputDir(out_dir, "paper" if res.paper else "run") as staged:
            written = write(res, staged, figures, summary, svg=svg, dpi=dpi)
            staged.commit()
        return written
    out = out_dir
    names: list[str] = []
    for stem, fig in figures.items():
        out.savefig(fig, f"{stem}.png", dpi=dpi)
        names.append(f"{stem}.png")
        if svg:
            out.savefig(fig, f"{stem}.svg")
            names.append(f"{stem}.svg")
    for stem, cols in _csv_tables(res).items():
        _write_csv(out, f"{stem}.csv", cols)
        names.append(f"{stem}.csv")
    out.write_text("params.toml", params_toml(res.params, res.options))
    names.append("params.toml")
    names += ["summary.json", "report.md"]
    summary["files"] = sorted(names)
    out.write_text("report.md", report_markdown(summary, figures))
    out.write_json("summary.json", summary)
    return summary["files"]  # type: ignore[no-any-return]
