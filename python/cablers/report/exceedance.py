"""The ``[exceedance]`` table of run files and ``cablers exceedance RUN.toml`` (docs/model §13).

The table::

    [exceedance]
    responses = ["tmd_stroke", "v_bar_M", {response = "rope", depth_m = 50.0}]
    levels_m = [0.3, 0.5]        # the levels b of every response (or levels_m per response)
    two_sided = true             # count |y| > b (false: y > b)
    clumping = ["poisson", "vanmarcke"]   # the first one gives the design levels
    probability = [0.01]         # design levels: the level with this P_f over the run
    monte_carlo_paths = 1000     # optional: count the same crossings on this many paths
    seed = 20260101              # of the Monte Carlo paths
    output_step_s = 0.05         # grid of the moment solution (and of the Monte Carlo outputs)
    step_s = 0.005               # Monte Carlo RK4 step

A response is a name (one of :func:`cablers.responses`) or an inline table with ``response``,
optional ``depth_m`` (for ``"rope"``), ``levels_m`` and ``key`` (its name in the outputs; default
the response, ``rope@<depth>`` for the rope).

``cablers exceedance RUN.toml`` solves the moment equations, computes :func:`cablers.exceedance`
for each response and clumping, the design levels, and (if ``monte_carlo_paths``) the Monte
Carlo counts, and writes ``exceedance.csv``, ``exceedance.json``, ``exceedance.png`` and
``exceedance.md`` through :class:`cablers.output.OutputDir`. ``cablers run`` with the table
adds the same as a section of ``report.md`` (with ``exceed.csv`` and ``exceed.png``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablers.limits import MAX_PATHS

__all__ = [
    "ExceedanceOptions",
    "ExceedanceSpec",
    "compute",
    "parse_table",
    "report_lines",
]

_TABLE_KEYS = (
    "responses",
    "levels_m",
    "two_sided",
    "clumping",
    "probability",
    "monte_carlo_paths",
    "seed",
    "output_step_s",
    "step_s",
)
_SPEC_KEYS = ("response", "depth_m", "levels_m", "key")

#: How the report names a response.
_NAMES = {
    "v_bar_M": "the car's deflection v̄_M",
    "car_lateral": "the car's lateral displacement v_M",
    "tmd_stroke": "the TMD stroke",
    "u_M": "the car's vertical displacement u_M",
}


@dataclass(frozen=True)
class ExceedanceSpec:
    """One response of the table: its key in the outputs, name, depth [m] and levels."""

    key: str
    response: str
    depth_m: float | None
    levels_m: tuple[float, ...]


@dataclass(frozen=True)
class ExceedanceOptions:
    """The checked ``[exceedance]`` table (see the module docstring)."""

    responses: tuple[ExceedanceSpec, ...]
    two_sided: bool = True
    clumping: tuple[str, ...] = ("poisson", "vanmarcke")
    probability: tuple[float, ...] = (0.01,)
    monte_carlo_paths: int | None = None
    seed: int = 20260101
    output_step_s: float = 0.05
    step_s: float = 5e-3


ErrorFn = Callable[[str | None, str], Exception]


def _levels(value: Any, where: str, error: ErrorFn, key: str) -> tuple[float, ...]:
    if isinstance(value, bool) or not isinstance(value, list | tuple) or not value:
        raise error(key, f"`{where}` must be a non-empty array of numbers")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise error(key, f"`{where}` must be an array of numbers, has {v!r}")
        b = float(v)
        if not (math.isfinite(b) and b >= 0.0):
            raise error(key, f"invalid `{where}` entry {b:g}: levels must be finite and ≥ 0")
        out.append(b)
    return tuple(out)


def parse_table(data: Any, params: Any, error: ErrorFn) -> ExceedanceOptions:
    """Checks an ``[exceedance]`` table for ``params``; ``error(key, message)`` builds the
    exception to raise (the run file's ``ConfigError`` naming the line)."""
    from cablers.exceedance import responses as valid_responses

    if not isinstance(data, dict):
        raise error(None, "`exceedance` must be a table [exceedance]")
    for key in data:
        if key not in _TABLE_KEYS:
            raise error(
                key, f"unknown key `{key}` in [exceedance] (known: {', '.join(_TABLE_KEYS)})"
            )
    valid = valid_responses(params)
    common = (
        _levels(data["levels_m"], "levels_m", error, "levels_m") if "levels_m" in data else None
    )
    raw = data.get("responses")
    if not isinstance(raw, list) or not raw:
        raise error("responses", "[exceedance] needs `responses`, a non-empty array")
    specs: list[ExceedanceSpec] = []
    for item in raw:
        entry: dict[str, Any] = {"response": item} if isinstance(item, str) else item
        if not isinstance(entry, dict):
            raise error("responses", f"a response is a name or an inline table, got {item!r}")
        for k in entry:
            if k not in _SPEC_KEYS:
                raise error(
                    "responses", f"unknown key `{k}` of a response (known: {', '.join(_SPEC_KEYS)})"
                )
        name = entry.get("response")
        if name not in valid:
            raise error(
                "responses",
                f"unknown response {name!r}: valid responses for mode_count = "
                f"{params.mode_count} are {', '.join(valid)}",
            )
        depth = entry.get("depth_m")
        if depth is not None and (isinstance(depth, bool) or not isinstance(depth, int | float)):
            raise error("responses", f"`depth_m` must be a number, got {depth!r}")
        if (name == "rope") != (depth is not None):
            raise error("responses", "`depth_m` is needed by, and only by, the response 'rope'")
        if "levels_m" in entry:
            levels = _levels(entry["levels_m"], "levels_m", error, "responses")
        elif common is not None:
            levels = common
        else:
            raise error("levels_m", f"no `levels_m` for the response {name!r}")
        key = entry.get("key", f"rope@{float(depth):g}" if depth is not None else name)
        if not isinstance(key, str) or not key:
            raise error("responses", f"`key` must be a non-empty string, got {key!r}")
        if any(s.key == key for s in specs):
            raise error("responses", f"the response key {key!r} appears twice")
        specs.append(
            ExceedanceSpec(key, str(name), None if depth is None else float(depth), levels)
        )
    two_sided = data.get("two_sided", True)
    if not isinstance(two_sided, bool):
        raise error("two_sided", "`two_sided` must be true or false")
    clumping = data.get("clumping", ["poisson", "vanmarcke"])
    clumping = [clumping] if isinstance(clumping, str) else clumping
    if (
        not isinstance(clumping, list)
        or not clumping
        or any(c not in ("poisson", "vanmarcke") for c in clumping)
    ):
        raise error("clumping", "`clumping` must be 'poisson', 'vanmarcke' or an array of them")
    probability = data.get("probability", [0.01])
    probability = [probability] if isinstance(probability, int | float) else probability
    if not isinstance(probability, list):
        raise error("probability", "`probability` must be a number or an array of numbers")
    for p in probability:
        if isinstance(p, bool) or not isinstance(p, int | float) or not (0.0 < p < 1.0):
            raise error("probability", f"invalid `probability` {p!r}: must lie in (0, 1)")
    paths = data.get("monte_carlo_paths")
    if paths is not None and (
        isinstance(paths, bool) or not isinstance(paths, int) or not 2 <= paths <= MAX_PATHS
    ):
        raise error(
            "monte_carlo_paths", f"`monte_carlo_paths` must be an integer in [2, {MAX_PATHS:.0e}]"
        )
    seed = data.get("seed", 20260101)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise error("seed", "`seed` must be an integer in [0, 2**64)")
    steps = {}
    for k, default in (("output_step_s", 0.05), ("step_s", 5e-3)):
        v = data.get(k, default)
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float)
            or not (math.isfinite(v) and 0.0 < v <= params.duration_s)
        ):
            raise error(k, f"invalid `{k}` = {v!r}: must be a number in (0, duration_s]")
        steps[k] = float(v)
    ratio = steps["output_step_s"] / steps["step_s"]
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise error("output_step_s", "`output_step_s` must be a multiple of `step_s`")
    return ExceedanceOptions(
        responses=tuple(specs),
        two_sided=two_sided,
        clumping=tuple(clumping),
        probability=tuple(float(p) for p in probability),
        monte_carlo_paths=paths,
        seed=seed,
        output_step_s=steps["output_step_s"],
        step_s=steps["step_s"],
    )


def table_toml(opts: ExceedanceOptions) -> str:
    """The ``[exceedance]`` table of ``opts`` (:func:`parse_table` gives it back)."""

    def spec(s: ExceedanceSpec) -> str:
        parts = [f'response = "{s.response}"', f'key = "{s.key}"']
        if s.depth_m is not None:
            parts.append(f"depth_m = {s.depth_m!r}")
        parts.append("levels_m = [" + ", ".join(repr(b) for b in s.levels_m) + "]")
        return "{" + ", ".join(parts) + "}"

    lines = [
        "",
        "# the exceedance of responses during the run (docs/model §13; cablers exceedance)",
        "[exceedance]",
        "responses = [" + ", ".join(spec(s) for s in opts.responses) + "]",
        f"two_sided = {'true' if opts.two_sided else 'false'}",
        "clumping = [" + ", ".join(f'"{c}"' for c in opts.clumping) + "]",
        "probability = [" + ", ".join(repr(p) for p in opts.probability) + "]",
    ]
    if opts.monte_carlo_paths is not None:
        lines.append(f"monte_carlo_paths = {opts.monte_carlo_paths}")
    lines += [
        f"seed = {opts.seed}",
        f"output_step_s = {opts.output_step_s!r}",
        f"step_s = {opts.step_s!r}",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# computing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ExceedanceRun:
    """What :func:`compute` found: per response key the results by clumping, the Monte Carlo
    counts (or ``None``) and the summary dict (JSON)."""

    results: dict[str, dict[str, Any]]
    counts: dict[str, Any]
    summary: dict[str, Any]


def _grid(params: Any, opts: ExceedanceOptions) -> Any:
    n = math.floor(params.duration_s / opts.output_step_s + 1e-9)
    return np.arange(n + 1, dtype=np.float64) * opts.output_step_s


def _describe(spec: ExceedanceSpec) -> str:
    if spec.response == "rope":
        return f"the rope's deflection at {spec.depth_m:g} m below the top"
    if spec.response in _NAMES:
        return _NAMES[spec.response]
    return f"the modal coordinate {spec.response}"


def compute(params: Any, opts: ExceedanceOptions, *, threads: int | None = None) -> ExceedanceRun:
    """The moment solution on the ``output_step_s`` grid, :func:`cablers.exceedance` of each
    response and clumping, the design levels and (optionally) the Monte Carlo counts."""
    import cablers

    t = _grid(params, opts)
    sol = cablers.solve_moments(params, t)
    results: dict[str, dict[str, Any]] = {}
    for s in opts.responses:
        results[s.key] = {
            c: cablers.exceedance(
                sol,
                s.response,
                list(s.levels_m),
                depth_m=s.depth_m,
                two_sided=opts.two_sided,
                clumping=c,  # type: ignore[arg-type]
            )
            for c in opts.clumping
        }
    counts: dict[str, Any] = {}
    if opts.monte_carlo_paths is not None:
        mc = cablers.monte_carlo(
            params,
            opts.monte_carlo_paths,
            opts.seed,
            t,
            opts.step_s,
            threads=threads,
            crossings={
                s.key: {
                    "response": s.response,
                    "depth_m": s.depth_m,
                    "levels_m": list(s.levels_m),
                    "two_sided": opts.two_sided,
                }
                for s in opts.responses
            },
        )
        counts = dict(mc.crossings)
    summary: dict[str, Any] = {
        "two_sided": opts.two_sided,
        "clumping": list(opts.clumping),
        "grid_step_s": opts.output_step_s,
        "duration_s": float(t[-1]),
        "monte_carlo_paths": opts.monte_carlo_paths,
        "responses": [],
    }
    for s in opts.responses:
        by = results[s.key]
        first = by[opts.clumping[0]]
        entry: dict[str, Any] = {
            "key": s.key,
            "response": s.response,
            "description": _describe(s),
            "depth_m": s.depth_m,
            "unit": first.unit,
            "peak_std": float(np.max(first.std_y)),
            "levels": [],
            "design_levels": [],
        }
        c = counts.get(s.key)
        for j, b in enumerate(s.levels_m):
            row: dict[str, Any] = {
                "level": b,
                "expected_crossings": float(first.expected_crossings[-1, j]),
                "first_passage_lower_bound": float(first.first_passage_lower_bound[-1, j]),
                "first_passage_bound": float(first.first_passage_bound[-1, j]),
            }
            for name, r in by.items():
                row[f"first_passage_{name}"] = float(r.first_passage_probability[-1, j])
            if c is not None:
                row["mc_mean_count"] = float(c.mean_count[j])
                row["mc_mean_count_stderr"] = float(c.mean_count_stderr[j])
                row["mc_first_passage"] = float(c.first_passage_probability[j])
                row["mc_first_passage_ci"] = [float(v) for v in c.first_passage_ci[j]]
            entry["levels"].append(row)
        for p in opts.probability:
            d: dict[str, Any] = {"p": p}
            for est, name in (("probability", "level"), ("bound", "level_bound")):
                try:
                    d[name] = first.design_level(p, est)
                except ValueError as exc:
                    d[name] = None
                    d[f"{name}_note"] = str(exc)
            entry["design_levels"].append(d)
        summary["responses"].append(entry)
    return ExceedanceRun(results, counts, summary)


# --------------------------------------------------------------------------------------------
# files and report
# --------------------------------------------------------------------------------------------


def to_csv(summary: Mapping[str, Any]) -> str:
    """One row per response and level: E[N], the P_f estimates, bounds, Monte Carlo."""
    clumps = list(summary["clumping"])
    head = ["key", "response", "depth_m", "level", "unit", "expected_crossings"]
    head += [f"first_passage_{c}" for c in clumps]
    head += ["first_passage_lower_bound", "first_passage_bound"]
    head += ["mc_mean_count", "mc_mean_count_stderr", "mc_first_passage", "mc_ci_low", "mc_ci_high"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for e in summary["responses"]:
        for row in e["levels"]:
            ci = row.get("mc_first_passage_ci", ["", ""])
            w.writerow(
                [e["key"], e["response"], "" if e["depth_m"] is None else e["depth_m"]]
                + [row["level"], e["unit"], row["expected_crossings"]]
                + [row[f"first_passage_{c}"] for c in clumps]
                + [row["first_passage_lower_bound"], row["first_passage_bound"]]
                + [row.get(k, "") for k in ("mc_mean_count", "mc_mean_count_stderr")]
                + [row.get("mc_first_passage", ""), ci[0], ci[1]]
            )
    return buf.getvalue()


def _pct(p: float) -> str:
    return f"{100.0 * p:.3g} %"


def report_lines(summary: Mapping[str, Any]) -> list[str]:
    """The Markdown section of the run report (docs/model §13)."""
    lines = ["", "## Exceedance during the run (docs/model §13)", ""]
    sided = "|y| > b" if summary["two_sided"] else "y > b"
    mc = summary.get("monte_carlo_paths")
    lines.append(
        f"First passage of {sided} over 0 … {summary['duration_s']:g} s from the Gaussian "
        f"moments (Rice's crossing rate; {', '.join(summary['clumping'])} estimates, with the "
        "rigorous upper bound P₀ + E[N])" + (f", checked by {mc} Monte Carlo paths." if mc else ".")
    )
    lines.append("")
    for e in summary["responses"]:
        unit = e["unit"] if e["unit"] != "-" else ""
        for row in e["levels"]:
            est = ", ".join(f"{_pct(row[f'first_passage_{c}'])} ({c})" for c in summary["clumping"])
            text = (
                f"- Probability that {e['description']} exceeds {row['level']:g} {unit} during "
                f"the trip: {est}; bound ≤ {_pct(row['first_passage_bound'])}"
            )
            if "mc_first_passage" in row:
                lo, hi = row["mc_first_passage_ci"]
                text += f"; Monte Carlo {_pct(row['mc_first_passage'])} [{_pct(lo)}, {_pct(hi)}]"
            lines.append(text + ".")
        for d in e["design_levels"]:
            lines.append(
                f"- Level of {e['description']} with P_f = {_pct(d['p'])} over the run: "
                f"{_num(d['level'])} {unit} ({summary['clumping'][0]}), "
                f"{_num(d['level_bound'])} {unit} from the bound (conservative)."
            )
    lines.append("")
    return lines


def _num(x: Any) -> str:
    return "–" if x is None else f"{x:.4g}"


def figure(run: ExceedanceRun) -> Any:
    """Per response: (left) P_f(t) of each level, estimate solid and bound dashed; (right) P_f
    over the run against the level, with the Monte Carlo fractions and their intervals."""
    from cablers.figures.exceedance import results_figure

    return results_figure(run.results, run.counts)


def tables_markdown(run: ExceedanceRun) -> list[str]:
    """The Monte Carlo comparison tables (:func:`cablers.exceedance.comparison_table`)."""
    from cablers.exceedance import comparison_table

    lines: list[str] = []
    for key, by in run.results.items():
        c = run.counts.get(key)
        if c is None:
            continue
        lines += ["", f"**{key}** against Monte Carlo ({c.n_paths} paths):", ""]
        lines.append(comparison_table(list(by.values()), c))
    return lines


def write_into(out: Any, run: ExceedanceRun, *, stem: str = "exceedance") -> list[str]:
    """Writes ``{stem}.csv`` and ``{stem}.png`` (and, for ``stem="exceedance"``, the JSON and
    the Markdown) into the :class:`cablers.output.OutputDir` ``out``; returns the names."""
    out.write_text(f"{stem}.csv", to_csv(run.summary))
    out.savefig(figure(run), f"{stem}.png", dpi=110)
    names = [f"{stem}.csv", f"{stem}.png"]
    if stem == "exceedance":
        out.write_text(
            "exceedance.json", json.dumps(run.summary, indent=2, ensure_ascii=False) + "\n"
        )
        text = ["# cablers exceedance", *report_lines(run.summary), *tables_markdown(run)]
        out.write_text("exceedance.md", "\n".join(text).strip() + "\n")
        names += ["exceedance.json", "exceedance.md"]
    return names


def add_to_run(
    params: Any, opts: ExceedanceOptions | None, out: Any, summary: dict[str, Any]
) -> None:
    """For ``cablers run``: computes the table's exceedance, writes ``exceed.csv`` and
    ``exceed.png`` and puts the numbers in ``summary["exceedance"]`` (the report's section)."""
    if opts is None:
        return
    run = compute(params, opts)
    names = write_into(out, run, stem="exceed")
    summary["exceedance"] = run.summary
    summary["files"] = sorted({*summary.get("files", []), *names})


def report_section(summary: Mapping[str, Any]) -> list[str]:
    """The run report's exceedance section (empty without an ``[exceedance]`` table)."""
    if "exceedance" not in summary:
        return []
    return report_lines(summary["exceedance"])


def command(
    config: str, out_dir: str | None, *, mc_paths: int | None, quiet: bool, force: bool
) -> int:
    """``cablers exceedance RUN.toml``: the [exceedance] table of the run file, into ``out_dir``
    (default: the run file's name without ``.toml``)."""
    import dataclasses
    from pathlib import Path

    from cablers.config import ConfigError, load
    from cablers.report.commands import default_out, echo, prepare_output

    cfg = load(config)
    opts = getattr(cfg, "exceedance", None)
    if opts is None:
        raise ConfigError(
            "the run file has no [exceedance] table (see `cablers.report.exceedance`)",
            path=str(config),
            line=None,
            key=None,
        )
    if mc_paths is not None:
        if not 2 <= mc_paths <= MAX_PATHS:
            raise ValueError(f"--mc-paths {mc_paths}: must be in [2, {MAX_PATHS:.0e}]")
        opts = dataclasses.replace(opts, monte_carlo_paths=mc_paths)
    target = Path(out_dir) if out_dir is not None else default_out(config)
    with prepare_output(target, "exceedance", force=force, config=config) as out:
        run = compute(cfg.params, opts)
        write_into(out, run)
        out.commit()
    if not quiet:
        echo(
            "\n".join(
                [f"cablers exceedance: files in {target}", *report_lines(run.summary)]
            ).rstrip()
        )
    return 0
