//! Monte Carlo simulation of the nonlinear SDE (MODEL.md §8), the reference for the linearization.
//!
//! The filter (v₀, v̇₀, X) is linear, so it is sampled exactly on the half-step grid
//! ([`filter::ExactStep`]); the six mechanical states are advanced by classical RK4 with the
//! filter's values at t, t + h/2 and t + h. The length-dependent coefficients are computed once per
//! half step and shared by all paths. Paths are simulated in fixed chunks, each with its own
//! random streams, and the chunk statistics are merged in chunk order, so the result is bitwise
//! the same for any number of threads.

use crate::error::{CablersError, Result};
use crate::filter::{self, ExactStep};
use crate::model::{mechanical_rhs_nonlinear, Coefficients, Mechanical, Sway};
use crate::moments::{Matrix, State};
use crate::params::Params;
use crate::rng::Xoshiro256pp;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Paths per chunk (fixed, so that results do not depend on the thread count).
pub const CHUNK_PATHS: usize = 64;

/// Everything shared by all paths of one run.
pub struct Plan {
    params: Params,
    step_s: f64,
    n_steps: usize,
    /// Coefficients at the half steps t = k h/2, k = 0 ..= 2 n_steps.
    coefficients: Vec<Coefficients>,
    filter_step: ExactStep,
    omega0: f64,
    zeta_f: f64,
    /// Output times and their step indices.
    output_times: Vec<f64>,
    output_steps: Vec<usize>,
    n_paths: usize,
    seed: u64,
}

/// Running statistics of a set of paths at every output time (Chan et al.'s pairwise merge).
#[derive(Debug, Clone)]
pub struct Moments {
    /// Number of paths.
    pub count: usize,
    /// Sample means, one per output time.
    pub mean: Vec<State>,
    /// Sums of centred outer products, one per output time.
    pub m2: Vec<Matrix>,
}

impl Moments {
    fn empty(n_out: usize) -> Self {
        Moments {
            count: 0,
            mean: vec![State::zeros(); n_out],
            m2: vec![Matrix::zeros(); n_out],
        }
    }

    /// Merges `other` into `self` (order matters for round-off; callers merge in chunk order).
    pub fn merge(&mut self, other: &Moments) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = other.clone();
            return;
        }
        let (na, nb) = (self.count as f64, other.count as f64);
        let n = na + nb;
        for k in 0..self.mean.len() {
            let delta = other.mean[k] - self.mean[k];
            self.mean[k] += delta * (nb / n);
            self.m2[k] += other.m2[k] + delta * delta.transpose() * (na * nb / n);
        }
        self.count += other.count;
    }
}

/// The result of a Monte Carlo run.
#[derive(Debug, Clone)]
pub struct McResult {
    /// Output times [s].
    pub t: Vec<f64>,
    /// Sample mean of Y at each output time.
    pub mean: Vec<State>,
    /// Sample covariance (divisor n − 1) of Y at each output time.
    pub cov: Vec<Matrix>,
    /// Standard error of each mean component, √(Σᵢᵢ/n).
    pub mean_stderr: Vec<State>,
    /// Number of paths.
    pub n_paths: usize,
}

impl Plan {
    /// Prepares a run of `n_paths` paths with step h = `step_s` [s], reporting at `t_eval` (each a
    /// multiple of h within 1e-9 relative, sorted, in [0, duration_s]).
    pub fn new(p: &Params, n_paths: usize, seed: u64, t_eval: &[f64], step_s: f64) -> Result<Self> {
        p.validate_stochastic()?;
        if n_paths < 2 {
            return Err(CablersError::invalid("n_paths", n_paths, "must be ≥ 2"));
        }
        if !(step_s.is_finite() && step_s > 0.0 && step_s <= p.duration_s) {
            return Err(CablersError::invalid(
                "step_s",
                step_s,
                format!("must be finite and in (0, duration_s = {}]", p.duration_s),
            ));
        }
        if t_eval.is_empty() {
            return Err(CablersError::invalid("t_eval_s", "[]", "must not be empty"));
        }
        let mut output_steps = Vec::with_capacity(t_eval.len());
        for (i, &t) in t_eval.iter().enumerate() {
            if !(t.is_finite() && t >= 0.0 && t <= p.duration_s * (1.0 + 1e-12)) {
                return Err(CablersError::invalid(
                    "t_eval_s",
                    t,
                    format!("every time must lie in [0, duration_s = {}]", p.duration_s),
                ));
            }
            let k = (t / step_s).round();
            if (k * step_s - t).abs() > 1e-9 * t.max(step_s) {
                return Err(CablersError::invalid(
                    "t_eval_s",
                    t,
                    format!("every time must be a multiple of step_s = {step_s} s"),
                ));
            }
            if i > 0 && t <= t_eval[i - 1] {
                return Err(CablersError::invalid(
                    "t_eval_s",
                    t,
                    "must be strictly increasing",
                ));
            }
            output_steps.push(k as usize);
        }
        let n_steps = *output_steps.last().unwrap_or(&0);
        let coefficients = (0..=2 * n_steps)
            .into_par_iter()
            .map(|k| Coefficients::at(p, p.length_m(0.5 * step_s * k as f64)))
            .collect::<Result<Vec<_>>>()?;
        let alpha = filter::alpha(p)?;
        Ok(Plan {
            params: p.clone(),
            step_s,
            n_steps,
            coefficients,
            filter_step: ExactStep::new(p, alpha, 0.5 * step_s),
            omega0: p.sway_omega_rad_per_s(),
            zeta_f: p.filter_damping_ratio,
            output_times: t_eval.to_vec(),
            output_steps,
            n_paths,
            seed,
        })
    }

    /// Number of chunks of [`CHUNK_PATHS`] paths.
    pub fn n_chunks(&self) -> usize {
        self.n_paths.div_ceil(CHUNK_PATHS)
    }

    #[inline]
    fn sway(&self, f: &Vector3<f64>) -> Sway {
        let w = self.omega0;
        Sway {
            v0: f[0],
            v0_dot: f[1],
            v0_ddot: f[2] - 2.0 * self.zeta_f * w * f[1] - w * w * f[0],
        }
    }

    /// Simulates one path; writes Y at the output steps into `out` (n_out states).
    fn simulate_path(&self, path: usize, out: &mut [State]) -> Result<()> {
        let mut rng = Xoshiro256pp::seed_from(self.seed, path as u64);
        let h = self.step_s;
        let phi: &Matrix3<f64> = &self.filter_step.transition;
        let lq: &Matrix3<f64> = &self.filter_step.noise_factor;
        let mut x: Mechanical = [0.0; 6];
        // §7: the harmonic sway's initial state v₀ = 0, v̇₀ = A₀Ω₀, X = 0.
        let mut f = Vector3::new(0.0, self.params.sway_amplitude_m * self.omega0, 0.0);
        let mut next_out = 0;
        let record = |x: &Mechanical, f: &Vector3<f64>| {
            State::from([x[0], x[1], x[2], x[3], x[4], x[5], f[0], f[1], f[2]])
        };
        while next_out < out.len() && self.output_steps[next_out] == 0 {
            out[next_out] = record(&x, &f);
            next_out += 1;
        }
        for n in 0..self.n_steps {
            let xi1 = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let xi2 = Vector3::new(rng.normal(), rng.normal(), rng.normal());
            let f_half = phi * f + lq * xi1;
            let f_next = phi * f_half + lq * xi2;
            let (s0, s_half, s1) = (self.sway(&f), self.sway(&f_half), self.sway(&f_next));
            let (c0, c_half, c1) = (
                &self.coefficients[2 * n],
                &self.coefficients[2 * n + 1],
                &self.coefficients[2 * n + 2],
            );
            let k1 = mechanical_rhs_nonlinear(c0, &x, s0);
            let k2 = mechanical_rhs_nonlinear(c_half, &axpy(&x, 0.5 * h, &k1), s_half);
            let k3 = mechanical_rhs_nonlinear(c_half, &axpy(&x, 0.5 * h, &k2), s_half);
            let k4 = mechanical_rhs_nonlinear(c1, &axpy(&x, h, &k3), s1);
            for i in 0..6 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
            f = f_next;
            if !x.iter().all(|v| v.is_finite()) {
                return Err(CablersError::PathDiverged {
                    path,
                    t_s: (n + 1) as f64 * h,
                });
            }
            while next_out < out.len() && self.output_steps[next_out] == n + 1 {
                out[next_out] = record(&x, &f);
                next_out += 1;
            }
        }
        Ok(())
    }

    /// Statistics of chunk `chunk` (paths chunk·64 .. min(n_paths, (chunk+1)·64)).
    pub fn run_chunk(&self, chunk: usize) -> Result<Moments> {
        let n_out = self.output_times.len();
        let first = chunk * CHUNK_PATHS;
        let last = (first + CHUNK_PATHS).min(self.n_paths);
        let mut paths = vec![State::zeros(); (last - first) * n_out];
        for (i, out) in paths.chunks_mut(n_out).enumerate() {
            self.simulate_path(first + i, out)?;
        }
        let count = last - first;
        let mut m = Moments::empty(n_out);
        m.count = count;
        for k in 0..n_out {
            let mean = (0..count).map(|i| paths[i * n_out + k]).sum::<State>() / count as f64;
            let mut m2 = Matrix::zeros();
            for i in 0..count {
                let d = paths[i * n_out + k] - mean;
                m2 += d * d.transpose();
            }
            m.mean[k] = mean;
            m.m2[k] = m2;
        }
        Ok(m)
    }

    /// Runs chunks `range` in parallel and merges them in chunk order.
    pub fn run_chunks(&self, range: std::ops::Range<usize>) -> Result<Moments> {
        let parts = range
            .into_par_iter()
            .map(|c| self.run_chunk(c))
            .collect::<Result<Vec<_>>>()?;
        let mut total = Moments::empty(self.output_times.len());
        for part in &parts {
            total.merge(part);
        }
        Ok(total)
    }

    /// Turns merged statistics into the result.
    pub fn finish(&self, m: Moments) -> McResult {
        let n = m.count as f64;
        let cov: Vec<Matrix> = m.m2.iter().map(|m2| m2 / (n - 1.0)).collect();
        let mean_stderr = cov
            .iter()
            .map(|c| State::from_fn(|i, _| (c[(i, i)].max(0.0) / n).sqrt()))
            .collect();
        McResult {
            t: self.output_times.clone(),
            mean: m.mean,
            cov,
            mean_stderr,
            n_paths: m.count,
        }
    }
}

#[inline]
fn axpy(x: &Mechanical, a: f64, k: &Mechanical) -> Mechanical {
    std::array::from_fn(|i| x[i] + a * k[i])
}

/// A whole run in one call (see [`Plan::new`]); `threads = None` uses rayon's global pool.
pub fn run(
    p: &Params,
    n_paths: usize,
    seed: u64,
    t_eval: &[f64],
    step_s: f64,
    threads: Option<usize>,
) -> Result<McResult> {
    let go = || {
        let plan = Plan::new(p, n_paths, seed, t_eval, step_s)?;
        let total = plan.run_chunks(0..plan.n_chunks())?;
        Ok(plan.finish(total))
    };
    match threads {
        None => go(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| CablersError::invalid("threads", n, e.to_string()))?
            .install(go),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deterministic;
    use crate::ode::{Atol, Options, Output};

    #[test]
    fn noise_free_limit_is_the_deterministic_response() {
        // ζ_f = 0 makes α = 0: no noise, and the filter reproduces A₀ sin Ω₀t exactly.
        let p = Params {
            filter_damping_ratio: 0.0,
            duration_s: 40.0,
            ..Params::default()
        };
        let ts: Vec<f64> = (0..=80).map(|i| i as f64 * 0.5).collect();
        let mc = run(&p, 2, 1, &ts, 5e-3, Some(1)).unwrap();
        let opts = Options {
            rtol: 1e-11,
            atol: Atol::Scalar(1e-13),
            ..Options::default()
        };
        let det = deterministic::solve(&p, Output::Times(ts.clone()), &opts).unwrap();
        for (k, y) in det.y.iter().enumerate() {
            for (i, scale) in [(0, 0.06), (2, 0.2), (4, 3.6e-3)] {
                let err = (mc.mean[k][i] - y[i]).abs();
                assert!(
                    err < 2e-6 * scale,
                    "t = {}: comp {i} {} vs {}",
                    ts[k],
                    mc.mean[k][i],
                    y[i]
                );
            }
            assert!(mc.cov[k].abs().max() < 1e-20);
        }
    }

    #[test]
    fn thread_count_does_not_change_the_result() {
        let p = Params {
            duration_s: 2.0,
            ..Params::default()
        };
        let ts = [0.5, 1.0, 2.0];
        let a = run(&p, 200, 7, &ts, 5e-3, Some(1)).unwrap();
        let b = run(&p, 200, 7, &ts, 5e-3, Some(2)).unwrap();
        assert_eq!(a.mean, b.mean);
        assert_eq!(a.cov, b.cov);
    }
}
