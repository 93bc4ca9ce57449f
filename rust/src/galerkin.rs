//! The N kept modes at one length with every Galerkin integral (docs/model §3, §9.2–§9.4), in
//! flat row-major arrays that are updated in place (no allocation on the hot path).
//!
//! Matrices are indexed [r, n] = `r * N + n`: row r = test function, column n = trial function.
//! Diagonal entries are the single-mode closed forms of §3 ([`modal_closed_forms`]), so that
//! N = 1 is the single-mode model to the last bit; off-diagonal entries use the r ≠ n forms of
//! §9.3 with sin and cos of (λ_r ± λ_n)L from the roots' own sines and cosines (no further
//! trigonometric calls).

// Index loops over small matrices read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use crate::error::Result;
use crate::modes::{modal_closed_forms, root_near_with_tension, sinc, ModalProperties, Root};
use crate::params::{Formulation, Params};
use crate::travel::Kinematics;

/// The modes `first_mode .. first_mode + N − 1` at one length (docs/model §9.3).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModeSet {
    /// Number of modes N.
    pub n: usize,
    /// The kinematics these values were computed for.
    pub kinematics: Kinematics,
    /// The roots λ_n with sin and cos of λ_n L.
    pub roots: Vec<Root>,
    /// Mode numbers.
    pub modes: Vec<usize>,
    /// The single-mode closed forms of each mode (docs/model §3): λ_n, U_n(L), U_n′(L), I₁, I₂,
    /// m_n, ω_n, k_n, ω̃_n, c̃_n, (e⁰_n, e¹_n, e²_n) and s_n of the formulation, mode i at index i
    /// (one record per mode, written in one store).
    pub modal: Vec<ModalProperties>,
    /// S_rn = ∫U_r U_n \[m\].
    pub s: Vec<f64>,
    /// κ_rn = ∫U_r′ U_n′ [1/m].
    pub kappa: Vec<f64>,
    /// W_rn = ∫U_n′ U_r [–].
    pub w: Vec<f64>,
    /// X_rn = ∫x U_r U_n \[m²\].
    pub x: Vec<f64>,
    /// H_rn = ∫x U_n″ U_r [–].
    pub h: Vec<f64>,
    /// Γ_rn = ∫U_n″ U_r [1/m].
    pub gamma: Vec<f64>,
    /// J_rn = W_rn + H_rn − L Γ_rn [–].
    pub j: Vec<f64>,
    /// C_rn = Γ_rn − U_n′(L) U_r(L) [1/m] (= −κ_rn).
    pub c: Vec<f64>,
    /// K_rn = m[g W_rn + (g − a)(H_rn − L Γ_rn)] [N/m].
    pub geometric_stiffness: Vec<f64>,
    /// W_L [–].
    pub bending_at_car: f64,
    /// w = (W_L − 1)/L [1/m].
    pub w_per_m: f64,
    /// The modes' derivatives along L (docs/model §10.2), formulation `"consistent"` only.
    pub moving: Moving,
}

/// Derivatives of the modes of the car at rest with respect to L and their integrals
/// (docs/model §10.2; ′ = d/dL, Y_n = ∂U_n/∂L = λ_n′ x cos λ_n x,
/// Z_n = ∂²U_n/∂L² = λ_n″ x cos λ_n x − λ_n′² x² sin λ_n x).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Moving {
    /// λ_n′ [1/m²], by implicit differentiation of eq. 9.
    pub d_eigenvalues: Vec<f64>,
    /// λ_n″ [1/m³].
    pub dd_eigenvalues: Vec<f64>,
    /// a_n′ = d U_n(L)/dL = cos(λ_nL)(λ_n′L + λ_n) [1/m].
    pub d_end_values: Vec<f64>,
    /// a_n″ [1/m²].
    pub dd_end_values: Vec<f64>,
    /// A_rn = ∫U_r Y_n [–], row-major.
    pub a: Vec<f64>,
    /// B_rn = ∫U_r Z_n [1/m], row-major.
    pub b: Vec<f64>,
    /// D_rn = ∫U_r ∂_xY_n [1/m], row-major.
    pub d: Vec<f64>,
    /// W_L′ [1/m], W_L″ [1/m²].
    pub d_bending: f64,
    /// W_L″ [1/m²].
    pub dd_bending: f64,
    /// w′ [1/m²].
    pub dw: f64,
    /// w″ [1/m³].
    pub ddw: f64,
}

/// ∫₀ᴸ cos(cx) dx = sin(cL)/c, given sin(cL) (the limit L at c = 0).
#[inline]
fn f_c(c: f64, l: f64, sin_cl: f64) -> f64 {
    if (c * l).abs() < 1e-4 {
        l * sinc(c * l)
    } else {
        sin_cl / c
    }
}

/// ∫₀ᴸ sin(cx) dx = (1 − cos cL)/c, given sin and cos of cL (no cancellation near c = 0).
#[inline]
fn f_s(c: f64, l: f64, sin_cl: f64, cos_cl: f64) -> f64 {
    let cl = c * l;
    if cl.abs() < 1e-4 {
        let s = sinc(0.5 * cl);
        0.5 * c * l * l * s * s
    } else {
        // 1 − cos x = sin²x / (1 + cos x) where cos x > 0, else 1 − cos x directly.
        let one_minus_cos = if cos_cl > 0.0 {
            sin_cl * sin_cl / (1.0 + cos_cl)
        } else {
            1.0 - cos_cl
        };
        one_minus_cos / c
    }
}

/// ∫₀ᴸ x cos(cx) dx = L sin(cL)/c + (cos cL − 1)/c², given sin and cos of cL.
#[inline]
fn f_xc(c: f64, l: f64, sin_cl: f64, cos_cl: f64) -> f64 {
    let cl = c * l;
    if cl.abs() < 1e-4 {
        let s = sinc(0.5 * cl);
        l * l * (sinc(cl) - 0.5 * s * s)
    } else {
        l * sin_cl / c - f_s(c, l, sin_cl, cos_cl) / c
    }
}

/// ∫₀ᴸ x sin(cx) dx = sin(cL)/c² − L cos(cL)/c, given sin and cos of cL (odd in c).
#[inline]
fn f_xs(c: f64, l: f64, sin_cl: f64, cos_cl: f64) -> f64 {
    let u = c * l;
    if u.abs() < 0.5 {
        // L² Σ (−1)ᵏ u^{2k+1} / ((2k + 1)! (2k + 3)).
        let (mut term, mut sum) = (u, 0.0);
        for k in 0..12 {
            sum += term / (2 * k + 3) as f64;
            term *= -u * u / (((2 * k + 2) * (2 * k + 3)) as f64);
        }
        l * l * sum
    } else {
        sin_cl / (c * c) - l * cos_cl / c
    }
}

/// ∫₀ᴸ x² cos(cx) dx = L² sin(cL)/c + 2L cos(cL)/c² − 2 sin(cL)/c³, given sin and cos of cL.
#[inline]
fn f_xxc(c: f64, l: f64, sin_cl: f64, cos_cl: f64) -> f64 {
    let u = c * l;
    if u.abs() < 0.5 {
        // L³ Σ (−1)ᵏ u^{2k} / ((2k)! (2k + 3)).
        let (mut term, mut sum) = (1.0, 0.0);
        for k in 0..12 {
            sum += term / (2 * k + 3) as f64;
            term *= -u * u / (((2 * k + 1) * (2 * k + 2)) as f64);
        }
        l * l * l * sum
    } else {
        l * l * sin_cl / c + 2.0 * l * cos_cl / (c * c) - 2.0 * sin_cl / (c * c * c)
    }
}

/// The tension in the frequency equation: (M + m_d)g for the modes of the car at rest
/// (`"consistent"`, docs/model §10.4), (M + m_d)(g − a) at the current a otherwise.
#[inline]
pub fn root_tension(p: &Params, kin: Kinematics) -> f64 {
    let a = match p.formulation {
        Formulation::Consistent => 0.0,
        Formulation::Paper | Formulation::Frozen => kin.acceleration_m_per_s2,
    };
    (p.car_mass_kg + p.tmd_mass_kg) * (p.gravity_m_per_s2 - a)
}

/// (λ′, λ″) [1/m², 1/m³] of a root λ of F(λ, L) = (k − βTλ²) sin λL + Tλ cos λL = 0
/// (β = M/m) by implicit differentiation: λ′ = −F_L/F_λ,
/// λ″ = −(F_λλ λ′² + 2F_λL λ′ + F_LL)/F_λ; `s`, `c` = sin λL, cos λL.
pub fn eigenvalue_derivatives(
    lam: f64,
    l: f64,
    s: f64,
    c: f64,
    k: f64,
    beta: f64,
    tension: f64,
) -> (f64, f64) {
    let t = tension;
    let amp = k - beta * t * lam * lam; // A(λ)
    let d_amp = -2.0 * beta * t * lam; // A′(λ)
    let dd_amp = -2.0 * beta * t; // A″(λ)
    let f_l = amp * lam * c - t * lam * lam * s;
    let f_ll = -amp * lam * lam * s - t * lam * lam * lam * c;
    let f_lam = d_amp * s + amp * l * c + t * c - t * lam * l * s;
    let f_lamlam =
        dd_amp * s + 2.0 * d_amp * l * c - amp * l * l * s - 2.0 * t * l * s - t * lam * l * l * c;
    let f_laml =
        d_amp * lam * c + amp * c - amp * l * lam * s - 2.0 * t * lam * s - t * lam * lam * l * c;
    let d1 = -f_l / f_lam;
    let d2 = -(f_lamlam * d1 * d1 + 2.0 * f_laml * d1 + f_ll) / f_lam;
    (d1, d2)
}

impl ModeSet {
    /// The N = `p.mode_count` modes at the kinematics `kin`, the roots searched cold.
    pub fn new(p: &Params, kin: Kinematics) -> Result<Self> {
        let mut set = ModeSet::default();
        set.update::<0>(p, kin, |_| None)?;
        Ok(set)
    }

    /// Recomputes everything for `kin`, the root search of mode i started from `guess(i)` = λL
    /// when given (e.g. extrapolated from the last lengths of a run). `N` is the mode count
    /// `p.mode_count` as a constant (so that the loops over the modes have fixed lengths), or 0
    /// to read it from `p`.
    #[inline(always)]
    pub fn update<const N: usize>(
        &mut self,
        p: &Params,
        kin: Kinematics,
        guess: impl Fn(usize) -> Option<f64>,
    ) -> Result<()> {
        let n = if N > 0 { N } else { p.mode_count };
        debug_assert!(
            N == 0 || N == p.mode_count,
            "N = {N}, mode_count = {}",
            p.mode_count
        );
        if self.n != n || self.modes.first() != Some(&p.mode) {
            self.resize(p, n);
        }
        let l = kin.length_m;
        let tension = root_tension(p, kin);
        let (roots, modal) = (&mut self.roots[..n], &mut self.modal[..n]);
        for i in 0..n {
            let mode = p.mode + i;
            let root = root_near_with_tension(p, l, mode, guess(i), tension)?;
            roots[i] = root;
            modal[i] = modal_closed_forms(
                p,
                l,
                mode,
                root,
                kin.speed_m_per_s,
                kin.acceleration_m_per_s2,
            );
        }
        // (W_L and w depend on L alone: every mode's record holds the same.)
        if let Some(first) = modal.first() {
            (self.bending_at_car, self.w_per_m) = (first.bending_at_car, first.w_per_m);
        }
        self.kinematics = kin;
        self.fill_diagonal::<N>(l);
        if n > 1 {
            self.fill_off_diagonal(p);
        }
        if p.formulation == Formulation::Consistent {
            self.fill_moving(p, tension);
        }
        Ok(())
    }

    /// Sizes every array for `n` modes `p.mode ..` (the values are set by [`ModeSet::update`]).
    #[cold]
    fn resize(&mut self, p: &Params, n: usize) {
        *self = ModeSet {
            n,
            roots: vec![
                Root {
                    eigenvalue_per_m: f64::NAN,
                    sin_z: f64::NAN,
                    cos_z: f64::NAN
                };
                n
            ],
            modes: (p.mode..p.mode + n).collect(),
            modal: vec![ModalProperties::default(); n],
            ..ModeSet::default()
        };
        for v in [
            &mut self.s,
            &mut self.kappa,
            &mut self.w,
            &mut self.x,
            &mut self.h,
            &mut self.gamma,
            &mut self.j,
            &mut self.c,
            &mut self.geometric_stiffness,
        ] {
            v.resize(n * n, 0.0);
        }
    }

    /// One column of the per-mode records, e.g. `per_mode(|m| m.end_value)` = U_n(L).
    pub fn per_mode(&self, f: impl Fn(&ModalProperties) -> f64) -> Vec<f64> {
        self.modal.iter().map(f).collect()
    }

    /// The diagonal entries of the matrices: the single-mode closed forms (docs/model §3).
    #[inline(always)]
    fn fill_diagonal<const N: usize>(&mut self, l: f64) {
        let n = if N > 0 { N } else { self.n };
        let nn = n * n;
        let modal = &self.modal[..n];
        let (s, kappa, w, x, h) = (
            &mut self.s[..nn],
            &mut self.kappa[..nn],
            &mut self.w[..nn],
            &mut self.x[..nn],
            &mut self.h[..nn],
        );
        let (gamma, j, c, k) = (
            &mut self.gamma[..nn],
            &mut self.j[..nn],
            &mut self.c[..nn],
            &mut self.geometric_stiffness[..nn],
        );
        for i in 0..n {
            let (m, d) = (&modal[i], i * n + i);
            s[d] = m.shape_integral_m;
            kappa[d] = m.kappa_per_m;
            w[d] = m.w_integral;
            h[d] = m.h_integral;
            gamma[d] = m.gamma_per_m;
            x[d] = -m.h_integral / (m.eigenvalue_per_m * m.eigenvalue_per_m);
            j[d] = m.w_integral + m.h_integral - l * m.gamma_per_m;
            c[d] = m.c_per_m;
            k[d] = m.geometric_stiffness_n_per_m;
        }
    }

    /// The r ≠ n entries from the roots (docs/model §9.3).
    fn fill_off_diagonal(&mut self, p: &Params) {
        let n = self.n;
        if n == 1 {
            return;
        }
        let l = self.kinematics.length_m;
        let m = p.mass_per_length_kg_per_m();
        let g = p.gravity_m_per_s2;
        let a = self.kinematics.acceleration_m_per_s2;
        for r in 0..n {
            for c in 0..n {
                if r == c {
                    continue;
                }
                let (rr, rc) = (self.roots[r], self.roots[c]);
                let (lr, ln) = (rr.eigenvalue_per_m, rc.eigenvalue_per_m);
                let (d, sum) = (lr - ln, lr + ln);
                // sin and cos of (λ_r ∓ λ_n)L from those of λ_r L and λ_n L.
                let sin_d = rr.sin_z * rc.cos_z - rr.cos_z * rc.sin_z;
                let cos_d = rr.cos_z * rc.cos_z + rr.sin_z * rc.sin_z;
                let sin_s = rr.sin_z * rc.cos_z + rr.cos_z * rc.sin_z;
                let cos_s = rr.cos_z * rc.cos_z - rr.sin_z * rc.sin_z;
                let k = r * n + c;
                let fcd = f_c(d, l, sin_d);
                let fcs = f_c(sum, l, sin_s);
                self.s[k] = 0.5 * (fcd - fcs);
                self.kappa[k] = 0.5 * lr * ln * (fcd + fcs);
                self.w[k] = 0.5 * ln * (f_s(sum, l, sin_s, cos_s) + f_s(d, l, sin_d, cos_d));
                self.x[k] = 0.5 * (f_xc(d, l, sin_d, cos_d) - f_xc(sum, l, sin_s, cos_s));
                self.gamma[k] = -ln * ln * self.s[k];
                self.h[k] = -ln * ln * self.x[k];
                self.j[k] = self.w[k] + self.h[k] - l * self.gamma[k];
                self.c[k] = self.gamma[k] - self.modal[c].end_slope_per_m * self.modal[r].end_value;
                self.geometric_stiffness[k] =
                    m * (g * self.w[k] + (g - a) * (self.h[k] - l * self.gamma[k]));
            }
        }
    }

    /// λ′, λ″, a′, a″, A, B, D and the derivatives of W_L and w (docs/model §10.2) for the roots
    /// of eq. 9 at the tension `tension` [N].
    fn fill_moving(&mut self, p: &Params, tension: f64) {
        let n = self.n;
        let l = self.kinematics.length_m;
        let mv = &mut self.moving;
        for v in [
            &mut mv.d_eigenvalues,
            &mut mv.dd_eigenvalues,
            &mut mv.d_end_values,
            &mut mv.dd_end_values,
        ] {
            v.resize(n, 0.0);
        }
        for v in [&mut mv.a, &mut mv.b, &mut mv.d] {
            v.resize(n * n, 0.0);
        }
        let beta = p.car_mass_kg / p.mass_per_length_kg_per_m();
        let k = p.guide_stiffness_n_per_m;
        for i in 0..n {
            let root = self.roots[i];
            let (lam, s, c) = (root.eigenvalue_per_m, root.sin_z, root.cos_z);
            let (d1, d2) = eigenvalue_derivatives(lam, l, s, c, k, beta, tension);
            mv.d_eigenvalues[i] = d1;
            mv.dd_eigenvalues[i] = d2;
            let dz = d1 * l + lam; // d(λL)/dL
            mv.d_end_values[i] = c * dz;
            mv.dd_end_values[i] = -s * dz * dz + c * (d2 * l + 2.0 * d1);
        }
        for r in 0..n {
            for c in 0..n {
                let (rr, rc) = (self.roots[r], self.roots[c]);
                let (lr, ln) = (rr.eigenvalue_per_m, rc.eigenvalue_per_m);
                let (d, sum) = (lr - ln, lr + ln);
                let sin_d = rr.sin_z * rc.cos_z - rr.cos_z * rc.sin_z;
                let cos_d = rr.cos_z * rc.cos_z + rr.sin_z * rc.sin_z;
                let sin_s = rr.sin_z * rc.cos_z + rr.cos_z * rc.sin_z;
                let cos_s = rr.cos_z * rc.cos_z - rr.sin_z * rc.sin_z;
                // ∫x sin λ_r x cos λ_n x, ∫sin λ_r x cos λ_n x, ∫x² sin λ_r x sin λ_n x.
                let xsc = 0.5 * (f_xs(sum, l, sin_s, cos_s) + f_xs(d, l, sin_d, cos_d));
                let sc = 0.5 * (f_s(sum, l, sin_s, cos_s) + f_s(d, l, sin_d, cos_d));
                let xxss = 0.5 * (f_xxc(d, l, sin_d, cos_d) - f_xxc(sum, l, sin_s, cos_s));
                let (d1, d2) = (mv.d_eigenvalues[c], mv.dd_eigenvalues[c]);
                let kk = r * n + c;
                mv.a[kk] = d1 * xsc;
                mv.b[kk] = d2 * xsc - d1 * d1 * xxss;
                mv.d[kk] = d1 * (sc - ln * self.x[kk]);
            }
        }
        // W(η) = 3η² − 2η³, η = (Z₀ − L)/Z₀; w = (W_L − 1)/L.
        let z0 = p.building_height_m;
        let eta = (z0 - l) / z0;
        mv.d_bending = -(6.0 * eta - 6.0 * eta * eta) / z0;
        mv.dd_bending = (6.0 - 12.0 * eta) / (z0 * z0);
        mv.dw = (mv.d_bending - self.w_per_m) / l;
        mv.ddw = (mv.dd_bending - 2.0 * mv.dw) / l;
    }

    /// The Galerkin mass matrix m S + M U Uᵀ \[kg\], row-major (diagonal for exact roots, §9.2).
    pub fn mass_matrix(&self, p: &Params) -> Vec<f64> {
        let n = self.n;
        (0..n * n)
            .map(|k| {
                let (r, c) = (k / n, k % n);
                p.mass_per_length_kg_per_m() * self.s[k]
                    + p.car_mass_kg * self.modal[r].end_value * self.modal[c].end_value
            })
            .collect()
    }

    /// The string stiffness T κ + k U Uᵀ [N/m] at the tension the modes solve eq. 9 with,
    /// row-major (diagonal for exact roots, §9.2).
    pub fn string_stiffness_matrix(&self, p: &Params) -> Vec<f64> {
        let n = self.n;
        let tension = root_tension(p, self.kinematics);
        (0..n * n)
            .map(|k| {
                let (r, c) = (k / n, k % n);
                tension * self.kappa[k]
                    + p.guide_stiffness_n_per_m * self.modal[r].end_value * self.modal[c].end_value
            })
            .collect()
    }

    /// Which formulation's excitation and strain these hold.
    pub fn formulation(p: &Params) -> Formulation {
        p.formulation
    }
}

#[cfg(test)]
#[allow(clippy::type_complexity, clippy::approx_constant)]
mod tests {
    use super::*;

    fn p_n(n: usize) -> Params {
        Params {
            mode_count: n,
            ..Params::paper()
        }
    }

    fn kin(l: f64) -> Kinematics {
        Kinematics {
            length_m: l,
            speed_m_per_s: 2.5,
            acceleration_m_per_s2: 0.0,
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    /// Simpson's rule on [0, L] with `n` (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, l: f64, n: usize) -> (f64, f64) {
        let h = l / n as f64;
        let (mut s, mut s_abs) = (0.0, 0.0);
        for k in 0..=n {
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let v = f(k as f64 * h);
            s += w * v;
            s_abs += w * v.abs();
        }
        (s * h / 3.0, s_abs * h / 3.0)
    }

    #[test]
    fn closed_forms_against_quadrature_docs_model_9_7() {
        for &l in &[20.0, 58.66, 161.0, 258.66] {
            let ms = ModeSet::new(&p_n(5), kin(l)).unwrap();
            let lam = ms.per_mode(|m| m.eigenvalue_per_m);
            for r in 0..5 {
                for c in 0..5 {
                    let k = r * 5 + c;
                    let (lr, ln) = (lam[r], lam[c]);
                    let checks: [(&str, f64, Box<dyn Fn(f64) -> f64>); 4] = [
                        (
                            "S",
                            ms.s[k],
                            Box::new(move |x| (lr * x).sin() * (ln * x).sin()),
                        ),
                        (
                            "kappa",
                            ms.kappa[k],
                            Box::new(move |x| lr * (lr * x).cos() * ln * (ln * x).cos()),
                        ),
                        (
                            "W",
                            ms.w[k],
                            Box::new(move |x| ln * (ln * x).cos() * (lr * x).sin()),
                        ),
                        (
                            "X",
                            ms.x[k],
                            Box::new(move |x| x * (lr * x).sin() * (ln * x).sin()),
                        ),
                    ];
                    for (name, got, f) in checks {
                        let (want, scale) = simpson(f, l, 20_000);
                        assert!(
                            (got - want).abs() <= 1e-12 * scale,
                            "{name}[{r},{c}] at L = {l}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn orthogonality_and_identities_docs_model_9_7() {
        for &l in &[20.0, 58.66, 100.0, 161.0, 230.0, 258.66] {
            for acc in [0.0, 0.5] {
                let p = Params {
                    acceleration_m_per_s2: acc,
                    ..p_n(6)
                };
                let ms = ModeSet::new(
                    &p,
                    Kinematics {
                        acceleration_m_per_s2: acc,
                        ..kin(l)
                    },
                )
                .unwrap();
                let mass = ms.mass_matrix(&p);
                let stiff = ms.string_stiffness_matrix(&p);
                for r in 0..6 {
                    let d = r * 6 + r;
                    assert!(close(mass[d], ms.modal[r].modal_mass_kg, 1e-13));
                    assert!(close(stiff[d], ms.modal[r].modal_stiffness_n_per_m, 1e-12));
                    for n in 0..6 {
                        let k = r * 6 + n;
                        let kt = n * 6 + r;
                        if r != n {
                            let scale_m = (mass[d] * mass[n * 6 + n]).sqrt();
                            let scale_k = (stiff[d] * stiff[n * 6 + n]).sqrt();
                            assert!(mass[k].abs() <= 1e-13 * scale_m, "M{r}{n} at {l}");
                            assert!(stiff[k].abs() <= 1e-12 * scale_k, "K{r}{n} at {l}");
                        }
                        let kap = ms.kappa[k].abs().max(ms.kappa[d].abs());
                        assert!((ms.c[k] + ms.kappa[k]).abs() <= 1e-12 * kap);
                        let uu = ms.modal[r].end_value * ms.modal[n].end_value;
                        assert!((ms.w[k] + ms.w[kt] - uu).abs() <= 1e-12);
                        let jscale = ms.j[d].abs().max(ms.j[n * 6 + n].abs());
                        assert!((ms.j[k] - ms.j[kt]).abs() <= 1e-11 * jscale);
                        let expect = p.mass_per_length_kg_per_m() * acc * (ms.w[k] - ms.w[kt]);
                        let kscale = ms.geometric_stiffness[d].abs();
                        assert!(
                            (ms.geometric_stiffness[k] - ms.geometric_stiffness[kt] - expect).abs()
                                <= 1e-11 * kscale
                        );
                    }
                }
            }
        }
    }

    #[test]
    #[allow(clippy::type_complexity)]
    fn reference_values_docs_model_9_3() {
        let p = p_n(4);
        let table: [(f64, [f64; 4], [f64; 4], [f64; 4], [f64; 4]); 3] = [
            (
                58.66,
                [0.603885, 3.178209, 6.301296, 9.436827],
                [2269.025, 388.291, 384.754, 384.129],
                [0.76033, 4.07162, 8.07446, 12.09281],
                [0.567845, -0.036608, 0.018109, -0.012048],
            ),
            (
                161.0,
                [1.435404, 3.258689, 6.334833, 9.458414],
                [7599.523, 1107.825, 1062.408, 1056.853],
                [0.66268, 1.58272, 3.08461, 4.60710],
                [0.990848, -0.116829, 0.051624, -0.033630],
            ),
            (
                258.66,
                [2.123003, 3.401016, 6.372806, 9.480659],
                [6953.137, 2013.675, 1722.188, 1702.799],
                [0.62083, 1.05476, 2.00304, 2.98302],
                [0.851369, -0.256523, 0.089500, -0.055852],
            ),
        ];
        for (l, z, mass, omega, u) in table {
            let ms = ModeSet::new(&p, kin(l)).unwrap();
            for r in 0..4 {
                assert!(
                    (ms.modal[r].eigenvalue_per_m * l - z[r]).abs() < 1e-6,
                    "{l} z{r}"
                );
                assert!(
                    (ms.modal[r].modal_mass_kg - mass[r]).abs() <= 5.01e-4,
                    "{l} m{r}"
                );
                assert!(
                    (ms.modal[r].omega_tilde_rad_per_s - omega[r]).abs() < 1e-5,
                    "{l} w{r}"
                );
                assert!((ms.modal[r].end_value - u[r]).abs() < 1e-6, "{l} u{r}");
            }
        }
        let ms = ModeSet::new(&p, kin(161.0)).unwrap();
        let k = [
            [97.589, 126.69, 28.638, 23.894],
            [126.69, 341.08, 308.20, 0.318],
            [28.638, 308.20, 1287.4, 818.70],
            [23.894, 0.318, 818.70, 2869.8],
        ];
        for r in 0..4 {
            for n in 0..4 {
                let got = ms.geometric_stiffness[r * 4 + n];
                assert!(
                    (got - k[r][n]).abs() <= 5e-4 * k[r][n].abs().max(1.0),
                    "K{r}{n} {got}"
                );
            }
        }
        assert!(close(ms.kappa[1], 4.620e-3, 1e-3));
        assert!(close(ms.s[1], 59.898, 1e-4));
        assert!(close(ms.w[1], -0.76342, 1e-4));
        assert!(close(ms.w[4], 0.64766, 1e-4));
        assert!(close(ms.h[1], -2.19988, 1e-4));
        let pc = Params {
            formulation: Formulation::Frozen,
            ..p_n(4)
        };
        let mc = ModeSet::new(&pc, kin(161.0)).unwrap();
        let e = [
            [291.44, 24.261, 12.506, 10.017],
            [6.3694, 29.129, -1.0331, 9.9310],
            [-2942.09, -612.49, -336.37, -221.49],
        ];
        for (k, row) in e.iter().enumerate() {
            for r in 0..4 {
                assert!(
                    close(mc.modal[r].excitation[k], row[r], 2e-4),
                    "e{k}_{r} {}",
                    mc.modal[r].excitation[k]
                );
            }
        }
    }

    fn consistent(n: usize) -> Params {
        Params {
            mode_count: n,
            formulation: Formulation::Consistent,
            ..Params::paper()
        }
    }

    /// The roots λ_n of the modes at rest at length L (cold).
    fn roots_at(p: &Params, l: f64) -> Vec<f64> {
        ModeSet::new(p, kin(l))
            .unwrap()
            .per_mode(|m| m.eigenvalue_per_m)
    }

    /// d/dL and d²/dL² of f at L by an 8th-order central difference with step h.
    fn derivatives(f: impl Fn(f64) -> f64, l: f64, h: f64) -> (f64, f64) {
        // Weights of the 9-point stencils for f′ and f″.
        let w1 = [
            1.0 / 280.0,
            -4.0 / 105.0,
            1.0 / 5.0,
            -4.0 / 5.0,
            0.0,
            4.0 / 5.0,
            -1.0 / 5.0,
            4.0 / 105.0,
            -1.0 / 280.0,
        ];
        let w2 = [
            -1.0 / 560.0,
            8.0 / 315.0,
            -1.0 / 5.0,
            8.0 / 5.0,
            -205.0 / 72.0,
            8.0 / 5.0,
            -1.0 / 5.0,
            8.0 / 315.0,
            -1.0 / 560.0,
        ];
        let (mut d1, mut d2) = (0.0, 0.0);
        for k in 0..9 {
            let v = f(l + (k as f64 - 4.0) * h);
            d1 += w1[k] * v;
            d2 += w2[k] * v;
        }
        (d1 / h, d2 / (h * h))
    }

    #[test]
    fn eigenvalue_and_end_value_derivatives_against_finite_differences() {
        let p = consistent(4);
        for &l in &[58.66, 120.0, 200.0, 258.66] {
            let ms = ModeSet::new(&p, kin(l)).unwrap();
            for i in 0..4 {
                let (d1, d2) = derivatives(|x| roots_at(&p, x)[i], l, 0.5);
                let mv = &ms.moving;
                assert!(
                    (mv.d_eigenvalues[i] - d1).abs() <= 1e-9 * d1.abs(),
                    "λ′{i} at {l}: {} vs {d1}",
                    mv.d_eigenvalues[i]
                );
                assert!(
                    (mv.dd_eigenvalues[i] - d2).abs() <= 1e-6 * d2.abs(),
                    "λ″{i} at {l}: {} vs {d2}",
                    mv.dd_eigenvalues[i]
                );
                let (a1, a2) = derivatives(|x| (roots_at(&p, x)[i] * x).sin(), l, 0.5);
                assert!((mv.d_end_values[i] - a1).abs() <= 1e-9 * a1.abs().max(1e-3 / l));
                assert!((mv.dd_end_values[i] - a2).abs() <= 1e-6 * a2.abs().max(1e-3 / (l * l)));
            }
            let wl = |x: f64| {
                let eta = (p.building_height_m - x) / p.building_height_m;
                eta * eta * (3.0 - 2.0 * eta)
            };
            let (b1, b2) = derivatives(wl, l, 0.5);
            assert!((ms.moving.d_bending - b1).abs() <= 1e-10 * b1.abs());
            assert!((ms.moving.dd_bending - b2).abs() <= 1e-7 * b2.abs().max(1e-8));
            let (w1, w2) = derivatives(|x| (wl(x) - 1.0) / x, l, 0.5);
            assert!((ms.moving.dw - w1).abs() <= 1e-9 * w1.abs());
            assert!((ms.moving.ddw - w2).abs() <= 1e-6 * w2.abs());
        }
    }

    #[test]
    fn moving_integrals_against_quadrature_docs_model_10_2() {
        for &l in &[20.0, 58.66, 161.0, 258.66] {
            let ms = ModeSet::new(&consistent(5), kin(l)).unwrap();
            let lam = ms.per_mode(|m| m.eigenvalue_per_m);
            let mv = &ms.moving;
            for r in 0..5 {
                for c in 0..5 {
                    let k = r * 5 + c;
                    let (lr, ln) = (lam[r], lam[c]);
                    let (d1, d2) = (mv.d_eigenvalues[c], mv.dd_eigenvalues[c]);
                    let y = move |x: f64| d1 * x * (ln * x).cos();
                    let z =
                        move |x: f64| d2 * x * (ln * x).cos() - d1 * d1 * x * x * (ln * x).sin();
                    let dy = move |x: f64| d1 * ((ln * x).cos() - ln * x * (ln * x).sin());
                    let checks: [(&str, f64, Box<dyn Fn(f64) -> f64>); 3] = [
                        ("A", mv.a[k], Box::new(move |x| (lr * x).sin() * y(x))),
                        ("B", mv.b[k], Box::new(move |x| (lr * x).sin() * z(x))),
                        ("D", mv.d[k], Box::new(move |x| (lr * x).sin() * dy(x))),
                    ];
                    for (name, got, f) in checks {
                        let (want, scale) = simpson(f, l, 20_000);
                        assert!(
                            (got - want).abs() <= 1e-12 * scale,
                            "{name}[{r},{c}] at L = {l}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn gyroscopic_identities_docs_model_10_2() {
        // G_rr = V dm_r/dL and G_rn + G_nr = 0 (r ≠ n), with ζ_r = 0 so that the damping matrix
        // is G alone.
        let p = Params {
            cable_damping_ratio: 0.0,
            ..consistent(4)
        };
        for &(l, v) in &[(58.66, 2.5), (150.0, -4.0), (240.0, 6.0)] {
            let k = Kinematics {
                length_m: l,
                speed_m_per_s: v,
                acceleration_m_per_s2: 0.0,
            };
            let c = crate::model::Coefficients::at(&p, k).unwrap();
            let g = c.packed().damping();
            let scale = g.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            for r in 0..4 {
                let (dm, _) = derivatives(
                    |x| ModeSet::new(&p, kin(x)).unwrap().modal[r].modal_mass_kg,
                    l,
                    0.5,
                );
                assert!(
                    (g[r * 4 + r] - v * dm).abs() <= 1e-10 * scale.max((v * dm).abs()),
                    "G{r}{r} at {l}: {} vs {}",
                    g[r * 4 + r],
                    v * dm
                );
                for n in 0..4 {
                    if n != r {
                        assert!(
                            (g[r * 4 + n] + g[n * 4 + r]).abs() <= 1e-10 * scale,
                            "G{r}{n} + G{n}{r} at {l}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn consistent_modes_are_those_of_the_car_at_rest() {
        // With a ≠ 0 the roots are those of eq. 9 at T⁰ = (M + m_d) g; the frozen model's at
        // (M + m_d)(g − a).
        let accel = Kinematics {
            acceleration_m_per_s2: 1.0,
            ..kin(120.0)
        };
        let c = ModeSet::new(&consistent(2), accel).unwrap();
        let rest = ModeSet::new(&consistent(2), kin(120.0)).unwrap();
        assert_eq!(c.roots, rest.roots);
        let f = ModeSet::new(
            &Params {
                formulation: Formulation::Frozen,
                ..consistent(2)
            },
            accel,
        )
        .unwrap();
        assert!(
            (f.modal[0].eigenvalue_per_m - c.modal[0].eigenvalue_per_m).abs()
                > 1e-6 * c.modal[0].eigenvalue_per_m
        );
    }
}
