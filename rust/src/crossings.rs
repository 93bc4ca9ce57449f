//! Level crossings and first passages of linear responses, counted on the Monte Carlo paths
//! between integration steps (docs/model §13).
//!
//! A response is y = Σ_c h_c(t) x_c over the mechanical states and the sway v₀ (the filter's
//! output, so any filter works); its row h(t_k) is given at every step t_k = k h. The counting
//! rule is the one of `CrossingCounts.from_paths` in Python: the step (t_k, t_{k+1}] holds an
//! up-crossing of b if y_k ≤ b < y_{k+1}, and, two-sided, a down-crossing of −b if
//! y_k ≥ −b > y_{k+1}. A path's first passage is the first time with y > b (|y| > b two-sided),
//! t = 0 included, interpolated linearly inside the step.
//!
//! Memory is the row table and, per path and level, a count and a first-passage time
//! ([`Tally`]); the response itself is kept only on request, at the output times.

use crate::error::{CablersError, Result};
use crate::real::Lanes;

/// Largest memory of the coefficient rows of all responses [bytes].
pub const MAX_ROW_BYTES: usize = 1 << 31;

/// One response to count, as given: its rows over `[mechanical states…, v₀]` at every step
/// 0..=n_steps (row-major, (n_steps + 1) × (2N + 5)), its levels b ≥ 0 and the counting rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// h(t_k) over the mechanical states and v₀, row-major.
    pub rows: Vec<f64>,
    /// Levels b ≥ 0 (in the response's unit).
    pub levels: Vec<f64>,
    /// Count |y| > b (up-crossings of b and down-crossings of −b), else y > b.
    pub two_sided: bool,
}

/// A response prepared for counting: only the columns that are not identically 0.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Counter {
    /// State index of each kept column; `mech` stands for v₀.
    cols: Vec<usize>,
    /// The kept columns at every step, row-major ((n_steps + 1) × cols.len()).
    rows: Vec<f64>,
    pub(crate) levels: Vec<f64>,
    two_sided: bool,
}

impl Counter {
    /// Checks `c` for `n_steps` steps and `mech` mechanical states, and keeps its nonzero
    /// columns. `which` names the response in errors.
    pub(crate) fn new(c: &Crossing, which: usize, n_steps: usize, mech: usize) -> Result<Self> {
        let width = mech + 1;
        let field = format!("crossings[{which}]");
        if c.rows.len() != (n_steps + 1) * width {
            return Err(CablersError::invalid(
                &format!("{field}.rows"),
                format!("{} values", c.rows.len()),
                format!(
                    "must hold (n_steps + 1) × (2N + 5) = {} × {width} values",
                    n_steps + 1
                ),
            ));
        }
        if let Some(v) = c.rows.iter().find(|v| !v.is_finite()) {
            return Err(CablersError::invalid(
                &format!("{field}.rows"),
                v,
                "must be finite",
            ));
        }
        if c.levels.is_empty() {
            return Err(CablersError::invalid(
                &format!("{field}.levels_m"),
                "[]",
                "must hold at least one level",
            ));
        }
        if let Some(b) = c.levels.iter().find(|b| !(b.is_finite() && **b >= 0.0)) {
            return Err(CablersError::invalid(
                &format!("{field}.levels_m"),
                b,
                "levels must be finite and ≥ 0",
            ));
        }
        let cols: Vec<usize> = (0..width)
            .filter(|&i| c.rows.chunks_exact(width).any(|r| r[i] != 0.0))
            .collect();
        let mut rows = Vec::with_capacity((n_steps + 1) * cols.len());
        for r in c.rows.chunks_exact(width) {
            rows.extend(cols.iter().map(|&i| r[i]));
        }
        Ok(Counter {
            cols,
            rows,
            levels: c.levels.clone(),
            two_sided: c.two_sided,
        })
    }

    /// y at step `step` of a batch with mechanical states `x` and sway `v0`.
    #[inline(always)]
    pub(crate) fn value<const L: usize>(
        &self,
        step: usize,
        x: &[Lanes<L>],
        v0: Lanes<L>,
    ) -> Lanes<L> {
        let n = self.cols.len();
        let row = &self.rows[step * n..(step + 1) * n];
        let mut y = Lanes::<L>::default();
        for (&c, &h) in self.cols.iter().zip(row) {
            let s = if c < x.len() { x[c] } else { v0 };
            y += s * h;
        }
        y
    }

    /// Counts the step from `y0` (time `t0`) to `y1` (time `t1`) of `valid` lanes, whose paths
    /// are `first_path..` of the tally (local indices).
    #[inline(always)]
    pub(crate) fn step<const L: usize>(
        &self,
        tally: &mut Tally,
        first_path: usize,
        valid: usize,
        y0: Lanes<L>,
        y1: Lanes<L>,
        t0: f64,
        t1: f64,
    ) {
        let m = self.levels.len();
        for lane in 0..valid {
            let (a, b) = (y0.0[lane], y1.0[lane]);
            let base = (first_path + lane) * m;
            let counts = &mut tally.counts[base..base + m];
            let first = &mut tally.first_passage_s[base..base + m];
            for (j, &level) in self.levels.iter().enumerate() {
                let up = a <= level && b > level;
                let down = self.two_sided && a >= -level && b < -level;
                counts[j] += u32::from(up | down);
                if first[j] == f64::INFINITY {
                    let above = if self.two_sided {
                        b.abs() > level
                    } else {
                        b > level
                    };
                    if above {
                        let barrier = if b > level { level } else { -level };
                        let span = if b != a { b - a } else { 1.0 };
                        let frac = ((barrier - a) / span).clamp(0.0, 1.0);
                        first[j] = t0 + frac * (t1 - t0);
                    }
                }
            }
        }
    }

    /// Marks the first passages already at t = 0 (y₀ above the level).
    #[inline(always)]
    pub(crate) fn start<const L: usize>(
        &self,
        tally: &mut Tally,
        first_path: usize,
        valid: usize,
        y: Lanes<L>,
    ) {
        let m = self.levels.len();
        for lane in 0..valid {
            let v = y.0[lane];
            let base = (first_path + lane) * m;
            for (j, &level) in self.levels.iter().enumerate() {
                let above = if self.two_sided {
                    v.abs() > level
                } else {
                    v > level
                };
                if above {
                    tally.first_passage_s[base + j] = 0.0;
                }
            }
        }
    }
}

/// The counts of one response over a set of consecutive paths.
#[derive(Debug, Clone, PartialEq)]
pub struct Tally {
    /// Number of levels m.
    pub n_levels: usize,
    /// Crossings of each path and level over the run (path-major, n_paths × m).
    pub counts: Vec<u32>,
    /// First-passage time of each path and level [s]; `f64::INFINITY` if none.
    pub first_passage_s: Vec<f64>,
    /// Σ over the paths of the crossings up to each output time (n_out × m).
    pub cumulative: Vec<f64>,
    /// y of each path at the output times (path-major, n_paths × n_out), if stored.
    pub paths: Vec<f64>,
}

impl Tally {
    pub(crate) fn empty(n_levels: usize, n_out: usize) -> Self {
        Tally {
            n_levels,
            counts: Vec::new(),
            first_passage_s: Vec::new(),
            cumulative: vec![0.0; n_out * n_levels],
            paths: Vec::new(),
        }
    }

    /// Room for `n_paths` paths, none counted yet.
    pub(crate) fn reset(&mut self, n_paths: usize, n_out: usize, store: bool) {
        let m = self.n_levels;
        self.counts = vec![0; n_paths * m];
        self.first_passage_s = vec![f64::INFINITY; n_paths * m];
        self.cumulative = vec![0.0; n_out * m];
        self.paths = if store {
            vec![0.0; n_paths * n_out]
        } else {
            Vec::new()
        };
    }

    /// Adds the crossings counted so far to the cumulative sums at output `k`.
    pub(crate) fn record_cumulative(&mut self, k: usize) {
        let m = self.n_levels;
        let out = &mut self.cumulative[k * m..(k + 1) * m];
        for c in self.counts.chunks_exact(m) {
            for (o, &v) in out.iter_mut().zip(c) {
                *o += f64::from(v);
            }
        }
    }

    /// Appends `other` (the paths after these).
    pub fn merge(&mut self, other: &Tally) {
        self.counts.extend_from_slice(&other.counts);
        self.first_passage_s
            .extend_from_slice(&other.first_passage_s);
        self.paths.extend_from_slice(&other.paths);
        for (a, b) in self.cumulative.iter_mut().zip(&other.cumulative) {
            *a += b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counter(levels: &[f64], two_sided: bool) -> Counter {
        // One mechanical state, y = x₀ at every step.
        let crossing = Crossing {
            rows: vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
            levels: levels.to_vec(),
            two_sided,
        };
        Counter::new(&crossing, 0, 2, 1).unwrap()
    }

    #[test]
    fn a_step_counts_by_the_rule_of_from_paths() {
        let c = counter(&[0.5, 1.0], true);
        assert_eq!(c.cols, vec![0]);
        let mut t = Tally::empty(2, 1);
        t.reset(2, 1, false);
        // Path 0: 0 → 0.75 (up through 0.5 at 2/3 of the step); path 1: 0 → −1.5 (down
        // through −0.5 and −1.0).
        let y0 = Lanes([0.0, 0.0]);
        let y1 = Lanes([0.75, -1.5]);
        c.start(&mut t, 0, 2, y0);
        c.step(&mut t, 0, 2, y0, y1, 1.0, 2.0);
        assert_eq!(t.counts, vec![1, 0, 1, 1]);
        assert!((t.first_passage_s[0] - (1.0 + 2.0 / 3.0)).abs() < 1e-15);
        assert_eq!(t.first_passage_s[1], f64::INFINITY);
        assert!((t.first_passage_s[2] - (1.0 + 1.0 / 3.0)).abs() < 1e-15);
        assert!((t.first_passage_s[3] - (1.0 + 2.0 / 3.0)).abs() < 1e-15);
        // One-sided: the down-crossings are not counted; a level touched (y = b) is not passed.
        let c = counter(&[0.5], false);
        let mut t = Tally::empty(1, 1);
        t.reset(2, 1, false);
        c.step(&mut t, 0, 2, Lanes([0.5, 0.0]), Lanes([0.5, -2.0]), 0.0, 1.0);
        assert_eq!(t.counts, vec![0, 0]);
        assert!(t.first_passage_s.iter().all(|v| *v == f64::INFINITY));
        t.record_cumulative(0);
        assert_eq!(t.cumulative, vec![0.0]);
    }

    #[test]
    fn bad_rows_and_levels_are_rejected() {
        let good = Crossing {
            rows: vec![1.0; 6],
            levels: vec![0.1],
            two_sided: true,
        };
        assert!(Counter::new(&good, 0, 2, 1).is_ok());
        let short = Crossing {
            rows: vec![1.0; 5],
            ..good.clone()
        };
        assert!(Counter::new(&short, 0, 2, 1).is_err());
        for b in [-1.0, f64::NAN, f64::INFINITY] {
            let bad = Crossing {
                levels: vec![b],
                ..good.clone()
            };
            let err = Counter::new(&bad, 3, 2, 1).unwrap_err().to_string();
            assert!(err.contains("crossings[3].levels_m"), "{err}");
        }
    }
}
