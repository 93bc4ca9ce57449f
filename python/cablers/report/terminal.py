"""The plain-text tables the ``cablers`` commands print."""

from __future__ import annotations

import unicodedata
from pathlib import Path
from typing import Any

__all__ = ["format_summary", "ljust", "short_number", "study_lines"]


def ljust(text: str, width: int) -> str:
    """``str.ljust`` by displayed width (combining marks, as in ω̃, take no column)."""
    shown = sum(not unicodedata.combining(c) for c in text)
    return text + " " * max(0, width - shown)


def short_number(x: Any, digits: int = 4) -> str:
    """A number for a table: ``-`` for None, scientific when very small or large."""
    if x is None:
        return "-"
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def format_summary(s: dict[str, Any], out_dir: str | Path) -> str:
    """A concise plain-text table of a run's summary (what ``cablers paper`` prints)."""
    lines: list[str] = []
    add = lines.append
    total = s["timings_s"].get("total")
    add(
        f"cablers {s['kind']}: {len(s.get('files', []))} files in {out_dir}"
        + (f" ({total:.1f} s)" if total is not None else "")
    )
    if s.get("modal_table"):
        add("")
        rows = s["modal_table"]
        add(
            f"{'modal data':<16}"
            + "".join(f"{'L = ' + short_number(r['length_m']) + ' m':>15}" for r in rows)
        )
        for key, label in (
            ("lambda_per_m", "λ [1/m]"),
            ("omega_rad_per_s", "ω [rad/s]"),
            ("omega_tilde_rad_per_s", "ω̃ [rad/s]"),
            ("modal_mass_kg", "m_r [kg]"),
            ("modal_stiffness_n_per_m", "k_r [N/m]"),
            ("K_rr_n_per_m", "K_rr [N/m]"),
            ("U_L", "U(L)"),
        ):
            add(f"  {label:<14}" + "".join(f"{short_number(r[key], 7):>15}" for r in rows))
    if "extremes" in s:
        add("")
        add(f"{'deterministic':<14}{'min':>12}{'at t [s]':>10}{'max':>12}{'at t [s]':>10}")
        for key, e in s["extremes"].items():
            name = key if e["unit"] == "–" else f"{key} [{e['unit']}]"
            add(
                f"  {name:<12}{short_number(e['min'], 5):>12}{short_number(e['t_min_s']):>10}"
                f"{short_number(e['max'], 5):>12}{short_number(e['t_max_s']):>10}"
            )
    if "fig3_max_percent" in s:
        f3 = s["fig3_max_percent"]
        zs = list(f3["by_zeta"])
        add("")
        add(
            f"{'Fig. 3 max [%]':<16}"
            + "".join(f"{'ζ_f=' + z:>11}" for z in zs)
            + f"   (t ≥ {f3['from_t_s']:g} s)"
        )
        for key in ("q", "z_d", "u_M"):
            add(
                f"  {key:<14}"
                + "".join(f"{short_number(f3['by_zeta'][z][key]['value'], 3):>11}" for z in zs)
            )
    if "fig4_max" in s:
        f4 = s["fig4_max"]
        zs = list(f4)
        add("")
        add(f"{'Fig. 4 max':<16}" + "".join(f"{'ζ_f=' + z:>11}" for z in zs))
        for key, name in (("q", "Var[q]"), ("z_d", "Var[z_d] m²"), ("v0", "Var[v0] m²")):
            add(
                f"  {name:<14}" + "".join(f"{short_number(f4[z][key]['value'], 3):>11}" for z in zs)
            )
    if "monte_carlo" in s:
        m = s["monte_carlo"]
        add("")
        add(
            f"Monte Carlo (ζ_f = {m['filter_damping_ratio']:g}, {m['n_paths']} paths, "
            f"variance SE ±{100 * m['variance_relative_standard_error']:.1f} %)"
        )
        add(
            "  max |ΔE|/SE   "
            + "  ".join(
                f"{k} {short_number(c['max_abs_diff_over_stderr'], 3)}"
                for k, c in m["mean"].items()
            )
        )
        add(
            "  ΔVar at peak  "
            + "  ".join(
                f"{k} {100 * c['relative_difference']:+.1f} %"
                for k, c in m["variance_at_peak"].items()
                if c["relative_difference"] is not None
            )
        )
    tun = s.get("tmd_tuning", {})
    if tun.get("length_m") is not None and "omega_tilde" in tun:
        add("")
        ref = "printed" if tun["compared_with"] == "printed" else "params"
        cur = tun["params"]
        add(f"TMD tuning at L = {tun['length_m']:g} m   m_d [kg]  k_d [N/m]  c_d [N s/m]")
        add(
            f"  {ref:<28}{cur['mass_kg']:>9.2f}{cur['stiffness_n_per_m']:>11.2f}"
            f"{cur['damping_n_s_per_m']:>13.2f}"
        )
        for freq, name in (("omega_tilde", "tuned to ω̃"), ("omega", "tuned to ω")):
            d = tun[freq]
            add(
                f"  {ljust(name, 28)}{d['mass_kg']:>9.2f}{d['stiffness_n_per_m']:>11.2f}"
                f"{d['damping_n_s_per_m']:>13.2f}"
            )
    rl, rt = s["resonance_lengths_m"], s["resonance_times_s"]
    add("")
    add(
        f"Resonance: ω̃ = Ω₀ at L = {short_number(rl['omega_tilde'], 5)} m (t = {short_number(rt['omega_tilde'])} s), "
        f"ω = Ω₀ at L = {short_number(rl['omega'], 5)} m"
    )
    add(
        "Run times [s]: "
        + ", ".join(f"{k} {v:.2f}" for k, v in s["timings_s"].items() if k != "total")
    )
    return "\n".join(lines)


def study_lines(summary: dict[str, Any], out: Path) -> list[str]:
    """The lines ``cablers sweep`` and ``cablers optimize`` print after a study."""
    lines = [f"cablers {summary['kind']}: {len(summary['files'])} files in {out}"]
    if summary["kind"] == "sweep":
        units = f" {summary['units']}" if summary["units"] not in ("", "-") else ""
        shape = " x ".join(str(n) for n in summary["shape"])
        lines.append(
            f"  {summary['quantity']}({summary['component']}) over {shape} = "
            f"{summary['n_configurations']} configurations in {summary['elapsed_s']:.1f} s"
        )
        for key in ("minimum", "maximum"):
            m = summary[key]
            if m is not None:
                at = ", ".join(f"{k} = {v:g}" for k, v in m["at"].items())
                lines.append(f"  {key} {short_number(m['value'], 5)}{units} at {at}")
        if summary["n_failed"]:
            lines.append(f"  {summary['n_failed']} configurations failed (NaN)")
    else:
        o, c = summary["optimum"], summary["classic_tuning"]
        obj = summary["objective"]
        lines.append(
            f"  objective {obj['quantity']}({obj['component']}), {summary['method']}, "
            f"{summary['n_evaluations']} evaluations in {summary['elapsed_s']:.1f} s"
        )
        lines.append(
            f"  {'':<22}{'m_d [kg]':>10}{'k_d [N/m]':>11}{'c_d [N s/m]':>13}{'objective':>12}"
        )
        lines.append(
            f"  {'optimum':<22}{o['tmd_mass_kg']:>10.2f}{o['tmd_stiffness_n_per_m']:>11.2f}"
            f"{o['tmd_damping_n_s_per_m']:>13.2f}{short_number(o['objective'], 5):>12}"
        )
        lines.append(
            f"  {'classic tuning':<22}{c['tmd_mass_kg']:>10.2f}{c['tmd_stiffness_n_per_m']:>11.2f}"
            f"{c['tmd_damping_n_s_per_m']:>13.2f}{short_number(c['objective'], 5):>12}"
        )
        lines.append(
            f"  {'printed TMD':<22}{'':>34}{short_number(summary['printed_objective'], 5):>12}"
        )
        lines.append(
            f"  improvement {summary['improvement_percent']:+.2f} % vs the classic tuning, "
            f"{summary['improvement_vs_printed_percent']:+.2f} % vs the printed TMD"
        )
        if o["at_bounds"]:
            lines.append(f"  on the bounds: {', '.join(o['at_bounds'])}")
    return lines
