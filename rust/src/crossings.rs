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

#![allow(clippy::needless_range_loop)] // lane loops index several arrays of the same lanes

use crate::error::{CablersError, Result};
use crate::real::Lanes;

/// Largest memory of the coefficient rows of all responses \[bytes\].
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
    /// State index of each kept column (ascending); `mech` stands for v₀.
    cols: Vec<usize>,
    /// The kept mechanical columns (`cols` without v₀, which is last when kept).
    mech_cols: Vec<usize>,
    /// Whether v₀ is a kept column.
    has_v0: bool,
    /// The kept columns at every step, row-major ((n_steps + 1) × cols.len()).
    rows: Vec<f64>,
    pub(crate) levels: Vec<f64>,
    /// The levels in ascending order, and the index in `levels` of each.
    sorted: Vec<f64>,
    order: Vec<usize>,
    /// The bracket ends: `ends[k]`, `ends[k + 1]` = s_{k−1}, s_k of the sorted levels
    /// (−∞ and +∞ beyond the ends), so that the bracket with k levels below it is
    /// (ends[k], ends[k + 1]].
    ends: Vec<f64>,
    /// next_up(ends[k]) and next_down(−ends[k]): the strict bracket ends as closed ones.
    ends_up: Vec<f64>,
    neg_ends_down: Vec<f64>,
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
        let mut order: Vec<usize> = (0..c.levels.len()).collect();
        order.sort_by(|&i, &j| c.levels[i].total_cmp(&c.levels[j]));
        let sorted: Vec<f64> = order.iter().map(|&i| c.levels[i]).collect();
        let ends: Vec<f64> = std::iter::once(f64::NEG_INFINITY)
            .chain(sorted.iter().copied())
            .chain(std::iter::once(f64::INFINITY))
            .collect();
        let has_v0 = cols.last() == Some(&mech);
        let mech_cols = cols.iter().copied().filter(|&c| c < mech).collect();
        Ok(Counter {
            cols,
            mech_cols,
            has_v0,
            rows,
            levels: c.levels.clone(),
            sorted,
            order,
            ends_up: ends.iter().map(|e| e.next_up()).collect(),
            neg_ends_down: ends.iter().map(|e| (-e).next_down()).collect(),
            ends,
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
        // Σ_c h_c x_c in the order of the columns (v₀, when kept, is the last), from 0.
        let n = self.cols.len();
        let row = &self.rows[step * n..(step + 1) * n];
        let mut y = Lanes::<L>::default();
        for (&c, &h) in self.mech_cols.iter().zip(row) {
            y += x[c] * h;
        }
        if self.has_v0 {
            y += v0 * row[n - 1];
        }
        y
    }

    /// The number k of sorted levels below `y`, walked from `k` (a step of y usually passes
    /// no level or one: this is cheaper than a binary search, whatever the number of levels).
    #[inline(always)]
    fn below_from(&self, mut k: usize, y: f64) -> usize {
        let sorted = &self.sorted;
        while k < sorted.len() && sorted[k] < y {
            k += 1;
        }
        while k > 0 && sorted[k - 1] >= y {
            k -= 1;
        }
        k
    }

    /// Whether y lies in the bracket (s_{k−1}, s_k] with k levels below it.
    #[inline(always)]
    fn in_bracket(&self, k: usize, y: f64) -> bool {
        (self.ends[k] < y) & (y <= self.ends[k + 1])
    }

    /// Sets the quiet interval [lo, hi] of `lane` from its indices: y in it (and only such a
    /// finite y) stays in the up bracket (s_{k−1} < y ≤ s_k, k = `up_k`), two-sided in the
    /// down bracket of −y, and passes no level not passed before (e ≤ s_k, k = `reach_k`, e = y
    /// or |y|): exactly the steps on which [`Counter::step_loud`] would change nothing. A
    /// strict a < y is written next_up(a) ≤ y, so that the test is two comparisons per lane.
    #[inline(always)]
    fn set_quiet<const L: usize>(&self, br: &mut Brackets<L>, lane: usize) {
        let (ku, kr) = (br.up_k[lane], br.reach_k[lane]);
        let (mut lo, mut hi) = (self.ends_up[ku], self.ends[ku + 1]);
        let reach = self.ends[kr + 1];
        if self.two_sided {
            let kd = br.down_k[lane];
            lo = lo.max(-self.ends[kd + 1]).max(-reach);
            hi = hi.min(self.neg_ends_down[kd]).min(reach);
        } else {
            hi = hi.min(reach);
        }
        br.quiet_lo.0[lane] = lo;
        br.quiet_hi.0[lane] = hi;
    }

    /// Counts the step from `y0` (time `t0`) to `y1` (time `t1`) of one batch (batch index
    /// `batch`, its first `valid` lanes are paths).
    ///
    /// With the levels sorted, the levels a step crosses are one range: up-crossings of b are
    /// the b in [y_k, y_{k+1}), down-crossings of −b the b in [−y_k, −y_{k+1}); y is above b iff
    /// b < e = y (|y| two-sided), so the levels passed for the first time in the step are those
    /// in [E, e), E the largest e so far. Each lane keeps the number of levels below y, below −y
    /// and below E, and the interval of y in which a step changes none of them and passes no
    /// level ([`Counter::set_quiet`]): a step with every lane in it (most steps) crosses
    /// nothing, which is checked with two comparisons per lane, vectorised; the others walk
    /// their indices from where they were, one level per level passed, whatever the number of
    /// levels.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step<const L: usize>(
        &self,
        lanes: &mut LaneCounts<L>,
        batch: usize,
        valid: usize,
        y0: Lanes<L>,
        y1: Lanes<L>,
        t0: f64,
        t1: f64,
    ) {
        let br = &lanes.brackets[batch];
        // Some lane outside its quiet interval (NaN included)? The lanes that are not paths
        // keep (−∞, ∞).
        let mut loud = false;
        for lane in 0..L {
            let y = y1.0[lane];
            loud |= !((br.quiet_lo.0[lane] <= y) & (y <= br.quiet_hi.0[lane]));
        }
        if loud {
            self.step_loud(lanes, batch, valid, y0, y1, t0, t1);
        }
    }

    /// The part of [`Counter::step`] for a batch with a lane outside its quiet interval: each
    /// such path, one at a time.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn step_loud<const L: usize>(
        &self,
        lanes: &mut LaneCounts<L>,
        batch: usize,
        valid: usize,
        y0: Lanes<L>,
        y1: Lanes<L>,
        t0: f64,
        t1: f64,
    ) {
        let two = self.two_sided;
        let br = &mut lanes.brackets[batch];
        let m = self.levels.len();
        let sorted = &self.sorted;
        let counts = &mut lanes.counts[batch * m..(batch + 1) * m];
        let totals = &mut lanes.totals;
        let first = &mut lanes.first[batch * m..(batch + 1) * m];
        for lane in 0..valid {
            let (a, b) = (y0.0[lane], y1.0[lane]);
            if (br.quiet_lo.0[lane] <= b) & (b <= br.quiet_hi.0[lane]) {
                continue;
            }
            let k = br.up_k[lane];
            if !self.in_bracket(k, b) {
                // k = the levels below a; up-crossings of the levels in [a, b).
                let k1 = self.below_from(k, b);
                for s in k..k1 {
                    counts[self.order[s]][lane] += 1;
                    totals[self.order[s]] += 1;
                }
                br.up_k[lane] = k1;
            }
            let k = br.down_k[lane];
            if two && !self.in_bracket(k, -b) {
                // Down-crossings of −s for the levels s in [−a, −b).
                let k1 = self.below_from(k, -b);
                for s in k..k1 {
                    counts[self.order[s]][lane] += 1;
                    totals[self.order[s]] += 1;
                }
                br.down_k[lane] = k1;
            }
            // The levels not passed before (k and above) that e is above.
            let e = if two { b.abs() } else { b };
            let k = br.reach_k[lane];
            if e > self.ends[k + 1] {
                let k1 = self.below_from(k, e);
                for s in k..k1 {
                    let level = sorted[s];
                    let barrier = if b > level { level } else { -level };
                    let span = if b != a { b - a } else { 1.0 };
                    let frac = ((barrier - a) / span).clamp(0.0, 1.0);
                    first[self.order[s]][lane] = t0 + frac * (t1 - t0);
                }
                br.reach_k[lane] = k1;
            }
            self.set_quiet(br, lane);
        }
    }

    /// Marks the first passages already at t = 0 (y₀ above the level) and sets the indices.
    #[inline(always)]
    pub(crate) fn start<const L: usize>(
        &self,
        lanes: &mut LaneCounts<L>,
        batch: usize,
        valid: usize,
        y: Lanes<L>,
    ) {
        let m = self.levels.len();
        let sorted = &self.sorted;
        let br = &mut lanes.brackets[batch];
        for lane in 0..valid {
            let v = y.0[lane];
            let e = if self.two_sided { v.abs() } else { v };
            let reach_k = sorted.partition_point(|&b| b < e);
            for s in 0..reach_k {
                lanes.first[batch * m + self.order[s]][lane] = 0.0;
            }
            br.reach_k[lane] = reach_k;
            br.up_k[lane] = sorted.partition_point(|&b| b < v);
            br.down_k[lane] = sorted.partition_point(|&b| b < -v);
            self.set_quiet(br, lane);
        }
    }
}

/// Per lane of a batch: the numbers of sorted levels below y, below −y and below the largest e
/// so far, and the quiet interval of y ([`Counter::set_quiet`]; the lanes that are not paths
/// keep (−∞, ∞) and are never counted).
#[derive(Debug, Clone)]
struct Brackets<const L: usize> {
    quiet_lo: Lanes<L>,
    quiet_hi: Lanes<L>,
    up_k: [usize; L],
    down_k: [usize; L],
    reach_k: [usize; L],
}

/// The counts of one response inside a chunk, lane-major for the SIMD loop: entry
/// `batch × m + level` holds the lanes of a batch.
#[derive(Debug, Clone)]
pub(crate) struct LaneCounts<const L: usize> {
    counts: Vec<[u32; L]>,
    /// Σ of `counts` over the paths (the lanes that are paths), per level.
    totals: Vec<u64>,
    first: Vec<[f64; L]>,
    /// Per batch: the level indices and quiet intervals of each lane.
    brackets: Vec<Brackets<L>>,
}

impl<const L: usize> LaneCounts<L> {
    pub(crate) fn new(n_batches: usize, n_levels: usize) -> Self {
        LaneCounts {
            counts: vec![[0; L]; n_batches * n_levels],
            totals: vec![0; n_levels],
            first: vec![[f64::INFINITY; L]; n_batches * n_levels],
            brackets: vec![
                Brackets {
                    quiet_lo: Lanes([f64::NEG_INFINITY; L]),
                    quiet_hi: Lanes([f64::INFINITY; L]),
                    up_k: [0; L],
                    down_k: [0; L],
                    reach_k: [0; L],
                };
                n_batches
            ],
        }
    }

    /// Σ over the paths of the crossings so far, per level, added to `out` (an integer below
    /// 2⁵³, so the same f64 as the sum of the paths' counts in any order).
    pub(crate) fn add_totals(&self, out: &mut [f64]) {
        for (o, &total) in out.iter_mut().zip(&self.totals) {
            *o += total as f64;
        }
    }

    /// Writes the `count` paths into `tally` (path-major).
    pub(crate) fn finish(&self, n_levels: usize, count: usize, tally: &mut Tally) {
        let m = n_levels;
        for path in 0..count {
            let (b, lane) = (path / L, path % L);
            for j in 0..m {
                tally.counts[path * m + j] = self.counts[b * m + j][lane];
                tally.first_passage_s[path * m + j] = self.first[b * m + j][lane];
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
    /// First-passage time of each path and level \[s\]; `f64::INFINITY` if none.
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
        let mut lanes = LaneCounts::<2>::new(1, 2);
        let mut t = Tally::empty(2, 1);
        t.reset(2, 1, false);
        // Path 0: 0 → 0.75 (up through 0.5 at 2/3 of the step); path 1: 0 → −1.5 (down
        // through −0.5 and −1.0).
        let y0 = Lanes([0.0, 0.0]);
        let y1 = Lanes([0.75, -1.5]);
        c.start(&mut lanes, 0, 2, y0);
        c.step(&mut lanes, 0, 2, y0, y1, 1.0, 2.0);
        lanes.finish(2, 2, &mut t);
        assert_eq!(t.counts, vec![1, 0, 1, 1]);
        assert!((t.first_passage_s[0] - (1.0 + 2.0 / 3.0)).abs() < 1e-15);
        assert_eq!(t.first_passage_s[1], f64::INFINITY);
        assert!((t.first_passage_s[2] - (1.0 + 1.0 / 3.0)).abs() < 1e-15);
        assert!((t.first_passage_s[3] - (1.0 + 2.0 / 3.0)).abs() < 1e-15);
        let mut totals = [0.0; 2];
        lanes.add_totals(&mut totals);
        assert_eq!(totals, [2.0, 1.0]);
        // One-sided: the down-crossings are not counted; a level touched (y = b) is not passed;
        // the second lane is not a path (valid = 1) and is not totalled.
        let c = counter(&[0.5], false);
        let mut lanes = LaneCounts::<2>::new(1, 1);
        c.step(
            &mut lanes,
            0,
            1,
            Lanes([0.5, 0.0]),
            Lanes([0.5, 2.0]),
            0.0,
            1.0,
        );
        let mut totals = [0.0];
        lanes.add_totals(&mut totals);
        assert_eq!(totals, [0.0]);
        let mut t = Tally::empty(1, 1);
        t.reset(1, 1, false);
        lanes.finish(1, 1, &mut t);
        assert_eq!(t.counts, vec![0]);
        assert_eq!(t.first_passage_s, vec![f64::INFINITY]);
    }

    #[test]
    fn sorted_ranges_give_the_naive_counts() {
        // Unsorted, repeated levels; a pseudo-random walk: each level counted by the plain rule.
        let levels = [0.3, 0.0, 0.7, 0.3, 1.1, 0.05];
        for two_sided in [true, false] {
            let c = counter(&levels, two_sided);
            let mut lanes = LaneCounts::<2>::new(1, levels.len());
            let mut state = 12345_u64;
            let mut next = || {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.8
            };
            let mut y = Lanes([0.2, -0.1]);
            let mut naive = vec![[0u32; 2]; levels.len()];
            let mut first = vec![[f64::INFINITY; 2]; levels.len()];
            c.start(&mut lanes, 0, 2, y);
            for (j, &b) in levels.iter().enumerate() {
                for lane in 0..2 {
                    let v = y.0[lane];
                    if v > b || (two_sided && v < -b) {
                        first[j][lane] = 0.0;
                    }
                }
            }
            for k in 0..400 {
                let y1 = Lanes([y.0[0] + next(), y.0[1] + next()]);
                let (t0, t1) = (k as f64, k as f64 + 1.0);
                c.step(&mut lanes, 0, 2, y, y1, t0, t1);
                for (j, &b) in levels.iter().enumerate() {
                    for lane in 0..2 {
                        let (a, v) = (y.0[lane], y1.0[lane]);
                        let up = a <= b && v > b;
                        let down = two_sided && a >= -b && v < -b;
                        naive[j][lane] += u32::from(up || down);
                        if first[j][lane] == f64::INFINITY && (v > b || (two_sided && v < -b)) {
                            let barrier = if v > b { b } else { -b };
                            let span = if v != a { v - a } else { 1.0 };
                            first[j][lane] = t0 + ((barrier - a) / span).clamp(0.0, 1.0);
                        }
                    }
                }
                y = y1;
            }
            assert_eq!(lanes.counts, naive, "two_sided = {two_sided}");
            assert_eq!(lanes.first, first, "two_sided = {two_sided}");
            assert!(naive.iter().filter(|c| c[0] + c[1] > 0).count() >= 4);
        }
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
