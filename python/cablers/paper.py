"""Reproduce the paper (and run a user's cable the same way): solves, figures, CSV, JSON, report.

:func:`run_paper` is ``cablers paper``: the default :class:`~cablers.Params`, the deterministic
response, the moment solutions for ζ_f ∈ {0.05, 0.01, 0.005, 0.001}, a Monte Carlo check at
ζ_f = 0.001, the modal data along the run and the TMD tuning against the printed values.
:func:`run` does the same for any parameters and :class:`~cablers.config.RunOptions`
(``cablers run``). Both check the output folder first, compute everything, write the files into
a temporary folder beside it and move them into place only when everything succeeded
(:class:`cablers.output.OutputDir`): a failure or Ctrl-C leaves the folder as it was.

Files written to the output directory (those that the run's options make relevant):

- ``fig2.png``, ``fig3.png``, ``fig4.png``, ``modal.png``, ``mc.png`` (and ``.svg``);
- ``fig2.csv`` … ``mc.csv``: the data behind every figure, header row with units;
- ``summary.json``: every number of the report; ``report.md``: the short report;
- ``params.toml``: the run file that reproduces the run (``cablers run params.toml``).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from cablers import exceedance_run, plot
from cablers.api import (
    modal_properties,
    monte_carlo,
    resonance_length,
    solve_deterministic,
    solve_moments,
    tune_tmd,
)
from cablers.config import PAPER_RUN, RunOptions, params_toml
from cablers.output import OutputDir
from cablers.params import Params
from cablers.results import (
    DeterministicSolution,
    FloatArray,
    ModalProperties,
    MomentSolution,
    MonteCarloResult,
    TmdTuning,
)

__all__ = [
    "PRINTED_TMD",
    "RunResults",
    "build_figures",
    "compute",
    "run",
    "run_paper",
    "summarize",
    "write",
]

#: The TMD of the paper (§5): m_d [kg], k_d [N/m], c_d [N s/m].
PRINTED_TMD: dict[str, float] = {
    "mass_kg": 382.85,
    "stiffness_n_per_m": 150.20,
    "damping_n_s_per_m": 61.04,
}

#: docs/model §3: independent reference values of the first mode with the defaults.
REFERENCE_MODAL: dict[float, dict[str, float]] = {
    58.66: {
        "lambda_per_m": 0.010294671102,
        "omega_rad_per_s": 0.7539142323,
        "omega_tilde_rad_per_s": 0.7603295426,
        "modal_mass_kg": 2269.025415,
        "modal_stiffness_n_per_m": 1289.683799,
        "K_rr_n_per_m": 22.04209253,
        "kappa_per_m": 5.514334258e-3,
        "U_L": 0.5678449680,
        "W_L": 0.8719374654,
        "b0": 0.02726836888,
        "b1": 0.01389825121,
        "b2": -1.191712403,
    },
    161.0: {
        "lambda_per_m": 0.008915552147,
        "omega_rad_per_s": 0.6529165998,
        "omega_tilde_rad_per_s": 0.6626775306,
        "modal_mass_kg": 7599.523495,
        "modal_stiffness_n_per_m": 3239.677522,
        "K_rr_n_per_m": 97.58869741,
        "kappa_per_m": 6.994909459e-3,
        "U_L": 0.9908484375,
        "W_L": 0.3307799369,
        "b0": 0.05191850789,
        "b1": 0.02646203256,
        "b2": -0.8472008205,
    },
}

#: docs/model §7: the maxima of Fig. 3 [%] that the paper's figure shows (about).
REFERENCE_FIG3: dict[float, dict[str, float]] = {
    0.001: {"q": 1.4, "z_d": 1.1, "u_M": 4.7},
    0.05: {"q": 44.0, "z_d": 39.0, "u_M": 90.0},
}

# the modal table: column name → (ModalProperties attribute, symbol, unit)
_MODAL_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("lambda_per_m", "eigenvalue_per_m", "λ_r", "1/m"),
    ("omega_rad_per_s", "omega_rad_per_s", "ω_r", "rad/s"),
    ("omega_tilde_rad_per_s", "omega_tilde_rad_per_s", "ω̃_r", "rad/s"),
    ("modal_mass_kg", "modal_mass_kg", "m_r", "kg"),
    ("modal_stiffness_n_per_m", "modal_stiffness_n_per_m", "k_r", "N/m"),
    ("K_rr_n_per_m", "geometric_stiffness_n_per_m", "K_rr", "N/m"),
    ("kappa_per_m", "kappa_per_m", "κ_rr", "1/m"),
    ("U_L", "end_value", "U_r(L)", "–"),
    ("W_L", "bending_at_car", "W_L", "–"),
    ("b0", "b0", "b⁰_r", "printed"),
    ("b1", "b1", "b¹_r", "printed"),
    ("b2", "b2", "b²_r", "printed"),
)
_MODAL_CURVE_EXTRA: tuple[tuple[str, str], ...] = (
    ("e0", "e0"),
    ("e1", "e1"),
    ("e2", "e2"),
    ("modal_damping_n_s_per_m", "modal_damping_n_s_per_m"),
)

# the response components: key → (state index, column/json name, unit)
_RESPONSE = {"q": (0, "q", "–"), "z_d": (2, "z_d_m", "m"), "u_M": (4, "u_M_m", "m")}
_VARIANCE = {"q": (0, "var_q", "–"), "z_d": (2, "var_z_d_m2", "m²"), "v0": (6, "var_v0_m2", "m²")}


def _zkey(z: float) -> str:
    return f"{z:g}"


@dataclass
class RunResults:
    """Everything a run computed (before anything is written)."""

    params: Params
    options: RunOptions
    paper: bool
    t_s: FloatArray
    det: DeterministicSolution | None
    moments: dict[float, MomentSolution]
    mc: MonteCarloResult | None
    mc_moments: MomentSolution | None
    mc_zeta: float | None
    modal_lengths_m: tuple[float, ...]
    modal_table: ModalProperties
    modal_curve: ModalProperties
    tuning_length_m: float | None
    tuning: dict[str, TmdTuning]
    resonance_m: dict[str, float | None]
    timings_s: dict[str, float] = field(default_factory=dict)
    source: str | None = None


class _Progress:
    """A tqdm bar over the stages, or nothing (quiet, or output is not a terminal)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total,
                desc="starting",
                unit="stage",
                file=sys.stderr,
                leave=False,
                bar_format="cablers: {desc:<20} {percentage:3.0f}%|{bar}| {n}/{total} [{elapsed}]",
            )

    def stage(self, name: str) -> None:
        if self._bar is not None:
            self._bar.set_description_str(name)

    def advance(self) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _progress_enabled(quiet: bool) -> bool:
    if quiet:
        return False
    try:
        return sys.stdout.isatty() and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def _timed(timings: dict[str, float], name: str, progress: _Progress) -> Iterator[None]:
    progress.stage(name)
    t0 = time.perf_counter()
    yield
    timings[name] = time.perf_counter() - t0
    progress.advance()


def output_grid(params: Params, step_s: float) -> FloatArray:
    """The output times 0, Δt, …, duration_s (Δt adjusted to divide the duration)."""
    n = max(1, round(params.duration_s / step_s))
    return np.linspace(0.0, params.duration_s, n + 1)


def mc_grid(params: Params, options: RunOptions) -> FloatArray:
    """The Monte Carlo output times: multiples of ``mc_output_step_s`` in [0, duration_s]."""
    k = math.floor(params.duration_s / options.mc_output_step_s + 1e-9)
    return np.arange(k + 1, dtype=np.float64) * options.mc_output_step_s


def _n_stages(options: RunOptions, params: Params) -> int:
    n = 1 + 2  # modal, figures, files
    n += int(options.deterministic)
    n += len(options.zetas(params)) if options.moments else 0
    n += int(options.monte_carlo)
    return n


def compute(
    params: Params,
    options: RunOptions,
    *,
    paper: bool = False,
    progress: Any = None,
) -> RunResults:
    """Run every solve that ``options`` asks for; nothing is written.

    Raises
    ------
    ValueError : invalid parameters or options.
    cablers.IntegrationError : a solve stopped early.
    """
    prog: _Progress = progress if progress is not None else _Progress(0, False)
    timings: dict[str, float] = {}
    t = output_grid(params, options.output_step_s)
    det = None
    if options.deterministic:
        with _timed(timings, "deterministic", prog):
            det = solve_deterministic(params, t, rtol=options.rtol, atol=options.atol)
    moments: dict[float, MomentSolution] = {}
    if options.moments:
        for z in options.zetas(params):
            with _timed(timings, f"moments ζ_f={_zkey(z)}", prog):
                moments[z] = solve_moments(
                    params.replace(filter_damping_ratio=z),
                    t,
                    rtol=options.moment_rtol,
                    atol=options.moment_atol,
                )
    mc = mc_moments = None
    mc_zeta = None
    if options.monte_carlo:
        mc_zeta = options.mc_zeta(params)
        with _timed(timings, "Monte Carlo", prog):
            p_mc = params.replace(filter_damping_ratio=mc_zeta)
            tm = mc_grid(params, options)
            mc = monte_carlo(
                p_mc,
                options.mc_paths,
                options.mc_seed,
                t_eval_s=tm,
                step_s=options.mc_step_s,
                threads=options.mc_threads,
            )
            mc_moments = solve_moments(
                p_mc, mc.t_s, rtol=options.moment_rtol, atol=options.moment_atol
            )
    with _timed(timings, "modal data", prog):
        resonance: dict[str, float | None] = {}
        for freq in ("omega_tilde", "omega"):
            try:
                resonance[freq] = resonance_length(params, freq)
            except ValueError:
                resonance[freq] = None
        tuning_length = options.tmd_tuning_length_m
        if tuning_length is None:
            tuning_length = resonance["omega_tilde"]
        tuning: dict[str, TmdTuning] = {}
        if tuning_length is not None:
            for freq in ("omega_tilde", "omega"):
                tuning[freq] = tune_tmd(
                    params,
                    tuning_length,
                    options.tmd_mass_ratio,
                    freq,  # type: ignore[arg-type]
                )
        lengths = options.modal_lengths_m
        if lengths is None:
            lengths = (params.length_m(0.0),) + (
                (tuning_length,) if tuning_length is not None else ()
            )
        table = modal_properties(params, np.asarray(lengths, dtype=np.float64))
        curve = modal_properties(params, _curve_lengths(params))
    return RunResults(
        params=params,
        options=options,
        paper=paper,
        t_s=t,
        det=det,
        moments=moments,
        mc=mc,
        mc_moments=mc_moments,
        mc_zeta=mc_zeta,
        modal_lengths_m=tuple(lengths),
        modal_table=table,
        modal_curve=curve,
        tuning_length_m=tuning_length,
        tuning=tuning,
        resonance_m=resonance,
        timings_s=timings,
    )


def _curve_lengths(params: Params, n: int = 401) -> FloatArray:
    (lo, _), (hi, _) = params.travel_profile.extremes(0.0, params.duration_s)
    if hi - lo < 1e-9:
        lo, hi = 0.9 * lo, min(1.1 * hi, 0.999 * params.building_height_m)
    return np.linspace(lo, hi, n)


def _time_at_length(params: Params, length_m: float | None) -> float | None:
    """The first time in [0, duration_s] at which L(t) = length_m (``None`` if never)."""
    if length_m is None:
        return None
    if params.travel is not None:
        return _travel_time_at_length(params, length_m)
    a, v, c = 0.5 * params.acceleration_m_per_s2, params.speed_m_per_s, params.initial_length_m
    c -= length_m
    if a == 0.0:
        roots = [] if v == 0.0 else [-c / v]
    else:
        disc = v * v - 4 * a * c
        roots = (
            [] if disc < 0 else [(-v - math.sqrt(disc)) / (2 * a), (-v + math.sqrt(disc)) / (2 * a)]
        )
    ok = sorted(r for r in roots if -1e-9 <= r <= params.duration_s + 1e-9)
    return max(0.0, ok[0]) if ok else None


def _travel_time_at_length(params: Params, length_m: float) -> float | None:
    """The first time at which ``params.travel`` passes ``length_m`` (piece by piece: the first
    piece whose range over its part of the run holds the length, then bisection)."""
    profile = params.travel_profile
    breaks, _ = profile.pieces()
    edges = sorted({0.0, params.duration_s, *(b for b in breaks if 0.0 < b < params.duration_s)})
    for t0, t1 in itertools.pairwise(edges):
        (lo, _), (hi, _) = profile.extremes(t0, t1)
        if not lo <= length_m <= hi:
            continue
        # The first crossing on [t0, t1]: a fine scan, then bisection on the bracketing cell.
        ts = np.linspace(t0, t1, 257)
        side = np.sign(profile.length_m(ts) - length_m)
        hit = np.flatnonzero(side[:-1] * side[1:] <= 0)
        if hit.size == 0:
            continue
        a, b = float(ts[hit[0]]), float(ts[hit[0] + 1])
        if side[hit[0]] == 0:
            return a
        fa = float(profile.length_m(a)) - length_m
        for _ in range(60):
            mid = 0.5 * (a + b)
            fm = float(profile.length_m(mid)) - length_m
            if fm == 0.0:
                return mid
            if (fm > 0) == (fa > 0):
                a, fa = mid, fm
            else:
                b = mid
        return 0.5 * (a + b)
    return None


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# numbers
# --------------------------------------------------------------------------------------------


def _f(x: Any) -> float | None:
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
    return {"value": _f(y[k]), "t_s": _f(t[k])}


def _extremes(det: DeterministicSolution) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, (i, name, unit) in _RESPONSE.items():
        x = det.state[:, i]
        kmin, kmax = int(np.argmin(x)), int(np.argmax(x))
        out[key] = {
            "column": name,
            "unit": unit,
            "min": _f(x[kmin]),
            "t_min_s": _f(det.t_s[kmin]),
            "max": _f(x[kmax]),
            "t_max_s": _f(det.t_s[kmax]),
        }
    return out


def _fig3_maxima(res: RunResults) -> dict[str, Any]:
    assert res.det is not None
    t = res.det.t_s
    late = t >= plot.FIG3_START_S
    out: dict[str, Any] = {"from_t_s": plot.FIG3_START_S, "by_zeta": {}}
    for z, m in res.moments.items():
        row: dict[str, Any] = {}
        for key in _RESPONSE:
            pct = plot.percentage_difference(res.det, m, key)
            row[key] = {
                **_argmax(t, pct, late),
                "value_all_t": _argmax(t, pct)["value"],
                "t_all_t_s": _argmax(t, pct)["t_s"],
            }
        out["by_zeta"][_zkey(z)] = row
    return out


def _fig4_maxima(res: RunResults) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for z, m in res.moments.items():
        out[_zkey(z)] = {
            key: {**_argmax(m.t_s, m.cov[:, i, i]), "column": name, "unit": unit}
            for key, (i, name, unit) in _VARIANCE.items()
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
    for key, (i, _name, _unit) in _RESPONSE.items():
        se = mc.mean_stderr[:, i]
        ok = se > 0.0
        z = np.where(ok, np.abs(el.mean[:, i] - mc.mean[:, i]) / np.where(ok, se, 1.0), np.nan)
        best = _argmax(mc.t_s, z)
        out["mean"][key] = {
            "max_abs_diff_over_stderr": best["value"],
            "t_s": best["t_s"],
            "fraction_within_2_stderr": _f(np.mean(z[ok] <= 2.0)) if ok.any() else None,
        }
    for key, (i, _name, unit) in _VARIANCE.items():
        v_el, v_mc = el.cov[:, i, i], mc.cov[:, i, i]
        k = int(np.argmax(v_el))
        out["variance_at_peak"][key] = {
            "t_s": _f(mc.t_s[k]),
            "el": _f(v_el[k]),
            "mc": _f(v_mc[k]),
            "unit": unit,
            "relative_difference": _f((v_mc[k] - v_el[k]) / v_el[k]) if v_el[k] > 0 else None,
        }
    return out


def _modal_rows(res: RunResults) -> list[dict[str, Any]]:
    rows = []
    tab = res.modal_table
    for j, length in enumerate(res.modal_lengths_m):
        row: dict[str, Any] = {"length_m": float(length)}
        for col, attr, _sym, _unit in _MODAL_COLUMNS:
            row[col] = _f(np.asarray(getattr(tab, attr)).reshape(-1)[j])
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
            k: _f(100.0 * (d[k] - v) / v) if v != 0 else None for k, v in current.items()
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
        "resonance_times_s": {k: _time_at_length(p, v) for k, v in res.resonance_m.items()},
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


# --------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------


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
        for i, name, _u in _RESPONSE.values():
            cols[name] = d.state[:, i]
        for z in zs:
            for i, name, _u in _RESPONSE.values():
                cols[f"mean_{name}_zf{_zkey(z)}"] = res.moments[z].mean[:, i]
        tables["fig2"] = cols
        if zs:
            cols = {"t_s": d.t_s}
            for z in zs:
                for key, (_i, name, _u) in _RESPONSE.items():
                    base = name.removesuffix("_m")
                    cols[f"{base}_diff_pct_zf{_zkey(z)}"] = plot.percentage_difference(
                        d, res.moments[z], key
                    )
            tables["fig3"] = cols
    if zs:
        cols = {"t_s": res.t_s}
        for z in zs:
            for i, name, _u in _VARIANCE.values():
                cols[f"{name}_zf{_zkey(z)}"] = res.moments[z].cov[:, i, i]
        tables["fig4"] = cols
    mp = res.modal_curve
    cols = {"L_m": np.asarray(mp.length_m)}
    for col, attr, _sym, _unit in _MODAL_COLUMNS:
        cols[col] = np.asarray(getattr(mp, attr))
    for col, attr in _MODAL_CURVE_EXTRA:
        cols[col] = np.asarray(getattr(mp, attr))
    tables["modal"] = cols
    if res.mc is not None and res.mc_moments is not None:
        mc, el = res.mc, res.mc_moments
        cols = {"t_s": mc.t_s}
        for i, name, _u in _RESPONSE.values():
            cols[f"mean_{name}_el"] = el.mean[:, i]
            cols[f"mean_{name}_mc"] = mc.mean[:, i]
            cols[f"stderr_{name}_mc"] = mc.mean_stderr[:, i]
        for i, name, _u in _VARIANCE.values():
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
    out.write_text("summary.json", json.dumps(summary, indent=2, ensure_ascii=False) + "\n")
    return summary["files"]  # type: ignore[no-any-return]


# --------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------


def _g(x: Any, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, int | float) and x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _pct(x: Any) -> str:
    return "–" if x is None else f"{x:+.2f} %"


def report_markdown(s: dict[str, Any], figures: dict[str, Figure] | None = None) -> str:
    """The Markdown report of a summary (``report.md``)."""
    figs = figures or {}
    paper = s["kind"] == "paper"
    lines: list[str] = []
    add = lines.append
    if paper:
        add("# cablers paper: Weber, Kaczmarczyk & Iwankiewicz (Meccanica 2020), reproduced")
        add("")
        add(
            "Default parameters (`cablers.Params.paper()`, the paper's §5 values, formulation "
            f"`{s['params']['formulation']}`), cablers {s['cablers_version']}."
        )
    else:
        add("# cablers run")
        add("")
        add(
            f"Run file: `{s['source'] or '-'}`, cablers {s['cablers_version']}, formulation "
            f"`{s['params']['formulation']}`."
        )
    g = s["grid"]
    add(
        f"Output grid: {g['n']} times from 0 to {_g(g['t_end_s'])} s (step {_g(g['step_s'])} s); "
        f"cable length L from {_g(s['length_range_m'][0])} to {_g(s['length_range_m'][1])} m; "
        f"Ω₀ = {s['sway_omega_rad_per_s']:.6f} rad/s."
    )
    add("")

    # modal data
    add("## Modal data")
    add("")
    rows = s["modal_table"]
    add("| quantity | unit | " + " | ".join(f"L = {_g(r['length_m'])} m" for r in rows) + " |")
    add("|---|---|" + "---|" * len(rows))
    for col, _attr, sym, unit in _MODAL_COLUMNS:
        add(f"| {sym} | {unit} | " + " | ".join(f"{r[col]:.10g}" for r in rows) + " |")
    refs = [r.get("reference_max_relative_difference") for r in rows]
    if any(v is not None for v in refs):
        add(
            "| max rel. diff. to docs/model §3 | – | "
            + " | ".join("–" if v is None else f"{v:.1e}" for v in refs)
            + " |"
        )
    add("")
    res_l, res_t = s["resonance_lengths_m"], s["resonance_times_s"]
    add(
        "Resonance crossing (first length where the natural frequency equals Ω₀): "
        f"ω̃ = Ω₀ at L = {_g(res_l['omega_tilde'], 6)} m (t = {_g(res_t['omega_tilde'])} s), "
        f"ω = Ω₀ at L = {_g(res_l['omega'], 6)} m (t = {_g(res_t['omega'])} s)."
    )
    add("")
    if "modal" in figs:
        add("![λ and ω̃ against L](modal.png)")
        add("")

    # TMD
    tun = s["tmd_tuning"]
    if tun["length_m"] is not None and "omega_tilde" in tun:
        ref = "printed in the paper" if tun["compared_with"] == "printed" else "of the parameters"
        add(f"## TMD tuning at L = {_g(tun['length_m'])} m (μ = {_g(tun['mass_ratio'])})")
        add("")
        add(
            f"Classic recipe (docs/model §5.4) against the TMD {ref}; "
            f"ζ_d = {tun['omega_tilde']['damping_ratio']:.5f}."
        )
        add("")
        add("| | m_d [kg] | k_d [N/m] | c_d [N s/m] |")
        add("|---|---|---|---|")
        cur = tun["params"]
        add(
            f"| {ref} | {cur['mass_kg']:.2f} | {cur['stiffness_n_per_m']:.2f} | "
            f"{cur['damping_n_s_per_m']:.2f} |"
        )
        for freq, name in (("omega_tilde", "ω = ω̃_r"), ("omega", "ω = ω_r")):
            d = tun[freq]
            rd = d["relative_difference_percent"]
            add(
                f"| tuned, {name} | {d['mass_kg']:.2f} ({_pct(rd['mass_kg'])}) | "
                f"{d['stiffness_n_per_m']:.2f} ({_pct(rd['stiffness_n_per_m'])}) | "
                f"{d['damping_n_s_per_m']:.2f} ({_pct(rd['damping_n_s_per_m'])}) |"
            )
        add("")

    # deterministic
    if "extremes" in s:
        add("## Deterministic response (Fig. 2)")
        add("")
        add("| | min | at t [s] | max | at t [s] |")
        add("|---|---|---|---|---|")
        for key, e in s["extremes"].items():
            unit = "" if e["unit"] == "–" else f" [{e['unit']}]"
            add(
                f"| {key}{unit} | {_g(e['min'], 5)} | {_g(e['t_min_s'])} | {_g(e['max'], 5)} | "
                f"{_g(e['t_max_s'])} |"
            )
        add("")
        add("Extremes on the output grid.")
        add("")
        if "fig2" in figs:
            add("![Fig. 2](fig2.png)")
            add("")

    if "fig3_max_percent" in s:
        f3 = s["fig3_max_percent"]
        add("## Percentage difference E[x] against x_det (Fig. 3)")
        add("")
        add(
            f"100·|E[x](t) − x_det(t)| / max_(s≤t)|x_det(s)|, maximum over t ≥ {_g(f3['from_t_s'])} s "
            "(in the first second |q_det| is of order 1e-10 and the ratio is a start-up "
            "artefact; the maximum over all t is in brackets)."
        )
        add("")
        add("| ζ_f | q [%] | z_d [%] | u_M [%] |")
        add("|---|---|---|---|")
        for z, row in f3["by_zeta"].items():
            cells = []
            for key in ("q", "z_d", "u_M"):
                c = row[key]
                cells.append(f"{_g(c['value'], 3)} at {_g(c['t_s'])} s ({_g(c['value_all_t'], 3)})")
            add(f"| {z} | " + " | ".join(cells) + " |")
        if paper:
            add("")
            add(
                "docs/model §7 (read from the paper's Fig. 3): about "
                + "; ".join(
                    f"ζ_f = {z:g}: {v['q']:g}, {v['z_d']:g}, {v['u_M']:g} %"
                    for z, v in REFERENCE_FIG3.items()
                )
                + "."
            )
        add("")
        if "fig3" in figs:
            add("![Fig. 3](fig3.png)")
            add("")

    if "fig4_max" in s:
        add("## Variances (Fig. 4)")
        add("")
        add(
            "| ζ_f | max Var[q] | at t [s] | max Var[z_d] [m²] | at t [s] | max Var[v0] [m²] | at t [s] |"
        )
        add("|---|---|---|---|---|---|---|")
        for z, row in s["fig4_max"].items():
            add(
                f"| {z} | "
                + " | ".join(
                    f"{_g(row[k]['value'])} | {_g(row[k]['t_s'])}" for k in ("q", "z_d", "v0")
                )
                + " |"
            )
        if paper:
            add("")
            add(
                "The paper's Fig. 4 peaks at about 5e-6 (q), 1e-4 m² (z_d) and 2.6–3.3e-4 m² (v0 at "
                "80 s); S₀ is not printed and S₀ = 0.9 m²/s³ fits Fig. 4c (docs/model §6), so Var[q] "
                "and Var[z_d] come out about 1.35× higher. The legend '0.050' of Fig. 4b is read "
                "as 0.005."
            )
        add("")
        if "fig4" in figs:
            add("![Fig. 4](fig4.png)")
            add("")

    if "monte_carlo" in s:
        m = s["monte_carlo"]
        add(
            f"## Equivalent linearization against Monte Carlo (ζ_f = {_g(m['filter_damping_ratio'])})"
        )
        add("")
        add(
            f"{m['n_paths']} paths, seed {m['seed']}, RK4 step {_g(m['step_s'])} s, compared at "
            f"{m['n_times']} times."
        )
        add("")
        add("| | max abs(ΔE)/SE | at t [s] | share within 2 SE |")
        add("|---|---|---|---|")
        for key, c in m["mean"].items():
            add(
                f"| E[{key}] | {_g(c['max_abs_diff_over_stderr'], 3)} | {_g(c['t_s'])} | "
                f"{_g(c['fraction_within_2_stderr'], 3)} |"
            )
        add("")
        add("| | t of peak [s] | EL | MC | (MC − EL)/EL |")
        add("|---|---|---|---|---|")
        for key, c in m["variance_at_peak"].items():
            add(
                f"| Var[{key}] | {_g(c['t_s'])} | {_g(c['el'])} | {_g(c['mc'])} | "
                f"{_pct(None if c['relative_difference'] is None else 100 * c['relative_difference'])} |"
            )
        add("")
        add(
            f"Sampling error of a variance: about ±{100 * m['variance_relative_standard_error']:.1f} % "
            "(one standard error, √(2/(n−1))). The largest |ΔE|/SE over many times is expected "
            "to reach 3 or so by chance."
        )
        add("")
        if "mc" in figs:
            add("![EL against Monte Carlo](mc.png)")
            add("")

    if "formulations" in s:
        fc = s["formulations"]
        pde = fc["pde"]
        add("## The moving cable: which formulation (docs/model §10)")
        add("")
        add(
            "Peaks over this run with EA = 0 and ζ_r = 0, the setting of the independent "
            "finite-element solution of the moving-boundary PDE (docs/model §10.5)"
            + (", whose peaks are the last row." if pde else ".")
        )
        add("")
        add("| formulation | modes | max \\|v̄_M\\| [m] | max \\|z_d\\| [m] |")
        add("|---|---|---|---|")
        for name, row in fc["peaks"].items():
            extra = ""
            if pde:
                dv = 100 * (row["v_bar_M_m"] / pde["v_bar_M_m"] - 1)
                dz = 100 * (row["z_d_m"] / pde["z_d_m"] - 1)
                extra = f" ({dv:+.1f} %, {dz:+.1f} %)"
            add(
                f"| `{name}` | {row['mode_count']} | {_g(row['v_bar_M_m'])} | "
                f"{_g(row['z_d_m'])}{extra} |"
            )
        if pde:
            add(f"| PDE (finite elements) | – | {_g(pde['v_bar_M_m'])} | {_g(pde['z_d_m'])} |")
        add("")
        add(
            "The printed equations (`paper`) reproduce the published figures but their "
            "excitation is 96 % off even at a fixed length; freezing L inside the time "
            "derivatives (`frozen`) is about 20 % off the PDE for every number of modes; "
            "`consistent`, the default, converges to the PDE (4 modes: within 1e-4 of the peak). "
            "Use `consistent` for a real lift."
        )
        add("")

    lines += exceedance_run.report_section(s)  # the [exceedance] table, if any
    add("## Run times")
    add("")
    add("| stage | time [s] |")
    add("|---|---|")
    for k, v in s["timings_s"].items():
        add(f"| {k} | {v:.3f} |")
    add("")
    if "files" in s:
        add("Files: " + ", ".join(f"`{f}`" for f in s["files"]) + ".")
        add("")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# the entry points
# --------------------------------------------------------------------------------------------


def run(
    params: Params,
    options: RunOptions,
    out_dir: str | Path | OutputDir,
    *,
    quiet: bool = False,
    paper: bool = False,
    source: str | None = None,
    on_figures: Callable[[dict[str, Figure]], None] | None = None,
    force: bool = False,
    exceedance: Any = None,
) -> dict[str, Any]:
    """Compute, plot and write one run; returns the summary (also ``summary.json``).

    The output folder is checked before anything is computed (:class:`cablers.output.
    OutputDir`: a folder holding files cablers did not write is refused unless ``force``; the
    run file ``source`` is never replaced). Nothing is written if a solve fails or Ctrl-C
    interrupts. ``on_figures`` (if given) receives the Figure objects before they are saved
    (tests inspect them).
    """
    if isinstance(out_dir, OutputDir):
        out = out_dir
    else:
        protect = [source] if source is not None and Path(source).exists() else []
        out = OutputDir(out_dir, "paper" if paper else "run", force=force, protect=protect)
    t_start = time.perf_counter()
    with out:
        progress = _Progress(_n_stages(options, params), _progress_enabled(quiet))
        try:
            res = compute(params, options, paper=paper, progress=progress)
            res.source = source
            with _timed(res.timings_s, "figures", progress):
                figures = build_figures(res)
            if on_figures is not None:
                on_figures(figures)
            summary = summarize(res)
            with _timed(res.timings_s, "files", progress):
                write(res, out, figures, summary, svg=options.svg)
            if exceedance is not None:  # the [exceedance] table (cablers.exceedance_run)
                t_ex = time.perf_counter()
                exceedance_run.add_to_run(params, exceedance, out, summary)
                res.timings_s["exceedance"] = time.perf_counter() - t_ex
            res.timings_s["total"] = time.perf_counter() - t_start
            summary["timings_s"] = dict(res.timings_s)
            # rewrite the two files that carry the run times, now complete
            out.write_text("report.md", report_markdown(summary, figures))
            out.write_text("summary.json", json.dumps(summary, indent=2, ensure_ascii=False) + "\n")
        finally:
            progress.close()
        out.commit()
    return summary


def run_paper(
    out_dir: str | Path | OutputDir,
    *,
    svg: bool = False,
    quiet: bool = False,
    mc_paths: int = 2000,
    on_figures: Callable[[dict[str, Figure]], None] | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """``cablers paper``: reproduce Fig. 2–4 of the paper and its numbers into ``out_dir``.

    Default :class:`~cablers.Params`; deterministic solve and moment solutions for
    ζ_f ∈ {0.05, 0.01, 0.005, 0.001} on ``np.linspace(0, 80, 1601)``; a Monte Carlo check
    (ζ_f = 0.001, ``mc_paths`` paths, seed 20200101, every 0.5 s); modal data at L₀ and 161 m;
    the TMD tuning at 161 m against the printed m_d, k_d, c_d; resonance lengths; extremes;
    Fig. 3 and Fig. 4 maxima; run times. Returns the summary dict (``summary.json``).
    """
    options = dataclasses.replace(PAPER_RUN, mc_paths=mc_paths, svg=svg)
    return run(
        Params.paper(),
        options,
        out_dir,
        quiet=quiet,
        paper=True,
        on_figures=on_figures,
        force=force,
    )
