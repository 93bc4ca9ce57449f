//! Rice's crossing rate and the crossing curves E\[N(t)\], P_f(t) of a Gaussian response
//! (docs/model §13), the kernel of `cablers.exceedance`.
//!
//! Given the means and (co)variances of (y, ẏ) at the output times, each level b and barrier
//! (up-crossings of b by y, and two-sided also by −y) gives, per node, z = (b ∓ μ_y)/σ_y and
//! Rice's rate ν = φ(z)/σ_y · max(σ_c φ(u) + m_c Φ(u), 0), u = m_c/σ_c, with m_c, σ_c the
//! conditional mean and deviation of ±ẏ given y = b; per interval, ∫ν dt by the rules of
//! `cablers.exceedance.rice._quadrature` (the z-form, the φ-centroid rule, the trapezoid; its
//! docstring states them), floored at the rise of P(±y > b); then the cumulative E\[N\], the
//! bracket of P_f and its Poisson or Vanmarcke estimate. Each level is independent: the levels
//! run in parallel, and the result does not depend on the number of threads.
//!
//! The arithmetic mirrors the NumPy formulation it replaced step by step (NaN propagates
//! through max and min as in NumPy), so the results agree with it to round-off.

#![allow(clippy::needless_range_loop)] // index loops over neighbouring nodes read like the rules

use crate::error::{CablersError, Result};
use crate::special::normal_density_and_tail;
use rayon::prelude::*;

/// |z| beyond which φ(z) < 1e-297 is taken as 0 (u = m_c/σ_c is clipped there).
const Z_LIVE: f64 = 37.0;
/// |z| beyond which a node contributes nothing: intervals with both ends beyond it, on one
/// side of the level, are skipped, and φ is 0 there.
const Z_ACTIVE: f64 = 20.0;
/// The smallest barrier distance r used in Vanmarcke's factor.
const R_FLOOR: f64 = 1e-3;
/// Intervals where z moves monotonically by at least this are integrated in z.
pub const Z_FORM_MIN_DZ: f64 = 0.3;
/// A move of z by at least this within one output step is a sweep through the level.
pub const SWEEP_DZ: f64 = 2.0;
/// Vanmarcke's exponent: δ_e = δ^1.2.
pub const VANMARCKE_EXPONENT: f64 = 1.2;

/// NumPy's `maximum` (NaN propagates).
#[inline]
fn nmax(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// NumPy's `minimum` (NaN propagates).
#[inline]
fn nmin(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// NumPy's `clip` (NaN propagates).
#[inline]
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    nmin(nmax(x, lo), hi)
}

/// Means and (co)variances of (y, ẏ) at each output time.
#[derive(Debug, Clone, Copy)]
pub struct Gaussian<'a> {
    /// μ_y.
    pub mean_y: &'a [f64],
    /// Var y.
    pub var_y: &'a [f64],
    /// μ_ẏ.
    pub mean_v: &'a [f64],
    /// Var ẏ.
    pub var_v: &'a [f64],
    /// Cov(y, ẏ).
    pub cov_yv: &'a [f64],
}

/// The crossing curves, each row-major (n times × m levels).
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    /// ν(t, b) [1/s] (both barriers, two-sided).
    pub rate: Vec<f64>,
    /// E\[N(t)\], cumulative.
    pub expected: Vec<f64>,
    /// P(|y(t)| > b) (or P(y(t) > b)).
    pub pointwise: Vec<f64>,
    /// max_{s ≤ t} of `pointwise`: a lower bound of P_f(t).
    pub lower: Vec<f64>,
    /// min(P(0) + E\[N(t)\], 1): an upper bound of P_f(t).
    pub upper: Vec<f64>,
    /// The Poisson or Vanmarcke estimate of P_f(t), inside the bounds.
    pub probability: Vec<f64>,
}

/// The per-time pieces of Rice's formula.
struct Prepared {
    mean_y: Vec<f64>,
    mean_v: Vec<f64>,
    sy: Vec<f64>,
    inv_sy: Vec<f64>,
    /// ρ σ_ẏ = Cov(y, ẏ)/σ_y.
    slope: Vec<f64>,
    /// σ_c = σ_ẏ √(1 − ρ²).
    sc: Vec<f64>,
    inv_sc: Vec<f64>,
    /// σ_c negligible: ẏ given y = b is deterministic.
    sharp: Vec<bool>,
    /// σ_y > 0.
    random: Vec<bool>,
}

impl Prepared {
    fn new(g: &Gaussian<'_>) -> Self {
        let n = g.mean_y.len();
        let mut p = Prepared {
            mean_y: g.mean_y.to_vec(),
            mean_v: g.mean_v.to_vec(),
            sy: vec![0.0; n],
            inv_sy: vec![0.0; n],
            slope: vec![0.0; n],
            sc: vec![0.0; n],
            inv_sc: vec![0.0; n],
            sharp: vec![false; n],
            random: vec![false; n],
        };
        for k in 0..n {
            let sy = nmax(g.var_y[k], 0.0).sqrt();
            let sv = nmax(g.var_v[k], 0.0).sqrt();
            let random = sy > 1e-300;
            let inv_sy = if random { 1.0 / sy } else { 0.0 };
            let slope = g.cov_yv[k] * inv_sy;
            let sc = nmax(g.var_v[k] - slope * slope, 0.0).sqrt();
            let sharp = sc <= 1e-12 * (sv + g.mean_v[k].abs());
            p.sy[k] = sy;
            p.inv_sy[k] = inv_sy;
            p.slope[k] = slope;
            p.sc[k] = sc;
            p.inv_sc[k] = if sharp { 0.0 } else { 1.0 / sc };
            p.sharp[k] = sharp;
            p.random[k] = random;
        }
        p
    }
}

/// σ_c φ(u) + m_c Φ(u), u clipped at ±37 (the clip changes φ and Φ by < 1e-297).
#[inline]
fn bracket(sc: f64, mc: f64, u: f64) -> f64 {
    let (density, tail) = normal_density_and_tail(u);
    let cdf = if u > 0.0 { 1.0 - tail } else { tail };
    sc * density + mc * cdf
}

/// Vanmarcke's [1 − exp(−c δ_e r)] / [1 − exp(−r²/2)], r floored at [`R_FLOOR`].
#[inline]
fn vanmarcke_factor(r: f64, delta_e: f64, c: f64) -> f64 {
    let r = if r.is_nan() {
        R_FLOOR
    } else if r == f64::INFINITY {
        1e150
    } else if r == f64::NEG_INFINITY {
        R_FLOOR
    } else {
        r
    };
    let rf = nmax(r, R_FLOOR);
    -(-c * delta_e * rf).exp_m1() / -(-0.5 * rf * rf).exp_m1()
}

/// One barrier of one level at the nodes.
struct Nodes {
    z: Vec<f64>,
    phi: Vec<f64>,
    smooth: Vec<f64>,
    mc: Vec<f64>,
    cdf: Vec<f64>,
    ccdf: Vec<f64>,
    /// (n − 1) intervals where the rate is not negligible.
    active: Vec<bool>,
}

fn nodes(pr: &Prepared, b: f64, sign: f64) -> Nodes {
    let n = pr.mean_y.len();
    let mut z = vec![0.0; n];
    let mut random = vec![false; n];
    for k in 0..n {
        let dist = b - sign * pr.mean_y[k];
        let zk = dist * pr.inv_sy[k];
        // σ_y = 0 (usually only t = 0), or an overflow of z: ±inf on the side the mean is.
        random[k] = pr.random[k] && zk.is_finite();
        z[k] = if random[k] {
            zk
        } else if dist >= 0.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        };
    }
    let live = |k: usize| z[k].abs() < Z_ACTIVE;
    let active: Vec<bool> = (0..n.saturating_sub(1))
        .map(|k| live(k) || live(k + 1) || ((z[k] > 0.0) != (z[k + 1] > 0.0)))
        .collect();
    let mut out = Nodes {
        phi: vec![0.0; n],
        smooth: vec![0.0; n],
        mc: vec![0.0; n],
        cdf: vec![0.0; n],
        ccdf: vec![0.0; n],
        active,
        z,
    };
    for k in 0..n {
        let at_node = (k > 0 && out.active[k - 1]) || (k + 1 < n && out.active[k]);
        let zk = out.z[k];
        if !(at_node && random[k]) {
            let step = if zk > 0.0 { 1.0 } else { 0.0 };
            out.cdf[k] = step;
            out.ccdf[k] = 1.0 - step;
            continue;
        }
        let mc = sign * pr.mean_v[k] + pr.slope[k] * zk;
        let u = clip(mc * pr.inv_sc[k], -Z_LIVE, Z_LIVE);
        let br = if pr.sharp[k] {
            mc
        } else {
            bracket(pr.sc[k], mc, u)
        };
        out.smooth[k] = nmax(br, 0.0) * pr.inv_sy[k];
        out.mc[k] = mc;
        // φ(z) (0 beyond |z| = 20) and the smaller of Φ(z), Φ(−z), accurate in the tail; the
        // other is 1 − it.
        let (density, small) = normal_density_and_tail(zk);
        if zk.abs() < Z_ACTIVE {
            out.phi[k] = density;
        }
        let flip = 1.0 - 2.0 * small;
        if zk < 0.0 {
            out.cdf[k] = small;
            out.ccdf[k] = small + flip;
        } else {
            out.cdf[k] = small + flip;
            out.ccdf[k] = small;
        }
    }
    out
}

/// The interval integrals of one barrier: c₀ w₀F₀ + c₁ w₁F₁ (+ `value` F(z*) on the centroid
/// intervals).
struct Quadrature {
    c0: Vec<f64>,
    c1: Vec<f64>,
    centroid: Vec<bool>,
    value: Vec<f64>,
    zstar: Vec<f64>,
}

fn quadrature(nd: &Nodes, pr: &Prepared, sign: f64, t: &[f64]) -> Quadrature {
    let n1 = nd.active.len();
    let mut q = Quadrature {
        c0: vec![0.0; n1],
        c1: vec![0.0; n1],
        centroid: vec![false; n1],
        value: vec![0.0; n1],
        zstar: vec![0.0; n1],
    };
    for k in 0..n1 {
        if !nd.active[k] {
            continue;
        }
        let dt = t[k + 1] - t[k];
        let (z0, z1, p0, p1) = (nd.z[k], nd.z[k + 1], nd.phi[k], nd.phi[k + 1]);
        q.c0[k] = 0.5 * dt * p0;
        q.c1[k] = 0.5 * dt * p1;
        let d = z1 - z0;
        let zb = z0 + 0.5 * d;
        // (NaN where an end has σ_y = 0: those stay trapezoids.)
        let spread = d.abs() * (1.0 + zb.abs());
        if spread.is_nan() || spread < 1e-2 {
            continue;
        }
        // Φ(z₁) − Φ(z₀) from the tail that does not cancel.
        let diff = if zb > 0.0 {
            nd.ccdf[k] - nd.ccdf[k + 1]
        } else {
            nd.cdf[k + 1] - nd.cdf[k]
        };
        let a0 = diff / d;
        let a1 = (p0 - p1 - z0 * diff) / (d * d);
        let (mc0, mc1) = (nd.mc[k], nd.mc[k + 1]);
        let (m0, m1) = (mc0.abs(), mc1.abs());
        let (sy0, sy1, sc0, sc1) = (pr.sy[k], pr.sy[k + 1], pr.sc[k], pr.sc[k + 1]);
        let absd = d.abs();
        let zform =
            mc0 * mc1 > 0.0 && mc0 * d < 0.0 && m0 >= sc0 && m1 >= sc1 && absd >= Z_FORM_MIN_DZ;
        if zform {
            q.c0[k] = absd * sy0 / m0 * (a0 - a1);
            q.c1[k] = absd * sy1 / m1 * a1;
            continue;
        }
        let theta = clip(a1 / if a0 > 0.0 { a0 } else { 1.0 }, 0.0, 1.0);
        let lerp = |c: &[f64]| c[k] + theta * (c[k + 1] - c[k]);
        let zs = z0 + theta * d;
        let mcs = sign * lerp(&pr.mean_v) + lerp(&pr.slope) * zs;
        let (scs, sys) = (lerp(&pr.sc), lerp(&pr.sy));
        let sharp = scs <= 1e-12 * (mcs.abs() + sc0 + sc1);
        let u = clip(mcs / if sharp { 1.0 } else { scs }, -Z_LIVE, Z_LIVE);
        // In a sweep the velocity at θ* must move z the way it went; otherwise the mean turned
        // inside the step and only the floor (the rise of P) is kept.
        let turned = absd >= SWEEP_DZ && mcs * d >= 0.0;
        let br = if turned {
            0.0
        } else if sharp {
            mcs
        } else {
            bracket(scs, mcs, u)
        };
        q.c0[k] = 0.0;
        q.c1[k] = 0.0;
        q.centroid[k] = true;
        q.value[k] = dt * a0 * nmax(br, 0.0) / sys;
        q.zstar[k] = zs;
    }
    q
}

impl Quadrature {
    /// ∫ν F dt over each interval (0 on the inactive ones); F = 1, or Vanmarcke's factor with
    /// δ_e at the nodes.
    fn integrate(&self, nd: &Nodes, vanmarcke: Option<(&[f64], f64)>) -> Vec<f64> {
        let n1 = nd.active.len();
        let weight = |k: usize| match vanmarcke {
            None => nd.smooth[k],
            Some((de, c)) => nd.smooth[k] * vanmarcke_factor(nd.z[k], de[k], c),
        };
        (0..n1)
            .map(|k| {
                if !nd.active[k] {
                    return 0.0;
                }
                let mut v = self.c0[k] * weight(k) + self.c1[k] * weight(k + 1);
                if self.centroid[k] {
                    v += match vanmarcke {
                        None => self.value[k],
                        Some((de, c)) => self.value[k] * vanmarcke_factor(self.zstar[k], de[k], c),
                    };
                }
                nmax(v, 0.0)
            })
            .collect()
    }
}

/// The curves of one level (columns of [`Curves`]).
struct Column {
    rate: Vec<f64>,
    expected: Vec<f64>,
    pointwise: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    probability: Vec<f64>,
}

fn column(
    pr: &Prepared,
    t: &[f64],
    b: f64,
    two_sided: bool,
    vanmarcke: Option<(&[f64], f64)>,
) -> Column {
    let n = t.len();
    let n1 = n.saturating_sub(1);
    let mut rate = vec![0.0; n];
    let mut pointwise = vec![0.0; n];
    let mut crossings = vec![0.0; n1];
    let mut hazard = vec![0.0; n1];
    let sides: &[f64] = if two_sided { &[1.0, -1.0] } else { &[1.0] };
    for &sign in sides {
        let nd = nodes(pr, b, sign);
        for k in 0..n {
            rate[k] += nd.phi[k] * nd.smooth[k];
            pointwise[k] += nd.ccdf[k];
        }
        if n < 2 {
            continue;
        }
        // E[N] over an interval is at least the rise of P(±y > b) over it.
        let q = quadrature(&nd, pr, sign, t);
        let integral = q.integrate(&nd, None);
        for k in 0..n1 {
            let rise = nmax(nd.ccdf[k + 1] - nd.ccdf[k], 0.0);
            crossings[k] += nmax(integral[k], rise);
        }
        if vanmarcke.is_some() {
            for (h, v) in hazard.iter_mut().zip(q.integrate(&nd, vanmarcke)) {
                *h += v;
            }
        }
    }
    for p in pointwise.iter_mut() {
        *p = nmin(*p, 1.0);
    }
    let mut expected = vec![0.0; n];
    let mut exponent = vec![0.0; n];
    for k in 1..n {
        expected[k] = expected[k - 1] + crossings[k - 1];
        exponent[k] = exponent[k - 1] + hazard[k - 1];
    }
    if vanmarcke.is_none() {
        exponent.clone_from(&expected);
    }
    let p0 = pointwise.first().copied().unwrap_or(0.0);
    let mut lower = vec![0.0; n];
    let mut running = f64::NEG_INFINITY;
    for k in 0..n {
        running = if k == 0 {
            pointwise[0]
        } else {
            nmax(running, pointwise[k])
        };
        lower[k] = running;
    }
    let upper: Vec<f64> = (0..n)
        .map(|k| nmax(nmin(p0 + expected[k], 1.0), lower[k]))
        .collect();
    let probability: Vec<f64> = (0..n)
        .map(|k| {
            let estimate = p0 + (1.0 - p0) * -(-exponent[k]).exp_m1();
            clip(estimate, lower[k], upper[k])
        })
        .collect();
    Column {
        rate,
        expected,
        pointwise,
        lower,
        upper,
        probability,
    }
}

/// The crossing curves of `levels` (each b ≥ 0) at the times `t_s` (nondecreasing) from the
/// moments `g` (docs/model §13). `bandwidth`: Vanmarcke's δ at each time for his estimate, or
/// `None` for Poisson's.
pub fn curves(
    t_s: &[f64],
    g: &Gaussian<'_>,
    levels: &[f64],
    two_sided: bool,
    bandwidth: Option<&[f64]>,
) -> Result<Curves> {
    let n = t_s.len();
    for (name, v) in [
        ("mean_y", g.mean_y),
        ("var_y", g.var_y),
        ("mean_ydot", g.mean_v),
        ("var_ydot", g.var_v),
        ("cov_y_ydot", g.cov_yv),
    ] {
        if v.len() != n {
            return Err(CablersError::invalid(
                name,
                format!("{} values", v.len()),
                format!("must hold one value per time ({n})"),
            ));
        }
    }
    if let Some(d) = bandwidth {
        if d.len() != n {
            return Err(CablersError::invalid(
                "bandwidth",
                format!("{} values", d.len()),
                format!("must hold one value per time ({n})"),
            ));
        }
    }
    let pr = Prepared::new(g);
    let delta_e: Option<Vec<f64>> =
        bandwidth.map(|d| d.iter().map(|x| x.powf(VANMARCKE_EXPONENT)).collect());
    let c = if two_sided {
        (std::f64::consts::PI / 2.0).sqrt()
    } else {
        (2.0 * std::f64::consts::PI).sqrt()
    };
    let vanmarcke = delta_e.as_deref().map(|d| (d, c));
    let columns: Vec<Column> = levels
        .par_iter()
        .map(|&b| column(&pr, t_s, b, two_sided, vanmarcke))
        .collect();
    let m = levels.len();
    let gather = |f: fn(&Column) -> &Vec<f64>| {
        let mut out = vec![0.0; n * m];
        for (j, col) in columns.iter().enumerate() {
            for (k, &v) in f(col).iter().enumerate() {
                out[k * m + j] = v;
            }
        }
        out
    };
    Ok(Curves {
        rate: gather(|c| &c.rate),
        expected: gather(|c| &c.expected),
        pointwise: gather(|c| &c.pointwise),
        lower: gather(|c| &c.lower),
        upper: gather(|c| &c.upper),
        probability: gather(|c| &c.probability),
    })
}
