//! Mode shapes of the cable with an end mass and spring, and their Galerkin integrals
//! (docs/model §3, eq. 8–10), plus the classic TMD tuning (docs/model §5.4).
//!
//! U_n(x) = sin(λ_n x), x from the top (x = 0) to the car (x = L); λ_n is the n-th positive root
//! of the frequency equation (eq. 9)
//!
//! ```text
//! F(λ) = (k − (M/m) T_Md λ²) sin(λL) + T_Md λ cos(λL) = 0.
//! ```

use crate::error::{CablersError, Result};
use crate::params::{Formulation, Params};
use std::f64::consts::PI;

/// sin(x)/x, with its limit 1 at x = 0.
#[inline]
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The frequency function divided by T_Md·λ, as a function of z = λL:
/// g(z) = (kL/T − (M/(mL)) z²) sinc(z) + cos z. It has the roots of eq. 9 but not the
/// spurious one at λ = 0, and g((n−1)π) and g(nπ) have opposite signs (docs/model §3).
#[derive(Debug, Clone, Copy)]
struct ScaledFrequency {
    /// g(z).
    g: f64,
    /// dg/dz.
    dg: f64,
    /// d²g/dz².
    d2g: f64,
    /// sin z.
    sin_z: f64,
    /// cos z.
    cos_z: f64,
}

/// g and its first two derivatives at z (one sin/cos), for a = kL/T and β = M/(mL).
#[inline]
fn scaled_frequency_function(a: f64, beta: f64, z: f64) -> ScaledFrequency {
    let (s, c) = z.sin_cos();
    // A(z) = a − βz² and sinc with their derivatives; (z sinc)″ = −sin z gives
    // sinc″ = −sinc − 2 sinc′/z.
    let amp = a - beta * z * z;
    let (sc, dsc, d2sc) = if z.abs() < 1e-4 {
        (1.0 - z * z / 6.0, -z / 3.0, -1.0 / 3.0 + z * z / 10.0)
    } else {
        let sc = s / z;
        let dsc = (c - sc) / z;
        (sc, dsc, -sc - 2.0 * dsc / z)
    };
    ScaledFrequency {
        g: amp * sc + c,
        dg: -2.0 * beta * z * sc + amp * dsc - s,
        d2g: -2.0 * beta * sc - 4.0 * beta * z * dsc + amp * d2sc - c,
        sin_z: s,
        cos_z: c,
    }
}

/// The frequency function F(λ) of eq. 9 [N/m], exactly as printed (for tests and scans).
pub fn frequency_function(p: &Params, length_m: f64, lambda_per_m: f64) -> f64 {
    let t = p.bottom_tension_n();
    let m = p.mass_per_length_kg_per_m();
    let z = lambda_per_m * length_m;
    (p.guide_stiffness_n_per_m - p.car_mass_kg / m * t * lambda_per_m * lambda_per_m) * z.sin()
        + t * lambda_per_m * z.cos()
}

/// λ_n [1/m], the n-th positive root (n ≥ 1) of the frequency equation at length L \[m\].
///
/// The root is bracketed in ((n−1)π/L, nπ/L) and refined by Halley's method (Newton's as a
/// fallback) safeguarded by bisection, to round-off. Errors if `n = 0`, `L ≤ 0` or the bracket has no sign change.
pub fn eigenvalue(p: &Params, length_m: f64, n: usize) -> Result<f64> {
    eigenvalue_near(p, length_m, n, None)
}

/// [`eigenvalue`] with the iteration started from `guess` = λL (e.g. the root at a nearby
/// length), which saves most iterations on the hot path; the bracket safeguard and stopping rule are unchanged.
pub fn eigenvalue_near(p: &Params, length_m: f64, n: usize, guess: Option<f64>) -> Result<f64> {
    Ok(root_near(p, length_m, n, guess)?.eigenvalue_per_m)
}

/// A root of the frequency equation with sin and cos of z = λL (which the closed forms need;
/// the root search has them at hand).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    /// λ [1/m].
    pub eigenvalue_per_m: f64,
    /// sin(λL).
    pub sin_z: f64,
    /// cos(λL).
    pub cos_z: f64,
}

/// [`eigenvalue_near`] returning the [`Root`] with its sine and cosine.
pub fn root_near(p: &Params, length_m: f64, n: usize, guess: Option<f64>) -> Result<Root> {
    root_near_with_tension(p, length_m, n, guess, p.bottom_tension_n())
}

/// [`root_near`] for the tension T_Md \[N\] in eq. 9 (T_Md = (M + m_d)(g − a(t)) along a
/// trip; (M + m_d)g for the modes of the car at rest, docs/model §10.4).
pub fn root_near_with_tension(
    p: &Params,
    length_m: f64,
    n: usize,
    guess: Option<f64>,
    tension: f64,
) -> Result<Root> {
    if n == 0 {
        return Err(CablersError::invalid("mode", 0, "must be ≥ 1"));
    }
    if !(length_m > 0.0 && length_m.is_finite()) {
        return Err(CablersError::invalid(
            "length_m",
            length_m,
            "must be finite and > 0",
        ));
    }
    let a = p.guide_stiffness_n_per_m * length_m / tension;
    let beta = p.car_mass_kg / (p.mass_per_length_kg_per_m() * length_m);
    let mut lo = (n - 1) as f64 * PI;
    let mut hi = n as f64 * PI;
    // Sign of g at the low end: (−1)^(n−1) (g(0) = a + 1 > 0 for n = 1).
    let sign_lo = if n.is_multiple_of(2) { -1.0 } else { 1.0 };
    // g(nπ) = (−1)ⁿ exactly, opposite to the low end; the f64 nπ is off by |ε| ≤ 4.5e-16 n, so
    // |g(hi) − (−1)ⁿ| ≤ |A(hi)| 4.5e-16 n / hi + ε²: the sign is certain unless |A| is huge,
    // and g(hi) is evaluated only then.
    let amp_hi = a - beta * hi * hi;
    if amp_hi.abs() * 4.5e-16 * n as f64 >= 0.5 * hi
        && scaled_frequency_function(a, beta, hi).g * sign_lo >= 0.0
    {
        return Err(CablersError::RootNotBracketed { mode: n, length_m });
    }
    let mut z = match guess {
        Some(g) if g > lo && g < hi => g,
        _ => 0.5 * (lo + hi),
    };
    let (mut sin_z, mut cos_z) = (f64::NAN, f64::NAN);
    for _ in 0..200 {
        let f = scaled_frequency_function(a, beta, z);
        (sin_z, cos_z) = (f.sin_z, f.cos_z);
        if f.g == 0.0 {
            break;
        }
        if f.g * sign_lo > 0.0 {
            lo = z;
        } else {
            hi = z;
        }
        // Halley's step (cubic convergence; Newton's where its denominator degenerates), kept in
        // the bracket by bisection.
        let halley_den = 2.0 * f.dg * f.dg - f.g * f.d2g;
        let (trial, is_halley) = if halley_den > 0.0 && halley_den.is_finite() {
            (z - 2.0 * f.g * f.dg / halley_den, true)
        } else {
            (z - f.g / f.dg, false)
        };
        // A step may land on a bracket end (it is the last iterate there, not a bisection).
        let in_bracket = trial >= lo && trial <= hi && trial.is_finite();
        let next = if in_bracket { trial } else { 0.5 * (lo + hi) };
        let delta = next - z;
        let step = delta.abs();
        z = next;
        // After a Halley step δ the error is O(δ³), after a Newton step O(δ²): below 1e-6 z and
        // 1e-9 z respectively that is ~1e-18 z, beyond round-off, so the iterate just taken is
        // final.
        let converged = in_bracket && step < if is_halley { 1e-6 } else { 1e-9 } * z.abs();
        if converged || step <= 2.0 * f64::EPSILON * z.abs() || hi - lo <= 2.0 * f64::EPSILON * hi {
            // sin, cos at the final z from those at the previous one: |δ| < 1e-6 z < 3.2e-6 n
            // (or round-off small), so the series to δ⁵ is exact to δ⁶/720 < 1.5e-36 n⁶.
            let d2 = delta * delta;
            let cos_d = 1.0 - 0.5 * d2 * (1.0 - d2 / 12.0);
            let sin_d = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0));
            (sin_z, cos_z) = (sin_z * cos_d + cos_z * sin_d, cos_z * cos_d - sin_z * sin_d);
            if !converged && step > 1e-6 * z.abs() {
                (sin_z, cos_z) = z.sin_cos();
            }
            break;
        }
    }
    if !sin_z.is_finite() {
        (sin_z, cos_z) = z.sin_cos();
    }
    Ok(Root {
        eigenvalue_per_m: z / length_m,
        sin_z,
        cos_z,
    })
}

/// Everything the single-mode model needs about mode r at one length (docs/model §3, §5).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModalProperties {
    /// Cable length L \[m\].
    pub length_m: f64,
    /// Mode number r.
    pub mode: usize,
    /// λ_r [1/m].
    pub eigenvalue_per_m: f64,
    /// S_rr = ∫U² dx \[m\].
    pub shape_integral_m: f64,
    /// κ_rr = ∫U′² dx [1/m].
    pub kappa_per_m: f64,
    /// Γ_rr = ∫U″U dx [1/m].
    pub gamma_per_m: f64,
    /// W_rr = ∫U′U dx [–].
    pub w_integral: f64,
    /// H_rr = ∫x U″U dx [–].
    pub h_integral: f64,
    /// I₁ = ∫U dx \[m\].
    pub i1_m: f64,
    /// I₂ = ∫x U dx \[m²\].
    pub i2_m2: f64,
    /// U_r(L) = sin(λL) [–].
    pub end_value: f64,
    /// U_r′(L) = λ cos(λL) [1/m].
    pub end_slope_per_m: f64,
    /// C_rr = Γ_rr − U′(L)U(L) [1/m] (= −κ_rr).
    pub c_per_m: f64,
    /// Modal mass m_r = m S + M U(L)² \[kg\].
    pub modal_mass_kg: f64,
    /// ω_r = λ √(T_Md/m) [rad/s].
    pub omega_rad_per_s: f64,
    /// k_r = m_r ω_r² [N/m].
    pub modal_stiffness_n_per_m: f64,
    /// K_rr = m[g W_rr + (g − a)(H_rr − L Γ_rr)] [N/m].
    pub geometric_stiffness_n_per_m: f64,
    /// ω̃_r = √((k_r + K_rr)/m_r) [rad/s].
    pub omega_tilde_rad_per_s: f64,
    /// c̃_r = 2 m_r ζ_r ω̃_r [N s/m].
    pub modal_damping_n_s_per_m: f64,
    /// W_L = W((Z₀ − L)/Z₀), the building's bending shape at the car [–].
    pub bending_at_car: f64,
    /// w = (W_L − 1)/L [1/m].
    pub w_per_m: f64,
    /// Printed excitation coefficient b⁰_r (eq. 10).
    pub b0: f64,
    /// Printed excitation coefficient b¹_r (eq. 10).
    pub b1: f64,
    /// Printed excitation coefficient b²_r (eq. 10).
    pub b2: f64,
    /// Excitation coefficients (e₀, e₁, e₂) of v₀, v̇₀, v̈₀ used by the chosen formulation (§4, §5).
    pub excitation: [f64; 3],
    /// Strain coefficient of q v₀: s_qv = w U(L) ("paper") or w U(L)/L ("consistent") (§5.1).
    pub strain_qv: f64,
}

/// The building's bending shape W(η) = 3η² − 2η³ at the car's height, η = (Z₀ − L)/Z₀ (§2).
#[inline]
pub fn bending_at_car(p: &Params, length_m: f64) -> f64 {
    let eta = (p.building_height_m - length_m) / p.building_height_m;
    eta * eta * (3.0 - 2.0 * eta)
}

/// Modal properties of mode r at length L \[m\], from the closed forms of docs/model §3.
pub fn modal_properties(p: &Params, length_m: f64, r: usize) -> Result<ModalProperties> {
    let lam = eigenvalue(p, length_m, r)?;
    Ok(modal_properties_from_eigenvalue(p, length_m, r, lam))
}

/// The closed forms of docs/model §3 given the root λ_r of the frequency equation.
pub fn modal_properties_from_eigenvalue(
    p: &Params,
    length_m: f64,
    r: usize,
    lam: f64,
) -> ModalProperties {
    let (sin_z, cos_z) = (lam * length_m).sin_cos();
    modal_properties_from_root(
        p,
        length_m,
        r,
        Root {
            eigenvalue_per_m: lam,
            sin_z,
            cos_z,
        },
    )
}

/// The closed forms of docs/model §3 given the root with its sine and cosine.
pub fn modal_properties_from_root(
    p: &Params,
    length_m: f64,
    r: usize,
    root: Root,
) -> ModalProperties {
    modal_closed_forms(
        p,
        length_m,
        r,
        root,
        p.speed_m_per_s,
        p.acceleration_m_per_s2,
    )
}

/// The closed forms of docs/model §3 for mode r at length L \[m\] given its root, with the
/// speed V [m/s] and acceleration a [m/s²] at that instant (the tension is (M + m_d)(g − a)).
#[inline(always)]
pub fn modal_closed_forms(
    p: &Params,
    length_m: f64,
    r: usize,
    root: Root,
    speed_m_per_s: f64,
    acceleration_m_per_s2: f64,
) -> ModalProperties {
    let lam = root.eigenvalue_per_m;
    let l = length_m;
    let m = p.mass_per_length_kg_per_m();
    let acc = acceleration_m_per_s2;
    let tension = (p.car_mass_kg + p.tmd_mass_kg) * (p.gravity_m_per_s2 - acc);
    let g = p.gravity_m_per_s2;
    let (sz, cz) = (root.sin_z, root.cos_z);
    let (s2z, c2z) = (2.0 * sz * cz, (cz - sz) * (cz + sz));
    // Reciprocals once (this runs at every right-hand-side stage; divisions are slow).
    let (inv_lam, inv_l) = (1.0 / lam, 1.0 / l);
    let s2z_4lam = 0.25 * s2z * inv_lam; // sin 2z / (4λ)
    let shape = 0.5 * l - s2z_4lam;
    let kappa = lam * lam * (0.5 * l + s2z_4lam);
    let gamma = -lam * lam * shape;
    let w_int = 0.5 * sz * sz;
    let h_int =
        -lam * lam * (0.25 * l * l - l * s2z_4lam - 0.125 * (c2z - 1.0) * inv_lam * inv_lam);
    let i1 = (1.0 - cz) * inv_lam;
    let i2 = (sz * inv_lam - l * cz) * inv_lam;
    let end_value = sz;
    let end_slope = lam * cz;
    let c_rr = gamma - end_slope * end_value;
    let modal_mass = m * shape + p.car_mass_kg * end_value * end_value;
    let wave_speed_sq = tension / m;
    let omega = lam * wave_speed_sq.sqrt();
    let modal_stiffness = modal_mass * lam * lam * wave_speed_sq; // m_r ω²
    let geometric = m * (g * w_int + (g - acc) * (h_int - l * gamma));
    let omega_tilde = ((modal_stiffness + geometric) / modal_mass).sqrt();
    let bending = bending_at_car(p, l);
    let w = (bending - 1.0) * inv_l;
    let inv_rpi = 1.0 / (r as f64 * PI);
    let parity = if r.is_multiple_of(2) { 1.0 } else { -1.0 }; // (−1)^r
    let b0 = 2.0 * g * inv_rpi * w * (parity - 1.0);
    let b1 = 4.0 * speed_m_per_s * inv_rpi * w * (parity - 1.0);
    let b2 = 2.0 * inv_rpi * (parity * bending - 1.0);
    let (excitation, strain_qv) = match p.formulation {
        Formulation::Paper => ([b0, b1, b2], w * end_value),
        Formulation::Frozen | Formulation::Consistent => (
            // docs/model §5.2: projections on U_r with the boundary terms at x = L.
            [
                -m * g * w * i1
                    - tension * w * end_value
                    - p.tmd_stiffness_n_per_m * bending * end_value,
                -2.0 * m * speed_m_per_s * w * i1 - p.tmd_damping_n_s_per_m * bending * end_value,
                -m * (i1 + w * i2) - p.car_mass_kg * bending * end_value,
            ],
            w * end_value * inv_l,
        ),
    };
    ModalProperties {
        length_m: l,
        mode: r,
        eigenvalue_per_m: lam,
        shape_integral_m: shape,
        kappa_per_m: kappa,
        gamma_per_m: gamma,
        w_integral: w_int,
        h_integral: h_int,
        i1_m: i1,
        i2_m2: i2,
        end_value,
        end_slope_per_m: end_slope,
        c_per_m: c_rr,
        modal_mass_kg: modal_mass,
        omega_rad_per_s: omega,
        modal_stiffness_n_per_m: modal_stiffness,
        geometric_stiffness_n_per_m: geometric,
        omega_tilde_rad_per_s: omega_tilde,
        modal_damping_n_s_per_m: 2.0 * modal_mass * p.cable_damping_ratio * omega_tilde,
        bending_at_car: bending,
        w_per_m: w,
        b0,
        b1,
        b2,
        excitation,
        strain_qv,
    }
}

/// Which modal frequency a tuning or resonance refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TuningFrequency {
    /// ω_r, the string frequency.
    Omega,
    /// ω̃_r, including the geometric stiffness K_rr.
    OmegaTilde,
}

impl TuningFrequency {
    /// Parses `"omega"` or `"omega_tilde"`.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "omega" => Ok(TuningFrequency::Omega),
            "omega_tilde" => Ok(TuningFrequency::OmegaTilde),
            other => Err(CablersError::invalid(
                "frequency",
                format!("{other:?}"),
                "must be \"omega\" or \"omega_tilde\"",
            )),
        }
    }
    fn of(self, m: &ModalProperties) -> f64 {
        match self {
            TuningFrequency::Omega => m.omega_rad_per_s,
            TuningFrequency::OmegaTilde => m.omega_tilde_rad_per_s,
        }
    }
}

/// A TMD designed by the classic recipe (docs/model §5.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TmdTuning {
    /// Length at which the TMD is tuned \[m\].
    pub length_m: f64,
    /// Effective mass ratio μ = m_d U(L)²/m_r [–].
    pub mass_ratio: f64,
    /// Frequency the TMD is tuned to [rad/s].
    pub target_omega_rad_per_s: f64,
    /// m_d = μ m_r / U(L)² \[kg\].
    pub mass_kg: f64,
    /// k_d = m_d (ω/(1 + μ))² [N/m].
    pub stiffness_n_per_m: f64,
    /// c_d = 2 m_d ζ_d ω/(1 + μ) [N s/m].
    pub damping_n_s_per_m: f64,
    /// ζ_d = √(3μ/(8(1 + μ)³)) [–].
    pub damping_ratio: f64,
}

/// Tunes a TMD to mode `p.mode` at length L \[m\] (docs/model §5.4). The modal properties are those
/// of `p` as given (its T_Md includes its current `tmd_mass_kg`; the recipe is not iterated).
pub fn tune_tmd(
    p: &Params,
    length_m: f64,
    mass_ratio: f64,
    frequency: TuningFrequency,
) -> Result<TmdTuning> {
    if !(mass_ratio > 0.0 && mass_ratio.is_finite()) {
        return Err(CablersError::invalid(
            "mass_ratio",
            mass_ratio,
            "must be finite and > 0",
        ));
    }
    check_length(p, length_m)?;
    let modal = modal_properties(p, length_m, p.mode)?;
    let omega = frequency.of(&modal);
    let mu = mass_ratio;
    let mass = mu * modal.modal_mass_kg / (modal.end_value * modal.end_value);
    let zeta = (3.0 * mu / (8.0 * (1.0 + mu).powi(3))).sqrt();
    Ok(TmdTuning {
        length_m,
        mass_ratio: mu,
        target_omega_rad_per_s: omega,
        mass_kg: mass,
        stiffness_n_per_m: mass * (omega / (1.0 + mu)).powi(2),
        damping_n_s_per_m: 2.0 * mass * zeta * omega / (1.0 + mu),
        damping_ratio: zeta,
    })
}

/// Checks 0 < L < Z₀ for a length given directly.
pub fn check_length(p: &Params, length_m: f64) -> Result<()> {
    if length_m.is_finite() && length_m > 0.0 && length_m < p.building_height_m {
        Ok(())
    } else {
        Err(CablersError::invalid(
            "length_m",
            length_m,
            format!(
                "must lie in (0, building_height_m = {})",
                p.building_height_m
            ),
        ))
    }
}

/// The shortest length L in (0, Z₀) at which the chosen frequency of mode `p.mode` equals the sway
/// frequency Ω₀ \[m\]: a scan of 400 points, then bisection to round-off.
pub fn resonance_length(p: &Params, frequency: TuningFrequency) -> Result<f64> {
    let omega0 = p.sway_omega_rad_per_s();
    let detuning =
        |l: f64| -> Result<f64> { Ok(frequency.of(&modal_properties(p, l, p.mode)?) - omega0) };
    let n = 400;
    let z0 = p.building_height_m;
    let mut lo = z0 * 1e-3;
    let mut f_lo = detuning(lo)?;
    for i in 1..n {
        let hi = z0 * i as f64 / n as f64;
        let f_hi = detuning(hi)?;
        if f_lo == 0.0 {
            return Ok(lo);
        }
        if f_lo * f_hi < 0.0 {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if mid <= a || mid >= b {
                    break;
                }
                if detuning(mid)? * f_lo > 0.0 {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            return Ok(0.5 * (a + b));
        }
        lo = hi;
        f_lo = f_hi;
    }
    Err(CablersError::invalid(
        "sway_frequency_hz",
        p.sway_frequency_hz,
        format!(
            "no cable length in (0, building_height_m = {z0}) puts mode {} in resonance",
            p.mode
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn reference_values_model_md_section_3() {
        let p = Params::paper();
        let m = modal_properties(&p, 58.66, 1).unwrap();
        assert!(rel(m.eigenvalue_per_m, 0.010294671102) < 1e-9);
        assert!(rel(m.omega_tilde_rad_per_s, 0.7603295426) < 1e-9);
        assert!(rel(m.modal_mass_kg, 2269.025415) < 1e-9);
        assert!(rel(m.geometric_stiffness_n_per_m, 22.04209253) < 1e-9);
        assert!(rel(m.b2, -1.191712403) < 1e-9);
        let m = modal_properties(&p, 161.0, 1).unwrap();
        assert!(rel(m.eigenvalue_per_m, 0.008915552147) < 1e-9);
        assert!(rel(m.modal_stiffness_n_per_m, 3239.677522) < 1e-9);
        assert!(rel(m.kappa_per_m, 6.994909459e-3) < 1e-9);
    }

    #[test]
    fn root_is_a_root_and_c_is_minus_kappa() {
        let p = Params::paper();
        for i in 0..50 {
            let l = 20.0 + 4.8 * i as f64;
            for n in 1..=6 {
                let lam = eigenvalue(&p, l, n).unwrap();
                assert!(lam * l > (n - 1) as f64 * PI && lam * l < n as f64 * PI);
                let t = p.bottom_tension_n();
                let scale = p.guide_stiffness_n_per_m
                    + p.car_mass_kg / p.mass_per_length_kg_per_m() * t * lam * lam
                    + t * lam;
                assert!(frequency_function(&p, l, lam).abs() < 1e-12 * scale);
                let m = modal_properties_from_eigenvalue(&p, l, n, lam);
                assert!((m.c_per_m + m.kappa_per_m).abs() < 1e-12 * m.kappa_per_m);
            }
        }
    }

    #[test]
    fn resonance_lengths_model_md_section_5() {
        let p = Params::paper();
        let lt = resonance_length(&p, TuningFrequency::OmegaTilde).unwrap();
        let lo = resonance_length(&p, TuningFrequency::Omega).unwrap();
        assert!((lt - 166.87).abs() < 0.01, "{lt}");
        assert!((lo - 149.20).abs() < 0.01, "{lo}");
    }

    #[test]
    fn tmd_recipe_model_md_section_5() {
        let p = Params::paper();
        let t = tune_tmd(&p, 161.0, 0.05, TuningFrequency::OmegaTilde).unwrap();
        assert!((t.mass_kg - 387.03).abs() < 0.01);
        assert!((t.stiffness_n_per_m - 154.16).abs() < 0.01);
        assert!((t.damping_n_s_per_m - 62.17).abs() < 0.01);
        assert!((t.damping_ratio - 0.12727).abs() < 1e-5);
        let t = tune_tmd(&p, 161.0, 0.05, TuningFrequency::Omega).unwrap();
        assert!((t.stiffness_n_per_m - 149.65).abs() < 0.01);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(2000)
        ))]

        /// Over wide parameter ranges the root is always bracketed, found without panicking, and
        /// satisfies the frequency equation to round-off.
        #[test]
        fn root_always_bracketed_and_exact(
            length in 0.5f64..2000.0,
            guide in 0.0f64..1e6,
            car in 1.0f64..1e5,
            rope_mass in 0.05f64..100.0,
            ropes in 1usize..20,
            tmd in 1e-3f64..1e4,
            n in 1usize..12,
            guess in proptest::option::of(0.0f64..40.0),
        ) {
            let p = Params {
                guide_stiffness_n_per_m: guide,
                car_mass_kg: car,
                rope_mass_per_length_kg_per_m: rope_mass,
                rope_count: ropes,
                tmd_mass_kg: tmd,
                ..Params::paper()
            };
            let lam = eigenvalue_near(&p, length, n, guess).unwrap();
            let z = lam * length;
            prop_assert!(z > (n - 1) as f64 * PI && z < n as f64 * PI);
            let t = p.bottom_tension_n();
            let scale = guide + car / p.mass_per_length_kg_per_m() * t * lam * lam + t * lam;
            prop_assert!(frequency_function(&p, length, lam).abs() <= 1e-11 * scale);
            let cold = eigenvalue(&p, length, n).unwrap();
            prop_assert!((cold - lam).abs() <= 8.0 * f64::EPSILON * lam);
            // The sine and cosine carried out of the iteration are those of λL.
            let root = root_near(&p, length, n, guess).unwrap();
            let zr = root.eigenvalue_per_m * length;
            prop_assert!((root.sin_z - zr.sin()).abs() <= 1e-14, "{} {}", root.sin_z, zr.sin());
            prop_assert!((root.cos_z - zr.cos()).abs() <= 1e-14, "{} {}", root.cos_z, zr.cos());
        }
    }
}
