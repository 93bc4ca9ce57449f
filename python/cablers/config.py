"""Run files: a TOML file with the model parameters and the choice of computations.

A run file has up to five optional tables::

    [params]            # the scalar fields of cablers.Params; missing fields keep their defaults
    car_mass_kg = 6768.0

    [travel]            # Params.travel: a profile of cablers.travel (docs/model §11)
    kind = "trip"       # constant_speed, constant_acceleration, parked, trip, journey, tabulated
    start_length_m = 58.66
    end_length_m = 250.0
    max_speed_m_per_s = 6.0
    max_acceleration_m_per_s2 = 1.0
    max_jerk_m_per_s3 = 1.5

    [sway]              # Params.sway: harmonic, harmonics or recorded (docs/model §12)
    kind = "harmonics"
    amplitudes_m = [0.1, 0.02]
    frequencies_hz = [0.105, 0.3]

    [sway_filter]       # Params.sway_filter: paper, kanai_tajimi, clough_penzien, wind,
    kind = "kanai_tajimi"  # linear_filter
    ground_frequency_rad_per_s = 15.6
    ...

    [run]               # what to compute (see RunOptions)
    moments = true
    filter_damping_ratios = [0.05, 0.01, 0.005, 0.001]

The model tables hold ``kind`` and the constructor arguments of the class (the model's
``to_dict()``); a journey's ``legs`` is an array of inline tables (``{kind = "trip", …}``,
``{kind = "dwell", duration_s = 20.0}``), a linear filter's ``a`` an array of rows. A recorded
sway may instead name a CSV file: ``kind = "recorded"``, ``csv = "sway.csv"`` (relative to the
run file), optional ``time_column`` and ``sway_column`` (see ``Recorded.from_csv``).

:func:`load` / :func:`loads` read and validate a file. Every problem (malformed TOML, an unknown
table or key, a wrong type, an out-of-range value) raises :class:`ConfigError`, whose one-line
message names the file, the line and the key. :func:`params_toml` writes a commented file that
:func:`loads` accepts, so ``cablers params > p.toml && cablers run p.toml`` reproduces the defaults.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablers import _core
from cablers._method import check_method
from cablers.api import (
    DEFAULT_DETERMINISTIC_ATOL,
    DEFAULT_DETERMINISTIC_RTOL,
    DEFAULT_MOMENT_RTOL,
    filter_alpha,
)
from cablers.files.params import MODEL_TABLES, load_models, load_params
from cablers.files.toml import (
    MAX_TOML_DEPTH,
    ConfigError,
    TomlFile,
    describe,
    is_int,
    is_real,
    parse_toml,
    read_text,
)
from cablers.limits import (
    MAX_PATHS,
    check_atol,
    check_output_size,
    check_rtol,
    check_threads,
    fmt,
    moment_row_values,
    short,
)
from cablers.params import MODEL_FIELDS, Params

__all__ = [
    "MAX_TOML_DEPTH",
    "MODEL_TABLES",
    "PAPER_FILTER_DAMPING_RATIOS",
    "PAPER_RUN",
    "PARAM_DOCS",
    "RUN_DOCS",
    "ConfigError",
    "RunConfig",
    "RunOptions",
    "load",
    "loads",
    "params_toml",
    "parse_toml",
]

#: The filter damping ratios of the paper's Fig. 2–4.
PAPER_FILTER_DAMPING_RATIOS: tuple[float, ...] = (0.05, 0.01, 0.005, 0.001)


@dataclass(frozen=True, slots=True, kw_only=True)
class RunOptions:
    """What ``cablers run`` computes (the ``[run]`` table). Every field is optional in the file.

    Attributes
    ----------
    deterministic : solve the deterministic response to the harmonic sway (Fig. 2).
    moments : solve the moment equations of the equivalent linearization (Fig. 3, Fig. 4).
    monte_carlo : run a Monte Carlo simulation of the nonlinear SDE and compare it with the
        moment solution for the same ζ_f.
    filter_damping_ratios : the ζ_f of the moment solutions; ``None``: ``params.filter_damping_ratio``.
    output_step_s : output time step [s] of the deterministic and moment solutions.
    rtol, atol : tolerances of the deterministic solve.
    moment_rtol, moment_atol : tolerances of the moment solve; ``moment_atol = None``: the
        solver's default (:data:`~cablers.DEFAULT_MOMENT_ATOL`, scaled per mode for N > 1,
        docs/model §9.9).
    method : the Runge–Kutta pair of the deterministic and moment solves: "RK45" (default),
        "DOP853" or "auto" (DOP853 at rtol ≤ 1e-6), as the solvers' ``method``.
    mc_paths, mc_seed : Monte Carlo sample size and seed.
    mc_step_s : RK4 step of the Monte Carlo [s]; mc_output_step_s: its output step [s] (a multiple).
    mc_filter_damping_ratio : ζ_f of the Monte Carlo; ``None``: ``params.filter_damping_ratio``.
    mc_threads : worker threads; ``None``: all cores.
    tmd_tuning_length_m : length [m] at which the classic TMD tuning is computed and compared with
        the TMD of ``params``; ``None``: the length where ω̃ = Ω₀ (if there is one).
    tmd_mass_ratio : μ of the tuning.
    modal_lengths_m : lengths [m] of the modal table; ``None``: L₀ and the tuning length.
    svg : also write the figures as SVG.
    """

    deterministic: bool = True
    moments: bool = True
    monte_carlo: bool = False
    filter_damping_ratios: tuple[float, ...] | None = None
    output_step_s: float = 0.05
    rtol: float = DEFAULT_DETERMINISTIC_RTOL
    atol: float = DEFAULT_DETERMINISTIC_ATOL
    moment_rtol: float = DEFAULT_MOMENT_RTOL
    moment_atol: float | None = None
    method: str = "RK45"
    mc_paths: int = 2000
    mc_seed: int = 20200101
    mc_step_s: float = 5e-3
    mc_output_step_s: float = 0.5
    mc_filter_damping_ratio: float | None = None
    mc_threads: int | None = None
    tmd_tuning_length_m: float | None = None
    tmd_mass_ratio: float = 0.05
    modal_lengths_m: tuple[float, ...] | None = None
    svg: bool = False

    def zetas(self, params: Params) -> tuple[float, ...]:
        """The ζ_f of the moment solutions."""
        if self.filter_damping_ratios is None:
            return (params.filter_damping_ratio,)
        return self.filter_damping_ratios

    def mc_zeta(self, params: Params) -> float:
        """The ζ_f of the Monte Carlo run."""
        if self.mc_filter_damping_ratio is None:
            return params.filter_damping_ratio
        return self.mc_filter_damping_ratio


#: The run of ``cablers paper`` (with the default ``Params()``): the four ζ_f of the paper, a
#: Monte Carlo check at ζ_f = 0.001 and the TMD tuning at the paper's L = 161 m.
PAPER_RUN = RunOptions(
    monte_carlo=True,
    filter_damping_ratios=PAPER_FILTER_DAMPING_RATIOS,
    mc_filter_damping_ratio=0.001,
    tmd_tuning_length_m=161.0,
    modal_lengths_m=(58.66, 161.0),
)


@dataclass(frozen=True, slots=True)
class RunConfig:
    """A loaded run file: the parameters, the options and where they came from."""

    params: Params
    run: RunOptions
    path: str = "<string>"
    exceedance: Any = None  # the [exceedance] table (cablers.report.exceedance.ExceedanceOptions)

    def to_toml(self) -> str:
        """The run file's text (:func:`params_toml` of ``params`` and ``run``); :func:`loads`
        gives back the same parameters and options."""
        from cablers.report import exceedance

        extra = "" if self.exceedance is None else exceedance.table_toml(self.exceedance)
        return params_toml(self.params, self.run) + extra


#: One comment line per field of :class:`cablers.Params`: symbol, unit and meaning.
PARAM_DOCS: dict[str, str] = {
    "rope_count": "n_r [-]: number of ropes acting together (m = n_r m1, EA = n_r EA1); int >= 1",
    "rope_mass_per_length_kg_per_m": "m1 [kg/m]: mass per unit length of one rope; > 0",
    "rope_axial_stiffness_n": "EA1 [N]: axial stiffness of one rope; >= 0 (0: linear limit)",
    "car_mass_kg": "M [kg]: mass of the car (main mass) at the lower end; > 0",
    "speed_m_per_s": "V [m/s]: transport speed, > 0 downwards (L grows), < 0 upwards",
    "acceleration_m_per_s2": "a [m/s^2]: transport acceleration, L = L0 + V t + a t^2/2; < g",
    "gravity_m_per_s2": "g [m/s^2]: gravitational acceleration",
    "building_height_m": "Z0 [m]: height of the host structure; 0 < L(t) < Z0 for the run",
    "initial_length_m": "L0 [m]: cable length at t = 0",
    "guide_stiffness_n_per_m": "k [N/m]: lateral guide spring at the car; >= 0",
    "sway_frequency_hz": "f0 [Hz]: frequency of the building sway, Omega0 = 2 pi f0; > 0",
    "sway_amplitude_m": "A0 [m]: amplitude of the sway at the top of the building; >= 0",
    "cable_damping_ratio": "zeta_r [-]: structural damping ratio of the cable mode; >= 0",
    "tmd_mass_kg": "m_d [kg]: mass of the tuned mass damper; > 0",
    "tmd_stiffness_n_per_m": "k_d [N/m]: stiffness of the TMD; >= 0 (k_d = c_d = 0: no TMD)",
    "tmd_damping_n_s_per_m": "c_d [N s/m]: damping of the TMD; >= 0",
    "mode": "r [-]: the (first) mode kept; int >= 1",
    "mode_count": "N [-]: number of modes kept, r .. r+N-1; int >= 1 (1: the paper's model)",
    "duration_s": "t_end [s]: end of the run",
    "filter_damping_ratio": "zeta_f [-]: damping ratio of the sway filter (eq. 13); >= 0",
    "noise_intensity_m2_per_s3": "S0 [m^2/s^3]: white-noise intensity of the filter (eq. 13)",
    "formulation": '"consistent" (the moving cable, the physical model, default), "frozen" (L '
    'frozen in the time derivatives) or "paper" (printed equations, reproduce the figures)',
}

#: One comment line per field of :class:`RunOptions`.
RUN_DOCS: dict[str, str] = {
    "deterministic": "solve the deterministic response to the harmonic sway (Fig. 2)",
    "moments": "solve the equivalent-linearization moment equations (Fig. 3 and Fig. 4)",
    "monte_carlo": "Monte Carlo of the nonlinear SDE, compared with the moment solution",
    "filter_damping_ratios": "zeta_f [-] of the moment solutions (default [params ζ_f])",
    "output_step_s": "output time step [s] of the deterministic and moment solutions",
    "rtol": "relative tolerance of the deterministic solve",
    "atol": "absolute tolerance of the deterministic solve",
    "moment_rtol": "relative tolerance of the moment solve",
    "moment_atol": "absolute tolerance of the moment solve",
    "method": 'Runge-Kutta pair of both solves: "RK45", "DOP853" or "auto" (DOP853 at rtol <= 1e-6)',
    "mc_paths": "number of Monte Carlo paths (>= 2)",
    "mc_seed": "seed of the Monte Carlo random streams (>= 0)",
    "mc_step_s": "RK4 step of the Monte Carlo [s]",
    "mc_output_step_s": "output step of the Monte Carlo [s], a multiple of mc_step_s",
    "mc_filter_damping_ratio": "zeta_f [-] of the Monte Carlo (default: params ζ_f)",
    "mc_threads": "Monte Carlo worker threads (default: all cores)",
    "tmd_tuning_length_m": "length L [m] of the classic TMD tuning (default: where ω̃ = Ω0)",
    "tmd_mass_ratio": "mass ratio mu = m_d U(L)^2 / m_r of the TMD tuning",
    "modal_lengths_m": "lengths L [m] of the modal table (default: L0 and the tuning length)",
    "svg": "also write the figures as SVG",
}

_BOOL_RUN = ("deterministic", "moments", "monte_carlo", "svg")


def _real_option(
    ctx: TomlFile,
    key: str,
    value: Any,
    *,
    lo: float | None = None,
    lo_open: bool = True,
    hi: float | None = None,
    hi_open: bool = True,
    entry: bool = False,
) -> float:
    if not is_real(value):
        raise ctx.error("run", key, f"`{key}` must be a number, got {describe(value)}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range
        x = math.inf
    bad = not math.isfinite(x)
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x >= hi if hi_open else x > hi
    if bad:
        rule = []
        if lo is not None:
            rule.append(f"{'>' if lo_open else '≥'} {lo:g}")
        if hi is not None:
            rule.append(f"{'<' if hi_open else '≤'} {hi:g}")
        raise ctx.error(
            "run",
            key,
            (
                f"invalid entry {fmt(value)} of `{key}`"
                if entry
                else f"invalid `{key}` = {fmt(value)}"
            )
            + ": must be finite"
            + (f" and {' and '.join(rule)}" if rule else ""),
        )
    return x


def _int_option(ctx: TomlFile, key: str, value: Any, *, lo: int, hi: int, cap: str = "") -> int:
    if not is_int(value):
        raise ctx.error("run", key, f"`{key}` must be an integer, got {describe(value)}")
    if value < lo:
        raise ctx.error("run", key, f"invalid `{key}` = {fmt(value)}: must be ≥ {lo}")
    if value > hi:
        where = f" ({cap})" if cap else ""
        raise ctx.error("run", key, f"invalid `{key}` = {fmt(value)}: must be ≤ {fmt(hi)}{where}")
    return int(value)


def _checked(ctx: TomlFile, key: str, check: Any, value: Any) -> Any:
    """``check(key, value)`` (a rule of :mod:`cablers.limits`), its error as a ConfigError."""
    if not (is_real(value) or value is None):
        raise ctx.error("run", key, f"`{key}` must be a number, got {describe(value)}")
    try:
        return check(key, value)
    except (ValueError, TypeError) as exc:
        raise ctx.error("run", key, str(exc)) from None


def _list_option(ctx: TomlFile, key: str, value: Any, check: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise ctx.error(
            "run", key, f"`{key}` must be a non-empty array of numbers, got {describe(value)}"
        )
    out = []
    for item in value:
        if not is_real(item):
            raise ctx.error(
                "run", key, f"`{key}` must be an array of numbers, has {describe(item)}"
            )
        out.append(check(float(item)))
    return tuple(out)


def _load_run(ctx: TomlFile, table: dict[str, Any], params: Params) -> RunOptions:
    known = [f.name for f in dataclasses.fields(RunOptions)]
    opts: dict[str, Any] = {}
    z0, t_end = params.building_height_m, params.duration_s
    for key, value in table.items():
        if key not in known:
            raise ctx.unknown("run", key, known)
        if key in _BOOL_RUN:
            if not isinstance(value, bool):
                raise ctx.error("run", key, f"`{key}` must be true or false, got {describe(value)}")
            opts[key] = value
        elif key in ("rtol", "moment_rtol"):
            opts[key] = _checked(ctx, key, check_rtol, value)
        elif key in ("atol", "moment_atol"):
            opts[key] = _checked(ctx, key, check_atol, value)
        elif key == "method":
            if not isinstance(value, str):
                raise ctx.error("run", key, f"`{key}` must be a string, got {describe(value)}")
            try:
                opts[key] = check_method(key, value)
            except ValueError as exc:
                raise ctx.error("run", key, str(exc)) from None
        elif key in ("output_step_s", "mc_step_s", "mc_output_step_s"):
            opts[key] = _real_option(ctx, key, value, lo=0.0, hi=t_end, hi_open=False)
        elif key == "mc_paths":
            opts[key] = _int_option(
                ctx, key, value, lo=2, hi=MAX_PATHS, cap="cablers.limits.MAX_PATHS"
            )
        elif key == "mc_seed":
            opts[key] = _int_option(ctx, key, value, lo=0, hi=2**64 - 1)
        elif key == "mc_threads":
            if not is_int(value):
                raise ctx.error("run", key, f"`{key}` must be an integer, got {describe(value)}")
            opts[key] = _checked(ctx, key, check_threads, value)
        elif key == "mc_filter_damping_ratio":
            opts[key] = _real_option(ctx, key, value, lo=0.0, lo_open=False)
        elif key == "tmd_tuning_length_m":
            opts[key] = _real_option(ctx, key, value, lo=0.0, hi=z0)
        elif key == "tmd_mass_ratio":
            opts[key] = _real_option(ctx, key, value, lo=0.0)
        elif key == "filter_damping_ratios":
            vals = _list_option(
                ctx,
                key,
                value,
                lambda x: _real_option(
                    ctx, "filter_damping_ratios", x, lo=0.0, lo_open=False, entry=True
                ),
            )
            if len(set(vals)) != len(vals):
                raise ctx.error("run", key, f"invalid `{key}` = {short(value)}: values must differ")
            opts[key] = vals
        elif key == "modal_lengths_m":
            opts[key] = _list_option(
                ctx,
                key,
                value,
                lambda x: _real_option(ctx, "modal_lengths_m", x, lo=0.0, hi=z0, entry=True),
            )
        else:  # pragma: no cover - every field is handled above
            raise AssertionError(key)
    run = RunOptions(**opts)
    # cross-checks
    _check_sizes(ctx, table, params, run)
    ratio = run.mc_output_step_s / run.mc_step_s
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        raise ctx.error(
            "run",
            "mc_output_step_s" if "mc_output_step_s" in table else "mc_step_s",
            f"invalid `mc_output_step_s` = {run.mc_output_step_s:g}: must be a multiple of "
            f"`mc_step_s` = {run.mc_step_s:g}",
        )
    stochastic: list[tuple[str, float]] = []
    if run.moments:
        stochastic += [("filter_damping_ratios", z) for z in run.zetas(params)]
    if run.monte_carlo:
        stochastic.append(("mc_filter_damping_ratio", run.mc_zeta(params)))
    for key, z in stochastic:
        try:
            filter_alpha(params.replace(filter_damping_ratio=z))
        except ValueError as exc:
            if key in table:
                raise ctx.error("run", key, f"ζ_f = {z:g}: {exc}") from None
            raise ctx.error("params", "noise_intensity_m2_per_s3", f"ζ_f = {z:g}: {exc}") from None
    return run


def _check_sizes(ctx: TomlFile, table: dict[str, Any], params: Params, run: RunOptions) -> None:
    """The outputs a run file asks for, against the caps of :mod:`cablers.limits` (before any
    solve allocates them)."""
    state = 2 * params.mode_count + 7
    n_t = max(1, round(params.duration_s / run.output_step_s)) + 1
    rows = []
    if run.deterministic:
        rows.append(state)
    if run.moments:
        rows.append(moment_row_values(state))
    for row in rows:
        try:
            check_output_size(
                f"`output_step_s` = {run.output_step_s:g} s: {n_t} output times × {row} values",
                float(n_t) * row,
            )
        except ValueError as exc:
            raise ctx.error("run", "output_step_s", str(exc)) from None
    if run.monte_carlo:
        key = "mc_step_s"
        n_steps = params.duration_s / run.mc_step_s
        if n_steps > _core.MC_MAX_STEPS:
            raise ctx.error(
                "run",
                key,
                f"invalid `{key}` = {run.mc_step_s:g}: gives {n_steps:.3g} steps over "
                f"duration_s; at most {_core.MC_MAX_STEPS} are allowed",
            )
        key = "mc_output_step_s"
        n_mc = math.floor(params.duration_s / run.mc_output_step_s + 1e-9) + 1
        if n_mc > _core.MC_MAX_OUTPUTS:
            raise ctx.error(
                "run",
                key,
                f"invalid `{key}` = {run.mc_output_step_s:g}: gives {n_mc} output times; "
                f"Monte Carlo reports at most {_core.MC_MAX_OUTPUTS}",
            )
        try:
            row = moment_row_values(state)
            check_output_size(
                f"`{key}` = {run.mc_output_step_s:g} s: {n_mc} output times × {row} values",
                float(n_mc) * row,
            )
        except ValueError as exc:
            raise ctx.error("run", key, str(exc)) from None


def loads(text: str, path: str = "<string>") -> RunConfig:
    """Parse and validate the text of a run file (see the module docstring).

    Raises
    ------
    ConfigError : with a one-line message ``path:line: ...`` naming the key.
    """
    data = parse_toml(text, path)
    ctx = TomlFile(text, path)
    tables = ["params", *MODEL_FIELDS, "run", "exceedance"]
    for key, value in data.items():
        if key in tables:
            if not isinstance(value, dict):
                raise ctx.error(
                    key, None, f"`{key}` must be a table [{key}], got {describe(value)}"
                )
        elif isinstance(value, dict):
            raise ctx.error(
                key,
                None,
                f"unknown table [{key}] (expected {', '.join(f'[{t}]' for t in tables)})",
            )
        else:
            raise ctx.unknown("", key, tables)
    params = load_params(ctx, data.get("params", {}), load_models(ctx, data))
    run = _load_run(ctx, data.get("run", {}), params)
    exceedance = None
    if "exceedance" in data:
        from cablers.report import exceedance as exceedance_table

        exceedance = exceedance_table.parse_table(
            data["exceedance"], params, lambda key, msg: ctx.error("exceedance", key, msg)
        )
    return RunConfig(params=params, run=run, path=path, exceedance=exceedance)


def load(path: str | Path) -> RunConfig:
    """Read and validate a run file. Raises :class:`ConfigError` (also for unreadable files,
    FIFOs, devices and files larger than :data:`cablers.limits.MAX_RUN_FILE_BYTES`)."""
    return loads(read_text(path), str(path))


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    """``value`` as TOML; NumPy scalars are written as the plain numbers they hold."""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        x = float(value)
        if not math.isfinite(x):
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return repr(x)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items() if v is not None)
        return "{" + items + "}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _model_toml(name: str, model: Any) -> list[str]:
    """The lines of a [travel], [sway] or [sway_filter] table (its ``to_dict()``)."""
    out = ["", f"# {MODEL_TABLES[name]}", f"[{name}]"]
    for key, value in model.to_dict().items():
        if value is not None:
            out.append(f"{key} = {_toml_value(value)}")
    return out


def params_toml(params: Params | None = None, run: RunOptions | None = None) -> str:
    """A commented TOML run file with every field of ``params`` (default ``Params()``) and the
    run options ``run`` (default: those of ``cablers paper``, without its ζ_f values if
    ``params.sway_filter`` is given). The models of ``params`` are written as the [travel],
    [sway] and [sway_filter] tables. :func:`loads` accepts it and gives back the same ``params``
    and ``run``. Options that are ``None`` are written as comments."""
    params = Params() if params is None else params
    if run is None:
        # The paper's run; its ζ_f values belong to the paper's filter only.
        run = (
            PAPER_RUN
            if params.sway_filter is None
            else dataclasses.replace(
                PAPER_RUN, filter_damping_ratios=None, mc_filter_damping_ratio=None
            )
        )
    out = [
        "# cablers run file (TOML), SI units. Run it with: cablers run THIS_FILE --out DIR",
        "# [params]: the model parameters (cablers.Params); a missing key keeps its default.",
        "# [run]: what to compute; a missing key keeps its default.",
        "",
        "[params]",
    ]
    for f in dataclasses.fields(Params):
        if f.name in MODEL_FIELDS:
            continue
        out.append(f"# {PARAM_DOCS[f.name]}")
        out.append(f"{f.name} = {_toml_value(getattr(params, f.name))}")
    for name in MODEL_FIELDS:
        model = getattr(params, name)
        if model is not None:
            out += _model_toml(name, model)
    out += ["", "[run]"]
    for f in dataclasses.fields(RunOptions):
        out.append(f"# {RUN_DOCS[f.name]}")
        value = getattr(run, f.name)
        if value is None:
            out.append(f"# {f.name} = ...")
        else:
            out.append(f"{f.name} = {_toml_value(value)}")
    return "\n".join(out) + "\n"
