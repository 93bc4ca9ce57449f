//! The car's travel: the cable length L(t), V(t) = L̇ and a(t) = L̈, written once (docs/model §2,
//! §11).
//!
//! Every travel profile is one piecewise cubic: on [t_k, t_{k+1}) with τ = t − t_k,
//!
//! ```text
//! L(t) = c₀ + c₁τ + c₂τ² + c₃τ³,
//! ```
//!
//! the last piece extending to +∞ and the first to −∞. The constant-acceleration profile of the
//! scalar fields (`initial_length_m`, `speed_m_per_s`, `acceleration_m_per_s2`) is one piece at
//! t₀ = 0. The stepper steps exactly onto every interior breakpoint (the jerk changes there).

use crate::error::{CablersError, Result};

/// L \[m\], V [m/s] and a [m/s²] at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// Cable length L \[m\].
    pub length_m: f64,
    /// V = dL/dt [m/s] (> 0: the car goes down, the cable lengthens).
    pub speed_m_per_s: f64,
    /// a = d²L/dt² [m/s²].
    pub acceleration_m_per_s2: f64,
}

/// A piecewise cubic L(t) (docs/model §11).
#[derive(Debug, Clone, PartialEq)]
pub struct Travel {
    /// Breakpoints t_k [s], strictly increasing; piece k starts at `breaks[k]`.
    breaks: Vec<f64>,
    /// (c₀, c₁, c₂, c₃) of each piece [m, m/s, m/s², m/s³].
    coefficients: Vec<[f64; 4]>,
    /// [t_start, t_end] on which the profile is defined [s]: (−∞, +∞) unless given
    /// ([`Travel::from_pieces`]; a tabulated profile is not extrapolated).
    domain: (f64, f64),
}

impl Travel {
    /// The profile from its pieces: `breaks[k]` is where piece k starts (strictly increasing,
    /// finite), `coefficients[k]` its (c₀, c₁, c₂, c₃) in τ = t − t_k.
    pub fn new(breaks: Vec<f64>, coefficients: Vec<[f64; 4]>) -> Result<Self> {
        if breaks.is_empty() || breaks.len() != coefficients.len() {
            return Err(CablersError::invalid(
                "travel",
                format!(
                    "{} breakpoints and {} pieces",
                    breaks.len(),
                    coefficients.len()
                ),
                "must hold at least one piece and one breakpoint per piece",
            ));
        }
        if let Some(t) = breaks.iter().find(|t| !t.is_finite()) {
            return Err(CablersError::invalid(
                "travel.breakpoints_s",
                t,
                "must be finite",
            ));
        }
        if let Some(w) = breaks.windows(2).find(|w| w[1] <= w[0]) {
            return Err(CablersError::invalid(
                "travel.breakpoints_s",
                w[1],
                format!("must be strictly increasing (follows {})", w[0]),
            ));
        }
        if let Some(c) = coefficients.iter().flatten().find(|c| !c.is_finite()) {
            return Err(CablersError::invalid(
                "travel.coefficients",
                c,
                "must be finite",
            ));
        }
        Ok(Travel {
            breaks,
            coefficients,
            domain: (f64::NEG_INFINITY, f64::INFINITY),
        })
    }

    /// The profile from K + 1 breakpoints t₀ < … < t_K and K pieces, as the Python profiles give
    /// them (`TravelProfile.pieces()`): piece k holds on [t_k, t_{k+1}), the profile is defined on
    /// [t₀, t_K] (t_K = +∞: the last piece extends for ever); [`Params::validate`] requires the
    /// run inside.
    ///
    /// [`Params::validate`]: crate::params::Params::validate
    pub fn from_pieces(breakpoints: Vec<f64>, coefficients: Vec<[f64; 4]>) -> Result<Self> {
        if breakpoints.len() != coefficients.len() + 1 || coefficients.is_empty() {
            return Err(CablersError::invalid(
                "travel",
                format!(
                    "{} breakpoints and {} pieces",
                    breakpoints.len(),
                    coefficients.len()
                ),
                "must hold K ≥ 1 pieces and K + 1 breakpoints",
            ));
        }
        let k = coefficients.len();
        let end = breakpoints[k];
        if end.is_nan() || end <= breakpoints[k - 1] {
            return Err(CablersError::invalid(
                "travel.breakpoints_s",
                end,
                format!(
                    "the last breakpoint must exceed the one before ({}) or be +inf",
                    breakpoints[k - 1]
                ),
            ));
        }
        let start = breakpoints[0];
        let mut travel = Travel::new(breakpoints[..k].to_vec(), coefficients)?;
        travel.domain = (start, end);
        Ok(travel)
    }

    /// [t_start, t_end] on which the profile is defined \[s\].
    pub fn domain_s(&self) -> (f64, f64) {
        self.domain
    }

    /// L, V and a at each of `t_s` (the kinematics on a result's grid).
    pub fn sample(&self, t_s: &[f64]) -> [Vec<f64>; 3] {
        let mut out = [
            Vec::with_capacity(t_s.len()),
            Vec::with_capacity(t_s.len()),
            Vec::with_capacity(t_s.len()),
        ];
        for &t in t_s {
            let k = self.at(t);
            out[0].push(k.length_m);
            out[1].push(k.speed_m_per_s);
            out[2].push(k.acceleration_m_per_s2);
        }
        out
    }

    /// L(t) = L₀ + V t + a t²/2 (the scalar fields; docs/model §2).
    pub fn constant_acceleration(
        initial_length_m: f64,
        speed_m_per_s: f64,
        acceleration_m_per_s2: f64,
    ) -> Self {
        Travel {
            breaks: vec![0.0],
            coefficients: vec![[
                initial_length_m,
                speed_m_per_s,
                0.5 * acceleration_m_per_s2,
                0.0,
            ]],
            domain: (f64::NEG_INFINITY, f64::INFINITY),
        }
    }

    /// The piece that holds t (the first for t before it, the last after it).
    #[inline]
    fn piece(&self, t_s: f64) -> usize {
        // partition_point: the number of breakpoints ≤ t.
        self.breaks.partition_point(|&b| b <= t_s).saturating_sub(1)
    }

    /// L(t) \[m\].
    #[inline]
    pub fn length_m(&self, t_s: f64) -> f64 {
        let k = self.piece(t_s);
        let [c0, c1, c2, c3] = self.coefficients[k];
        let tau = t_s - self.breaks[k];
        // Written as c₀ + c₁τ + c₂τ² + c₃τ³ (for one piece at 0 with c₃ = 0 this is
        // L₀ + Vt + (a/2)t² to the last bit).
        c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau
    }

    /// L, V and a at t.
    #[inline]
    pub fn at(&self, t_s: f64) -> Kinematics {
        let k = self.piece(t_s);
        let [c0, c1, c2, c3] = self.coefficients[k];
        let tau = t_s - self.breaks[k];
        Kinematics {
            length_m: c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau,
            speed_m_per_s: c1 + 2.0 * c2 * tau + 3.0 * c3 * tau * tau,
            acceleration_m_per_s2: 2.0 * c2 + 6.0 * c3 * tau,
        }
    }

    /// The jerk ȧ = d³L/dt³ [m/s³] at t (piecewise constant; the right-hand value at a
    /// breakpoint).
    #[inline]
    pub fn jerk_m_per_s3(&self, t_s: f64) -> f64 {
        6.0 * self.coefficients[self.piece(t_s)][3]
    }

    /// The breakpoints strictly inside (t0, t1) \[s\]: where the stepper must stop.
    pub fn breakpoints_in(&self, t0: f64, t1: f64) -> Vec<f64> {
        self.breaks
            .iter()
            .copied()
            .filter(|&b| b > t0 && b < t1)
            .collect()
    }

    /// All breakpoints \[s\].
    pub fn breakpoints(&self) -> &[f64] {
        &self.breaks
    }

    /// The pieces' coefficients.
    pub fn coefficients(&self) -> &[[f64; 4]] {
        &self.coefficients
    }

    /// The first time in [0, t_end] at which L leaves the open interval (lo, hi), with L there:
    /// each piece's cubic is split at the roots of its derivative into monotone parts, the
    /// first part that leaves is bisected to the crossing (to the last bit). `None` if L stays
    /// inside.
    pub fn first_exit(&self, t_end_s: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
        let outside = |l: f64| l.is_nan() || l <= lo || l >= hi;
        for k in 0..self.breaks.len() {
            let t0 = self.breaks[k];
            let start = if k == 0 { 0.0 } else { t0.max(0.0) };
            let end = self
                .breaks
                .get(k + 1)
                .copied()
                .unwrap_or(f64::INFINITY)
                .min(t_end_s);
            if start > t_end_s || end < start {
                continue;
            }
            let [c0, c1, c2, c3] = self.coefficients[k];
            let l_at = |t: f64| {
                let tau = t - t0;
                c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau
            };
            let mut points = vec![start];
            let mut roots: Vec<f64> = quadratic_roots(3.0 * c3, 2.0 * c2, c1)
                .into_iter()
                .map(|tau| t0 + tau)
                .filter(|&t| t > start && t < end)
                .collect();
            roots.sort_by(f64::total_cmp);
            points.extend(roots);
            points.push(end);
            for w in points.windows(2) {
                let (a, b) = (w[0], w[1]);
                if outside(l_at(a)) {
                    return Some((a, l_at(a)));
                }
                if outside(l_at(b)) {
                    // Monotone on [a, b]: one crossing; bisect to it.
                    let (mut inside, mut out) = (a, b);
                    for _ in 0..200 {
                        let mid = 0.5 * (inside + out);
                        if mid <= inside || mid >= out {
                            break;
                        }
                        if outside(l_at(mid)) {
                            out = mid;
                        } else {
                            inside = mid;
                        }
                    }
                    return Some((out, l_at(out)));
                }
            }
        }
        None
    }

    /// The extremes of L and of |a| over [0, t_end]: each piece's cubic at its ends and at the
    /// real roots of its derivative (exact, not sampled). Returns
    /// ((L_min, t), (L_max, t), (a_min, t), (a_max, t)).
    #[allow(clippy::type_complexity)]
    pub fn extremes(&self, t_end_s: f64) -> ((f64, f64), (f64, f64), (f64, f64), (f64, f64)) {
        let mut l_min = (f64::INFINITY, 0.0);
        let mut l_max = (f64::NEG_INFINITY, 0.0);
        let mut a_min = (f64::INFINITY, 0.0);
        let mut a_max = (f64::NEG_INFINITY, 0.0);
        let mut visit = |t: f64| {
            let k = self.at(t);
            if k.length_m < l_min.0 {
                l_min = (k.length_m, t);
            }
            if k.length_m > l_max.0 {
                l_max = (k.length_m, t);
            }
            if k.acceleration_m_per_s2 < a_min.0 {
                a_min = (k.acceleration_m_per_s2, t);
            }
            if k.acceleration_m_per_s2 > a_max.0 {
                a_max = (k.acceleration_m_per_s2, t);
            }
        };
        visit(0.0);
        visit(t_end_s);
        for k in 0..self.breaks.len() {
            let start = if k == 0 { 0.0 } else { self.breaks[k].max(0.0) };
            let end = self
                .breaks
                .get(k + 1)
                .copied()
                .unwrap_or(f64::INFINITY)
                .min(t_end_s);
            if start > t_end_s || end < 0.0 || end < start {
                continue;
            }
            visit(start);
            // Just before the next breakpoint (a is only piecewise continuous in general).
            if end < t_end_s {
                visit(end - 1e-12 * end.abs().max(1.0));
            }
            let [_, c1, c2, c3] = self.coefficients[k];
            let t0 = self.breaks[k];
            // dL/dτ = c₁ + 2c₂τ + 3c₃τ² = 0.
            for tau in quadratic_roots(3.0 * c3, 2.0 * c2, c1) {
                let t = t0 + tau;
                if t > start && t < end {
                    visit(t);
                }
            }
        }
        (l_min, l_max, a_min, a_max)
    }
}

/// The real roots of a x² + b x + c = 0 (a = 0 allowed), without cancellation.
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b != 0.0 { vec![-c / b] } else { vec![] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return vec![];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    vec![q / a, c / q]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_acceleration_is_the_scalar_formula_to_the_bit() {
        let tr = Travel::constant_acceleration(58.66, 2.5, 0.3);
        for t in [0.0, 0.1, 1.0 / 3.0, 17.25, 80.0] {
            let exact = 58.66 + 2.5 * t + 0.5 * 0.3 * t * t;
            assert_eq!(tr.length_m(t), exact);
            let k = tr.at(t);
            assert_eq!(k.length_m, exact);
            assert!((k.speed_m_per_s - (2.5 + 0.3 * t)).abs() < 1e-14);
            assert!((k.acceleration_m_per_s2 - 0.3).abs() < 1e-15);
        }
    }

    #[test]
    fn pieces_and_extremes() {
        // Up at 1 m/s for 10 s, then a cubic that turns back.
        let tr = Travel::new(
            vec![0.0, 10.0],
            vec![[100.0, 1.0, 0.0, 0.0], [110.0, 1.0, 0.0, -0.01]],
        )
        .unwrap();
        assert_eq!(tr.length_m(5.0), 105.0);
        assert_eq!(tr.length_m(10.0), 110.0);
        // Maximum of 110 + τ − 0.01τ³ at τ = √(100/3).
        let tau = (100.0_f64 / 3.0).sqrt();
        let (lmin, lmax, amin, _) = tr.extremes(30.0);
        assert!((lmax.1 - (10.0 + tau)).abs() < 1e-12);
        assert!((lmax.0 - (110.0 + tau - 0.01 * tau.powi(3))).abs() < 1e-12);
        // The cubic falls past its maximum: 110 + 20 − 0.01·20³ = 50 m at the end (t = 30 s).
        assert!((lmin.0 - 50.0).abs() < 1e-12 && lmin.1 == 30.0, "{lmin:?}");
        assert!((amin.0 - (-0.06 * 20.0)).abs() < 1e-9);
        assert!(Travel::new(vec![0.0, 0.0], vec![[1.0; 4], [1.0; 4]]).is_err());
        assert!(Travel::new(vec![0.0], vec![[f64::NAN, 0.0, 0.0, 0.0]]).is_err());
        assert_eq!(tr.breakpoints_in(0.0, 80.0), vec![10.0]);
    }

    #[test]
    fn first_exit_is_the_first_crossing() {
        // 58.66 − 2.5 t reaches 0 at t = 23.464 s.
        let tr = Travel::constant_acceleration(58.66, -2.5, 0.0);
        let (t, l) = tr.first_exit(80.0, 0.0, 261.86).unwrap();
        assert!((t - 58.66 / 2.5).abs() < 1e-12, "{t}");
        assert!(l <= 0.0 && l > -1e-12, "{l}");
        assert!(tr.first_exit(20.0, 0.0, 261.86).is_none());
        // Up over the top of a cubic bump and back: the first crossing, not the extreme.
        let bump = Travel::new(vec![0.0], vec![[100.0, 30.0, 0.0, -0.1]]).unwrap();
        let (t, l) = bump.first_exit(100.0, 0.0, 200.0).unwrap();
        assert!((l - 200.0).abs() < 1e-9 && t > 0.0 && t < 10.0, "{t} {l}");
        // Outside already at t = 0.
        assert_eq!(
            Travel::constant_acceleration(300.0, 0.0, 0.0).first_exit(1.0, 0.0, 261.86),
            Some((0.0, 300.0))
        );
    }

    #[test]
    fn from_pieces_keeps_the_domain() {
        let tr = Travel::from_pieces(
            vec![0.0, 10.0, f64::INFINITY],
            vec![[100.0, 1.0, 0.0, 0.0], [110.0, 1.0, 0.0, -0.01]],
        )
        .unwrap();
        assert_eq!(tr.domain_s(), (0.0, f64::INFINITY));
        assert_eq!(tr.breakpoints(), &[0.0, 10.0]);
        let tab = Travel::from_pieces(vec![-1.0, 5.0], vec![[100.0, 1.0, 0.0, 0.0]]).unwrap();
        assert_eq!(tab.domain_s(), (-1.0, 5.0));
        assert!(Travel::from_pieces(vec![0.0], vec![[1.0; 4]]).is_err());
        assert!(Travel::from_pieces(vec![0.0, 0.0], vec![[1.0; 4]]).is_err());
        let [l, v, a] = tab.sample(&[0.0, 1.0]);
        assert_eq!(
            (l, v, a),
            (vec![101.0, 102.0], vec![1.0, 1.0], vec![0.0, 0.0])
        );
    }
}
