//! The equations of motion, written once (MODEL.md §4–§6).
//!
//! [`Coefficients`] holds everything that depends on the length L(t); it is evaluated once per
//! right-hand-side stage. [`accelerations`] is the one place where the equations of motion are
//! written; the deterministic model, the stochastic drift, its Gaussian expectation and the Monte
//! Carlo integrator all call it, and differ only in how they supply the sway (v₀, v̇₀, v̈₀) and
//! the stretching forces ([`StretchForces`]).

use crate::error::Result;
use crate::modes::{modal_properties, modal_properties_from_root, root_near, ModalProperties};
use crate::params::Params;
use crate::real::Real;

/// Length-dependent coefficients of the single-mode equations at one L (MODEL.md §3–§5).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coefficients {
    /// Cable length L [m].
    pub length_m: f64,
    /// Modal mass m_r [kg].
    pub modal_mass_kg: f64,
    /// Modal damping c̃_r [N s/m].
    pub damping_n_s_per_m: f64,
    /// Modal stiffness k̃_r = k_r + K_rr [N/m].
    pub stiffness_n_per_m: f64,
    /// U_r(L) [–].
    pub end_value: f64,
    /// C_rr [1/m].
    pub c_per_m: f64,
    /// w = (W_L − 1)/L [1/m].
    pub w_per_m: f64,
    /// W_L [–].
    pub bending_at_car: f64,
    /// Strain coefficients (s_qq, s_qv, s_vv) of ε = u_M/L + ½(s_qq q² + 2 s_qv q v₀ + s_vv v₀²).
    pub strain: [f64; 3],
    /// Excitation (e₀, e₁, e₂) of v₀, v̇₀, v̈₀ in the modal equation.
    pub excitation: [f64; 3],
    /// EA [N].
    pub axial_stiffness_n: f64,
    /// k_d [N/m].
    pub tmd_stiffness_n_per_m: f64,
    /// c_d [N s/m].
    pub tmd_damping_n_s_per_m: f64,
    /// m_d [kg].
    pub tmd_mass_kg: f64,
    /// M + m_d [kg].
    pub suspended_mass_kg: f64,
    /// (1/m_r, 1/m_d, 1/(M + m_d)) [1/kg], so the equations multiply instead of divide.
    pub inverse_masses: [f64; 3],
    /// z = λL, the root of the frequency equation these coefficients use.
    pub eigenvalue_times_length: f64,
    /// 1/L [1/m].
    pub inverse_length_per_m: f64,
}

/// Evaluates [`Coefficients`] along a run. Consecutive right-hand-side stages are at nearby
/// lengths, so each root search starts from the root extrapolated (quadratically in L) from the
/// last three evaluations, and a repeated length (the last two Dormand–Prince stages share t + h)
/// returns the last coefficients. One per integration (the ODE systems' workspace); the result
/// does not depend on the history beyond the last bit of the root.
#[derive(Debug, Default, Clone)]
pub struct CoefficientHistory {
    /// The last coefficients (valid once `count` > 0).
    last: Coefficients,
    /// Up to three (L, λL) pairs at distinct lengths, newest last.
    roots: [(f64, f64); 3],
    /// How many of `roots` are set.
    count: usize,
}

impl CoefficientHistory {
    /// `f` applied to the coefficients at length L [m], without copying them out.
    #[inline]
    pub fn with<R>(
        &mut self,
        p: &Params,
        length_m: f64,
        f: impl FnOnce(&Coefficients) -> R,
    ) -> Result<R> {
        if self.count == 0 || self.last.length_m != length_m {
            let guess = self.guess(length_m);
            self.last = Coefficients::near(p, length_m, guess)?;
            self.record();
        }
        Ok(f(&self.last))
    }

    /// The coefficients at length L [m].
    #[inline]
    pub fn at(&mut self, p: &Params, length_m: f64) -> Result<Coefficients> {
        self.with(p, length_m, |c| *c)
    }

    /// λL at `length_m` extrapolated from the stored roots (None before the first).
    fn guess(&self, length_m: f64) -> Option<f64> {
        let [(l0, z0), (l1, z1), (l2, z2)] = self.roots;
        match self.count {
            0 => None,
            1 => Some(z2),
            2 => Some(z2 + (z2 - z1) / (l2 - l1) * (length_m - l2)),
            _ => {
                // Newton's divided differences through the last three points.
                let d21 = (z2 - z1) / (l2 - l1);
                let d10 = (z1 - z0) / (l1 - l0);
                let d210 = (d21 - d10) / (l2 - l0);
                let z = z2 + (length_m - l2) * (d21 + d210 * (length_m - l1));
                Some(if z.is_finite() { z } else { z2 })
            }
        }
    }

    /// Adds the root of `last` to the history.
    fn record(&mut self) {
        let (l, z) = (self.last.length_m, self.last.eigenvalue_times_length);
        if self.count > 0 && self.roots.iter().rev().take(self.count).any(|r| r.0 == l) {
            // Keep the lengths distinct (the divided differences divide by their differences).
        } else {
            self.roots.rotate_left(1);
            self.roots[2] = (l, z);
            self.count = (self.count + 1).min(3);
        }
    }
}

impl Coefficients {
    /// The coefficients at length L [m], for mode `p.mode`.
    pub fn at(p: &Params, length_m: f64) -> Result<Self> {
        Ok(Self::from_modal(p, &modal_properties(p, length_m, p.mode)?))
    }

    /// As [`Coefficients::at`], with the root search started from `guess` = λL.
    pub fn near(p: &Params, length_m: f64, guess: Option<f64>) -> Result<Self> {
        let root = root_near(p, length_m, p.mode, guess)?;
        Ok(Self::from_modal(
            p,
            &modal_properties_from_root(p, length_m, p.mode, root),
        ))
    }

    /// The coefficients from already computed modal properties.
    pub fn from_modal(p: &Params, m: &ModalProperties) -> Self {
        Coefficients {
            length_m: m.length_m,
            modal_mass_kg: m.modal_mass_kg,
            damping_n_s_per_m: m.modal_damping_n_s_per_m,
            stiffness_n_per_m: m.modal_stiffness_n_per_m + m.geometric_stiffness_n_per_m,
            end_value: m.end_value,
            c_per_m: m.c_per_m,
            w_per_m: m.w_per_m,
            bending_at_car: m.bending_at_car,
            strain: [
                m.kappa_per_m / m.length_m,
                m.strain_qv,
                m.w_per_m * m.w_per_m,
            ],
            excitation: m.excitation,
            axial_stiffness_n: p.axial_stiffness_n(),
            tmd_stiffness_n_per_m: p.tmd_stiffness_n_per_m,
            tmd_damping_n_s_per_m: p.tmd_damping_n_s_per_m,
            tmd_mass_kg: p.tmd_mass_kg,
            suspended_mass_kg: p.suspended_mass_kg(),
            inverse_masses: [
                1.0 / m.modal_mass_kg,
                1.0 / p.tmd_mass_kg,
                1.0 / p.suspended_mass_kg(),
            ],
            eigenvalue_times_length: m.eigenvalue_per_m * m.length_m,
            inverse_length_per_m: 1.0 / m.length_m,
        }
    }

    /// Axial strain ε of eq. 12 (§4; s_qv per formulation, §5.1) [–].
    #[inline(always)]
    pub fn strain<T: Real>(&self, q: T, u_m: T, v0: T) -> T {
        let [sqq, sqv, svv] = self.strain;
        u_m * self.inverse_length_per_m + (q * q * sqq + q * v0 * (2.0 * sqv) + v0 * v0 * svv) * 0.5
    }

    /// The generalized coordinate multiplying EA ε in the modal equation: C_rr q − w U(L) v₀.
    #[inline(always)]
    pub fn strain_projection<T: Real>(&self, q: T, v0: T) -> T {
        q * self.c_per_m - v0 * (self.w_per_m * self.end_value)
    }

    /// The stretching forces of a definite state.
    #[inline(always)]
    pub fn stretch_forces<T: Real>(&self, q: T, u_m: T, v0: T) -> StretchForces<T> {
        let axial = self.strain(q, u_m, v0) * self.axial_stiffness_n;
        StretchForces {
            modal_n: axial * self.strain_projection(q, v0),
            axial_n: axial,
        }
    }
}

/// The cable-stretching forces: EA ε (C_rr q − w U(L) v₀) on the mode and EA ε on the car
/// (their Gaussian expectations in the linearized model) [N].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StretchForces<T = f64> {
    /// EA ε (C_rr q − w U(L) v₀) [N].
    pub modal_n: T,
    /// EA ε [N].
    pub axial_n: T,
}

/// The sway at the top: v₀ [m], v̇₀ [m/s], v̈₀ [m/s²].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sway<T = f64> {
    /// v₀ [m].
    pub v0: T,
    /// v̇₀ [m/s].
    pub v0_dot: T,
    /// v̈₀ [m/s²].
    pub v0_ddot: T,
}

/// Mechanical state [q, q̇, z_d, ż_d, u_M, u̇_M] (units: –, 1/s, m, m/s, m, m/s).
pub type Mechanical<T = f64> = [T; 6];

/// The accelerations (q̈ [1/s²], z̈_d [m/s²], ü_M [m/s²]) of MODEL.md §4:
///
/// ```text
/// m_r q̈ = −c̃_r q̇ − k̃_r q + U(L) F_d + EA ε (C_rr q − w U(L) v₀) + e₀ v₀ + e₁ v̇₀ + e₂ v̈₀
/// m_d z̈_d = −F_d + k_d W_L v₀ + c_d W_L v̇₀,   F_d = k_d (z_d − U(L) q) + c_d (ż_d − U(L) q̇)
/// (M + m_d) ü_M = −EA ε
/// ```
#[inline(always)]
pub fn accelerations<T: Real>(
    c: &Coefficients,
    x: &Mechanical<T>,
    sway: Sway<T>,
    stretch: StretchForces<T>,
) -> [T; 3] {
    let [q, q_dot, z_d, z_d_dot, _u_m, _u_m_dot] = *x;
    let u_l = c.end_value;
    let tmd_force = (z_d - q * u_l) * c.tmd_stiffness_n_per_m
        + (z_d_dot - q_dot * u_l) * c.tmd_damping_n_s_per_m;
    let [e0, e1, e2] = c.excitation;
    let q_ddot = (tmd_force * u_l - q_dot * c.damping_n_s_per_m - q * c.stiffness_n_per_m
        + stretch.modal_n
        + sway.v0 * e0
        + sway.v0_dot * e1
        + sway.v0_ddot * e2)
        * c.inverse_masses[0];
    let z_d_ddot = (sway.v0 * (c.tmd_stiffness_n_per_m * c.bending_at_car)
        + sway.v0_dot * (c.tmd_damping_n_s_per_m * c.bending_at_car)
        - tmd_force)
        * c.inverse_masses[1];
    let u_m_ddot = -(stretch.axial_n * c.inverse_masses[2]);
    [q_ddot, z_d_ddot, u_m_ddot]
}

/// Time derivative of the mechanical state for given sway and stretching forces.
#[inline(always)]
pub fn mechanical_rhs<T: Real>(
    c: &Coefficients,
    x: &Mechanical<T>,
    sway: Sway<T>,
    stretch: StretchForces<T>,
) -> Mechanical<T> {
    let [q_ddot, z_d_ddot, u_m_ddot] = accelerations(c, x, sway, stretch);
    [x[1], q_ddot, x[3], z_d_ddot, x[5], u_m_ddot]
}

/// Mechanical right-hand side with the stretching forces of the state itself (no expectation).
#[inline(always)]
pub fn mechanical_rhs_nonlinear<T: Real>(
    c: &Coefficients,
    x: &Mechanical<T>,
    sway: Sway<T>,
) -> Mechanical<T> {
    mechanical_rhs(c, x, sway, c.stretch_forces(x[0], x[4], sway.v0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn history_along_a_run_equals_cold_evaluations() {
        // Lengths as the stepper visits them: forward in stages, a repeated stage length, a
        // rejected step going back, and jumps; every value must equal the cold evaluation.
        let p = Params::default();
        let mut history = CoefficientHistory::default();
        let mut lengths = Vec::new();
        let mut l = 100.0;
        for step in 0..200 {
            let h = if step % 17 == 5 { 2.0 } else { 0.05 };
            for c in [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0] {
                lengths.push(l + c * h);
            }
            if step % 17 != 5 {
                l += h;
            }
        }
        lengths.extend([150.0, 120.0, 120.0, 180.0]);
        for &l in &lengths {
            let warm = history.at(&p, l).unwrap();
            let cold = Coefficients::at(&p, l).unwrap();
            assert_eq!(warm.length_m, l);
            assert!(rel(warm.eigenvalue_times_length, cold.eigenvalue_times_length) <= 4e-16);
            for (w, c) in [
                (warm.modal_mass_kg, cold.modal_mass_kg),
                (warm.stiffness_n_per_m, cold.stiffness_n_per_m),
                (warm.end_value, cold.end_value),
                (warm.c_per_m, cold.c_per_m),
                (warm.excitation[2], cold.excitation[2]),
                (warm.strain[0], cold.strain[0]),
            ] {
                assert!(rel(w, c) <= 1e-14, "L = {l}: {w} vs {c}");
            }
        }
        // A repeated length returns the same coefficients.
        assert_eq!(
            history.at(&p, 180.0).unwrap(),
            history.at(&p, 180.0).unwrap()
        );
    }

    #[test]
    fn quadratic_extrapolation_of_the_root() {
        // Along L the extrapolated start is far better than the last root: the Halley iteration
        // then stops after one step.
        let p = Params::default();
        let mut history = CoefficientHistory::default();
        for l in [100.0, 100.01, 100.02] {
            history.last = Coefficients::at(&p, l).unwrap();
            history.record();
        }
        let exact = Coefficients::at(&p, 100.03)
            .unwrap()
            .eigenvalue_times_length;
        let guess = history.guess(100.03).unwrap();
        let last = history.roots[2].1;
        assert!((guess - exact).abs() <= 1e-6 * (last - exact).abs());
    }
}
