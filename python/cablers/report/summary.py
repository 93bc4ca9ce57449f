"""The numbers of a run: extremes, the maxima of Fig. 3 and Fig. 4, the Monte Carlo comparison,
the modal table, the TMD tuning and the formulations compared (``summary.json``)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from cablers.api import (
    solve_deterministic,
)
from cablers.figures import paper as plot
from cablers.params import Params
from cablers.report.compute import (
    MODAL_COLUMNS,
    REFERENCE_MODAL,
    RESPONSE,
    VARIANCE,
    RunResults,
    output_grid,
    time_at_length,
    zkey,
)
from cablers.results import (
    DeterministicSolution,
    FloatArray,
)


def json_float(x: Any) -> float | None:
    """A JSON-safe float (NaN and infinities become ``None``)."""
    v = float(x)
    return v if math.isfinite(v) else None


def _argmax(t: FloatArray, y: FloatArray, mask: Any = None) -> dict[str, float | None]:
    yy = np.where(np.isfinite(y), y, -np.inf)
    if mask is not None:
        yy = np.where(mask, yy, -np.inf)
    k = int(np.argmax(yy))
    if not np.isfinite(yy[k]):
        return {"value": None, "t_s": None}
    return {"value": json_float(y[k]), "t_s": json_float(t[k])}


def _extremes(det: DeterministicSolution) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, (i, name, unit) in RESPONSE.items():
        x = det.state[:, i]
        kmin, kmax = int(np.argmin(x)), int(np.argmax(x))
        out[key] = {
            "column": name,
            "unit": unit,
            "min": json_float(x[kmin]),
            "t_min_s": json_float(det.t_s[kmin]),
            "max": json_float(x[kmax]),
            "t_max_s": json_float(det.t_s[kmax]),
        }
    return out


def _fig3_maxima(res: RunResults) -> dict[str, Any]:
    assert res.det is not None
    t = res.det.t_s
    late = t >= plot.FIG3_START_S
    out: dict[str, Any] = {"from_t_s": plot.FIG3_START_S, "by_zeta": {}}
    for z, m in res.moments.items():
        row: dict[str, Any] = {}
        for key in RESPONSE:
            pct = plot.percentage_difference(res.det, m, key)
            row[key] = {
                **_argmax(t, pct, late),
                "value_all_t": _argmax(t, pct)["value"],
                "t_all_t_s": _argmax(t, pct)["t_s"],
            }
        out["by_zeta"][zkey(z)] = row
    return out


def _fig4_maxima(res: RunResults) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for z, m in res.moments.items():
        out[zkey(z)] = {
            key: {**_argmax(m.t_s, m.cov[:, i, i]), "column": name, "unit": unit}
            for key, (i, name, unit) in VARIANCE.items()
        }
    return out


def _mc_comparison(res: RunResults) -> dict[str, Any]:
    mc, el = res.mc, res.mc_moments
    assert mc is not None and el is not None
    out: dict[str, Any] = {
        "filter_damping_ratio": res.mc_zeta,
        "n_paths": mc.n_paths,
        "seed": res.options.mc_seed,
        "step_s": res.options.mc_step_s,
        "n_times": len(mc.t_s),
        "variance_relative_standard_error": math.sqrt(2.0 / (mc.n_paths - 1)),
        "mean": {},
        "variance_at_peak": {},
    }
    for key, (i, _name, _unit) in RESPONSE.items():
        se = mc.mean_stderr[:, i]
        ok = se > 0.0
        z = np.where(ok, np.abs(el.mean[:, i] - mc.mean[:, i]) / np.where(ok, se, 1.0), np.nan)
        best = _argmax(mc.t_s, z)
        out["mean"][key] = {
            "max_abs_diff_over_stderr": best["value"],
            "t_s": best["t_s"],
            "fraction_within_2_stderr": json_float(np.mean(z[ok] <= 2.0)) if ok.any() else None,
        }
    for key, (i, _name, unit) in VARIANCE.items():
        v_el, v_mc = el.cov[:, i, i], mc.cov[:, i, i]
        k = int(np.argmax(v_el))
        out["variance_at_peak"][key] = {
            "t_s": json_float(mc.t_s[k]),
            "el": json_float(v_el[k]),
            "mc": json_float(v_mc[k]),
            "unit": unit,
            "relative_difference": json_float((v_mc[k] - v_el[k]) / v_el[k])
            if v_el[k] > 0
            else None,
        }
    return out


def _modal_rows(res: RunResults) -> list[dict[str, Any]]:
    rows = []
    tab = res.modal_table
    for j, length in enumerate(res.modal_lengths_m):
        row: dict[str, Any] = {"length_m": float(length)}
        for col, attr, _sym, _unit in MODAL_COLUMNS:
            row[col] = json_float(np.asarray(getattr(tab, attr)).reshape(-1)[j])
        ref = REFERENCE_MODAL.get(round(float(length), 6)) if res.paper else None
        if ref is not None and res.params == Params.paper():
            row["reference_max_relative_difference"] = max(
                abs(row[k] - v) / abs(v) for k, v in ref.items()
            )
        rows.append(row)
    return rows


def _tuning(res: RunResults) -> dict[str, Any]:
    p = res.params
    current = {
        "mass_kg": p.tmd_mass_kg,
        "stiffness_n_per_m": p.tmd_stiffness_n_per_m,
        "damping_n_s_per_m": p.tmd_damping_n_s_per_m,
    }
    out: dict[str, Any] = {
        "length_m": res.tuning_length_m,
        "mass_ratio": res.options.tmd_mass_ratio,
        "compared_with": "printed" if res.paper else "params",
        "params": current,
    }
    for freq, tun in res.tuning.items():
        d = dataclasses.asdict(tun)
        d["relative_difference_percent"] = {
            k: json_float(100.0 * (d[k] - v) / v) if v != 0 else None for k, v in current.items()
        }
        out[freq] = d
    return out


def summarize(res: RunResults) -> dict[str, Any]:
    """The JSON-ready summary of a run (``summary.json``)."""
    from cablers import __version__

    p = res.params
    s: dict[str, Any] = {
        "cablers_version": __version__,
        "kind": "paper" if res.paper else "run",
        "source": res.source,
        "params": p.to_dict(),
        "run": {
            k: (list(v) if isinstance(v, tuple) else v)
            for k, v in dataclasses.asdict(res.options).items()
        },
        "grid": {
            "t_start_s": 0.0,
            "t_end_s": float(res.t_s[-1]),
            "n": len(res.t_s),
            "step_s": float(res.t_s[1] - res.t_s[0]) if len(res.t_s) > 1 else 0.0,
        },
        "sway_omega_rad_per_s": p.sway_omega_rad_per_s,
        "length_range_m": [float(res.modal_curve.length_m[0]), float(res.modal_curve.length_m[-1])],
        "resonance_lengths_m": dict(res.resonance_m),
        "resonance_times_s": {k: time_at_length(p, v) for k, v in res.resonance_m.items()},
        "modal_table": _modal_rows(res),
        "tmd_tuning": _tuning(res),
        "filter_damping_ratios": [float(z) for z in res.moments],
    }
    if res.det is not None:
        s["extremes"] = _extremes(res.det)
        # The counters only: the summary is the same on every run (no timings).
        stats = dataclasses.asdict(res.det.stats)
        stats.pop("core_time_s")
        s["deterministic_stats"] = stats
    if res.det is not None and res.moments:
        s["fig3_max_percent"] = _fig3_maxima(res)
    if res.moments:
        s["fig4_max"] = _fig4_maxima(res)
    if res.mc is not None:
        s["monte_carlo"] = _mc_comparison(res)
    if res.det is not None:
        s["formulations"] = _formulation_comparison(p)
    s["timings_s"] = dict(res.timings_s)
    return s


#: Peaks over the paper's run (V = 2.5 m/s down from 58.66 m, 0–80 s, harmonic sway, EA = 0,
#: ζ_r = 0) of an independent finite-element solution of the moving-boundary PDE
#: (tests/reference/pde.py; docs/model §10.5): |v̄_M| [m], |z_d| [m].
PDE_PEAKS_PAPER_RUN: dict[str, float] = {"v_bar_M_m": 0.38158369, "z_d_m": 1.39589627}


def _formulation_comparison(params: Params) -> dict[str, Any]:
    """Peak |v̄_M| and |z_d| of the three formulations over this run with EA = 0 and ζ_r = 0 (the
    PDE reference's setting; docs/model §10.5), and the PDE's peaks when the run is the paper's."""
    rows: dict[str, Any] = {}
    for formulation, n in (("paper", 1), ("frozen", 4), ("consistent", 4)):
        q = params.replace(
            formulation=formulation,
            mode_count=n,
            rope_axial_stiffness_n=0.0,
            cable_damping_ratio=0.0,
        )
        det = solve_deterministic(q, output_grid(q, 0.05))
        z_d = det.state[:, det.labels.index("z_d")]
        rows[formulation] = {
            "mode_count": n,
            "v_bar_M_m": float(np.max(np.abs(det.v_bar_M))),
            "z_d_m": float(np.max(np.abs(z_d))),
        }
    paper_run = Params.paper()
    same_run = all(
        getattr(params, f) == getattr(paper_run, f)
        for f in (
            "initial_length_m",
            "speed_m_per_s",
            "acceleration_m_per_s2",
            "duration_s",
            "sway_amplitude_m",
            "sway_frequency_hz",
            "car_mass_kg",
            "tmd_mass_kg",
            "tmd_stiffness_n_per_m",
            "tmd_damping_n_s_per_m",
            "guide_stiffness_n_per_m",
            "rope_count",
            "rope_mass_per_length_kg_per_m",
            "building_height_m",
            "gravity_m_per_s2",
        )
    )
    return {"peaks": rows, "pde": dict(PDE_PEAKS_PAPER_RUN) if same_run else None}
