//! Monte Carlo simulation of the nonlinear SDE (docs/model §8, §9.6), the reference for the
//! linearization, for any N and any linear sway filter.
//!
//! The filter is linear, so it is sampled exactly on the half-step grid
//! ([`Filter::exact_step`](crate::excitation::Filter::exact_step)); the 2N + 4 mechanical states
//! are advanced by classical RK4 with the filter's values at t, t + h/2 and t + h, through the
//! same [`mechanical_rhs_nonlinear`] as every other solver, in [`Lanes`] of 8 paths. The
//! coefficients are computed once per half step and shared by all paths. Paths are simulated in
//! fixed chunks, each with its own random streams, and the chunk statistics are merged in chunk
//! order, so the result is bitwise the same for any number of threads and instruction set.

#![allow(clippy::needless_range_loop)] // index loops read like the statistics they compute

use crate::crossings::{Counter, Crossing, LaneCounts, Tally, MAX_ROW_BYTES};
use crate::error::{CablersError, Result};
pub use crate::isa::Isa;
use crate::layout::Layout;
use crate::model::{mechanical_rhs_nonlinear, Packed};
use crate::parallel;
use crate::params::Params;
use crate::problem::StochasticProblem;
use crate::real::{Lanes, Real};
use crate::rng::{LaneRngs, NormalScratch, Xoshiro256pp};
use crate::solve::Cancel;
use rayon::prelude::*;

/// Paths per chunk (the unit of parallel work and of the in-order merge).
pub const CHUNK_PATHS: usize = 64;
/// Largest number of RK4 steps (the coefficient table holds 2 per step).
pub const MAX_STEPS: usize = 10_000_000;
/// Largest number of output times.
pub const MAX_OUTPUTS: usize = 200_000;
/// Steps between checks of the cancel token inside a chunk.
pub const CANCEL_CHECK_STEPS: usize = 256;
/// Paths advanced together (structure of arrays).
pub const LANES: usize = 8;
/// The largest mechanical state 2N + 4 (N ≤ `Layout::MAX_MODES`).
const MAX_MECHANICAL: usize = 2 * Layout::MAX_MODES + 4;
/// The stage buffer length of the kernel for a compile-time mode count `n` (0: read at run
/// time, the largest).
const fn stage_len(n: usize) -> usize {
    if n > 0 {
        2 * n + 4
    } else {
        MAX_MECHANICAL
    }
}
/// Consecutive half steps whose coefficients one thread computes with warm-started roots.
const COEFFICIENT_BLOCK: usize = 512;
/// Largest memory of the coefficient table (all half steps) \[bytes\].
pub const MAX_COEFFICIENT_BYTES: usize = 1 << 32;

/// Memory of one half step's coefficients for N modes \[bytes\] (a [`Packed`] block).
pub fn coefficient_bytes(n: usize) -> usize {
    8 * Packed::len(n)
}

/// A prepared Monte Carlo run.
pub struct Plan {
    problem: StochasticProblem,
    layout: Layout,
    step_s: f64,
    n_steps: usize,
    /// The coefficients at every half step, as contiguous [`Packed`] blocks of `stride` values.
    coefficients: Vec<f64>,
    stride: usize,
    /// The filter's exact half step: Φ and the noise factor L (row-major F × F).
    transition: Vec<f64>,
    noise_factor: Vec<f64>,
    output_times: Vec<f64>,
    output_steps: Vec<usize>,
    n_paths: usize,
    seed: u64,
    isa: Isa,
    /// The responses whose crossings are counted (docs/model §13).
    counters: Vec<Counter>,
    /// Keep each counted response at the output times, per path.
    store_paths: bool,
}

/// Running statistics (count, mean, M2 = Σ (y − ȳ)(y − ȳ)ᵀ) at each output time; flat
/// row-major, `mean[k]` of length d and `m2[k]` of d × d.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// Number of paths.
    pub count: usize,
    /// Means at each output time.
    pub mean: Vec<Vec<f64>>,
    /// M2 at each output time.
    pub m2: Vec<Vec<f64>>,
    /// The crossing counts of each counted response (in the plan's order).
    pub crossings: Vec<Tally>,
}

impl Moments {
    fn empty(n_out: usize, d: usize) -> Self {
        Moments {
            count: 0,
            mean: vec![vec![0.0; d]; n_out],
            m2: vec![vec![0.0; d * d]; n_out],
            crossings: Vec::new(),
        }
    }

    /// Adds a batch of `count` paths, `ys` row-major (count × d), at output k after `before`
    /// paths (Chan et al.); `scratch` holds at least 2d + d² values. `d` is the state dimension
    /// (given, so that the kernel's compile-time dimension sizes every loop: this is inlined
    /// into the chunk kernel and compiled with its instruction set).
    #[inline(always)]
    fn add_batch(
        &mut self,
        k: usize,
        d: usize,
        ys: &[f64],
        count: usize,
        before: usize,
        scratch: &mut [f64],
    ) {
        debug_assert_eq!(d, self.mean[k].len());
        let nb = count as f64;
        let (mean_b, rest) = scratch.split_at_mut(d);
        let (centred, m2_b) = rest.split_at_mut(d);
        let m2_b = &mut m2_b[..d * d];
        let (mean, m2) = (&mut self.mean[k][..d], &mut self.m2[k][..d * d]);
        mean_b.fill(0.0);
        m2_b.fill(0.0);
        for y in ys.chunks_exact(d).take(count) {
            for i in 0..d {
                mean_b[i] += y[i];
            }
        }
        for m in mean_b.iter_mut() {
            *m /= nb;
        }
        // M2 is symmetric (dᵢdⱼ = dⱼdᵢ exactly): the upper triangle is summed, then mirrored.
        for y in ys.chunks_exact(d).take(count) {
            for j in 0..d {
                centred[j] = y[j] - mean_b[j];
            }
            for (i, row) in m2_b.chunks_exact_mut(d).enumerate() {
                let di = centred[i];
                for j in i..d {
                    row[j] += di * centred[j];
                }
            }
        }
        for i in 0..d {
            for j in 0..i {
                m2_b[i * d + j] = m2_b[j * d + i];
            }
        }
        if before == 0 {
            mean.copy_from_slice(mean_b);
            m2.copy_from_slice(m2_b);
            return;
        }
        let na = before as f64;
        let n = na + nb;
        // δ = mean_b − mean, into mean_b (its own values are no longer needed after this).
        for i in 0..d {
            mean_b[i] -= mean[i];
        }
        let delta = &*mean_b;
        for i in 0..d {
            mean[i] += delta[i] * (nb / n);
        }
        for i in 0..d {
            for j in 0..d {
                m2[i * d + j] += m2_b[i * d + j] + delta[i] * delta[j] * (na * nb / n);
            }
        }
    }

    /// Merges `other` (paths after these) into `self` (Chan et al.'s pairwise update).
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
            let d = self.mean[k].len();
            let delta: Vec<f64> = (0..d).map(|i| other.mean[k][i] - self.mean[k][i]).collect();
            for i in 0..d {
                self.mean[k][i] += delta[i] * (nb / n);
            }
            for i in 0..d {
                for j in 0..d {
                    self.m2[k][i * d + j] +=
                        other.m2[k][i * d + j] + delta[i] * delta[j] * (na * nb / n);
                }
            }
        }
        for (a, b) in self.crossings.iter_mut().zip(&other.crossings) {
            a.merge(b);
        }
        self.count += other.count;
    }
}

/// The statistics of a run: at each output time the mean, the covariance (d × d, row-major) and
/// the standard error of the mean.
#[derive(Debug, Clone, PartialEq)]
pub struct McResult {
    /// Output times \[s\].
    pub t: Vec<f64>,
    /// Means.
    pub mean: Vec<Vec<f64>>,
    /// Covariances (unbiased).
    pub cov: Vec<Vec<f64>>,
    /// Standard errors of the means √(Σᵢᵢ/n).
    pub mean_stderr: Vec<Vec<f64>>,
    /// Number of paths.
    pub n_paths: usize,
    /// The crossing counts of each counted response (paths in order).
    pub crossings: Vec<Tally>,
}

impl Plan {
    /// Validates the run and precomputes the coefficients at every half step.
    pub fn new(p: &Params, n_paths: usize, seed: u64, t_eval: &[f64], step_s: f64) -> Result<Self> {
        Self::new_cancellable(p, n_paths, seed, t_eval, step_s, &Cancel::default())
    }

    /// [`Plan::new`], stopping with [`CablersError::Cancelled`] when `cancel` is set while the
    /// coefficient table is computed.
    pub fn new_cancellable(
        p: &Params,
        n_paths: usize,
        seed: u64,
        t_eval: &[f64],
        step_s: f64,
        cancel: &Cancel,
    ) -> Result<Self> {
        let problem = StochasticProblem::new(p)?;
        let layout = problem.layout();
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
        // The coefficients at every half step, in blocks of consecutive times (each block's
        // root searches warm-started along L, the blocks in parallel). Their memory is bounded
        // before anything is allocated.
        let travel = &problem.problem.travel;
        let n_half = 2 * n_steps + 1;
        let bytes = n_half as f64 * coefficient_bytes(layout.n_modes) as f64;
        if bytes > MAX_COEFFICIENT_BYTES as f64 {
            return Err(CablersError::invalid(
                "step_s",
                step_s,
                format!(
                    "gives {n_steps} steps, whose coefficient table for {} modes would need \
                     {:.3e} bytes; at most {MAX_COEFFICIENT_BYTES:e} are allowed (use a larger \
                     step_s or a shorter duration_s)",
                    layout.n_modes, bytes
                ),
            ));
        }
        let stride = Packed::len(layout.n_modes);
        let blocks: Vec<Vec<f64>> = (0..n_half.div_ceil(COEFFICIENT_BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut history = crate::model::CoefficientHistory::default();
                if cancel.is_cancelled() {
                    return Err(CablersError::Cancelled);
                }
                let range = b * COEFFICIENT_BLOCK..((b + 1) * COEFFICIENT_BLOCK).min(n_half);
                let mut out = Vec::with_capacity(range.len() * stride);
                for k in range {
                    let c = history.at::<0>(p, travel.at(0.5 * step_s * k as f64))?;
                    out.extend_from_slice(c.packed_values());
                }
                Ok(out)
            })
            .collect::<Result<Vec<_>>>()?;
        let coefficients: Vec<f64> = blocks.concat();
        let (transition, noise_factor) = problem.filter.exact_step(0.5 * step_s);
        Ok(Plan {
            layout,
            problem,
            step_s,
            n_steps,
            coefficients,
            stride,
            transition,
            noise_factor,
            output_times: t_eval.to_vec(),
            output_steps,
            n_paths,
            seed,
            isa: Isa::detected(),
            counters: Vec::new(),
            store_paths: false,
        })
    }

    /// Counts the crossings of `crossings` on every step of every path (docs/model §13); with
    /// `store_paths` each response is also kept at the output times, per path (for checks on
    /// small runs). Each response's rows are given at the steps 0..=[`Plan::n_steps`].
    pub fn with_crossings(mut self, crossings: &[Crossing], store_paths: bool) -> Result<Self> {
        let mech = self.layout.mechanical_dim();
        let bytes: f64 = crossings.iter().map(|c| 8.0 * c.rows.len() as f64).sum();
        if bytes > MAX_ROW_BYTES as f64 {
            return Err(CablersError::invalid(
                "crossings",
                format!("{bytes:.3e} bytes of rows"),
                format!("at most {MAX_ROW_BYTES:e} bytes are allowed (use a larger step_s)"),
            ));
        }
        if store_paths {
            let values = (self.n_paths * self.output_times.len() * crossings.len()) as f64;
            if 8.0 * values > MAX_ROW_BYTES as f64 {
                return Err(CablersError::invalid(
                    "store_paths",
                    format!("{values:.3e} values"),
                    format!(
                        "the stored paths may take at most {MAX_ROW_BYTES:e} bytes (fewer \
                         paths or output times)"
                    ),
                ));
            }
        }
        self.counters = crossings
            .iter()
            .enumerate()
            .map(|(i, c)| Counter::new(c, i, self.n_steps, mech))
            .collect::<Result<_>>()?;
        self.store_paths = store_paths;
        Ok(self)
    }

    /// Number of RK4 steps (up to the last output time).
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The step h \[s\].
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The step index of each output time.
    pub fn output_steps(&self) -> &[usize] {
        &self.output_steps
    }

    /// The state layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The state labels (the filter's own last).
    pub fn labels(&self) -> Vec<String> {
        self.layout.labels(self.problem.filter.labels())
    }

    /// The state units (the filter's own last).
    pub fn units(&self) -> Vec<String> {
        self.layout.units(self.problem.filter.units())
    }

    /// The travel profile L(t) of the run.
    pub fn travel(&self) -> &crate::travel::Travel {
        &self.problem.problem.travel
    }

    /// Number of chunks.
    pub fn n_chunks(&self) -> usize {
        self.n_paths.div_ceil(CHUNK_PATHS)
    }

    /// The mechanical and filter dimensions of the kernel for a compile-time mode count
    /// (N > 0) and filter dimension (F > 0), or the layout's.
    #[inline(always)]
    fn dims<const N: usize, const F: usize>(&self) -> (usize, usize) {
        let l = self.layout;
        (
            if N > 0 { 2 * N + 4 } else { l.mechanical_dim() },
            if F > 0 { F } else { l.filter_dim },
        )
    }

    /// Records the `count` paths of a chunk at output k: the counted responses (`ys`) and
    /// the crossing totals, then the states (`xs`, `fs`) batch by batch into the statistics.
    /// A function, not a closure, and inlined, so that it is compiled with the kernel's
    /// instruction set and sizes. The last argument: a row buffer of `LANES × d` values and the
    /// [`Moments::add_batch`] scratch.
    #[inline(always)]
    fn record<const N: usize, const F: usize>(
        &self,
        stats: &mut Moments,
        k: usize,
        count: usize,
        (xs, fs, ys): (&[Lanes<LANES>], &[Lanes<LANES>], &[Lanes<LANES>]),
        lane_counts: &[LaneCounts<LANES>],
        (rows, scratch): (&mut [f64], &mut [f64]),
    ) {
        let (mech, fdim) = self.dims::<N, F>();
        let d = mech + fdim;
        let n_out = self.output_times.len();
        let n_batches = count.div_ceil(LANES);
        let valid = |b: usize| (count - b * LANES).min(LANES);
        let n_resp = self.counters.len();
        for (r, tally) in stats.crossings.iter_mut().enumerate() {
            if self.store_paths {
                for b in 0..n_batches {
                    for lane in 0..valid(b) {
                        tally.paths[(b * LANES + lane) * n_out + k] = ys[b * n_resp + r].0[lane];
                    }
                }
            }
            let m = tally.n_levels;
            lane_counts[r].add_totals(&mut tally.cumulative[k * m..(k + 1) * m]);
        }
        let rows = &mut rows[..LANES * d];
        for b in 0..n_batches {
            let x = &xs[b * mech..(b + 1) * mech];
            let f = &fs[b * fdim..(b + 1) * fdim];
            for lane in 0..valid(b) {
                let row = &mut rows[lane * d..(lane + 1) * d];
                for i in 0..mech {
                    row[i] = x[i].0[lane];
                }
                for j in 0..fdim {
                    row[mech + j] = f[j].0[lane];
                }
            }
            stats.add_batch(k, d, rows, valid(b), b * LANES, scratch);
        }
    }

    /// Simulates paths first..last into `stats`.
    #[inline(always)]
    fn simulate_chunk_generic<const N: usize, const F: usize, const M: usize>(
        &self,
        first: usize,
        last: usize,
        stats: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        let l = self.layout;
        // Compile-time sizes where the mode count (N > 0) and the filter (F > 0) allow.
        let (mech, fdim) = self.dims::<N, F>();
        let filter = &self.problem.filter;
        let n_out = self.output_times.len();
        let count = last - first;
        let n_batches = count.div_ceil(LANES);
        let valid = |b: usize| (count - b * LANES).min(LANES);
        let mut rngs: Vec<LaneRngs<LANES>> = (0..n_batches)
            .map(|b| {
                LaneRngs::from_streams(std::array::from_fn(|lane| {
                    Xoshiro256pp::seed_from(self.seed, (first + b * LANES + lane) as u64)
                }))
            })
            .collect();
        let h = self.step_s;
        let zero = Lanes::<LANES>::default();
        let mut xs = vec![zero; n_batches * mech];
        let f_init: Vec<Lanes<LANES>> = filter
            .initial_mean()
            .iter()
            .map(|&v| Lanes::splat(v))
            .collect();
        let mut fs: Vec<Lanes<LANES>> = (0..n_batches)
            .flat_map(|_| f_init.iter().copied())
            .collect();
        let d = mech + fdim;
        let mut rows = vec![0.0; LANES * d];
        let mut scratch = vec![0.0; 2 * d + d * d];
        // The counted responses: y of every batch at the last step, (n_batches × responses).
        let counters = &self.counters;
        let n_resp = counters.len();
        for t in stats.crossings.iter_mut() {
            t.reset(count, n_out, self.store_paths);
        }
        let mut ys = vec![zero; n_batches * n_resp];
        let mut lane_counts: Vec<LaneCounts<LANES>> = counters
            .iter()
            .map(|c| LaneCounts::new(n_batches, c.levels.len()))
            .collect();
        for b in 0..n_batches {
            let v0 = filter.v0(&fs[b * fdim..(b + 1) * fdim]);
            for (r, c) in counters.iter().enumerate() {
                let y = c.value(0, &xs[b * mech..(b + 1) * mech], v0);
                c.start(&mut lane_counts[r], b, valid(b), y);
                ys[b * n_resp + r] = y;
            }
        }
        let mut next_out = 0;
        // Sliced to their exact lengths once, so that with a compile-time F the kernel's
        // indexing needs no bounds checks.
        let (phi, lq) = (
            &self.transition[..fdim * fdim],
            &self.noise_factor[..fdim * fdim],
        );
        let mut normals = vec![[0.0; LANES]; 2 * fdim];
        let normals = &mut normals[..2 * fdim];
        let mut normal_scratch = NormalScratch::<LANES>::new(2 * fdim);
        let (mut f_half, mut f_next) = (vec![zero; fdim], vec![zero; fdim]);
        let (f_half, f_next) = (&mut f_half[..fdim], &mut f_next[..fdim]);
        // The stage buffers as local arrays of M = 2N + 4 (distinct from every heap buffer, and
        // small, so that the stages stay in registers), sliced to the mechanical dimension.
        let mut stages = [[zero; M]; 5];
        let [k1, k2, k3, k4, tmp] = &mut stages;
        let (k1, k2, k3, k4, tmp) = (
            &mut k1[..mech],
            &mut k2[..mech],
            &mut k3[..mech],
            &mut k4[..mech],
            &mut tmp[..mech],
        );
        // Step `step` records the outputs due at its start (so the last, n_steps, only those).
        for step in 0..=self.n_steps {
            while next_out < n_out && self.output_steps[next_out] == step {
                self.record::<N, F>(
                    stats,
                    next_out,
                    count,
                    (&xs, &fs, &ys),
                    &lane_counts,
                    (&mut rows, &mut scratch),
                );
                next_out += 1;
            }
            if step == self.n_steps {
                break;
            }
            if step % CANCEL_CHECK_STEPS == 0 && cancel.is_cancelled() {
                return Err(CablersError::Cancelled);
            }
            // The step's three coefficient blocks (t, t + h/2, t + h), shared by all batches.
            let stride = self.stride;
            let blocks = &self.coefficients[2 * step * stride..(2 * step + 3) * stride];
            let (c0, c_half, c1) = (
                Packed::new(l.n_modes, &blocks[..stride]),
                Packed::new(l.n_modes, &blocks[stride..2 * stride]),
                Packed::new(l.n_modes, &blocks[2 * stride..]),
            );
            for b in 0..n_batches {
                // The step's 2F normals of every lane: the first F for the first half step.
                rngs[b].fill_normal_rows(normals, &mut normal_scratch);
                let f = &mut fs[b * fdim..(b + 1) * fdim];
                filter_step(phi, lq, f, &normals[..fdim], f_half);
                filter_step(phi, lq, f_half, &normals[fdim..], f_next);
                let (s0, s_half, s1) = (
                    filter.outputs(f),
                    filter.outputs(f_half),
                    filter.outputs(f_next),
                );
                let x = &mut xs[b * mech..(b + 1) * mech];
                mechanical_rhs_nonlinear::<Lanes<LANES>, N>(c0, x, s0, k1);
                axpy(tmp, x, 0.5 * h, k1);
                mechanical_rhs_nonlinear::<Lanes<LANES>, N>(c_half, tmp, s_half, k2);
                axpy(tmp, x, 0.5 * h, k2);
                mechanical_rhs_nonlinear::<Lanes<LANES>, N>(c_half, tmp, s_half, k3);
                axpy(tmp, x, h, k3);
                mechanical_rhs_nonlinear::<Lanes<LANES>, N>(c1, tmp, s1, k4);
                for i in 0..mech {
                    x[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
                }
                f.copy_from_slice(f_next);
                // x·0 is 0 for finite x and NaN otherwise: one vectorised probe per batch.
                let mut probe = zero;
                for &v in x.iter().take(mech) {
                    probe += v * 0.0;
                }
                if !probe.0[..valid(b)].iter().all(|p| *p == 0.0) {
                    if let Some(lane) = (0..valid(b)).find(|&lane| probe.0[lane] != 0.0) {
                        return Err(CablersError::PathDiverged {
                            path: first + b * LANES + lane,
                            t_s: (step + 1) as f64 * h,
                        });
                    }
                }
                // The crossings of the step, between t_k and t_{k+1} (docs/model §13).
                if n_resp > 0 {
                    let v0 = filter.v0(f);
                    let (t0, t1) = (step as f64 * h, (step + 1) as f64 * h);
                    for (r, c) in counters.iter().enumerate() {
                        let y1 = c.value(step + 1, x, v0);
                        let y0 = std::mem::replace(&mut ys[b * n_resp + r], y1);
                        c.step(&mut lane_counts[r], b, valid(b), y0, y1, t0, t1);
                    }
                }
            }
        }
        for (r, tally) in stats.crossings.iter_mut().enumerate() {
            lane_counts[r].finish(tally.n_levels, count, tally);
        }
        Ok(())
    }

    /// Whether the chunks run on the instruction set of [`Plan::isa`]: only the kernels of the
    /// 3-state filter with a constant mode count (N ≤ [`crate::model::MAX_FIXED_MODES`]) have
    /// wide copies, since every copy is a whole kernel more to compile; harmonic sway and
    /// larger N run the baseline.
    fn has_wide_kernel(&self) -> bool {
        self.layout.filter_dim == 3 && self.layout.n_modes <= crate::model::MAX_FIXED_MODES
    }

    // One function per kernel and instruction set, each with the kernel inlined into it: target
    // features apply only to code compiled inside the function that enables them (a separately
    // compiled kernel would run the baseline instructions whatever the `Isa`), and one function
    // per kernel keeps each small enough for the compiler (all of them inlined into one
    // dispatching function made a single 1.3 MB function that took minutes to optimise).

    #[inline(never)]
    fn simulate_chunk_baseline<const N: usize, const F: usize, const M: usize>(
        &self,
        first: usize,
        last: usize,
        stats: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        self.simulate_chunk_generic::<N, F, M>(first, last, stats, cancel)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    fn simulate_chunk_avx2<const N: usize, const F: usize, const M: usize>(
        &self,
        first: usize,
        last: usize,
        stats: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        self.simulate_chunk_generic::<N, F, M>(first, last, stats, cancel)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    #[inline(never)]
    fn simulate_chunk_avx512<const N: usize, const F: usize, const M: usize>(
        &self,
        first: usize,
        last: usize,
        stats: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        self.simulate_chunk_generic::<N, F, M>(first, last, stats, cancel)
    }

    /// Simulates paths first..last into `stats` with the kernel of this plan's mode count and
    /// filter, on [`Plan::isa`] where it has a wide copy ([`Plan::has_wide_kernel`]).
    fn simulate_chunk(
        &self,
        first: usize,
        last: usize,
        stats: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        let three_states = self.layout.filter_dim == 3;
        let wide = self.has_wide_kernel();
        crate::with_mode_count!(self.layout.n_modes, |N| {
            const M: usize = stage_len(N);
            if !three_states {
                self.simulate_chunk_baseline::<N, 0, M>(first, last, stats, cancel)
            } else if wide && const { N != 0 } {
                crate::isa::dispatch!(self.isa,
                    baseline: self.simulate_chunk_baseline::<N, 3, M>(first, last, stats, cancel),
                    avx2: self.simulate_chunk_avx2::<N, 3, M>(first, last, stats, cancel),
                    avx512: self.simulate_chunk_avx512::<N, 3, M>(first, last, stats, cancel),
                )
            } else {
                self.simulate_chunk_baseline::<N, 3, M>(first, last, stats, cancel)
            }
        })
    }

    /// The instruction set chosen for the chunks (kernels without a wide copy run the
    /// baseline whatever it is: see `has_wide_kernel`).
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Runs with `isa` instead (if this machine supports it; for tests and benches).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        if isa.is_supported() {
            self.isa = isa;
        }
        self
    }

    /// The statistics of chunk `chunk` (`cancel` is checked every [`CANCEL_CHECK_STEPS`] steps).
    pub fn run_chunk(&self, chunk: usize, cancel: &Cancel) -> Result<Moments> {
        let first = chunk * CHUNK_PATHS;
        let last = (first + CHUNK_PATHS).min(self.n_paths);
        let mut stats = self.empty_moments();
        self.simulate_chunk(first, last, &mut stats, cancel)?;
        stats.count = last - first;
        // Finite paths can still have squares beyond f64 (states of ~1e160): the statistics
        // must be finite too; reported like a diverged path (the chunk's first), at the first
        // output time where they overflow.
        if let Some(k) = (0..stats.m2.len()).find(|&k| {
            !stats.m2[k]
                .iter()
                .chain(&stats.mean[k])
                .all(|v| v.is_finite())
        }) {
            return Err(CablersError::PathDiverged {
                path: first,
                t_s: self.output_times[k],
            });
        }
        Ok(stats)
    }

    /// Runs `range` of chunks on the current rayon pool, merging into `total` in chunk order.
    /// A failure keeps the chunks before the first failing one; cancelling `cancel` stops it
    /// (inside chunks too) with [`CablersError::Cancelled`].
    pub fn run_chunks(
        &self,
        range: std::ops::Range<usize>,
        total: &mut Moments,
        cancel: &Cancel,
    ) -> Result<()> {
        parallel::for_each_ordered(
            range,
            cancel.flag(),
            |c| self.run_chunk(c, cancel),
            |part| total.merge(&part),
        )
    }

    /// Empty statistics for this plan's outputs.
    pub fn empty_moments(&self) -> Moments {
        let n_out = self.output_times.len();
        let mut m = Moments::empty(n_out, self.layout.dim());
        m.crossings = self
            .counters
            .iter()
            .map(|c| Tally::empty(c.levels.len(), n_out))
            .collect();
        m
    }

    /// The result of merged statistics.
    pub fn finish(&self, m: Moments) -> McResult {
        let n = m.count as f64;
        let d = self.layout.dim();
        let cov: Vec<Vec<f64>> =
            m.m2.iter()
                .map(|m2| m2.iter().map(|v| v / (n - 1.0)).collect())
                .collect();
        let mean_stderr = cov
            .iter()
            .map(|c| (0..d).map(|i| (c[i * d + i].max(0.0) / n).sqrt()).collect())
            .collect();
        McResult {
            t: self.output_times.clone(),
            mean: m.mean,
            cov,
            mean_stderr,
            n_paths: m.count,
            crossings: m.crossings,
        }
    }
}

/// One exact filter step over h/2 (docs/model §8): `out` = Φ f + L ξ, Φ and L row-major F × F
/// (F = `out.len()`).
#[inline(always)]
fn filter_step(
    phi: &[f64],
    lq: &[f64],
    f: &[Lanes<LANES>],
    xi: &[[f64; LANES]],
    out: &mut [Lanes<LANES>],
) {
    let fdim = out.len();
    let (phi, lq, f, xi) = (
        &phi[..fdim * fdim],
        &lq[..fdim * fdim],
        &f[..fdim],
        &xi[..fdim],
    );
    for i in 0..fdim {
        let (phi_row, lq_row) = (
            &phi[i * fdim..(i + 1) * fdim],
            &lq[i * fdim..(i + 1) * fdim],
        );
        let mut acc = f[0] * phi_row[0];
        for j in 1..fdim {
            acc += f[j] * phi_row[j];
        }
        for j in 0..fdim {
            acc += Lanes(xi[j]) * lq_row[j];
        }
        out[i] = acc;
    }
}

/// An RK4 stage state: `out` = x + a k (length `out.len()`).
#[inline(always)]
fn axpy(out: &mut [Lanes<LANES>], x: &[Lanes<LANES>], a: f64, k: &[Lanes<LANES>]) {
    let d = out.len();
    let (x, k) = (&x[..d], &k[..d]);
    for i in 0..d {
        out[i] = x[i] + k[i] * a;
    }
}

/// Runs a whole Monte Carlo simulation on `threads` threads (`None`: the current pool).
pub fn run(
    p: &Params,
    n_paths: usize,
    seed: u64,
    t_eval: &[f64],
    step_s: f64,
    threads: Option<usize>,
) -> Result<McResult> {
    run_with_crossings(p, n_paths, seed, t_eval, step_s, threads, &[])
}

/// [`run`], counting the crossings of `crossings` (see [`Plan::with_crossings`]).
pub fn run_with_crossings(
    p: &Params,
    n_paths: usize,
    seed: u64,
    t_eval: &[f64],
    step_s: f64,
    threads: Option<usize>,
    crossings: &[Crossing],
) -> Result<McResult> {
    let go = || {
        let plan = Plan::new(p, n_paths, seed, t_eval, step_s)?.with_crossings(crossings, false)?;
        let mut total = plan.empty_moments();
        plan.run_chunks(0..plan.n_chunks(), &mut total, &Cancel::default())?;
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
        for n in [1, 2] {
            let p = Params {
                filter_damping_ratio: 0.0,
                duration_s: 40.0,
                mode_count: n,
                ..Params::paper()
            };
            let ts: Vec<f64> = (0..=80).map(|i| i as f64 * 0.5).collect();
            let mc = run(&p, 2, 1, &ts, 5e-3, Some(1)).unwrap();
            let opts = Options {
                rtol: 1e-11,
                atol: Atol::Scalar(1e-13),
                ..Options::default()
            };
            let det =
                deterministic::solve(&p, Output::Times(ts.clone()), &opts, &Cancel::default())
                    .unwrap();
            let l = Layout::deterministic(n);
            for (k, y) in det.rows().enumerate() {
                for (i, scale) in [(l.q(0), 0.06), (l.z_d(), 0.2), (l.u_m(), 3.6e-3)] {
                    let err = (mc.mean[k][i] - y[i]).abs();
                    assert!(
                        err < 2e-6 * scale,
                        "N = {n}, t = {}: comp {i} {} vs {}",
                        ts[k],
                        mc.mean[k][i],
                        y[i]
                    );
                }
                assert!(mc.cov[k].iter().all(|c| c.abs() < 1e-20));
            }
        }
    }

    /// y = q₁ + v₀ (constant rows) at two levels, and the stroke-like z_d − q₁.
    fn two_crossings(plan: &Plan) -> Vec<Crossing> {
        let mech = plan.layout().mechanical_dim();
        let l = plan.layout();
        let mut a = vec![0.0; mech + 1];
        a[l.q(0)] = 1.0;
        a[mech] = 1.0;
        let mut b = vec![0.0; mech + 1];
        b[l.z_d()] = 1.0;
        b[l.q(0)] = -1.0;
        let rows = |r: &[f64]| r.repeat(plan.n_steps() + 1);
        vec![
            Crossing {
                rows: rows(&a),
                levels: vec![0.0, 0.05, 0.1],
                two_sided: true,
            },
            Crossing {
                rows: rows(&b),
                levels: vec![0.02],
                two_sided: false,
            },
        ]
    }

    #[test]
    fn crossing_counts_do_not_depend_on_threads_or_instruction_set() {
        for n in [1, 3] {
            let p = Params {
                duration_s: 4.0,
                mode_count: n,
                ..Params::paper()
            };
            let ts = [1.0, 2.0, 4.0];
            let runs: Vec<Moments> = [(1, Isa::Baseline), (2, Isa::detect())]
                .into_iter()
                .map(|(threads, isa)| {
                    let plan = Plan::new(&p, 150, 7, &ts, 5e-3).unwrap().with_isa(isa);
                    let crossings = two_crossings(&plan);
                    let plan = plan.with_crossings(&crossings, true).unwrap();
                    let mut total = plan.empty_moments();
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .unwrap()
                        .install(|| {
                            plan.run_chunks(0..plan.n_chunks(), &mut total, &Cancel::default())
                        })
                        .unwrap();
                    total
                })
                .collect();
            assert_eq!(runs[0], runs[1]);
            let t = &runs[0].crossings[0];
            assert_eq!(t.counts.len(), 150 * 3);
            assert_eq!(t.paths.len(), 150 * 3);
            // Level 0 is crossed by every path; the cumulative sums end at the total count.
            assert!(t.counts.chunks_exact(3).all(|c| c[0] > 0 && c[0] >= c[1]));
            let total: u32 = t.counts.iter().step_by(3).sum();
            assert_eq!(t.cumulative[2 * 3], f64::from(total));
            // The stored paths are y at the output times: their mean is that of q₁ + v₀.
            let l = Layout::stochastic(n, 3);
            for k in 0..3 {
                let mean: f64 = (0..150).map(|i| t.paths[i * 3 + k]).sum::<f64>() / 150.0;
                let want = runs[0].mean[k][l.q(0)] + runs[0].mean[k][l.filter(0)];
                assert!(
                    (mean - want).abs() < 1e-12 * (1.0 + want.abs()),
                    "{mean} {want}"
                );
            }
        }
    }

    #[test]
    fn counting_does_not_change_the_moments() {
        let p = Params {
            duration_s: 2.0,
            ..Params::paper()
        };
        let plain = run(&p, 70, 3, &[1.0, 2.0], 5e-3, Some(1)).unwrap();
        let plan = Plan::new(&p, 70, 3, &[1.0, 2.0], 5e-3).unwrap();
        let crossings = two_crossings(&plan);
        let counted =
            run_with_crossings(&p, 70, 3, &[1.0, 2.0], 5e-3, Some(1), &crossings).unwrap();
        assert_eq!(plain.mean, counted.mean);
        assert_eq!(plain.cov, counted.cov);
        assert_eq!(counted.crossings.len(), 2);
        let bad = Crossing {
            rows: vec![1.0; 3],
            ..crossings[0].clone()
        };
        assert!(plan.with_crossings(&[bad], false).is_err());
    }

    #[test]
    fn thread_count_does_not_change_the_result() {
        for n in [1, 3] {
            let p = Params {
                duration_s: 2.0,
                mode_count: n,
                ..Params::paper()
            };
            let ts = [0.5, 1.0, 2.0];
            let a = run(&p, 200, 7, &ts, 5e-3, Some(1)).unwrap();
            let b = run(&p, 200, 7, &ts, 5e-3, Some(2)).unwrap();
            assert_eq!(a, b);
        }
    }

    #[test]
    fn a_failing_run_keeps_the_chunks_before_the_first_failure() {
        // A sway far beyond the step's stability: path 347 (chunk 5) diverges first; chunks
        // 0..5 are kept, whatever the threads and however far the later chunks got.
        let p = Params {
            sway_amplitude_m: 54.0,
            noise_intensity_m2_per_s3: 1e4,
            duration_s: 8.0,
            ..Params::paper()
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
                    .install(|| plan.run_chunks(0..plan.n_chunks(), &mut total, &Cancel::default()))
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
        assert_eq!(outcomes[0].1, outcomes[1].1);
    }

    #[test]
    fn a_cancelled_run_stops() {
        for n in [1, 2] {
            let p = Params {
                mode_count: n,
                ..Params::paper()
            };
            let plan = Plan::new(&p, 256, 1, &[80.0], 5e-3).unwrap();
            let cancel = Cancel::default();
            cancel.cancel();
            let mut total = plan.empty_moments();
            let err = plan
                .run_chunks(0..plan.n_chunks(), &mut total, &cancel)
                .unwrap_err();
            assert_eq!(err, CablersError::Cancelled);
            assert_eq!(total.count, 0);
            // Inside a chunk, too.
            assert_eq!(
                plan.run_chunk(0, &cancel).unwrap_err(),
                CablersError::Cancelled
            );
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        // 100 paths: a full and a partial chunk, a partial batch; a strong sway so that the
        // stretching nonlinearity matters.
        for n in [1, 2] {
            let p = Params {
                duration_s: 2.0,
                sway_amplitude_m: 1.0,
                mode_count: n,
                ..Params::paper()
            };
            let ts = [0.5, 1.0, 2.0];
            let results: Vec<(Isa, McResult)> = [Isa::Baseline, Isa::Avx2, Isa::Avx512]
                .into_iter()
                .filter(|isa| isa.is_supported())
                .map(|isa| {
                    let plan = Plan::new(&p, 100, 3, &ts, 5e-3).unwrap().with_isa(isa);
                    assert_eq!(plan.isa(), isa);
                    let mut total = plan.empty_moments();
                    plan.run_chunks(0..plan.n_chunks(), &mut total, &Cancel::default())
                        .unwrap();
                    (isa, plan.finish(total))
                })
                .collect();
            for (isa, r) in &results[1..] {
                assert_eq!(r, &results[0].1, "{isa:?}");
            }
        }
    }
}
