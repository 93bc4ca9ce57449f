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
use crate::parallel;
use crate::params::Params;
use crate::real::{Lanes, Real};
use crate::rng::{LaneRngs, Xoshiro256pp};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Paths per chunk (fixed, so that results do not depend on the thread count).
pub const CHUNK_PATHS: usize = 64;
/// Largest number of RK4 steps of one run (the shared coefficient table has 2·n + 1 entries).
pub const MAX_STEPS: usize = 10_000_000;
/// Largest number of output times of one run (each chunk keeps 90 numbers per output time).
pub const MAX_OUTPUTS: usize = 200_000;
/// Steps between checks for [`Plan::cancel`] inside a chunk (~20 ms of work).
pub const CANCEL_CHECK_STEPS: usize = 1024;
/// Paths advanced in lockstep (structure of arrays) inside a chunk.
pub const LANES: usize = 8;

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
    /// The instruction set the batches are compiled for (the best this CPU has).
    isa: Isa,
    /// Set by [`Plan::cancel`].
    cancelled: AtomicBool,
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

    /// Merges a batch of paths `ys` at output `k` into the `before` paths already there (the
    /// caller sets `count` once every batch has been merged at every output).
    fn add_batch(&mut self, k: usize, ys: &[State], before: usize) {
        let nb = ys.len() as f64;
        let mean_b = ys.iter().sum::<State>() / nb;
        let mut m2_b = Matrix::zeros();
        for y in ys {
            let d = y - mean_b;
            m2_b += d * d.transpose();
        }
        if before == 0 {
            self.mean[k] = mean_b;
            self.m2[k] = m2_b;
            return;
        }
        let na = before as f64;
        let n = na + nb;
        let delta = mean_b - self.mean[k];
        self.mean[k] += delta * (nb / n);
        self.m2[k] += m2_b + delta * delta.transpose() * (na * nb / n);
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
        if t_eval.is_empty() || t_eval.len() > MAX_OUTPUTS {
            return Err(CablersError::invalid(
                "t_eval_s",
                format!("{} times", t_eval.len()),
                format!("must hold between 1 and {MAX_OUTPUTS} times"),
            ));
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
        if n_steps > MAX_STEPS {
            return Err(CablersError::invalid(
                "step_s",
                step_s,
                format!("gives {n_steps} steps; at most {MAX_STEPS} are allowed (memory)"),
            ));
        }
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
            isa: Isa::detect(),
            cancelled: AtomicBool::new(false),
        })
    }

    /// The step index of each output time.
    pub fn output_steps(&self) -> &[usize] {
        &self.output_steps
    }

    /// Number of chunks of [`CHUNK_PATHS`] paths.
    pub fn n_chunks(&self) -> usize {
        self.n_paths.div_ceil(CHUNK_PATHS)
    }

    #[inline(always)]
    fn sway(&self, f: &[Lanes<LANES>; 3]) -> Sway<Lanes<LANES>> {
        let w = self.omega0;
        Sway {
            v0: f[0],
            v0_dot: f[1],
            v0_ddot: f[2] - f[1] * (2.0 * self.zeta_f * w) - f[0] * (w * w),
        }
    }

    /// Simulates the paths `first .. last` of one chunk in lockstep: batches of LANES paths as
    /// structure of arrays, all batches advanced step by step, so each step's coefficients are
    /// read once for the whole chunk. Merges the paths into `stats` at every output time (batch
    /// by batch, in order; the spare lanes of the last batch are simulated and dropped, so a
    /// path's result never depends on its neighbours).
    #[inline(always)]
    fn simulate_chunk_generic(&self, first: usize, last: usize, stats: &mut Moments) -> Result<()> {
        let n_out = self.output_times.len();
        let count = last - first;
        let n_batches = count.div_ceil(LANES);
        let valid = |b: usize| (count - b * LANES).min(LANES);
        let mut rngs: Vec<LaneRngs<LANES>> = (0..n_batches)
            .map(|b| {
                LaneRngs::from_streams(std::array::from_fn(|l| {
                    Xoshiro256pp::seed_from(self.seed, (first + b * LANES + l) as u64)
                }))
            })
            .collect();
        let h = self.step_s;
        let zero = Lanes::<LANES>::default();
        let mut xs: Vec<Mechanical<Lanes<LANES>>> = vec![[zero; 6]; n_batches];
        // §7: the harmonic sway's initial state v₀ = 0, v̇₀ = A₀Ω₀, X = 0.
        let f0 = [
            zero,
            Lanes::splat(self.params.sway_amplitude_m * self.omega0),
            zero,
        ];
        let mut fs: Vec<[Lanes<LANES>; 3]> = vec![f0; n_batches];
        let record = |stats: &mut Moments,
                      k: usize,
                      xs: &[Mechanical<Lanes<LANES>>],
                      fs: &[[Lanes<LANES>; 3]]| {
            for (b, (x, f)) in xs.iter().zip(fs).enumerate() {
                let ys: [State; LANES] = std::array::from_fn(|l| {
                    State::from([
                        x[0].0[l], x[1].0[l], x[2].0[l], x[3].0[l], x[4].0[l], x[5].0[l],
                        f[0].0[l], f[1].0[l], f[2].0[l],
                    ])
                });
                stats.add_batch(k, &ys[..valid(b)], b * LANES);
            }
        };
        let mut next_out = 0;
        while next_out < n_out && self.output_steps[next_out] == 0 {
            record(stats, next_out, &xs, &fs);
            next_out += 1;
        }
        // One exact filter step over h/2: Φ f + L ξ, with the 3 × 3 factors as plain arrays.
        let phi = &self.filter_step.transition;
        let lq = &self.filter_step.noise_factor;
        let phi: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| phi[(i, j)]));
        let lq: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| lq[(i, j)]));
        #[inline(always)]
        fn row(
            f: &[Lanes<LANES>; 3],
            xi: &[Lanes<LANES>; 3],
            phi: &[f64; 3],
            lq: &[f64; 3],
        ) -> Lanes<LANES> {
            f[0] * phi[0]
                + f[1] * phi[1]
                + f[2] * phi[2]
                + xi[0] * lq[0]
                + xi[1] * lq[1]
                + xi[2] * lq[2]
        }
        #[inline(always)]
        fn filter_step(
            f: &[Lanes<LANES>; 3],
            xi: &[Lanes<LANES>; 3],
            phi: &[[f64; 3]; 3],
            lq: &[[f64; 3]; 3],
        ) -> [Lanes<LANES>; 3] {
            [
                row(f, xi, &phi[0], &lq[0]),
                row(f, xi, &phi[1], &lq[1]),
                row(f, xi, &phi[2], &lq[2]),
            ]
        }
        let mut normals = [[0.0; LANES]; 6];
        let (mut xi1, mut xi2);
        for n in 0..self.n_steps {
            if n % CANCEL_CHECK_STEPS == 0 && self.cancelled.load(Ordering::Relaxed) {
                return Err(CablersError::Cancelled);
            }
            let (c0, c_half, c1) = (
                &self.coefficients[2 * n],
                &self.coefficients[2 * n + 1],
                &self.coefficients[2 * n + 2],
            );
            for b in 0..n_batches {
                // The step's 6 normals of every lane: xi1 for the first half step, xi2 for the second.
                rngs[b].fill_normal(&mut normals);
                xi1 = std::array::from_fn(|r| Lanes(normals[r]));
                xi2 = std::array::from_fn(|r| Lanes(normals[3 + r]));
                let f = &fs[b];
                let f_half = filter_step(f, &xi1, &phi, &lq);
                let f_next = filter_step(&f_half, &xi2, &phi, &lq);
                let (s0, s_half, s1) = (self.sway(f), self.sway(&f_half), self.sway(&f_next));
                let x = &mut xs[b];
                let k1 = mechanical_rhs_nonlinear(c0, x, s0);
                let k2 = mechanical_rhs_nonlinear(c_half, &axpy(x, 0.5 * h, &k1), s_half);
                let k3 = mechanical_rhs_nonlinear(c_half, &axpy(x, 0.5 * h, &k2), s_half);
                let k4 = mechanical_rhs_nonlinear(c1, &axpy(x, h, &k3), s1);
                for i in 0..6 {
                    x[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
                }
                fs[b] = f_next;
                // x·0 is 0 for finite x and NaN otherwise: one vectorised probe per batch.
                let probe = x.iter().fold(zero, |acc, &v| acc + v * 0.0);
                if !probe.0[..valid(b)].iter().all(|p| *p == 0.0) {
                    if let Some(l) = (0..valid(b)).find(|&l| probe.0[l] != 0.0) {
                        return Err(CablersError::PathDiverged {
                            path: first + b * LANES + l,
                            t_s: (n + 1) as f64 * h,
                        });
                    }
                }
            }
            while next_out < n_out && self.output_steps[next_out] == n + 1 {
                record(stats, next_out, &xs, &fs);
                next_out += 1;
            }
        }
        Ok(())
    }

    /// [`Plan::simulate_chunk_generic`] compiled for AVX2 (4-wide f64).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn simulate_chunk_avx2(&self, first: usize, last: usize, stats: &mut Moments) -> Result<()> {
        self.simulate_chunk_generic(first, last, stats)
    }

    /// [`Plan::simulate_chunk_generic`] compiled for AVX-512 (8-wide f64 and u64: a batch of 8
    /// paths is one register; vector rotates and i64 → f64 conversions for the generator).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    fn simulate_chunk_avx512(&self, first: usize, last: usize, stats: &mut Moments) -> Result<()> {
        self.simulate_chunk_generic(first, last, stats)
    }

    /// Simulates one chunk in the build for `self.isa`. The builds differ only in vector width:
    /// the same IEEE operations in the same order (no fused multiply-adds are introduced), so
    /// every build gives bitwise the same result (tested).
    fn simulate_chunk(&self, first: usize, last: usize, stats: &mut Moments) -> Result<()> {
        match self.isa {
            Isa::Baseline => self.simulate_chunk_generic(first, last, stats),
            // SAFETY (both): `isa` is `Avx2`/`Avx512` only when `is_x86_feature_detected!` has
            // reported every feature the function enables (`Isa::detect`, `Plan::with_isa`),
            // the precondition of calling it.
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            Isa::Avx2 => unsafe { self.simulate_chunk_avx2(first, last, stats) },
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            Isa::Avx512 => unsafe { self.simulate_chunk_avx512(first, last, stats) },
        }
    }

    /// The instruction set the paths are simulated with.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// This plan with the paths simulated in the build for `isa`, if the CPU supports it
    /// (otherwise unchanged); for comparing the builds.
    pub fn with_isa(mut self, isa: Isa) -> Self {
        if isa.is_supported() {
            self.isa = isa;
        }
        self
    }

    /// Statistics of chunk `chunk` (paths chunk·64 .. min(n_paths, (chunk+1)·64)).
    pub fn run_chunk(&self, chunk: usize) -> Result<Moments> {
        let first = chunk * CHUNK_PATHS;
        let last = (first + CHUNK_PATHS).min(self.n_paths);
        let mut stats = Moments::empty(self.output_times.len());
        self.simulate_chunk(first, last, &mut stats)?;
        stats.count = last - first;
        Ok(stats)
    }

    /// Runs chunks `range` on the threads of the current rayon pool and merges them into
    /// `total` in chunk order. Each thread takes the next chunk as soon as it is free (so the
    /// load balances whatever the threads' speeds), and finished chunks are merged as soon as
    /// every earlier one is, so only a few are held at a time. A failing chunk stops the run:
    /// `total` then holds the chunks before the first failing one, as after a serial run, and
    /// that chunk's error is returned. [`Plan::cancel`] (from any thread) stops the run within
    /// about a thousand steps with [`CablersError::Cancelled`].
    pub fn run_chunks(&self, range: std::ops::Range<usize>, total: &mut Moments) -> Result<()> {
        parallel::for_each_ordered(
            range,
            &self.cancelled,
            |c| self.run_chunk(c),
            |part| total.merge(&part),
        )
    }

    /// Asks a running [`Plan::run_chunks`] to stop (thread-safe; it returns
    /// [`CablersError::Cancelled`]). A cancelled plan stays cancelled.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Empty statistics for this plan's output times.
    pub fn empty_moments(&self) -> Moments {
        Moments::empty(self.output_times.len())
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

/// The instruction sets the Monte Carlo batches are compiled for, chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512 F/DQ/VL (with AVX2 and FMA).
    Avx512,
}

impl Isa {
    /// The best instruction set this CPU supports.
    pub fn detect() -> Self {
        [Isa::Avx512, Isa::Avx2]
            .into_iter()
            .find(|isa| isa.is_supported())
            .unwrap_or(Isa::Baseline)
    }

    /// Whether this CPU can run the build for `self`.
    pub fn is_supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::is_x86_feature_detected as has;
            match self {
                Isa::Baseline => true,
                Isa::Avx2 => has!("avx2") && has!("fma"),
                Isa::Avx512 => {
                    has!("avx2")
                        && has!("fma")
                        && has!("avx512f")
                        && has!("avx512dq")
                        && has!("avx512vl")
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Isa::Baseline
        }
    }
}

#[inline(always)]
fn axpy<T: Real>(x: &Mechanical<T>, a: f64, k: &Mechanical<T>) -> Mechanical<T> {
    [
        x[0] + k[0] * a,
        x[1] + k[1] * a,
        x[2] + k[2] * a,
        x[3] + k[3] * a,
        x[4] + k[4] * a,
        x[5] + k[5] * a,
    ]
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
        let mut total = plan.empty_moments();
        plan.run_chunks(0..plan.n_chunks(), &mut total)?;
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

    #[test]
    fn a_failing_run_keeps_the_chunks_before_the_first_failure() {
        // A sway far beyond the step's stability: path 347 (chunk 5) diverges first; chunks
        // 0..5 are kept, whatever the threads and however far the later chunks got.
        let p = Params {
            sway_amplitude_m: 54.0,
            noise_intensity_m2_per_s3: 1e4,
            duration_s: 8.0,
            ..Params::default()
        };
        let ts: Vec<f64> = (0..=80).map(|i| f64::from(i) * 0.1).collect();
        let outcomes: Vec<(CablersError, Moments)> = [1, 2]
            .into_iter()
            .map(|threads| {
                let plan = Plan::new(&p, 640, 1, &ts, 0.1).unwrap();
                let mut total = plan.empty_moments();
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let err = pool
                    .install(|| plan.run_chunks(0..plan.n_chunks(), &mut total))
                    .unwrap_err();
                (err, total)
            })
            .collect();
        for (err, total) in &outcomes {
            assert!(
                matches!(err, CablersError::PathDiverged { path: 347, .. }),
                "{err}"
            );
            assert_eq!(total.count, 5 * CHUNK_PATHS);
        }
        assert_eq!(outcomes[0].1.mean, outcomes[1].1.mean);
        assert_eq!(outcomes[0].1.m2, outcomes[1].1.m2);
    }

    #[test]
    fn a_cancelled_run_stops() {
        let plan = Plan::new(&Params::default(), 256, 1, &[80.0], 5e-3).unwrap();
        plan.cancel();
        let mut total = plan.empty_moments();
        let err = plan.run_chunks(0..plan.n_chunks(), &mut total).unwrap_err();
        assert_eq!(err, CablersError::Cancelled);
        assert_eq!(total.count, 0);
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        // 100 paths: a full and a partial chunk, a partial batch; a strong sway so that the
        // stretching nonlinearity matters.
        let p = Params {
            duration_s: 2.0,
            sway_amplitude_m: 1.0,
            ..Params::default()
        };
        let ts = [0.5, 1.0, 2.0];
        let results: Vec<(Isa, McResult)> = [Isa::Baseline, Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|isa| isa.is_supported())
            .map(|isa| {
                let plan = Plan::new(&p, 100, 3, &ts, 5e-3).unwrap().with_isa(isa);
                assert_eq!(plan.isa(), isa);
                let mut total = plan.empty_moments();
                plan.run_chunks(0..plan.n_chunks(), &mut total).unwrap();
                (isa, plan.finish(total))
            })
            .collect();
        for (isa, r) in &results[1..] {
            assert_eq!(r.mean, results[0].1.mean, "{isa:?}");
            assert_eq!(r.cov, results[0].1.cov, "{isa:?}");
        }
        eprintln!(
            "compared {:?}",
            results.iter().map(|r| r.0).collect::<Vec<_>>()
        );
    }
}
