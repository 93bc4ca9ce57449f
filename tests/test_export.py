"""Export of results to pandas and xarray, with units."""

from __future__ import annotations

import numpy as np
import pytest

import cablers

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")


def _results() -> list[object]:
    p = cablers.Params.paper(duration_s=4.0)
    t = np.linspace(0, 4, 9)
    return [
        cablers.solve_deterministic(p, t_eval_s=t),
        cablers.solve_moments(p, t_eval_s=t),
        cablers.monte_carlo(p, 16, 1, t_eval_s=np.arange(0, 4.01, 0.5)),
        cablers.solve_deterministic(p.replace(mode_count=2), t_eval_s=t),
    ]


def test_to_dataframe_columns_and_units() -> None:
    det, mom, mc, det2 = _results()
    df = det.to_dataframe()  # type: ignore[attr-defined]
    assert list(df.columns[:6]) == ["q", "q_dot", "z_d", "z_d_dot", "u_M", "u_M_dot"]
    assert df.index.name == "t_s" and len(df) == 9
    np.testing.assert_array_equal(df["u_M"].to_numpy(), det.u_M)  # type: ignore[attr-defined]
    assert df.attrs["units"]["z_d"] == "m" and df.attrs["units"]["t_s"] == "s"
    assert df.attrs["units"]["v_bar_M"] == "m"
    dfm = mom.to_dataframe()  # type: ignore[attr-defined]
    assert "mean_q" in dfm and "std_v0" in dfm and dfm.attrs["units"]["std_X"] == "m/s^2"
    dfc = mc.to_dataframe()  # type: ignore[attr-defined]
    assert "mean_stderr_q" in dfc
    df2 = det2.to_dataframe()  # type: ignore[attr-defined]
    assert "q2" in df2 and df2.attrs["units"]["q2_dot"] == "1/s"


def test_to_xarray_variables_and_units() -> None:
    det, mom, mc, _ = _results()
    ds = det.to_xarray()  # type: ignore[attr-defined]
    assert ds["z_d"].attrs["units"] == "m" and ds["t_s"].attrs["units"] == "s"
    np.testing.assert_array_equal(ds["q"].values, det.q)  # type: ignore[attr-defined]
    dsm = mom.to_xarray()  # type: ignore[attr-defined]
    assert dsm["mean_u_M"].dims == ("t_s",)
    assert mc.to_xarray()["std_v0"].attrs["units"] == "m"  # type: ignore[attr-defined]
