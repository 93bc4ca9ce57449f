"""TMD optimisation: k_d, c_d (and optionally m_d under a mass budget) that minimise a peak
measure under the stochastic sway, with SciPy's optimisers in log coordinates from several
starts, compared with the classic tuning of docs/model §5.4 and the paper's printed TMD."""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers.api import filter_alpha, tune_tmd
from cablers.design.execution import Solver, check_chunk_output, check_times, tolerances
from cablers.design.grids import to_float
from cablers.design.measures import (
    DEFAULT_OUTPUT_STEP_S,
    TMD_ALIASES,
    TMD_FIELDS,
    Measure,
    Method,
    make_measure,
)
from cablers.design.optimum import OptimizerRun, TmdOptimum
from cablers.limits import check_threads, fmt, short
from cablers.params import Params
from cablers.results import FloatArray, TmdTuning

__all__ = ["OptimizeSetup", "objective_spec", "optimize_setup", "optimize_tmd", "positive_number"]


@dataclass(frozen=True)
class OptimizeSetup:
    variables: tuple[str, ...]
    lo: FloatArray  # log bounds
    hi: FloatArray
    starts: FloatArray | None  # log start points
    n_starts: int
    measure: Measure
    method: str
    classic: TmdTuning
    classic_params: Params
    printed_params: Params
    bounds: dict[str, tuple[float, float]]


def objective_spec(objective: Any) -> tuple[Any, Any]:
    if isinstance(objective, str):
        return objective, "q"
    if isinstance(objective, Sequence) and len(objective) == 2:
        return objective[0], objective[1]
    raise ValueError(
        f"invalid `objective` = {short(objective)}: must be a quantity or (quantity, component), "
        "e.g. ('peak_std', 'q')"
    )


def positive_number(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.floating | np.integer
    ):
        raise TypeError(f"invalid `{name}` = {fmt(value)}: must be a number")
    x = to_float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"invalid `{name}` = {fmt(value)}: must be finite and > 0")
    return x


def optimize_setup(
    params: Params,
    objective: Any,
    bounds: Mapping[str, Sequence[float]] | None,
    optimize_mass: bool,
    mass_budget_kg: float | None,
    starts: Any,
    n_starts: int,
    method: str,
    classic_length_m: float,
    classic_mass_ratio: float,
) -> OptimizeSetup:
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    quantity, component = objective_spec(objective)
    measure = make_measure("moments", quantity, component, [params.mode_count])
    filter_alpha(params)  # eq. 14
    if method not in ("Nelder-Mead", "Powell", "L-BFGS-B"):
        raise ValueError(
            f"invalid `method` = {short(method)}: must be 'Nelder-Mead', 'Powell' or 'L-BFGS-B'"
        )
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ValueError(f"invalid `n_starts` = {short(n_starts)}: must be an int ≥ 1")
    variables = TMD_FIELDS if optimize_mass else TMD_FIELDS[:2]
    if mass_budget_kg is not None:
        if not optimize_mass:
            raise ValueError("`mass_budget_kg` needs optimize_mass=True")
        mass_budget_kg = positive_number("mass_budget_kg", mass_budget_kg)
    classic = tune_tmd(
        params,
        positive_number("classic_length_m", classic_length_m),
        positive_number("classic_mass_ratio", classic_mass_ratio),
    )
    classic_params = params.replace(
        tmd_mass_kg=classic.mass_kg,
        tmd_stiffness_n_per_m=classic.stiffness_n_per_m,
        tmd_damping_n_s_per_m=classic.damping_n_s_per_m,
    )
    printed = Params.paper()
    printed_params = params.replace(
        tmd_mass_kg=printed.tmd_mass_kg,
        tmd_stiffness_n_per_m=printed.tmd_stiffness_n_per_m,
        tmd_damping_n_s_per_m=printed.tmd_damping_n_s_per_m,
    )
    given: dict[str, tuple[float, float]] = {}
    for key, pair in (bounds or {}).items():
        name = TMD_ALIASES.get(key, key)
        if name not in variables:
            if name == "tmd_mass_kg":
                raise ValueError("a bound on `tmd_mass_kg` needs optimize_mass=True")
            raise ValueError(
                f"invalid bound `{key}`: the variables are {', '.join(variables)} "
                "(or k_d, c_d, m_d)"
            )
        if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
            raise ValueError(f"invalid bound `{key}` = {short(pair)}: must be (low, high)")
        low, high = positive_number(f"{key} low", pair[0]), positive_number(f"{key} high", pair[1])
        if not low < high:
            raise ValueError(f"invalid bound `{key}` = {short(pair)}: must have low < high")
        given[name] = (low, high)
    ref = {
        "tmd_stiffness_n_per_m": classic.stiffness_n_per_m,
        "tmd_damping_n_s_per_m": classic.damping_n_s_per_m,
    }
    box: dict[str, tuple[float, float]] = {}
    for name in variables:
        if name in given:
            box[name] = given[name]
        elif name == "tmd_mass_kg":
            if mass_budget_kg is None:
                raise ValueError(
                    "optimize_mass=True needs `mass_budget_kg` or a bound on `tmd_mass_kg`"
                )
            box[name] = (mass_budget_kg / 10.0, mass_budget_kg)
        else:
            if ref[name] <= 0.0:
                raise ValueError(f"the classic tuning gives {name} = {ref[name]}: give `bounds`")
            box[name] = (ref[name] / 10.0, ref[name] * 10.0)
    if mass_budget_kg is not None and box["tmd_mass_kg"][1] > mass_budget_kg * (1 + 1e-12):
        raise ValueError(
            f"the bound on `tmd_mass_kg` ({box['tmd_mass_kg'][1]:g} kg) exceeds "
            f"`mass_budget_kg` = {mass_budget_kg:g} kg"
        )
    lo = np.log([box[v][0] for v in variables])
    hi = np.log([box[v][1] for v in variables])
    start_arr: FloatArray | None = None
    if starts is not None:
        rows: list[list[float]] = []
        for j, s in enumerate(starts):
            if isinstance(s, Mapping):
                unknown = {str(TMD_ALIASES.get(k, k)) for k in s} - set(variables)
                if unknown:
                    raise ValueError(f"starts[{j}]: unknown variable(s) {sorted(unknown)}")
                named = {TMD_ALIASES.get(k, k): v for k, v in s.items()}
                if set(named) != set(variables):
                    raise ValueError(f"starts[{j}] must give {', '.join(variables)}")
                row = [positive_number(f"starts[{j}].{v}", named[v]) for v in variables]
            else:
                vals = list(s)
                if len(vals) != len(variables):
                    raise ValueError(
                        f"starts[{j}] must have {len(variables)} values ({', '.join(variables)})"
                    )
                row = [positive_number(f"starts[{j}]", v) for v in vals]
            z = np.log(row)
            if np.any(z < lo - 1e-12) or np.any(z > hi + 1e-12):
                raise ValueError(f"starts[{j}] = {row} lies outside the bounds {box}")
            rows.append(list(np.clip(z, lo, hi)))
        if not rows:
            raise ValueError("`starts` must not be empty")
        start_arr = np.asarray(rows, dtype=np.float64)
    return OptimizeSetup(
        variables=variables,
        lo=lo,
        hi=hi,
        starts=start_arr,
        n_starts=n_starts,
        measure=measure,
        method=method,
        classic=classic,
        classic_params=classic_params,
        printed_params=printed_params,
        bounds=box,
    )


class _Evaluator:
    """The objective in log coordinates, evaluated through the batch API, with a cache and a
    record of every evaluation."""

    def __init__(self, base: Params, setup: OptimizeSetup, solver: Solver) -> None:
        self.base = base
        self.variables = setup.variables
        self.low = np.asarray([setup.bounds[v][0] for v in self.variables])
        self.high = np.asarray([setup.bounds[v][1] for v in self.variables])
        self.solver = solver
        self.times = solver.times(base)
        self.cache: dict[bytes, float] = {}
        self.history: list[tuple[int, FloatArray, float]] = []
        self.run = -1
        self.n_solves = 0

    def physical(self, z: FloatArray) -> FloatArray:
        """The variables at log coordinates ``z``, exactly within the bounds."""
        return np.clip(np.exp(z), self.low, self.high)

    def params_at(self, z: FloatArray) -> Params:
        x = self.physical(z)
        return self.base.replace(**{v: float(a) for v, a in zip(self.variables, x, strict=True)})

    def solve(self, items: list[Params]) -> list[float]:
        """The objective of each configuration (inf where its solve failed), in one batch."""
        self.n_solves += len(items)
        values, _ = self.solver.batch(items, self.times)
        return [f if math.isfinite(f) else math.inf for f in values]

    def many(self, zs: Sequence[FloatArray]) -> list[float]:
        keys = [np.asarray(z, dtype=np.float64).tobytes() for z in zs]
        todo = [k for k in dict.fromkeys(keys) if k not in self.cache]
        if todo:
            items = [self.params_at(np.frombuffer(k)) for k in todo]
            for k, f in zip(todo, self.solve(items), strict=True):
                self.cache[k] = f if math.isfinite(f) else math.inf
                self.history.append((self.run, self.physical(np.frombuffer(k)), self.cache[k]))
        return [self.cache[k] for k in keys]

    def one(self, z: FloatArray) -> float:
        return self.many([z])[0]


def _screening_points(lo: FloatArray, hi: FloatArray) -> list[FloatArray]:
    levels = np.array([0.125, 0.375, 0.625, 0.875])
    axes = [a + levels * (b - a) for a, b in zip(lo, hi, strict=True)]
    return [np.asarray(c, dtype=np.float64) for c in itertools.product(*axes)]


def _pick_starts(zs: list[FloatArray], fs: list[float], span: FloatArray, n: int) -> list[int]:
    """The ``n`` best points, skipping points within 10 % of the box of a better one."""
    order = sorted(range(len(zs)), key=lambda i: fs[i])
    chosen: list[int] = []
    for i in order:
        if all(np.max(np.abs(zs[i] - zs[j]) / span) > 0.1 for j in chosen):
            chosen.append(i)
        if len(chosen) == n:
            break
    return chosen


def _local_run(
    ev: _Evaluator,
    z0: FloatArray,
    setup: OptimizeSetup,
    scale: float,
    max_evaluations: int,
    xtol: float,
    ftol: float,
) -> tuple[FloatArray, float, bool, str]:
    from scipy.optimize import minimize

    lo, hi = setup.lo, setup.hi
    bounds = list(zip(lo, hi, strict=True))
    d = len(z0)

    def fun(z: FloatArray) -> float:
        return ev.one(np.clip(np.asarray(z, dtype=np.float64), lo, hi)) / scale

    if setup.method == "Nelder-Mead":
        step = np.minimum(0.15, 0.25 * (hi - lo))
        simplex = [z0.copy()]
        for i in range(d):
            z = z0.copy()
            z[i] = z0[i] + step[i] if z0[i] + step[i] <= hi[i] else z0[i] - step[i]
            simplex.append(z)
        res = minimize(
            fun,
            z0,
            method="Nelder-Mead",
            bounds=bounds,
            options={
                "initial_simplex": np.asarray(simplex),
                "xatol": xtol,
                "fatol": ftol,
                "maxfev": max_evaluations,
            },
        )
    elif setup.method == "Powell":
        res = minimize(
            fun,
            z0,
            method="Powell",
            bounds=bounds,
            options={"xtol": xtol, "ftol": ftol, "maxfev": max_evaluations},
        )
    else:
        h = 1e-4

        def fun_grad(z: FloatArray) -> tuple[float, FloatArray]:
            z = np.clip(np.asarray(z, dtype=np.float64), lo, hi)
            pts = [z]
            steps = np.empty(d)
            for i in range(d):
                steps[i] = h if z[i] + h <= hi[i] else -h
                e = z.copy()
                e[i] += steps[i]
                pts.append(e)
            fs = np.asarray(ev.many(pts)) / scale  # one batch call: parallel in Rust
            return float(fs[0]), (fs[1:] - fs[0]) / steps

        res = minimize(
            fun_grad,
            z0,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": ftol, "maxfun": max_evaluations, "gtol": 1e-8},
        )
    z = np.clip(np.asarray(res.x, dtype=np.float64), lo, hi)
    return z, ev.one(z), bool(res.success), str(res.message)


def optimize_tmd(
    params: Params,
    objective: str | tuple[str, str] = ("peak_std", "q"),
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    optimize_mass: bool = False,
    mass_budget_kg: float | None = None,
    starts: Sequence[Sequence[float] | Mapping[str, float]] | None = None,
    n_starts: int = 3,
    method: Method = "Nelder-Mead",
    classic_length_m: float = 161.0,
    classic_mass_ratio: float = 0.05,
    t_eval_s: ArrayLike | None = None,
    output_step_s: float = DEFAULT_OUTPUT_STEP_S,
    rtol: float | None = None,
    atol: float | ArrayLike | None = None,
    threads: int | None = None,
    max_evaluations: int = 300,
    xtol: float = 1e-3,
    ftol: float = 1e-6,
) -> TmdOptimum:
    """Choose the TMD's k_d and c_d (and optionally m_d) that minimise a peak response under the
    stochastic sway (equivalent linearization, :func:`~cablers.solve_moments`).

    The variables are optimised in log coordinates within ``bounds``. The start points (given, or
    the classic tuning, ``params``' own TMD and a 4ᵈ log-grid over the bounds, evaluated in one
    batch call) are screened and a local SciPy optimisation runs from the ``n_starts`` best distinct
    ones. ``L-BFGS-B`` gets forward-difference gradients evaluated in one batch call each.

    Parameters
    ----------
    params : the model (its TMD fields are the "given" design; m_d is kept unless optimised).
    objective : ``(quantity, component)`` or a quantity (component ``"q"``), as in :func:`sweep`
        for the moments: ``"peak_std"``, ``"peak_abs_mean"`` or ``"peak_mean_square"``.
    bounds : ``{field: (low, high)}`` for ``tmd_stiffness_n_per_m``, ``tmd_damping_n_s_per_m``,
        ``tmd_mass_kg`` (or ``k_d``, ``c_d``, ``m_d``); default: the classic tuning's
        k_d and c_d (1/10 to 10 times), and m_d from ``mass_budget_kg``/10 to ``mass_budget_kg``.
    optimize_mass : also optimise m_d (needs ``mass_budget_kg`` or a bound on m_d).
    mass_budget_kg : the largest admissible m_d [kg].
    starts : explicit start points (sequences in the order k_d, c_d[, m_d], or dicts); then every
        start is run and ``n_starts`` is ignored.
    n_starts : number of local optimisations from the screened points.
    method : ``"Nelder-Mead"`` (default), ``"Powell"`` or ``"L-BFGS-B"``, all with bounds.
    classic_length_m, classic_mass_ratio : the classic tuning of docs/model §5.4 compared with
        (:func:`~cablers.tune_tmd`; the paper's 161 m and μ = 0.05).
    t_eval_s, output_step_s, rtol, atol, threads : as for :func:`sweep`.
    max_evaluations : limit on the evaluations of each local optimisation.
    xtol, ftol : convergence tolerances in log coordinates (≈ relative) and on the objective
        relative to the classic tuning's.

    Returns
    -------
    TmdOptimum with the optimum, its objective, the classic tuning's and the printed TMD's
    objective, the improvement in %, the runs and the history of the evaluations.
    """
    t_start = time.perf_counter()
    setup = optimize_setup(
        params,
        objective,
        bounds,
        optimize_mass,
        mass_budget_kg,
        starts,
        n_starts,
        method,
        classic_length_m,
        classic_mass_ratio,
    )
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int):
        raise TypeError(f"invalid `max_evaluations` = {short(max_evaluations)}: must be an int")
    r, a = tolerances("moments", rtol, atol)
    if not (isinstance(output_step_s, int | float) and 0.0 < output_step_s < math.inf):
        raise ValueError(f"invalid `output_step_s` = {fmt(output_step_s)}: must be > 0")
    solver = Solver(
        setup.measure,
        check_times([params], t_eval_s),
        float(output_step_s),
        r,
        a,
        check_threads("threads", threads),
    )
    check_chunk_output(solver, [params], 4 ** len(setup.variables) + 2, t_eval_s is not None)
    ev = _Evaluator(params, setup, solver)
    # the reference designs, and the screening of the starts: one batch call
    references = [setup.classic_params, setup.printed_params, params]
    lo, hi = setup.lo, setup.hi
    if setup.starts is not None:
        candidates = list(setup.starts)
    else:
        own = [
            np.log([getattr(p, v) for v in setup.variables]) for p in (setup.classic_params, params)
        ]
        candidates = [np.clip(z, lo, hi) for z in own] + _screening_points(lo, hi)
    ref_f = ev.solve(references)
    classic_f, printed_f, given_f = ref_f
    scale = classic_f if math.isfinite(classic_f) and classic_f > 0.0 else 1.0
    cand_f = ev.many(candidates)
    if setup.starts is not None:
        chosen = list(range(len(candidates)))
    else:
        chosen = _pick_starts(candidates, cand_f, np.maximum(hi - lo, 1e-12), setup.n_starts)
    runs: list[OptimizerRun] = []
    best: tuple[float, FloatArray] | None = None
    for k, i in enumerate(chosen):
        ev.run = k
        before = ev.n_solves
        z, f, ok, msg = _local_run(ev, candidates[i], setup, scale, max_evaluations, xtol, ftol)
        runs.append(
            OptimizerRun(
                start=dict(zip(setup.variables, ev.physical(candidates[i]).tolist(), strict=True)),
                optimum=dict(zip(setup.variables, ev.physical(z).tolist(), strict=True)),
                start_objective=cand_f[i],
                objective=f,
                n_evaluations=ev.n_solves - before,
                success=ok,
                message=msg,
            )
        )
        if best is None or f < best[0]:
            best = (f, z)
    assert best is not None
    f_opt, z_opt = best
    at_bounds = []
    for v, z, a_, b_ in zip(setup.variables, z_opt, lo, hi, strict=True):
        if z - a_ < 10 * xtol:
            at_bounds.append(f"{v} (lower)")
        elif b_ - z < 10 * xtol:
            at_bounds.append(f"{v} (upper)")
    hist = ev.history
    return TmdOptimum(
        params=ev.params_at(z_opt),
        variables=setup.variables,
        optimum=dict(zip(setup.variables, ev.physical(z_opt).tolist(), strict=True)),
        objective=f_opt,
        quantity=setup.measure.quantity,
        component=setup.measure.component,
        units=setup.measure.units,
        classic_tuning=setup.classic,
        classic_params=setup.classic_params,
        classic_objective=classic_f,
        printed_objective=printed_f,
        given_objective=given_f,
        improvement_percent=100.0 * (classic_f - f_opt) / classic_f,
        improvement_vs_printed_percent=100.0 * (printed_f - f_opt) / printed_f,
        bounds=setup.bounds,
        at_bounds=tuple(at_bounds),
        runs=tuple(runs),
        history_x=np.asarray([x for _, x, _ in hist], dtype=np.float64).reshape(
            len(hist), len(setup.variables)
        ),
        history_objective=np.asarray([f for _, _, f in hist], dtype=np.float64),
        history_run=np.asarray([k for k, _, _ in hist], dtype=np.int64),
        n_evaluations=ev.n_solves,
        method=setup.method,
        elapsed_s=time.perf_counter() - t_start,
    )
