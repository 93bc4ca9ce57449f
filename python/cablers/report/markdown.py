"""``report.md``: the short Markdown report of a run, from its summary."""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure

from cablers.report.compute import MODAL_COLUMNS, REFERENCE_FIG3
from cablers.report.exceedance import report_section as exceedance_section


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

    def image(name: str, title: str) -> None:
        """The figure ``name`` (``name.png``), if the run drew it."""
        if name in figs:
            add(f"![{title}]({name}.png)")
            add("")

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
    for col, _attr, sym, unit in MODAL_COLUMNS:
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
    image("modal", "λ and ω̃ against L")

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
        image("fig2", "Fig. 2")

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
        image("fig3", "Fig. 3")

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
        image("fig4", "Fig. 4")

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
        image("mc", "EL against Monte Carlo")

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

    lines += exceedance_section(s)  # the [exceedance] table, if any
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
