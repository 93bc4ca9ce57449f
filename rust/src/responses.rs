//! Named linear responses y = h(t)ᵀ Y over the displacement states and their time derivatives
//! ḣ(t) (docs/model §13), written once: `cablers.linear_response` (and through it
//! `cablers.exceedance` and the Monte Carlo crossing counts) reads them from here.
//!
//! The rows are over the displacement components `[q₁ … q_N, z_d, u_M, v₀]` (N + 3 columns);
//! ẏ = Σ_i h_i Ẏ_i + ḣ_i Y_i follows from them with the state's own velocities. The modes are
//! the state's: the roots of eq. 9 at the tension the integrator uses ([`root_tension`]), so
//! U_n depends on t through L(t) and, in the `"paper"` and `"frozen"` formulations, through
//! T_Md = (M + m_d)(g − a(t)):
//!
//! - `q_i`: h = e_{q_i};
//! - `v_bar_M`: v̄_M = Σ U_n(L) q_n, U_n(L) = sin λ_n L;
//! - `car_lateral`: v_M = v̄_M + W_L v₀, W_L = W((Z₀ − L)/Z₀), W(η) = 3η² − 2η³;
//! - `tmd_stroke`: z_d − v_M;
//! - `u_M`: h = e_{u_M};
//! - `rope` at depth x: Σ U_n(x) q_n + (1 + w x − W((Z₀ − x)/Z₀)) v₀, w = (W_L − 1)/L.
//!
//! With z_n = λ_n L: λ̇_n = λ_n′(L) V + (∂λ_n/∂T) Ṫ (implicit differentiation of eq. 9,
//! [`eigenvalue_derivatives`]; Ṫ = −(M + m_d) ȧ), d U_n(L)/dt = cos z_n (λ̇_n L + λ_n V),
//! d U_n(x)/dt = x cos(λ_n x) λ̇_n, Ẇ_L = W′(η)(−V/Z₀), ẇ = Ẇ_L/L − (W_L − 1)V/L².

use crate::error::{CablersError, Result};
use crate::galerkin::{eigenvalue_derivatives, root_tension};
use crate::modes::{check_length, root_near_with_tension};
use crate::params::{Formulation, Params};
use rayon::prelude::*;

/// Times per block of warm-started root searches (the blocks run in parallel; each starts
/// cold, so the result does not depend on the number of threads).
const BLOCK: usize = 512;

/// A named linear response (docs/model §13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// The i-th kept modal coordinate q_{i+1} (0-based).
    Mode(usize),
    /// v̄_M, the car relative to the building at its height \[m\].
    VBarM,
    /// v_M = v̄_M + W_L v₀, the car's absolute lateral displacement \[m\].
    CarLateral,
    /// z_d − v_M, the TMD's travel relative to the car \[m\].
    TmdStroke,
    /// u_M, the car's vertical displacement \[m\].
    UM,
    /// The rope's deflection relative to the shaft wall at `depth_m` below the top \[m\].
    Rope {
        /// Depth x below the top \[m\], 0 < x ≤ L(t).
        depth_m: f64,
    },
}

impl Response {
    /// The response called `name` (`"q1"`…, `"v_bar_M"`, `"car_lateral"`, `"tmd_stroke"`,
    /// `"u_M"`, `"rope"`) for `n_modes` modes; `depth_m` for `"rope"` only.
    pub fn parse(name: &str, depth_m: Option<f64>, n_modes: usize) -> Result<Self> {
        let r = match name {
            "v_bar_M" => Response::VBarM,
            "car_lateral" => Response::CarLateral,
            "tmd_stroke" => Response::TmdStroke,
            "u_M" => Response::UM,
            "rope" => {
                let x = depth_m.ok_or_else(|| {
                    CablersError::invalid("depth_m", "None", "the response 'rope' needs a depth")
                })?;
                if !(x.is_finite() && x > 0.0) {
                    return Err(CablersError::invalid(
                        "depth_m",
                        x,
                        "must be finite and > 0",
                    ));
                }
                return Ok(Response::Rope { depth_m: x });
            }
            _ => match name.strip_prefix('q').and_then(|i| i.parse::<usize>().ok()) {
                Some(i) if i >= 1 && i <= n_modes => Response::Mode(i - 1),
                _ => {
                    return Err(CablersError::invalid(
                        "response",
                        name,
                        format!(
                            "must be q1…q{n_modes}, v_bar_M, car_lateral, tmd_stroke, u_M or rope"
                        ),
                    ))
                }
            },
        };
        if depth_m.is_some() {
            return Err(CablersError::invalid(
                "depth_m",
                depth_m.unwrap_or(f64::NAN),
                format!("applies only to the response 'rope', not {name:?}"),
            ));
        }
        Ok(r)
    }

    /// The columns of `[q₁ … q_N, z_d, u_M, v₀]` the response uses (its other entries are 0).
    pub fn columns(&self, n_modes: usize) -> Vec<usize> {
        let (z_d, u_m, v0) = (n_modes, n_modes + 1, n_modes + 2);
        let modes = 0..n_modes;
        match *self {
            Response::Mode(i) => vec![i],
            Response::UM => vec![u_m],
            Response::VBarM => modes.collect(),
            Response::CarLateral | Response::Rope { .. } => modes.chain([v0]).collect(),
            Response::TmdStroke => modes.chain([z_d, v0]).collect(),
        }
    }

    /// Whether h depends on the modes (and so on L(t)).
    fn modal(&self) -> bool {
        !matches!(self, Response::Mode(_) | Response::UM)
    }
}

/// h(t) and ḣ(t) of a response over `[q₁ … q_N, z_d, u_M, v₀]` at each time, row-major
/// (n_t × (N + 3)).
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseRows {
    /// N + 3.
    pub width: usize,
    /// h(t_k).
    pub h: Vec<f64>,
    /// ḣ(t_k) [1/s per unit of h].
    pub h_dot: Vec<f64>,
}

/// W(η) = 3η² − 2η³ (docs/model §2).
#[inline]
fn bending(eta: f64) -> f64 {
    eta * eta * (3.0 - 2.0 * eta)
}

/// The rows of `response` at the times `t_s` \[s\] (docs/model §13). Every L(t) must lie in
/// (0, Z₀), and for `"rope"` the depth in (0, L(t)].
pub fn response_rows(p: &Params, response: Response, t_s: &[f64]) -> Result<ResponseRows> {
    let n = p.mode_count;
    let width = n + 3;
    if let Response::Mode(i) = response {
        if i >= n {
            return Err(CablersError::invalid("response", i + 1, "no such mode"));
        }
    }
    let blocks: Vec<(Vec<f64>, Vec<f64>)> = t_s
        .par_chunks(BLOCK)
        .map(|times| rows_block(p, response, times))
        .collect::<Result<_>>()?;
    let mut h = Vec::with_capacity(t_s.len() * width);
    let mut h_dot = Vec::with_capacity(t_s.len() * width);
    for (a, b) in blocks {
        h.extend_from_slice(&a);
        h_dot.extend_from_slice(&b);
    }
    Ok(ResponseRows { width, h, h_dot })
}

fn rows_block(p: &Params, response: Response, times: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
    let n = p.mode_count;
    let width = n + 3;
    let (z_d, u_m, v0) = (n, n + 1, n + 2);
    let mut h = vec![0.0; times.len() * width];
    let mut hd = vec![0.0; times.len() * width];
    let travel = p.travel_profile();
    let z0 = p.building_height_m;
    let k = p.guide_stiffness_n_per_m;
    let beta = p.car_mass_kg / p.mass_per_length_kg_per_m();
    let suspended = p.car_mass_kg + p.tmd_mass_kg;
    let tension_moves = p.formulation != Formulation::Consistent;
    // The last roots z = λL of each mode (warm starts along the block).
    let mut guess: Vec<Option<f64>> = vec![None; n];
    for (j, &t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(CablersError::invalid("t_s", t, "must be finite"));
        }
        let row = &mut h[j * width..(j + 1) * width];
        let drow = &mut hd[j * width..(j + 1) * width];
        match response {
            Response::Mode(i) => {
                row[i] = 1.0;
                continue;
            }
            Response::UM => {
                row[u_m] = 1.0;
                continue;
            }
            _ => {}
        }
        debug_assert!(response.modal());
        let kin = travel.at(t);
        let (l, v) = (kin.length_m, kin.speed_m_per_s);
        check_length(p, l)?;
        if let Response::Rope { depth_m } = response {
            if depth_m > l {
                return Err(CablersError::invalid(
                    "depth_m",
                    depth_m,
                    format!("must lie in (0, L(t)], but L({t}) = {l} m"),
                ));
            }
        }
        let tension = root_tension(p, kin);
        // Ṫ = −(M + m_d) ȧ where the tension follows a(t).
        let tension_rate = if tension_moves {
            -suspended * travel.jerk_m_per_s3(t)
        } else {
            0.0
        };
        let w_l = bending((z0 - l) / z0);
        let eta = (z0 - l) / z0;
        let dw_l = 6.0 * eta * (1.0 - eta) * (-v / z0);
        let sign = if response == Response::TmdStroke {
            -1.0
        } else {
            1.0
        };
        for i in 0..n {
            let root = root_near_with_tension(p, l, p.mode + i, guess[i], tension)?;
            let (lam, s, c) = (root.eigenvalue_per_m, root.sin_z, root.cos_z);
            guess[i] = Some(lam * l);
            let (d_lam_d_l, _) = eigenvalue_derivatives(lam, l, s, c, k, beta, tension);
            // ∂λ/∂T = −F_T/F_λ, F = (k − βTλ²) sin λL + Tλ cos λL.
            let d_lam_d_t = if tension_rate != 0.0 {
                let amp = k - beta * tension * lam * lam;
                let f_lam = -2.0 * beta * tension * lam * s + amp * l * c + tension * c
                    - tension * lam * l * s;
                let f_t = -beta * lam * lam * s + lam * c;
                -f_t / f_lam
            } else {
                0.0
            };
            let lam_dot = d_lam_d_l * v + d_lam_d_t * tension_rate;
            if let Response::Rope { depth_m: x } = response {
                let (sx, cx) = (lam * x).sin_cos();
                row[i] = sx;
                drow[i] = x * cx * lam_dot;
            } else {
                row[i] = sign * s;
                drow[i] = sign * c * (lam_dot * l + lam * v);
            }
        }
        match response {
            Response::CarLateral | Response::TmdStroke => {
                row[v0] = sign * w_l;
                drow[v0] = sign * dw_l;
                if response == Response::TmdStroke {
                    row[z_d] = 1.0;
                }
            }
            Response::Rope { depth_m: x } => {
                let w = (w_l - 1.0) / l;
                let dw = dw_l / l - (w_l - 1.0) * v / (l * l);
                row[v0] = 1.0 + w * x - bending((z0 - x) / z0);
                drow[v0] = dw * x;
            }
            _ => {}
        }
    }
    Ok((h, hd))
}

/// The rows h(t_k) of several responses over the mechanical states and the sway v₀,
/// `[q₁ … q_N, q̇₁ … q̇_N, z_d, ż_d, u_M, u̇_M, v₀]` (2N + 5 columns, the velocities 0), at the
/// Monte Carlo steps t_k = k `step_s`, k = 0..=`n_steps` (row-major, (n_steps + 1) × (2N + 5)
/// each): what the crossing counts need (docs/model §13), h only.
///
/// The mode roots are solved once per time for all the responses (not once per response), in
/// the blocks of [`response_rows`] with the same warm starts, so every value is bitwise that of
/// [`response_rows`]'s `h`.
pub fn step_rows(
    p: &Params,
    responses: &[Response],
    n_steps: usize,
    step_s: f64,
) -> Result<Vec<Vec<f64>>> {
    let n = p.mode_count;
    for r in responses {
        if let Response::Mode(i) = *r {
            if i >= n {
                return Err(CablersError::invalid("response", i + 1, "no such mode"));
            }
        }
    }
    let width = 2 * n + 5;
    let n_t = n_steps + 1;
    let bytes = 8.0 * (responses.len() * width) as f64 * n_t as f64;
    if bytes > crate::crossings::MAX_ROW_BYTES as f64 {
        return Err(CablersError::invalid(
            "crossings",
            format!("{bytes:.3e} bytes of rows"),
            format!(
                "at most {:e} bytes are allowed (use a larger step_s)",
                crate::crossings::MAX_ROW_BYTES
            ),
        ));
    }
    let blocks: Vec<Vec<Vec<f64>>> = (0..n_t.div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let steps = b * BLOCK..((b + 1) * BLOCK).min(n_t);
            step_rows_block(p, responses, steps, step_s)
        })
        .collect::<Result<_>>()?;
    let mut out: Vec<Vec<f64>> = responses
        .iter()
        .map(|_| Vec::with_capacity(n_t * width))
        .collect();
    for block in blocks {
        for (o, rows) in out.iter_mut().zip(block) {
            o.extend_from_slice(&rows);
        }
    }
    Ok(out)
}

/// [`step_rows`] on the steps `steps`: the h part of [`rows_block`] for every response, its
/// roots (the same warm starts) shared.
fn step_rows_block(
    p: &Params,
    responses: &[Response],
    steps: std::ops::Range<usize>,
    step_s: f64,
) -> Result<Vec<Vec<f64>>> {
    let n = p.mode_count;
    let width = 2 * n + 5;
    let (z_d, v0) = (2 * n, 2 * n + 4);
    let u_m = 2 * n + 2;
    let mut out: Vec<Vec<f64>> = responses
        .iter()
        .map(|_| vec![0.0; steps.len() * width])
        .collect();
    let modal = responses.iter().any(Response::modal);
    let travel = p.travel_profile();
    let z0 = p.building_height_m;
    let mut guess: Vec<Option<f64>> = vec![None; n];
    // (λ_n, sin λ_n L) of each mode at the current time.
    let mut roots = vec![(0.0, 0.0); n];
    for (j, k) in steps.enumerate() {
        let t = k as f64 * step_s;
        let (mut l, mut w_l) = (f64::NAN, f64::NAN);
        if modal {
            let kin = travel.at(t);
            l = kin.length_m;
            check_length(p, l)?;
            for r in responses {
                if let Response::Rope { depth_m } = *r {
                    if depth_m > l {
                        return Err(CablersError::invalid(
                            "depth_m",
                            depth_m,
                            format!("must lie in (0, L(t)], but L({t}) = {l} m"),
                        ));
                    }
                }
            }
            let tension = root_tension(p, kin);
            w_l = bending((z0 - l) / z0);
            for i in 0..n {
                let root = root_near_with_tension(p, l, p.mode + i, guess[i], tension)?;
                let lam = root.eigenvalue_per_m;
                guess[i] = Some(lam * l);
                roots[i] = (lam, root.sin_z);
            }
        }
        for (r, rows) in responses.iter().zip(out.iter_mut()) {
            let row = &mut rows[j * width..(j + 1) * width];
            match *r {
                Response::Mode(i) => row[i] = 1.0,
                Response::UM => row[u_m] = 1.0,
                Response::VBarM | Response::CarLateral => {
                    for i in 0..n {
                        row[i] = roots[i].1;
                    }
                    if *r == Response::CarLateral {
                        row[v0] = w_l;
                    }
                }
                Response::TmdStroke => {
                    for i in 0..n {
                        row[i] = -roots[i].1;
                    }
                    row[v0] = -w_l;
                    row[z_d] = 1.0;
                }
                Response::Rope { depth_m: x } => {
                    for i in 0..n {
                        row[i] = (roots[i].0 * x).sin();
                    }
                    let w = (w_l - 1.0) / l;
                    row[v0] = 1.0 + w * x - bending((z0 - x) / z0);
                }
            }
        }
    }
    Ok(out)
}

/// dλ_n/dL [1/m²] at length L \[m\] for the tension T_Md = (M + m_d)(g − a) of the scalar
/// fields (the roots of [`crate::modes::eigenvalue`]), by implicit differentiation of eq. 9
/// ([`eigenvalue_derivatives`]).
pub fn eigenvalue_derivative(p: &Params, length_m: f64, n: usize) -> Result<f64> {
    let tension = p.bottom_tension_n();
    let root = root_near_with_tension(p, length_m, n, None, tension)?;
    let beta = p.car_mass_kg / p.mass_per_length_kg_per_m();
    let (d1, _) = eigenvalue_derivatives(
        root.eigenvalue_per_m,
        length_m,
        root.sin_z,
        root.cos_z,
        p.guide_stiffness_n_per_m,
        beta,
        tension,
    );
    Ok(d1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::travel::Travel;

    fn rows(p: &Params, r: Response, t: &[f64]) -> ResponseRows {
        response_rows(p, r, t).unwrap()
    }

    /// ḣ against central differences of h, for the constant-acceleration trip and a piecewise
    /// cubic travel (nonzero jerk: the tension moves in the "paper" formulation).
    #[test]
    fn h_dot_is_the_derivative_of_h() {
        let cubic = Travel::new(
            vec![0.0, 30.0],
            vec![[60.0, 2.0, 0.0, 1e-3], [147.0, 4.7, 0.09, -1e-3]],
        )
        .unwrap();
        let base = Params {
            mode_count: 3,
            ..Params::paper()
        };
        for formulation in [Formulation::Paper, Formulation::Consistent] {
            for travel in [None, Some(cubic.clone())] {
                let p = Params {
                    formulation,
                    travel: travel.clone(),
                    ..base.clone()
                };
                for r in [
                    Response::VBarM,
                    Response::CarLateral,
                    Response::TmdStroke,
                    Response::Rope { depth_m: 30.0 },
                ] {
                    let t = [3.0, 20.0, 45.0];
                    let eps = 1e-4;
                    let mid = rows(&p, r, &t);
                    let plus = rows(&p, r, &t.map(|x| x + eps));
                    let minus = rows(&p, r, &t.map(|x| x - eps));
                    let scale = mid.h_dot.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
                    assert!(scale > 0.0);
                    for i in 0..mid.h.len() {
                        let fd = (plus.h[i] - minus.h[i]) / (2.0 * eps);
                        assert!(
                            (fd - mid.h_dot[i]).abs() <= 1e-6 * mid.h_dot[i].abs() + 1e-8 * scale,
                            "{formulation:?} {r:?} {i}: {fd} vs {}",
                            mid.h_dot[i]
                        );
                    }
                }
            }
        }
    }

    /// The shared-root step rows are bitwise the h of `response_rows` (each response solved on
    /// its own), placed over the mechanical states: more than one block of times, N = 1 and 3,
    /// a tension that moves with a(t) and one that does not, and a travel profile.
    #[test]
    fn step_rows_are_bitwise_the_response_rows() {
        let cubic = Travel::new(
            vec![0.0, 30.0],
            vec![[60.0, 2.0, 0.0, 1e-3], [147.0, 4.7, 0.09, -1e-3]],
        )
        .unwrap();
        for n in [1, 3] {
            for formulation in [Formulation::Paper, Formulation::Consistent] {
                for travel in [None, Some(cubic.clone())] {
                    let p = Params {
                        mode_count: n,
                        formulation,
                        travel: travel.clone(),
                        ..Params::paper()
                    };
                    let mut list = vec![
                        Response::TmdStroke,
                        Response::VBarM,
                        Response::Mode(n - 1),
                        Response::CarLateral,
                        Response::UM,
                        Response::Rope { depth_m: 50.0 },
                    ];
                    let (n_steps, h) = (1100, 0.04);
                    let all = step_rows(&p, &list, n_steps, h).unwrap();
                    // Alone, and with the non-modal responses only.
                    list.truncate(1);
                    assert_eq!(step_rows(&p, &list, n_steps, h).unwrap()[0], all[0]);
                    let fixed = step_rows(&p, &[Response::UM], n_steps, h).unwrap();
                    assert_eq!(fixed[0], all[4]);
                    let t: Vec<f64> = (0..=n_steps).map(|k| k as f64 * h).collect();
                    let l = crate::layout::Layout::deterministic(n);
                    let width = 2 * n + 5;
                    for (r, got) in [
                        Response::TmdStroke,
                        Response::VBarM,
                        Response::Mode(n - 1),
                        Response::CarLateral,
                        Response::UM,
                        Response::Rope { depth_m: 50.0 },
                    ]
                    .into_iter()
                    .zip(&all)
                    {
                        let want = rows(&p, r, &t);
                        assert_eq!(got.len(), t.len() * width);
                        for (k, row) in want.h.chunks_exact(n + 3).enumerate() {
                            let mut mech = vec![0.0; width];
                            for i in 0..n {
                                mech[l.q(i)] = row[i];
                            }
                            mech[l.z_d()] = row[n];
                            mech[l.u_m()] = row[n + 1];
                            mech[l.mechanical_dim()] = row[n + 2];
                            let g = &got[k * width..(k + 1) * width];
                            // Bitwise (the sign of zero too).
                            let bits =
                                |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                            assert_eq!(
                                bits(g),
                                bits(&mech),
                                "N = {n} {formulation:?} {r:?} step {k}"
                            );
                        }
                    }
                }
            }
        }
        let p = Params::paper();
        assert!(step_rows(&p, &[Response::Rope { depth_m: 70.0 }], 10, 4.0).is_err());
        assert!(step_rows(&p, &[Response::Mode(1)], 10, 1.0).is_err());
    }

    #[test]
    fn rows_are_the_mode_shapes_and_bad_input_is_an_error() {
        let p = Params {
            mode_count: 2,
            ..Params::paper()
        };
        let t = [0.0, 40.0];
        let car = rows(&p, Response::CarLateral, &t);
        let stroke = rows(&p, Response::TmdStroke, &t);
        for (j, &tj) in t.iter().enumerate() {
            let l = p.travel_profile().at(tj).length_m;
            for i in 0..2 {
                let lam = crate::modes::eigenvalue(&p, l, i + 1).unwrap();
                assert!((car.h[j * 5 + i] - (lam * l).sin()).abs() < 1e-14);
            }
            assert_eq!(car.h[j * 5 + 4], crate::modes::bending_at_car(&p, l));
            assert_eq!(stroke.h[j * 5 + 2], 1.0);
            assert_eq!(stroke.h[j * 5], -car.h[j * 5]);
        }
        assert_eq!(rows(&p, Response::Mode(1), &t).h[1], 1.0);
        assert_eq!(rows(&p, Response::UM, &t).h[3], 1.0);
        assert_eq!(Response::parse("q2", None, 2).unwrap(), Response::Mode(1));
        assert!(Response::parse("q3", None, 2).is_err());
        assert!(Response::parse("rope", None, 2).is_err());
        assert!(Response::parse("rope", Some(-1.0), 2).is_err());
        assert!(Response::parse("v_bar_M", Some(1.0), 2).is_err());
        assert!(response_rows(&p, Response::Rope { depth_m: 70.0 }, &t).is_err());
        assert!(response_rows(&p, Response::VBarM, &[f64::NAN]).is_err());
        assert_eq!(Response::TmdStroke.columns(2), vec![0, 1, 2, 4]);
    }
}
