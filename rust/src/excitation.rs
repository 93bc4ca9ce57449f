//! The sway at the top of the cable, written once (docs/model §6, §12): it enters the equations
//! of motion only through v₀, v̇₀ and v̈₀.
//!
//! - [`DeterministicSway`]: v₀(t) given in time (a sum of harmonics, the paper's one harmonic
//!   included, or a C² spline through a record);
//! - [`Filter`]: a linear filter ẋ_f = A x_f + b ξ(t) (unit white noise) with v₀ = c₀ᵀx_f,
//!   v̇₀ = c₁ᵀx_f, v̈₀ = c₂ᵀx_f; its state is the tail of the stochastic state. The paper's filter
//!   of eq. 13–14 is one instance ([`Filter::paper`]); nothing outside this module knows that it
//!   has three states.

use crate::error::{CablersError, Result};
use crate::filter as paper_filter;
use crate::params::Params;
use crate::real::Real;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// The sway at the top: v₀ \[m\], v̇₀ [m/s], v̈₀ [m/s²].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sway<T = f64> {
    /// v₀ \[m\].
    pub v0: T,
    /// v̇₀ [m/s].
    pub v0_dot: T,
    /// v̈₀ [m/s²].
    pub v0_ddot: T,
}

/// v₀ given in time (docs/model §12).
#[derive(Debug, Clone, PartialEq)]
pub enum DeterministicSway {
    /// v₀ = Σ A_k sin(Ω_k t + φ_k).
    Harmonics {
        /// A_k \[m\].
        amplitudes_m: Vec<f64>,
        /// Ω_k [rad/s].
        omegas_rad_per_s: Vec<f64>,
        /// φ_k \[rad\].
        phases_rad: Vec<f64>,
    },
    /// v₀(t) a piecewise cubic (a C² spline through a record): on [t_k, t_{k+1}),
    /// v₀ = c₀ + c₁τ + c₂τ² + c₃τ³ with τ = t − t_k. The run must lie inside [t₀, t_K].
    Spline {
        /// t_0 < … < t_K \[s\] (K + 1 values for K pieces).
        breaks: Vec<f64>,
        /// (c₀, c₁, c₂, c₃) of each piece.
        coefficients: Vec<[f64; 4]>,
    },
}

impl DeterministicSway {
    /// The paper's harmonic A₀ sin(Ω₀t) from the scalar fields.
    pub fn harmonic(p: &Params) -> Self {
        DeterministicSway::Harmonics {
            amplitudes_m: vec![p.sway_amplitude_m],
            omegas_rad_per_s: vec![p.sway_omega_rad_per_s()],
            phases_rad: vec![0.0],
        }
    }

    /// Checks the data and that the sway is defined over [0, t_end].
    pub fn validate(&self, duration_s: f64) -> Result<()> {
        match self {
            DeterministicSway::Harmonics {
                amplitudes_m,
                omegas_rad_per_s,
                phases_rad,
            } => {
                let n = amplitudes_m.len();
                if n == 0 || omegas_rad_per_s.len() != n || phases_rad.len() != n {
                    return Err(CablersError::invalid(
                        "sway",
                        format!(
                            "{} amplitudes, {} frequencies, {} phases",
                            n,
                            omegas_rad_per_s.len(),
                            phases_rad.len()
                        ),
                        "must be non-empty and of equal length",
                    ));
                }
                for (name, v) in [
                    ("sway.amplitudes_m", amplitudes_m),
                    ("sway.frequencies", omegas_rad_per_s),
                    ("sway.phases_rad", phases_rad),
                ] {
                    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                        return Err(CablersError::invalid(name, x, "must be finite"));
                    }
                }
                Ok(())
            }
            DeterministicSway::Spline {
                breaks,
                coefficients,
            } => {
                if breaks.len() < 2 || breaks.len() != coefficients.len() + 1 {
                    return Err(CablersError::invalid(
                        "sway",
                        format!(
                            "{} breakpoints, {} pieces",
                            breaks.len(),
                            coefficients.len()
                        ),
                        "a recorded sway needs K + 1 breakpoints for K ≥ 1 pieces",
                    ));
                }
                if let Some(w) = breaks
                    .windows(2)
                    .find(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
                {
                    return Err(CablersError::invalid(
                        "sway.times_s",
                        w[1],
                        format!("must be strictly increasing (follows {})", w[0]),
                    ));
                }
                if let Some(c) = coefficients.iter().flatten().find(|c| !c.is_finite()) {
                    return Err(CablersError::invalid("sway.sway_m", c, "must be finite"));
                }
                let (first, last) = (breaks[0], breaks[breaks.len() - 1]);
                if first > 0.0 || last < duration_s {
                    return Err(CablersError::invalid(
                        "sway.times_s",
                        format!("[{first}, {last}] s"),
                        format!("the record must cover the run [0, {duration_s}] s"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// v₀, v̇₀, v̈₀ at t.
    #[inline]
    pub fn at(&self, t_s: f64) -> Sway {
        match self {
            DeterministicSway::Harmonics {
                amplitudes_m,
                omegas_rad_per_s,
                phases_rad,
            } => {
                let mut out = Sway::default();
                for ((&a, &omega), &phase) in
                    amplitudes_m.iter().zip(omegas_rad_per_s).zip(phases_rad)
                {
                    let (s, c) = (omega * t_s + phase).sin_cos();
                    out.v0 += a * s;
                    out.v0_dot += a * omega * c;
                    out.v0_ddot += -a * omega * omega * s;
                }
                out
            }
            DeterministicSway::Spline {
                breaks,
                coefficients,
            } => {
                let k = breaks
                    .partition_point(|&b| b <= t_s)
                    .saturating_sub(1)
                    .min(coefficients.len() - 1);
                let [c0, c1, c2, c3] = coefficients[k];
                let tau = t_s - breaks[k];
                // The same expressions as the travel's pieces and Python's `Recorded`
                // (c₀ + c₁τ + c₂ττ + c₃τττ, not Horner), so both evaluate the record alike.
                Sway {
                    v0: c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau,
                    v0_dot: c1 + 2.0 * c2 * tau + 3.0 * c3 * tau * tau,
                    v0_ddot: 2.0 * c2 + 6.0 * c3 * tau,
                }
            }
        }
    }

    /// Times inside (t0, t1) where v̈₀'s slope changes (the spline's knots) \[s\].
    pub fn breakpoints_in(&self, t0: f64, t1: f64) -> Vec<f64> {
        match self {
            DeterministicSway::Harmonics { .. } => vec![],
            DeterministicSway::Spline { breaks, .. } => breaks
                .iter()
                .copied()
                .filter(|&b| b > t0 && b < t1)
                .collect(),
        }
    }
}

/// Which closed forms the filter evaluates with.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FilterKind {
    /// The paper's filter (eq. 13–14): states (v₀, v̇₀, X), written as printed so that its
    /// results are those of the original 9-state code to the last bit.
    Paper {
        /// Ω₀ [rad/s].
        omega: f64,
        /// ζ_f [–].
        zeta: f64,
        /// α [1/s].
        alpha: f64,
    },
    /// Any filter: A, b, c₀, c₁, c₂ as given.
    General,
}

/// A linear filter ẋ_f = A x_f + b ξ(t), v₀ = c₀ᵀx_f (docs/model §12).
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    kind: FilterKind,
    dim: usize,
    /// A, row-major [1/s].
    a: Vec<f64>,
    /// b (the noise column).
    b: Vec<f64>,
    /// c₀, c₁ = Aᵀc₀, c₂ = Aᵀc₁.
    c: [Vec<f64>; 3],
    /// E[x_f(0)].
    mean0: Vec<f64>,
    labels: Vec<String>,
    units: Vec<String>,
}

impl Filter {
    /// The paper's filter of eq. 13–14 (docs/model §6): v̈₀ + 2ζ_fΩ₀v̇₀ + Ω₀²v₀ = X,
    /// Ẋ + αX = α√(2πS₀) ξ, starting from the harmonic sway's state (0, A₀Ω₀, 0).
    pub fn paper(p: &Params) -> Result<Self> {
        let alpha = paper_filter::alpha(p)?;
        let omega = p.sway_omega_rad_per_s();
        let zeta = p.filter_damping_ratio;
        let noise = paper_filter::noise_amplitude(p, alpha);
        Ok(Filter {
            kind: FilterKind::Paper { omega, zeta, alpha },
            dim: 3,
            a: {
                let a = paper_filter::drift_matrix(p, alpha);
                (0..9).map(|k| a[(k / 3, k % 3)]).collect()
            },
            b: vec![0.0, 0.0, noise],
            c: {
                // v̈₀ = X − 2ζ_fΩ₀v̇₀ − Ω₀²v₀: the second row of A.
                let a = paper_filter::drift_matrix(p, alpha);
                [
                    vec![1.0, 0.0, 0.0],
                    vec![0.0, 1.0, 0.0],
                    vec![a[(1, 0)], a[(1, 1)], a[(1, 2)]],
                ]
            },
            mean0: vec![0.0, p.sway_amplitude_m * omega, 0.0],
            labels: ["v0", "v0_dot", "X"].map(String::from).to_vec(),
            units: ["m", "m/s", "m/s^2"].map(String::from).to_vec(),
        })
    }

    /// The paper's filter of eq. 13–14 for its own ζ_f, S₀ and the harmonic (A₀, f₀) it is matched
    /// to (Python's `PaperFilter`): [`Filter::paper`] of the parameters with those four values,
    /// so bitwise the filter of the scalar fields when they agree. Errors name the
    /// `sway_filter.…` field.
    pub fn paper_matched(
        damping_ratio: f64,
        noise_intensity_m2_per_s3: f64,
        amplitude_m: f64,
        frequency_hz: f64,
    ) -> Result<Self> {
        let p = Params {
            filter_damping_ratio: damping_ratio,
            noise_intensity_m2_per_s3,
            sway_amplitude_m: amplitude_m,
            sway_frequency_hz: frequency_hz,
            ..Params::paper()
        };
        Filter::paper(&p).map_err(|e| match e {
            CablersError::InvalidParameter {
                name,
                value,
                constraint,
            } => {
                let field = match name.as_str() {
                    "filter_damping_ratio" => "damping_ratio",
                    "sway_amplitude_m" => "amplitude_m",
                    "sway_frequency_hz" => "frequency_hz",
                    other => other,
                };
                CablersError::InvalidParameter {
                    name: format!("sway_filter.{field}"),
                    value,
                    constraint,
                }
            }
            other => other,
        })
    }

    /// A general filter. Checks the shapes, finiteness, stability (every eigenvalue of A with
    /// negative real part) and that v₀ is three times differentiable in mean square:
    /// c₀ᵀb = 0 and c₀ᵀAb = 0 (then v̇₀ = c₁ᵀx, v̈₀ = c₂ᵀx with c₁ = Aᵀc₀, c₂ = Aᵀc₁).
    pub fn general(
        a: DMatrix<f64>,
        b: DVector<f64>,
        c0: DVector<f64>,
        mean0: DVector<f64>,
        labels: Vec<String>,
        units: Vec<String>,
    ) -> Result<Self> {
        let f = a.nrows();
        if f == 0 || a.ncols() != f {
            return Err(CablersError::invalid(
                "sway_filter.a",
                format!("shape ({}, {})", a.nrows(), a.ncols()),
                "must be square and non-empty",
            ));
        }
        for (name, len) in [
            ("sway_filter.b", b.len()),
            ("sway_filter.c0", c0.len()),
            ("sway_filter.mean0", mean0.len()),
            ("sway_filter.labels", labels.len()),
            ("sway_filter.units", units.len()),
        ] {
            if len != f {
                return Err(CablersError::invalid(
                    name,
                    format!("length {len}"),
                    format!("must have one entry per filter state ({f}, the size of a)"),
                ));
            }
        }
        for (name, values) in [
            ("sway_filter.a", a.as_slice()),
            ("sway_filter.b", b.as_slice()),
            ("sway_filter.c0", c0.as_slice()),
            ("sway_filter.mean0", mean0.as_slice()),
        ] {
            if let Some(x) = values.iter().find(|x| !x.is_finite()) {
                return Err(CablersError::invalid(name, x, "entries must be finite"));
            }
        }
        if let Some(ev) = a
            .complex_eigenvalues()
            .iter()
            .find(|e| e.re.is_nan() || e.re >= 0.0)
            .copied()
        {
            return Err(CablersError::invalid(
                "sway_filter.a",
                format!("eigenvalue {} {:+}i", ev.re, ev.im),
                "must be stable: every eigenvalue needs a negative real part (a stationary sway)",
            ));
        }
        let scale = a.abs().max() * b.abs().max() * c0.abs().max() + f64::MIN_POSITIVE;
        let c1 = a.transpose() * &c0;
        let c2 = a.transpose() * &c1;
        let d0 = c0.dot(&b);
        let d1 = c1.dot(&b);
        if d0.abs() > 1e-12 * scale {
            return Err(CablersError::invalid(
                "sway_filter.c0",
                format!("c0ᵀb = {d0:e}"),
                "must be 0: white noise would reach v₀ directly, so v̇₀ would not exist",
            ));
        }
        if d1.abs() > 1e-12 * scale * a.abs().max().max(1.0) {
            return Err(CablersError::invalid(
                "sway_filter.c0",
                format!("c0ᵀAb = {d1:e}"),
                "must be 0: white noise would reach v̇₀ directly, so v̈₀ (which drives the \
                 cable) would not exist",
            ));
        }
        Ok(Filter {
            kind: FilterKind::General,
            dim: f,
            a: (0..f * f).map(|k| a[(k / f, k % f)]).collect(),
            b: b.iter().copied().collect(),
            c: [
                c0.iter().copied().collect(),
                c1.iter().copied().collect(),
                c2.iter().copied().collect(),
            ],
            mean0: mean0.iter().copied().collect(),
            labels,
            units,
        })
    }

    /// Number of filter states F.
    #[inline(always)]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Labels of the filter's states.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// Units of the filter's states.
    pub fn units(&self) -> &[String] {
        &self.units
    }

    /// E[x_f(0)].
    pub fn initial_mean(&self) -> &[f64] {
        &self.mean0
    }

    /// The noise column b.
    pub fn diffusion(&self) -> &[f64] {
        &self.b
    }

    /// A (row-major, F × F).
    pub fn drift_matrix(&self) -> &[f64] {
        &self.a
    }

    /// c₀, c₁, c₂: v₀, v̇₀, v̈₀ as linear functions of the filter state.
    pub fn outputs_matrix(&self) -> &[Vec<f64>; 3] {
        &self.c
    }

    /// v₀, v̇₀, v̈₀ of a filter state, in any arithmetic.
    #[inline(always)]
    pub fn outputs<T: Real>(&self, x: &[T]) -> Sway<T> {
        match self.kind {
            FilterKind::Paper { omega, zeta, .. } => Sway {
                v0: x[0],
                v0_dot: x[1],
                v0_ddot: x[2] - x[1] * (2.0 * zeta * omega) - x[0] * (omega * omega),
            },
            FilterKind::General => Sway {
                v0: dot(&self.c[0], x),
                v0_dot: dot(&self.c[1], x),
                v0_ddot: dot(&self.c[2], x),
            },
        }
    }

    /// v₀ = c₀ᵀx_f alone, in any arithmetic.
    #[inline(always)]
    pub fn v0<T: Real>(&self, x: &[T]) -> T {
        match self.kind {
            FilterKind::Paper { .. } => x[0],
            FilterKind::General => dot(&self.c[0], x),
        }
    }

    /// The filter's drift A x_f, in any arithmetic (`sway` = its outputs, already computed).
    #[inline(always)]
    pub fn drift<T: Real>(&self, x: &[T], sway: &Sway<T>, out: &mut [T]) {
        match self.kind {
            FilterKind::Paper { alpha, .. } => {
                out[0] = sway.v0_dot;
                out[1] = sway.v0_ddot;
                out[2] = x[2] * (-alpha);
            }
            FilterKind::General => {
                let f = self.dim;
                for (i, o) in out.iter_mut().enumerate().take(f) {
                    *o = dot(&self.a[i * f..(i + 1) * f], x);
                }
            }
        }
    }

    /// The exact transition over τ \[s\]: x(t + τ) = Φ x(t) + L η with η ~ N(0, I), Φ = e^{Aτ} and
    /// L Lᵀ = ∫₀^τ e^{As} b bᵀ e^{Aᵀs} ds (Van Loan), both row-major F × F (docs/model §8).
    pub fn exact_step(&self, tau_s: f64) -> (Vec<f64>, Vec<f64>) {
        let f = self.dim;
        let flat = |m: &DMatrix<f64>| (0..f * f).map(|k| m[(k / f, k % f)]).collect::<Vec<_>>();
        if let FilterKind::Paper { .. } = self.kind {
            // The original fixed-size computation (bitwise the original Monte Carlo).
            let a = nalgebra::Matrix3::from_row_slice(&self.a);
            let g = nalgebra::Vector3::from_column_slice(&self.b);
            let step = paper_filter::ExactStep::from_drift(a, g, tau_s);
            let to_dyn = |m: &nalgebra::Matrix3<f64>| DMatrix::from_fn(3, 3, |i, j| m[(i, j)]);
            return (
                flat(&to_dyn(&step.transition)),
                flat(&to_dyn(&step.noise_factor)),
            );
        }
        let a = DMatrix::from_row_slice(f, f, &self.a);
        let b = DVector::from_column_slice(&self.b);
        let mut van_loan = DMatrix::zeros(2 * f, 2 * f);
        van_loan.view_mut((0, 0), (f, f)).copy_from(&(-&a * tau_s));
        van_loan
            .view_mut((0, f), (f, f))
            .copy_from(&(&b * b.transpose() * tau_s));
        van_loan
            .view_mut((f, f), (f, f))
            .copy_from(&(a.transpose() * tau_s));
        let e = van_loan.exp();
        let transition = e.view((f, f), (f, f)).transpose();
        let q = &transition * e.view((0, f), (f, f));
        let q = 0.5 * (&q + q.transpose());
        let eig = SymmetricEigen::new(q);
        let mut factor = eig.eigenvectors;
        for (j, lam) in eig.eigenvalues.iter().enumerate() {
            let s = lam.max(0.0).sqrt();
            for i in 0..f {
                factor[(i, j)] *= s;
            }
        }
        (flat(&transition), flat(&factor))
    }
}

/// Σ cᵢ xᵢ over the nonzero cᵢ (so that a filter with sparse outputs costs only its nonzeros).
#[inline(always)]
fn dot<T: Real>(c: &[f64], x: &[T]) -> T {
    let mut acc = T::splat(0.0);
    for (&ci, &xi) in c.iter().zip(x) {
        if ci != 0.0 {
            acc += xi * ci;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_filter_as_a_general_filter() {
        // The same A, b, c₀ through the general path: the outputs, the drift and the exact step
        // agree with the paper's closed forms.
        let p = Params {
            filter_damping_ratio: 0.01,
            ..Params::paper()
        };
        let paper = Filter::paper(&p).unwrap();
        let general = Filter::general(
            DMatrix::from_row_slice(3, 3, paper.drift_matrix()),
            DVector::from_column_slice(paper.diffusion()),
            DVector::from_column_slice(&[1.0, 0.0, 0.0]),
            DVector::from_column_slice(paper.initial_mean()),
            paper.labels().to_vec(),
            paper.units().to_vec(),
        )
        .unwrap();
        let x = [0.01, -0.02, 0.3];
        let (sp, sg) = (paper.outputs(&x), general.outputs(&x));
        for (a, b) in [
            (sp.v0, sg.v0),
            (sp.v0_dot, sg.v0_dot),
            (sp.v0_ddot, sg.v0_ddot),
        ] {
            assert!((a - b).abs() <= 1e-15 * a.abs().max(1e-3));
        }
        let (mut dp, mut dg) = ([0.0; 3], [0.0; 3]);
        paper.drift(&x, &sp, &mut dp);
        general.drift(&x, &sg, &mut dg);
        for i in 0..3 {
            assert!((dp[i] - dg[i]).abs() <= 1e-15 * dp[i].abs().max(1e-3));
        }
        let (phi_p, l_p) = paper.exact_step(0.0025);
        let (phi_g, l_g) = general.exact_step(0.0025);
        for k in 0..9 {
            assert!((phi_p[k] - phi_g[k]).abs() < 1e-13);
        }
        // L is unique up to an orthogonal factor: compare L Lᵀ.
        for i in 0..3 {
            for j in 0..3 {
                let qp: f64 = (0..3).map(|k| l_p[i * 3 + k] * l_p[j * 3 + k]).sum();
                let qg: f64 = (0..3).map(|k| l_g[i * 3 + k] * l_g[j * 3 + k]).sum();
                assert!(
                    (qp - qg).abs() <= 1e-10 * qp.abs().max(1e-12),
                    "{i}{j} {qp} {qg}"
                );
            }
        }
    }

    #[test]
    fn general_filter_rejects_bad_input() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, -0.1]);
        let ok = |a: DMatrix<f64>, b: &[f64], c: &[f64]| {
            Filter::general(
                a,
                DVector::from_column_slice(b),
                DVector::from_column_slice(c),
                DVector::zeros(2),
                vec!["x1".into(), "x2".into()],
                vec!["m".into(), "m/s".into()],
            )
        };
        // A second-order filter driven in its velocity: c₀ᵀAb ≠ 0 (v̈₀ would be white).
        let e = ok(a.clone(), &[0.0, 1.0], &[1.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("c0ᵀAb"), "{e}");
        let e = ok(a.clone(), &[1.0, 0.0], &[1.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("c0ᵀb"), "{e}");
        let unstable = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.1]);
        let e = ok(unstable, &[0.0, 1.0], &[1.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("eigenvalue"), "{e}");
    }

    #[test]
    fn paper_matched_is_the_scalar_fields_filter() {
        let p = Params {
            filter_damping_ratio: 0.01,
            ..Params::paper()
        };
        let a = Filter::paper(&p).unwrap();
        let b = Filter::paper_matched(0.01, 0.9, 0.1, 0.105).unwrap();
        assert_eq!(a, b);
        let e = Filter::paper_matched(0.05, 1e-9, 0.1, 0.105)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sway_filter.noise_intensity_m2_per_s3"), "{e}");
    }

    #[test]
    fn spline_sway_is_the_expanded_cubic() {
        let s = DeterministicSway::Spline {
            breaks: vec![0.0, 1.0, 2.0],
            coefficients: vec![[0.1, 0.2, 0.3, 0.4], [1.0, 2.0, 3.0, 4.0]],
        };
        let tau: f64 = 0.25;
        let v = s.at(1.0 + tau);
        assert_eq!(
            v.v0,
            1.0 + 2.0 * tau + 3.0 * tau * tau + 4.0 * tau * tau * tau
        );
        assert_eq!(v.v0_dot, 2.0 + 2.0 * 3.0 * tau + 3.0 * 4.0 * tau * tau);
        assert_eq!(v.v0_ddot, 2.0 * 3.0 + 6.0 * 4.0 * tau);
        assert_eq!(s.breakpoints_in(0.0, 2.0), vec![1.0]);
    }

    #[test]
    fn harmonic_is_the_paper_formula() {
        let p = Params::paper();
        let s = DeterministicSway::harmonic(&p).at(3.7);
        let w = p.sway_omega_rad_per_s();
        let (sn, cs) = (w * 3.7).sin_cos();
        assert_eq!(s.v0, p.sway_amplitude_m * sn);
        assert_eq!(s.v0_dot, p.sway_amplitude_m * w * cs);
        assert_eq!(s.v0_ddot, -p.sway_amplitude_m * w * w * sn);
    }
}
