//! Model parameters (docs/model §1) and their validation.
//!
//! Field names and defaults are exactly those of the Python dataclass `cablers.Params`.

use crate::error::{CablersError, Result};
use crate::excitation::{DeterministicSway, Filter};
use crate::travel::{Kinematics, Travel};
use std::f64::consts::PI;

/// Which form of the equations to use (docs/model §5, §10.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Formulation {
    /// The equations as printed in the paper (they reproduce its figures; docs/model §4).
    Paper,
    /// The dimensionally consistent projection with L frozen inside the time derivatives
    /// (docs/model §5, §9) — kept for comparison; 15–30 % off the moving-boundary PDE.
    Frozen,
    /// The consistent projection on the modes of the car at rest with every transport and
    /// slow-time term of the moving cable (docs/model §10.2): the physical model, the default.
    Consistent,
}

impl Formulation {
    /// Parses `"paper"`, `"frozen"` or `"consistent"`.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Formulation::Paper),
            "frozen" => Ok(Formulation::Frozen),
            "consistent" => Ok(Formulation::Consistent),
            other => Err(CablersError::invalid(
                "formulation",
                format!("{other:?}"),
                "must be \"paper\", \"frozen\" or \"consistent\"",
            )),
        }
    }

    /// The name `parse` reads.
    pub fn name(self) -> &'static str {
        match self {
            Formulation::Paper => "paper",
            Formulation::Frozen => "frozen",
            Formulation::Consistent => "consistent",
        }
    }
}

/// The parameters of the hoist cable, car, TMD, sway and run (docs/model §1). SI units throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Number of ropes n_r acting together (m = n_r m₁, EA = n_r EA₁).
    pub rope_count: usize,
    /// Mass per unit length of one rope m₁ [kg/m].
    pub rope_mass_per_length_kg_per_m: f64,
    /// Axial stiffness of one rope EA₁ \[N\]; 0 is the linear limit.
    pub rope_axial_stiffness_n: f64,
    /// Car (main) mass M at the lower end \[kg\].
    pub car_mass_kg: f64,
    /// Downward transport speed V [m/s]; negative is upward travel.
    pub speed_m_per_s: f64,
    /// Transport acceleration a [m/s²].
    pub acceleration_m_per_s2: f64,
    /// Gravitational acceleration g [m/s²].
    pub gravity_m_per_s2: f64,
    /// Height of the host structure Z₀ \[m\].
    pub building_height_m: f64,
    /// Cable length at t = 0, L₀ \[m\].
    pub initial_length_m: f64,
    /// Lateral guide spring at the car k [N/m].
    pub guide_stiffness_n_per_m: f64,
    /// Sway frequency f₀ \[Hz\]; Ω₀ = 2π f₀.
    pub sway_frequency_hz: f64,
    /// Sway amplitude at the top A₀ \[m\].
    pub sway_amplitude_m: f64,
    /// Structural damping ratio ζ_r of the cable mode [–].
    pub cable_damping_ratio: f64,
    /// TMD mass m_d \[kg\].
    pub tmd_mass_kg: f64,
    /// TMD stiffness k_d [N/m].
    pub tmd_stiffness_n_per_m: f64,
    /// TMD damping c_d [N s/m].
    pub tmd_damping_n_s_per_m: f64,
    /// First mode kept, r ≥ 1.
    pub mode: usize,
    /// Number of modes kept N ≥ 1 (the solvers implement N = 1, the paper's model).
    pub mode_count: usize,
    /// End of the run t_end \[s\].
    pub duration_s: f64,
    /// Damping ratio ζ_f of the second-order sway filter [–] (eq. 13).
    pub filter_damping_ratio: f64,
    /// Intensity S₀ of the white noise driving the filter [m²/s³] (eq. 13).
    pub noise_intensity_m2_per_s3: f64,
    /// Printed or consistent equations (docs/model §5).
    pub formulation: Formulation,
    /// The travel profile; `None`: L₀ + V t + a t²/2 from the scalar fields (docs/model §11).
    pub travel: Option<Travel>,
    /// The deterministic sway; `None`: the harmonic A₀ sin Ω₀t of the scalar fields (§12).
    pub sway: Option<DeterministicSway>,
    /// The stochastic sway filter; `None`: the paper's filter of eq. 13–14 (§6, §12).
    pub sway_filter: Option<Filter>,
}

impl Default for Params {
    /// The paper's cable, car, TMD and run (docs/model §1) with the physical model: formulation
    /// `"consistent"` and two modes (docs/model §10.4).
    fn default() -> Self {
        Params {
            formulation: Formulation::Consistent,
            mode_count: 2,
            ..Params::paper()
        }
    }
}

impl Params {
    /// The paper's case exactly: its values (docs/model §1), the printed equations (`"paper"`)
    /// and one mode.
    pub fn paper() -> Self {
        Params {
            rope_count: 6,
            rope_mass_per_length_kg_per_m: 2.18,
            rope_axial_stiffness_n: 22.889e6,
            car_mass_kg: 6768.0,
            speed_m_per_s: 2.5,
            acceleration_m_per_s2: 0.0,
            gravity_m_per_s2: 9.81,
            building_height_m: 261.86,
            initial_length_m: 58.66,
            guide_stiffness_n_per_m: 2800.0,
            sway_frequency_hz: 0.105,
            sway_amplitude_m: 0.1,
            cable_damping_ratio: 0.01,
            tmd_mass_kg: 382.85,
            tmd_stiffness_n_per_m: 150.20,
            tmd_damping_n_s_per_m: 61.04,
            mode: 1,
            mode_count: 1,
            duration_s: 80.0,
            filter_damping_ratio: 0.001,
            noise_intensity_m2_per_s3: 0.9,
            formulation: Formulation::Paper,
            travel: None,
            sway: None,
            sway_filter: None,
        }
    }
}

impl Params {
    /// Mass per unit length of the cable m = n_r m₁ [kg/m].
    pub fn mass_per_length_kg_per_m(&self) -> f64 {
        self.rope_count as f64 * self.rope_mass_per_length_kg_per_m
    }
    /// Axial stiffness of the cable EA = n_r EA₁ \[N\].
    pub fn axial_stiffness_n(&self) -> f64 {
        self.rope_count as f64 * self.rope_axial_stiffness_n
    }
    /// Sway angular frequency Ω₀ = 2π f₀ [rad/s].
    pub fn sway_omega_rad_per_s(&self) -> f64 {
        2.0 * PI * self.sway_frequency_hz
    }
    /// Tension at the car T_Md = (M + m_d)(g − a) \[N\] (eq. 9).
    pub fn bottom_tension_n(&self) -> f64 {
        (self.car_mass_kg + self.tmd_mass_kg) * (self.gravity_m_per_s2 - self.acceleration_m_per_s2)
    }
    /// Mass that moves with u_M, M + m_d \[kg\].
    pub fn suspended_mass_kg(&self) -> f64 {
        self.car_mass_kg + self.tmd_mass_kg
    }
    /// The travel profile: `travel`, or L₀ + V t + a t²/2 from the scalar fields (§11).
    pub fn travel_profile(&self) -> Travel {
        self.travel.clone().unwrap_or_else(|| {
            Travel::constant_acceleration(
                self.initial_length_m,
                self.speed_m_per_s,
                self.acceleration_m_per_s2,
            )
        })
    }

    /// The deterministic sway: `sway`, or the harmonic of the scalar fields (§12).
    pub fn deterministic_sway(&self) -> DeterministicSway {
        self.sway
            .clone()
            .unwrap_or_else(|| DeterministicSway::harmonic(self))
    }

    /// The stochastic sway filter: `sway_filter`, or the paper's filter (§6, §12).
    pub fn filter(&self) -> Result<Filter> {
        match &self.sway_filter {
            Some(f) => Ok(f.clone()),
            None => Filter::paper(self),
        }
    }

    /// Cable length L(t) \[m\] (one-off evaluations; solvers hold the profile).
    pub fn length_m(&self, t_s: f64) -> f64 {
        self.travel_profile().length_m(t_s)
    }

    /// L, V and a at t (one-off evaluations; solvers hold the profile).
    pub fn kinematics(&self, t_s: f64) -> Kinematics {
        self.travel_profile().at(t_s)
    }

    /// Checks every rule of docs/model §1 except the stochastic one (eq. 14).
    pub fn validate(&self) -> Result<()> {
        let finite: [(&str, f64); 18] = [
            (
                "rope_mass_per_length_kg_per_m",
                self.rope_mass_per_length_kg_per_m,
            ),
            ("rope_axial_stiffness_n", self.rope_axial_stiffness_n),
            ("car_mass_kg", self.car_mass_kg),
            ("speed_m_per_s", self.speed_m_per_s),
            ("acceleration_m_per_s2", self.acceleration_m_per_s2),
            ("gravity_m_per_s2", self.gravity_m_per_s2),
            ("building_height_m", self.building_height_m),
            ("initial_length_m", self.initial_length_m),
            ("guide_stiffness_n_per_m", self.guide_stiffness_n_per_m),
            ("sway_frequency_hz", self.sway_frequency_hz),
            ("sway_amplitude_m", self.sway_amplitude_m),
            ("cable_damping_ratio", self.cable_damping_ratio),
            ("tmd_mass_kg", self.tmd_mass_kg),
            ("tmd_stiffness_n_per_m", self.tmd_stiffness_n_per_m),
            ("tmd_damping_n_s_per_m", self.tmd_damping_n_s_per_m),
            ("duration_s", self.duration_s),
            ("filter_damping_ratio", self.filter_damping_ratio),
            ("noise_intensity_m2_per_s3", self.noise_intensity_m2_per_s3),
        ];
        for (name, value) in finite {
            if !value.is_finite() {
                return Err(CablersError::invalid(name, value, "must be finite"));
            }
        }
        if self.rope_count == 0 {
            return Err(CablersError::invalid("rope_count", 0, "must be ≥ 1"));
        }
        if self.mode == 0 {
            return Err(CablersError::invalid("mode", 0, "must be ≥ 1"));
        }
        if self.mode_count == 0 {
            return Err(CablersError::invalid("mode_count", 0, "must be ≥ 1"));
        }
        let positive = [
            (
                "rope_mass_per_length_kg_per_m",
                self.rope_mass_per_length_kg_per_m,
            ),
            ("car_mass_kg", self.car_mass_kg),
            ("tmd_mass_kg", self.tmd_mass_kg),
            ("building_height_m", self.building_height_m),
            ("sway_frequency_hz", self.sway_frequency_hz),
            ("duration_s", self.duration_s),
        ];
        for (name, value) in positive {
            if value <= 0.0 {
                return Err(CablersError::invalid(name, value, "must be > 0"));
            }
        }
        let non_negative = [
            ("rope_axial_stiffness_n", self.rope_axial_stiffness_n),
            ("guide_stiffness_n_per_m", self.guide_stiffness_n_per_m),
            ("tmd_stiffness_n_per_m", self.tmd_stiffness_n_per_m),
            ("tmd_damping_n_s_per_m", self.tmd_damping_n_s_per_m),
            ("sway_amplitude_m", self.sway_amplitude_m),
            ("cable_damping_ratio", self.cable_damping_ratio),
            ("filter_damping_ratio", self.filter_damping_ratio),
            ("noise_intensity_m2_per_s3", self.noise_intensity_m2_per_s3),
        ];
        for (name, value) in non_negative {
            if value < 0.0 {
                return Err(CablersError::invalid(name, value, "must be ≥ 0"));
            }
        }
        if self.gravity_m_per_s2 <= self.acceleration_m_per_s2 {
            return Err(CablersError::invalid(
                "acceleration_m_per_s2",
                self.acceleration_m_per_s2,
                format!(
                    "must be < gravity_m_per_s2 = {} (the cable must stay in tension)",
                    self.gravity_m_per_s2
                ),
            ));
        }
        if self.mode_count > crate::layout::Layout::MAX_MODES {
            return Err(CablersError::invalid(
                "mode_count",
                self.mode_count,
                format!("must be ≤ {}", crate::layout::Layout::MAX_MODES),
            ));
        }
        self.validate_models()?;
        match &self.travel {
            None => self.validate_length_history()?,
            Some(travel) => self.validate_travel(travel)?,
        }
        if let Some(sway) = &self.sway {
            sway.validate(self.duration_s)?;
        }
        self.validate_derived()
    }

    /// The derived quantities the mode shapes need must be finite and non-degenerate: T_Md > 0,
    /// m, EA finite, and the frequency equation's coefficients kL/T and M/(mL) finite over the run.
    fn validate_derived(&self) -> Result<()> {
        let tension = self.bottom_tension_n();
        if !(tension.is_finite() && tension > 0.0 && tension >= f64::MIN_POSITIVE * 1e10) {
            return Err(CablersError::invalid(
                "gravity_m_per_s2",
                self.gravity_m_per_s2,
                format!(
                    "gives a tension at the car (M + m_d)(g − a) = {tension:e} N, which must be \
                     finite and positive (check car_mass_kg, tmd_mass_kg, acceleration_m_per_s2)"
                ),
            ));
        }
        let m = self.mass_per_length_kg_per_m();
        let ea = self.axial_stiffness_n();
        for (name, value, derived) in [
            (
                "rope_mass_per_length_kg_per_m",
                self.rope_mass_per_length_kg_per_m,
                m,
            ),
            ("rope_axial_stiffness_n", self.rope_axial_stiffness_n, ea),
        ] {
            if !derived.is_finite() {
                return Err(CablersError::invalid(
                    name,
                    value,
                    "times rope_count overflows",
                ));
            }
        }
        // The frequency equation's coefficients over the run (L lies in (0, Z₀)).
        let a = self.guide_stiffness_n_per_m * self.building_height_m / tension;
        let travel = self.travel_profile();
        let ((min_length, _), (max_length, _), _, _) = travel.extremes(self.duration_s);
        let beta = self.car_mass_kg / (m * min_length);
        let omega2 = tension / m;
        if !(a.is_finite()
            && beta.is_finite()
            && beta < 1e200
            && omega2.is_finite()
            && omega2 > 0.0)
        {
            return Err(CablersError::invalid(
                "rope_mass_per_length_kg_per_m",
                self.rope_mass_per_length_kg_per_m,
                format!(
                    "with the other parameters makes the frequency equation degenerate \
                     (kZ₀/T = {a:e}, M/(mL) = {beta:e}, T/m = {omega2:e} must be finite and > 0)"
                ),
            ));
        }
        // The mode must exist and be stable (k_r + K_rr > 0) along the run; L is monotone
        // between its extremes, so the ends and the turning point of L(t) cover it.
        let mut lengths = vec![
            self.initial_length_m,
            travel.length_m(self.duration_s),
            min_length,
            max_length,
        ];
        if self.travel.is_some() {
            lengths[0] = travel.length_m(0.0);
        }
        for l in lengths {
            let m = crate::modes::modal_properties(self, l, self.mode).map_err(|e| {
                CablersError::invalid("parameters", format!("L = {l} m"), e.to_string())
            })?;
            let stiffness = m.modal_stiffness_n_per_m + m.geometric_stiffness_n_per_m;
            let values = [
                m.modal_mass_kg,
                stiffness,
                m.omega_tilde_rad_per_s,
                m.modal_damping_n_s_per_m,
                m.b0,
                m.b1,
                m.b2,
            ];
            if !(values.iter().all(|v| v.is_finite()) && stiffness > 0.0 && m.modal_mass_kg > 0.0) {
                return Err(CablersError::invalid(
                    "parameters",
                    format!("L = {l} m"),
                    format!(
                        "mode {} must have a finite, positive modal mass and stiffness \
                         (m_r = {:e} kg, k_r + K_rr = {stiffness:e} N/m)",
                        self.mode, m.modal_mass_kg
                    ),
                ));
            }
        }
        Ok(())
    }

    /// No scalar field is silently ignored: a field whose every use a given model replaces must
    /// keep its default (docs/model §11, §12).
    ///
    /// - `travel` replaces `initial_length_m`, `speed_m_per_s`, `acceleration_m_per_s2`;
    /// - `sway_filter` replaces `filter_damping_ratio`, `noise_intensity_m2_per_s3`;
    /// - `sway_amplitude_m`, `sway_frequency_hz` give the harmonic sway (replaced by `sway`) and
    ///   the harmonic the paper's filter is matched to (replaced by `sway_filter`): only both
    ///   models together replace them.
    fn validate_models(&self) -> Result<()> {
        let d = Params::default();
        let mut rules: Vec<(&str, f64, f64, &str)> = Vec::new();
        if self.travel.is_some() {
            let why = "`travel` is given (the travel profile replaces the scalar kinematics \
                       initial_length_m, speed_m_per_s, acceleration_m_per_s2)";
            rules.extend([
                (
                    "initial_length_m",
                    self.initial_length_m,
                    d.initial_length_m,
                    why,
                ),
                ("speed_m_per_s", self.speed_m_per_s, d.speed_m_per_s, why),
                (
                    "acceleration_m_per_s2",
                    self.acceleration_m_per_s2,
                    d.acceleration_m_per_s2,
                    why,
                ),
            ]);
        }
        if self.sway_filter.is_some() {
            let why = "`sway_filter` is given (it replaces the paper filter's \
                       filter_damping_ratio and noise_intensity_m2_per_s3)";
            rules.extend([
                (
                    "filter_damping_ratio",
                    self.filter_damping_ratio,
                    d.filter_damping_ratio,
                    why,
                ),
                (
                    "noise_intensity_m2_per_s3",
                    self.noise_intensity_m2_per_s3,
                    d.noise_intensity_m2_per_s3,
                    why,
                ),
            ]);
        }
        if self.sway.is_some() && self.sway_filter.is_some() {
            let why = "both `sway` and `sway_filter` are given (they replace the harmonic \
                       sway and the harmonic the paper's filter is matched to)";
            rules.extend([
                (
                    "sway_amplitude_m",
                    self.sway_amplitude_m,
                    d.sway_amplitude_m,
                    why,
                ),
                (
                    "sway_frequency_hz",
                    self.sway_frequency_hz,
                    d.sway_frequency_hz,
                    why,
                ),
            ]);
        }
        for (name, value, default, why) in rules {
            if value != default {
                return Err(CablersError::invalid(
                    name,
                    value,
                    format!("must keep its default {default} when {why}"),
                ));
            }
        }
        if let Some(filter) = &self.sway_filter {
            let cable = crate::layout::Layout::deterministic(self.mode_count).labels(&[]);
            if let Some(label) = filter.labels().iter().find(|l| cable.contains(l)) {
                return Err(CablersError::invalid(
                    "sway_filter.labels",
                    format!("{label:?}"),
                    format!(
                        "must differ from the cable's state labels ({}): the filter's states \
                         are appended to them",
                        cable.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A given travel profile: defined over [0, t_end], 0 < L(t) < Z₀ and |a(t)| < g there
    /// (exact extremes of the cubic pieces); the error names the value and the time.
    fn validate_travel(&self, travel: &Travel) -> Result<()> {
        let (start, end) = travel.domain_s();
        if start > 0.0 || end < self.duration_s {
            return Err(CablersError::invalid(
                "travel",
                format!("defined on [{start}, {end}] s"),
                format!(
                    "must cover the run [0, duration_s = {}] s (a tabulated profile is not \
                     extrapolated)",
                    self.duration_s
                ),
            ));
        }
        let (_, _, (a_min, ta_min), (a_max, ta_max)) = travel.extremes(self.duration_s);
        // The first time L(t) leaves (0, Z₀), and L there.
        if let Some((t, l)) = travel.first_exit(self.duration_s, 0.0, self.building_height_m) {
            return Err(CablersError::invalid(
                "travel",
                format!("L = {l} m at t = {t:.6} s"),
                format!(
                    "the cable length must stay in (0, building_height_m = {}) over the run \
                     [0, duration_s = {}] s",
                    self.building_height_m, self.duration_s
                ),
            ));
        }
        let g = self.gravity_m_per_s2;
        for (a, t) in [(a_min, ta_min), (a_max, ta_max)] {
            if a.is_nan() || a.abs() >= g {
                return Err(CablersError::invalid(
                    "travel",
                    format!("a = {a} m/s² at t = {t:.6} s"),
                    format!(
                        "|a| must stay < gravity_m_per_s2 = {g} (the cable must stay in tension)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// 0 < L(t) < Z₀ for all t in [0, t_end]; the error names the first time it leaves.
    fn validate_length_history(&self) -> Result<()> {
        let l0 = self.initial_length_m;
        if !(l0 > 0.0 && l0 < self.building_height_m) {
            return Err(CablersError::invalid(
                "initial_length_m",
                l0,
                format!(
                    "must lie in (0, building_height_m = {})",
                    self.building_height_m
                ),
            ));
        }
        // First time in (0, t_end] at which L(t) reaches 0 or Z₀.
        let mut exit: Option<(f64, f64)> = None;
        for level in [0.0, self.building_height_m] {
            if let Some(t) = first_crossing(
                0.5 * self.acceleration_m_per_s2,
                self.speed_m_per_s,
                l0 - level,
                self.duration_s,
            ) {
                if exit.is_none_or(|(te, _)| t < te) {
                    exit = Some((t, level));
                }
            }
        }
        if let Some((t, level)) = exit {
            let (name, value) = if self.acceleration_m_per_s2 != 0.0 && self.speed_m_per_s == 0.0 {
                ("acceleration_m_per_s2", self.acceleration_m_per_s2)
            } else {
                ("speed_m_per_s", self.speed_m_per_s)
            };
            return Err(CablersError::invalid(
                name,
                value,
                format!(
                    "the cable length L(t) = L0 + V t + a t²/2 must stay in (0, building_height_m = {}) \
                     for t in [0, duration_s = {}]; it reaches {} m at t = {:.6} s",
                    self.building_height_m, self.duration_s, level, t
                ),
            ));
        }
        Ok(())
    }

    /// The stochastic model's extra rule π S₀ > ζ_f Ω₀³ A₀² (eq. 14), on top of [`Params::validate`].
    pub fn validate_stochastic(&self) -> Result<()> {
        self.validate()?;
        let omega = self.sway_omega_rad_per_s();
        let threshold =
            self.filter_damping_ratio * omega.powi(3) * self.sway_amplitude_m.powi(2) / PI;
        if self.noise_intensity_m2_per_s3 <= threshold || self.noise_intensity_m2_per_s3 <= 0.0 {
            return Err(CablersError::invalid(
                "noise_intensity_m2_per_s3",
                self.noise_intensity_m2_per_s3,
                format!(
                    "must exceed ζ_f Ω₀³ A₀² / π = {threshold:.6e} m²/s³ (eq. 14: the filtered noise \
                     must be able to carry the harmonic sway's mean square A₀²/2) and be > 0"
                ),
            ));
        }
        Ok(())
    }
}

/// Smallest t in (0, t_end] with c2 t² + c1 t + c0 = 0, given c0 ≠ 0 at t = 0.
fn first_crossing(c2: f64, c1: f64, c0: f64, t_end: f64) -> Option<f64> {
    let mut roots = [f64::NAN; 2];
    if c2 == 0.0 {
        if c1 != 0.0 {
            roots[0] = -c0 / c1;
        }
    } else {
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc >= 0.0 {
            // Numerically stable quadratic roots.
            let sign = if c1 >= 0.0 { 1.0 } else { -1.0 };
            let q = -0.5 * (c1 + sign * disc.sqrt());
            roots = [q / c2, if q != 0.0 { c0 / q } else { f64::NAN }];
        }
    }
    roots
        .into_iter()
        .filter(|t| t.is_finite() && *t > 0.0 && *t <= t_end)
        .min_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        Params::paper().validate_stochastic().unwrap();
        assert!((Params::paper().length_m(80.0) - 258.66).abs() < 1e-12);
    }

    #[test]
    fn length_leaving_the_building_names_the_time() {
        let p = Params {
            speed_m_per_s: 5.0,
            ..Params::paper()
        };
        let msg = p.validate().unwrap_err().to_string();
        // L0 + 5 t = 261.86 → t = 40.64 s
        assert!(
            msg.contains("speed_m_per_s") && msg.contains("t = 40.64"),
            "{msg}"
        );
        let up = Params {
            speed_m_per_s: -1.0,
            ..Params::paper()
        };
        assert!(up.validate().unwrap_err().to_string().contains("t = 58.66"));
        let braking = Params {
            acceleration_m_per_s2: -0.1,
            ..Params::paper()
        };
        // 58.66 + 2.5 t − 0.05 t² = 0 → t ≈ 70.2 s
        let msg = braking.validate().unwrap_err().to_string();
        assert!(msg.contains("reaches 0 m"), "{msg}");
    }

    #[test]
    fn models_replace_their_scalar_fields() {
        let trip =
            Travel::from_pieces(vec![0.0, f64::INFINITY], vec![[100.0, 0.0, 0.0, 0.0]]).unwrap();
        let p = Params {
            travel: Some(trip.clone()),
            ..Params::paper()
        };
        p.validate().unwrap();
        let bad = Params {
            speed_m_per_s: 3.0,
            ..p.clone()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(
            msg.contains("speed_m_per_s") && msg.contains("travel"),
            "{msg}"
        );
        // A tabulated profile that ends before the run.
        let short = Params {
            travel: Some(
                Travel::from_pieces(vec![0.0, 10.0], vec![[100.0, 0.0, 0.0, 0.0]]).unwrap(),
            ),
            ..Params::paper()
        };
        let msg = short.validate().unwrap_err().to_string();
        assert!(msg.contains("must cover the run"), "{msg}");
        // The sway scalars are replaced only by both sway models.
        let filter = Filter::paper_matched(0.01, 0.9, 0.1, 0.105).unwrap();
        let sway = DeterministicSway::harmonic(&Params::paper());
        let one = Params {
            sway: Some(sway.clone()),
            sway_amplitude_m: 0.2,
            ..Params::paper()
        };
        one.validate().unwrap();
        let both = Params {
            sway_filter: Some(filter.clone()),
            ..one.clone()
        };
        assert!(both
            .validate()
            .unwrap_err()
            .to_string()
            .contains("sway_amplitude_m"));
        let zeta = Params {
            sway_filter: Some(filter),
            filter_damping_ratio: 0.05,
            ..Params::paper()
        };
        assert!(zeta
            .validate()
            .unwrap_err()
            .to_string()
            .contains("filter_damping_ratio"));
    }

    #[test]
    fn eq14_rule() {
        let p = Params {
            noise_intensity_m2_per_s3: 1e-9,
            ..Params::paper()
        };
        assert!(p.validate().is_ok());
        let msg = p.validate_stochastic().unwrap_err().to_string();
        assert!(msg.contains("noise_intensity_m2_per_s3"), "{msg}");
    }
}
