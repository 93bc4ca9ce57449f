"""numbalsoda peers: its ``dop853`` and ``lsoda`` with numba ``cfunc`` right-hand sides.

The cfuncs wrap the same kernels as the numba port (:mod:`model`). numbalsoda passes one
float64 ``data`` array to the right-hand side; it carries the parameter vector, then the
warm-start root and the scratch of the kernels (so nothing allocates per call):
``[params (20) | guess (1) | coefficients (14) | Σ (81) | B (81)]``.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np
from model import N_COEF, N_PARAMS, N_STOCH, det_rhs, moment_rhs

_G0 = N_PARAMS
_C0 = _G0 + 1
_S0 = _C0 + N_COEF
_B0 = _S0 + N_STOCH * N_STOCH
N_DATA = _B0 + N_STOCH * N_STOCH

_SIG = nb.types.void(
    nb.types.double,
    nb.types.CPointer(nb.types.double),
    nb.types.CPointer(nb.types.double),
    nb.types.CPointer(nb.types.double),
)


def data_vector(pvec: np.ndarray) -> np.ndarray:
    """The ``data`` array of the cfuncs for the parameter vector ``pvec``."""
    data = np.zeros(N_DATA)
    data[:N_PARAMS] = pvec
    return data


@nb.cfunc(_SIG, cache=True)
def _det_cfunc(t, u, du, d):  # type: ignore[no-untyped-def]
    y = nb.carray(u, 6)
    dy = nb.carray(du, 6)
    data = nb.carray(d, N_DATA)
    det_rhs(
        t,
        y,
        dy,
        data[:N_PARAMS],
        data[_G0:_C0],
        data[_C0:_S0],
        data[_S0:_B0].reshape((N_STOCH, N_STOCH)),
        data[_B0:].reshape((N_STOCH, N_STOCH)),
    )


@nb.cfunc(_SIG, cache=True)
def _mom_cfunc(t, u, du, d):  # type: ignore[no-untyped-def]
    y = nb.carray(u, 54)
    dy = nb.carray(du, 54)
    data = nb.carray(d, N_DATA)
    moment_rhs(
        t,
        y,
        dy,
        data[:N_PARAMS],
        data[_G0:_C0],
        data[_C0:_S0],
        data[_S0:_B0].reshape((N_STOCH, N_STOCH)),
        data[_B0:].reshape((N_STOCH, N_STOCH)),
    )


DET_ADDRESS = _det_cfunc.address
MOM_ADDRESS = _mom_cfunc.address


def solve(
    method: str,
    kind: str,
    pvec: np.ndarray,
    y0: np.ndarray,
    t_eval: np.ndarray,
    rtol: float,
    atol: float,
) -> np.ndarray:
    """States at ``t_eval`` (from y0 at t_eval[0]) by numbalsoda's ``method`` ("dop853"/"lsoda")."""
    import numbalsoda

    fn: Any = numbalsoda.dop853 if method == "dop853" else numbalsoda.lsoda
    address = DET_ADDRESS if kind == "deterministic" else MOM_ADDRESS
    data = data_vector(pvec)
    kwargs: dict[str, Any] = {"data": data, "rtol": rtol, "atol": atol}
    if method == "lsoda":
        kwargs["mxstep"] = 1_000_000
    usol, success = fn(address, y0, t_eval, **kwargs)
    if not success:
        raise RuntimeError(f"numbalsoda {method} failed on the {kind} solve")
    return np.asarray(usol)
