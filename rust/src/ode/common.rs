//! What the Runge–Kutta steppers share: argument checks, the first output, Hairer's starting
//! step, the step-size controller, the scaled error sum, the output reservation and the
//! vectorised linear combination of stages.

use super::{Atol, FailureKind, Method, OdeState, OdeSystem, Options, Output, Solution, Stats};
use crate::error::{CablersError, Result};
use crate::isa::Isa;

/// Checks t0 ≤ t_end (both finite) and that the output times are sorted inside [t0, t_end].
pub(super) fn check_interval(t0: f64, t_end: f64, output: &Output) -> Result<()> {
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(CablersError::invalid(
            "t_end",
            t_end,
            format!("must be finite and ≥ t0 = {t0}"),
        ));
    }
    if let Output::Times(ts) = output {
        if let Some(bad) = ts.iter().find(|&&t| !(t >= t0 && t <= t_end)) {
            return Err(CablersError::invalid(
                "t_eval_s",
                bad,
                format!("every output time must lie in [{t0}, {t_end}]"),
            ));
        }
        if ts.windows(2).any(|w| w[1] < w[0]) {
            return Err(CablersError::invalid(
                "t_eval_s",
                "unsorted",
                "must be sorted ascending",
            ));
        }
    }
    Ok(())
}

/// The solution holding the output at t0, and the index of the next output time.
pub(super) fn initial_solution<St: OdeState>(
    output: &Output,
    t0: f64,
    y0: &St,
    stats: Stats,
) -> (Solution<St>, usize) {
    let mut solution = Solution {
        t: Vec::new(),
        y: Vec::new(),
        stats,
        failure: None,
    };
    let mut next_output = 0;
    match output {
        Output::Steps => {
            solution.t.push(t0);
            solution.y.push(y0.clone());
        }
        Output::Times(ts) => {
            while next_output < ts.len() && ts[next_output] == t0 {
                solution.t.push(t0);
                solution.y.push(y0.clone());
                next_output += 1;
            }
        }
    }
    (solution, next_output)
}

/// The end of the next step from t: t + h_abs, cut at the next stop (or t_end) if it would pass
/// it. Advances `next_stop` past the stops already reached.
pub(super) fn step_end(
    t: f64,
    h_abs: f64,
    t_end: f64,
    stops: &[f64],
    next_stop: &mut usize,
) -> f64 {
    while *next_stop < stops.len() && stops[*next_stop] <= t {
        *next_stop += 1;
    }
    let limit = stops.get(*next_stop).copied().unwrap_or(t_end);
    if t + h_abs >= limit {
        limit
    } else {
        t + h_abs
    }
}

/// The smallest step allowed at t: 10 ulp.
#[inline]
pub(super) fn min_step(t: f64) -> f64 {
    10.0 * (next_up(t) - t)
}

/// Step-size factor after an accepted step of scaled error `error` < 1: the elementary
/// controller h ∝ err^(−alpha) (alpha = 1/(order + 1)), or with `beta` > 0 Gustafsson's PI
/// controller err^(−alpha) err_prev^beta, bounded by `max_factor` (and by 1 right after a rejection).
pub(super) fn accept_factor(
    error: f64,
    alpha: f64,
    previous_error: f64,
    last_rejected: bool,
    opts: &Options,
) -> f64 {
    let mut factor = if error == 0.0 {
        opts.max_factor
    } else {
        (opts.safety * error.powf(-alpha) * previous_error.powf(opts.beta)).min(opts.max_factor)
    };
    if last_rejected {
        factor = factor.min(1.0);
    }
    factor
}

/// Step-size factor after a rejected step of scaled error `error` ≥ 1 (NaN: `min_factor`).
pub(super) fn reject_factor(error: f64, exponent: f64, opts: &Options) -> f64 {
    if error.is_finite() {
        (opts.safety * error.powf(-exponent)).max(opts.min_factor)
    } else {
        opts.min_factor
    }
}

/// The failure of a rejected step whose next step `h_abs` fell below the minimum at t.
pub(super) fn check_underflow(t: f64, h_abs: f64, error: f64) -> Result<(), FailureKind> {
    if h_abs < min_step(t) {
        return Err(if error.is_finite() {
            FailureKind::StepSizeUnderflow { h: h_abs }
        } else {
            FailureKind::NonFinite
        });
    }
    Ok(())
}

/// Σ_i (h err_i / (atol_i + rtol max(|y_i|, |y_new_i|)))² over the first `n` components.
pub(super) fn scaled_sum_of_squares(
    h: f64,
    err: &[f64],
    y: &[f64],
    y_new: &[f64],
    rtol: f64,
    atol: &Atol,
) -> f64 {
    let n = err.len();
    let y = &y[..n];
    let y_new = &y_new[..n];
    match atol {
        Atol::Scalar(a) => ordered_sum_of_squares(n, |i| {
            h * err[i] / (a + rtol * y[i].abs().max(y_new[i].abs()))
        }),
        Atol::PerComponent(a) => {
            let a = &a[..n];
            ordered_sum_of_squares(n, |i| {
                h * err[i] / (a[i] + rtol * y[i].abs().max(y_new[i].abs()))
            })
        }
    }
}

/// Σ_{i < n} r(i)², the squares added in the order of i (as `Iterator::sum` does, so the same
/// bits), with the terms computed eight at a time so that the compiler can vectorise them.
#[inline(always)]
fn ordered_sum_of_squares(n: usize, r: impl Fn(usize) -> f64) -> f64 {
    const W: usize = 8;
    let mut sum = -0.0;
    let full = n - n % W;
    for start in (0..full).step_by(W) {
        let block: [f64; W] = std::array::from_fn(|j| {
            let v = r(start + j);
            v * v
        });
        for v in block {
            sum += v;
        }
    }
    for i in full..n {
        let v = r(i);
        sum += v * v;
    }
    sum
}

/// Room for one more step in an output of every step, within `max_output_values` and
/// without aborting when memory runs out.
pub(super) fn reserve_step_output<St>(
    solution: &mut Solution<St>,
    dim: usize,
    max_values: usize,
) -> Result<(), FailureKind> {
    let limit = FailureKind::OutputLimit { max_values };
    let steps = solution.t.len() + 1;
    if steps.saturating_mul(dim.max(1)) > max_values {
        return Err(limit);
    }
    if solution.t.try_reserve(1).is_err() || solution.y.try_reserve(1).is_err() {
        return Err(limit);
    }
    Ok(())
}

/// Largest number of terms [`combine_on`] takes.
pub(super) const MAX_TERMS: usize = 16;

/// The instruction set a stepper's stage sums run on for states of `len` components: the
/// widest of this machine, but the baseline for short states (there a call to a wider copy
/// costs more than it saves).
pub(super) fn stage_isa(len: usize) -> Isa {
    if len < WIDE_COMBINE_MIN_LEN {
        Isa::Baseline
    } else {
        Isa::detected()
    }
}

/// The state length from which [`stage_isa`] picks the widest instruction set.
const WIDE_COMBINE_MIN_LEN: usize = 16;

/// out = base + Σ_j w_j k_j (base = 0 if None), accumulated term by term in the given order
/// for each component (at most [`MAX_TERMS`] terms), in one pass over the components, compiled
/// for `isa` (bitwise the same on every instruction set).
#[inline(always)]
pub(super) fn combine_on<'k>(
    isa: Isa,
    out: &mut [f64],
    base: Option<&[f64]>,
    terms: impl Iterator<Item = (f64, &'k [f64])>,
) {
    let n = out.len();
    let mut weights = [0.0; MAX_TERMS];
    let mut ks: [&[f64]; MAX_TERMS] = [&[]; MAX_TERMS];
    let mut m = 0;
    for (w, k) in terms {
        weights[m] = w;
        ks[m] = &k[..n];
        m += 1;
    }
    match m {
        0 => match base {
            Some(y) => out.copy_from_slice(&y[..n]),
            None => out.fill(0.0),
        },
        1 => pass_on::<1>(isa, out, base, head(&weights), head(&ks)),
        2 => pass_on::<2>(isa, out, base, head(&weights), head(&ks)),
        3 => pass_on::<3>(isa, out, base, head(&weights), head(&ks)),
        4 => pass_on::<4>(isa, out, base, head(&weights), head(&ks)),
        5 => pass_on::<5>(isa, out, base, head(&weights), head(&ks)),
        6 => pass_on::<6>(isa, out, base, head(&weights), head(&ks)),
        7 => pass_on::<7>(isa, out, base, head(&weights), head(&ks)),
        8 => pass_on::<8>(isa, out, base, head(&weights), head(&ks)),
        9 => pass_on::<9>(isa, out, base, head(&weights), head(&ks)),
        10 => pass_on::<10>(isa, out, base, head(&weights), head(&ks)),
        11 => pass_on::<11>(isa, out, base, head(&weights), head(&ks)),
        12 => pass_on::<12>(isa, out, base, head(&weights), head(&ks)),
        13 => pass_on::<13>(isa, out, base, head(&weights), head(&ks)),
        14 => pass_on::<14>(isa, out, base, head(&weights), head(&ks)),
        15 => pass_on::<15>(isa, out, base, head(&weights), head(&ks)),
        // (More than MAX_TERMS terms stopped at `weights[m]` above.)
        _ => pass_on::<MAX_TERMS>(isa, out, base, &weights, &ks),
    }
}

/// The first M entries of `a`.
fn head<T, const M: usize>(a: &[T; MAX_TERMS]) -> &[T; M] {
    a.first_chunk::<M>()
        .expect("a term count of at most MAX_TERMS")
}

/// The number of nonzero entries of `row` (a tableau row's terms; for constant term counts).
pub(super) const fn nonzero_count(row: &[f64]) -> usize {
    let mut count = 0;
    let mut j = 0;
    while j < row.len() {
        if row[j] != 0.0 {
            count += 1;
        }
        j += 1;
    }
    count
}

/// The terms of a stage sum Σ_j h·row_j k_j over the nonzero entries of `row` (paired with `k`
/// in order; M of them, a constant, so that with a constant row the gathering folds away), as
/// [`pass_on`] takes them.
#[inline(always)]
pub(super) fn nonzero_terms<'k, St: OdeState, const M: usize>(
    row: &[f64],
    k: &'k [St],
    h: f64,
) -> ([f64; M], [&'k [f64]; M]) {
    let mut weights = [0.0; M];
    let mut ks: [&[f64]; M] = [&[]; M];
    let mut m = 0;
    for (a, k) in row.iter().zip(k) {
        if *a != 0.0 && m < M {
            weights[m] = h * a;
            ks[m] = k.as_slice();
            m += 1;
        }
    }
    debug_assert_eq!(m, M, "the nonzero weights of the row");
    (weights, ks)
}

/// One pass of [`combine_on`] with the term count known at compile time, so the inner sum unrolls
/// and the outer loop vectorises.
#[inline(always)]
fn pass<const M: usize>(out: &mut [f64], base: Option<&[f64]>, w: &[f64; M], k: &[&[f64]; M]) {
    let n = out.len();
    let k: [&[f64]; M] = std::array::from_fn(|j| &k[j][..n]);
    match base {
        Some(y) => {
            let y = &y[..n];
            for i in 0..n {
                let mut x = y[i];
                for j in 0..M {
                    x += w[j] * k[j][i];
                }
                out[i] = x;
            }
        }
        None => {
            for i in 0..n {
                let mut x = w[0] * k[0][i];
                for j in 1..M {
                    x += w[j] * k[j][i];
                }
                out[i] = x;
            }
        }
    }
}

/// Terms of a [`combine_on`] pass: the weights and the vectors.
type Terms<'a, 'k, const M: usize> = (&'a [f64; M], &'a [&'k [f64]; M]);

/// One pass of [`combine_on`] with M terms, compiled for `isa` (the same additions in the same
/// order for each component on every instruction set: only more components at once).
#[inline(always)]
pub(super) fn pass_on<const M: usize>(
    isa: Isa,
    out: &mut [f64],
    base: Option<&[f64]>,
    w: &[f64; M],
    k: &[&[f64]; M],
) {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn avx2<const M: usize>(out: &mut [f64], base: Option<&[f64]>, (w, k): Terms<'_, '_, M>) {
        pass::<M>(out, base, w, k);
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    fn avx512<const M: usize>(out: &mut [f64], base: Option<&[f64]>, (w, k): Terms<'_, '_, M>) {
        pass::<M>(out, base, w, k);
    }
    crate::isa::dispatch!(isa,
        baseline: pass::<M>(out, base, w, k),
        avx2: avx2::<M>(out, base, (w, k)),
        avx512: avx512::<M>(out, base, (w, k)),
    )
}

/// The next representable f64 above t.
pub(super) fn next_up(t: f64) -> f64 {
    if t.is_nan() || t == f64::INFINITY {
        return t;
    }
    if t == 0.0 {
        return f64::from_bits(1);
    }
    let bits = t.to_bits();
    f64::from_bits(if t > 0.0 { bits + 1 } else { bits - 1 })
}

/// Hairer's starting-step algorithm (Hairer I, II.4), as in SciPy's `select_initial_step`, for
/// an error estimator of order `error_order` (h₁ = (0.01 / max(d₁, d₂))^(1/(order + 1))).
/// Returns the step and the number of RHS evaluations it used.
#[allow(clippy::too_many_arguments)]
pub(super) fn initial_step<S: OdeSystem>(
    system: &S,
    workspace: &mut S::Workspace,
    t0: f64,
    y0: &S::State,
    f0: &S::State,
    t_end: f64,
    options: &Options,
    error_order: f64,
) -> (f64, usize) {
    let interval = t_end - t0;
    let y = y0.as_slice();
    let n = y.len();
    if n == 0 || interval == 0.0 {
        return (interval.max(f64::MIN_POSITIVE), 0);
    }
    let scale: Vec<f64> = (0..n)
        .map(|i| options.atol.get(i) + y[i].abs() * options.rtol)
        .collect();
    let rms = |v: &mut dyn Iterator<Item = f64>| (v.map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    let f = f0.as_slice();
    let d0 = rms(&mut (0..n).map(|i| y[i] / scale[i]));
    let d1 = rms(&mut (0..n).map(|i| f[i] / scale[i]));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(interval);
    let mut y1 = y0.clone();
    for (x, d) in y1.as_mut_slice().iter_mut().zip(f) {
        *x += h0 * d;
    }
    let mut f1 = y0.clone();
    system.rhs(workspace, t0 + h0, &y1, &mut f1);
    let f1s = f1.as_slice();
    let d2 = rms(&mut (0..n).map(|i| (f1s[i] - f[i]) / scale[i])) / h0;
    let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (error_order + 1.0))
    };
    let h = (100.0 * h0).min(h1).min(interval).min(options.max_step);
    (if h.is_finite() && h > 0.0 { h } else { h0 }, 1)
}

/// What a stepper starts from: its workspace, f(t0, y0), the solution with the first output
/// and the index of the next output time, and the first step size.
pub(super) struct Start<S: OdeSystem> {
    pub workspace: S::Workspace,
    pub f0: S::State,
    pub solution: Solution<S::State>,
    pub next_output: usize,
    pub h_abs: f64,
}

/// The checks and the first evaluations every stepper starts with: `options` and the interval
/// validated, f(t0, y0), the first output, and the first step (`options.first_step`, else
/// Hairer's starting step for a method whose error estimate has order `error_order`).
pub(super) fn start<S: OdeSystem>(
    system: &S,
    t0: f64,
    y0: &S::State,
    t_end: f64,
    output: &Output,
    options: &Options,
    method: Method,
    error_order: f64,
) -> Result<Start<S>> {
    options.validate(y0.as_slice().len())?;
    check_interval(t0, t_end, output)?;
    let mut workspace = system.workspace();
    let mut f0 = y0.clone();
    system.rhs(&mut workspace, t0, y0, &mut f0);
    let mut stats = Stats {
        n_rhs_evals: 1,
        method,
        ..Stats::default()
    };
    let (mut solution, next_output) = initial_solution(output, t0, y0, stats);
    let h_abs = match options.first_step {
        Some(h) => h.min(options.max_step),
        None => {
            let (h, evals) = initial_step(
                system,
                &mut workspace,
                t0,
                y0,
                &f0,
                t_end,
                options,
                error_order,
            );
            stats.n_rhs_evals += evals;
            h
        }
    };
    solution.stats = stats;
    Ok(Start {
        workspace,
        f0,
        solution,
        next_output,
        h_abs,
    })
}

/// The stops a stepper must land on: those strictly inside (t, t_end), finite, sorted, once.
pub(super) fn usable_stops(mut stops: Vec<f64>, t: f64, t_end: f64) -> Vec<f64> {
    stops.retain(|&s| s > t && s < t_end && s.is_finite());
    stops.sort_by(f64::total_cmp);
    stops.dedup();
    stops
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reproducible numbers of mixed signs and magnitudes (SplitMix64).
    fn numbers(seed: u64, len: usize) -> Vec<f64> {
        let mut state = seed;
        (0..len)
            .map(|_| {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                let unit = (z >> 11) as f64 / (1u64 << 53) as f64;
                (unit - 0.5) * 10f64.powi((z % 7) as i32 - 3)
            })
            .collect()
    }

    #[test]
    fn combine_is_the_plain_sum_bitwise_on_every_instruction_set() {
        for len in [1, 3, 6, 9, 54, 67] {
            for m in 0..=MAX_TERMS {
                let ks: Vec<Vec<f64>> = (0..m)
                    .map(|j| numbers(100 * len as u64 + j as u64, len))
                    .collect();
                let w = numbers(7 + m as u64, m);
                let y = numbers(999, len);
                for base in [Some(&y[..]), None] {
                    // The definition: term by term, in order, for each component.
                    let expected: Vec<u64> = (0..len)
                        .map(|i| {
                            let mut x = match (base, m) {
                                (Some(y), _) => y[i],
                                (None, 0) => 0.0,
                                (None, _) => w[0] * ks[0][i],
                            };
                            let first = usize::from(base.is_none() && m > 0);
                            for j in first..m {
                                x += w[j] * ks[j][i];
                            }
                            x.to_bits()
                        })
                        .collect();
                    for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
                        if !isa.is_supported() {
                            continue;
                        }
                        let mut out = vec![f64::NAN; len];
                        let terms = w.iter().zip(&ks).map(|(&wj, k)| (wj, &k[..]));
                        combine_on(isa, &mut out, base, terms);
                        let got: Vec<u64> = out.iter().map(|x| x.to_bits()).collect();
                        assert_eq!(got, expected, "{isa:?}, {len} components, {m} terms");
                    }
                }
            }
        }
    }
}
