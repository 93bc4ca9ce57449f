"""numba ``prange`` batches of the numba-port solves (issue 19's batch peers).

Each configuration is one :func:`dopri5.solve` call with its own parameter vector; the
configurations are shared among the threads by a ``prange`` over them.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from dopri5 import solve
from model import det_rhs, moment_rhs


@nb.njit(parallel=True)
def det_batch(pmat, y0, rtol, atol, t_eval):  # type: ignore[no-untyped-def]
    """Deterministic solves for the parameter vectors ``pmat`` (n, 20): states (n, len(t), 6)."""
    n = pmat.shape[0]
    out = np.empty((n, t_eval.size, y0.size))
    for i in nb.prange(n):
        ys, _ = solve(det_rhs, pmat[i], y0, t_eval[0], t_eval[-1], rtol, atol, t_eval)
        out[i] = ys
    return out


@nb.njit(parallel=True)
def mom_batch(pmat, y0, rtol, atol, t_eval):  # type: ignore[no-untyped-def]
    """Moment solves for the parameter vectors ``pmat`` (n, 20): states (n, len(t), 54)."""
    n = pmat.shape[0]
    out = np.empty((n, t_eval.size, y0.size))
    for i in nb.prange(n):
        ys, _ = solve(moment_rhs, pmat[i], y0, t_eval[0], t_eval[-1], rtol, atol, t_eval)
        out[i] = ys
    return out
