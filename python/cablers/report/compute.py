"""The computations of ``cablers paper`` and ``cablers run``: the solves a run's options ask
for, timed, with a progress bar (docs/model §3–§8)."""

from __future__ import annotations

import itertools
import math
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cablers.api import (
    modal_properties,
    monte_carlo,
    resonance_length,
    solve_deterministic,
    solve_moments,
    tune_tmd,
)
from cablers.config import RunOptions
from cablers.params import Params
from cablers.results import (
    DeterministicSolution,
    FloatArray,
    ModalProperties,
    MomentSolution,
    MonteCarloResult,
    TmdTuning,
)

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
MODAL_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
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
MODAL_CURVE_EXTRA: tuple[tuple[str, str], ...] = (
    ("e0", "e0"),
    ("e1", "e1"),
    ("e2", "e2"),
    ("modal_damping_n_s_per_m", "modal_damping_n_s_per_m"),
)

# the response components: key → (state index, column/json name, unit)
RESPONSE = {"q": (0, "q", "–"), "z_d": (2, "z_d_m", "m"), "u_M": (4, "u_M_m", "m")}
VARIANCE = {"q": (0, "var_q", "–"), "z_d": (2, "var_z_d_m2", "m²"), "v0": (6, "var_v0_m2", "m²")}


def zkey(z: float) -> str:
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


class Progress:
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


def progress_enabled(quiet: bool) -> bool:
    if quiet:
        return False
    try:
        return sys.stdout.isatty() and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def timed(timings: dict[str, float], name: str, progress: Progress) -> Iterator[None]:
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


def n_stages(options: RunOptions, params: Params) -> int:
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
    prog: Progress = progress if progress is not None else Progress(0, False)
    timings: dict[str, float] = {}
    t = output_grid(params, options.output_step_s)
    det = None
    if options.deterministic:
        with timed(timings, "deterministic", prog):
            det = solve_deterministic(
                params, t, rtol=options.rtol, atol=options.atol, method=options.method
            )
    moments: dict[float, MomentSolution] = {}
    if options.moments:
        for z in options.zetas(params):
            with timed(timings, f"moments ζ_f={zkey(z)}", prog):
                moments[z] = solve_moments(
                    params.replace(filter_damping_ratio=z),
                    t,
                    rtol=options.moment_rtol,
                    atol=options.moment_atol,
                    method=options.method,
                )
    mc = mc_moments = None
    mc_zeta = None
    if options.monte_carlo:
        mc_zeta = options.mc_zeta(params)
        with timed(timings, "Monte Carlo", prog):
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
                p_mc,
                mc.t_s,
                rtol=options.moment_rtol,
                atol=options.moment_atol,
                method=options.method,
            )
    with timed(timings, "modal data", prog):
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


def time_at_length(params: Params, length_m: float | None) -> float | None:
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
