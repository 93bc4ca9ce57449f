//! The state layout, named once (docs/model §9.6): indices, labels and units of
//!
//! ```text
//! Y = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M, x_f]     (x_f: the sway filter's F states)
//! ```
//!
//! The deterministic state is the mechanical part (F = 0). Nothing else in the crate computes
//! an index from N.

/// Indices, labels and units of the state for N modes and an F-state sway filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of modes N.
    pub n_modes: usize,
    /// Number of sway-filter states F (0 for the deterministic model).
    pub filter_dim: usize,
}

impl Layout {
    /// Largest number of modes (the root brackets are certain and the stack buffers sized up to
    /// it).
    pub const MAX_MODES: usize = 32;

    /// The layout of the deterministic state (no filter).
    pub fn deterministic(n_modes: usize) -> Self {
        Layout {
            n_modes,
            filter_dim: 0,
        }
    }

    /// The layout of the stochastic state with an F-state filter.
    pub fn stochastic(n_modes: usize, filter_dim: usize) -> Self {
        Layout {
            n_modes,
            filter_dim,
        }
    }

    /// This layout, with its sizes the compile-time constants of a kernel where it has them
    /// (`N` modes when N > 0; state dimension `D` when also D > 0), so that the compiler folds
    /// every index. The values are the layout's own.
    #[inline(always)]
    pub fn fixed<const N: usize, const D: usize>(self) -> Self {
        if N == 0 {
            return self;
        }
        debug_assert_eq!(N, self.n_modes);
        debug_assert!(D == 0 || D == self.dim());
        Layout {
            n_modes: N,
            filter_dim: if D > 0 {
                D - (2 * N + 4)
            } else {
                self.filter_dim
            },
        }
    }

    /// q_r (r = 0-based).
    #[inline(always)]
    pub fn q(&self, r: usize) -> usize {
        r
    }
    /// q̇_r.
    #[inline(always)]
    pub fn q_dot(&self, r: usize) -> usize {
        self.n_modes + r
    }
    /// z_d.
    #[inline(always)]
    pub fn z_d(&self) -> usize {
        2 * self.n_modes
    }
    /// ż_d.
    #[inline(always)]
    pub fn z_d_dot(&self) -> usize {
        2 * self.n_modes + 1
    }
    /// u_M.
    #[inline(always)]
    pub fn u_m(&self) -> usize {
        2 * self.n_modes + 2
    }
    /// u̇_M.
    #[inline(always)]
    pub fn u_m_dot(&self) -> usize {
        2 * self.n_modes + 3
    }
    /// Filter state k.
    #[inline(always)]
    pub fn filter(&self, k: usize) -> usize {
        2 * self.n_modes + 4 + k
    }
    /// Dimension of the mechanical part, 2N + 4.
    #[inline(always)]
    pub fn mechanical_dim(&self) -> usize {
        2 * self.n_modes + 4
    }
    /// Dimension of the state, 2N + 4 + F.
    #[inline(always)]
    pub fn dim(&self) -> usize {
        2 * self.n_modes + 4 + self.filter_dim
    }
    /// Number of distinct covariance entries d(d + 1)/2.
    #[inline(always)]
    pub fn packed_covariance_dim(&self) -> usize {
        self.dim() * (self.dim() + 1) / 2
    }
    /// Dimension of the moment state: the means and the distinct covariances.
    #[inline(always)]
    pub fn moment_dim(&self) -> usize {
        self.dim() + self.packed_covariance_dim()
    }

    /// The mechanical labels: N = 1 gives "q", "q_dot"; N > 1 numbers them q1..qN,
    /// q1_dot..qN_dot; then z_d, z_d_dot, u_M, u_M_dot.
    pub fn mechanical_labels(&self) -> Vec<String> {
        let n = self.n_modes;
        let mut out = Vec::with_capacity(self.mechanical_dim());
        if n == 1 {
            out.extend(["q".to_owned(), "q_dot".to_owned()]);
        } else {
            out.extend((1..=n).map(|i| format!("q{i}")));
            out.extend((1..=n).map(|i| format!("q{i}_dot")));
        }
        out.extend(["z_d", "z_d_dot", "u_M", "u_M_dot"].map(String::from));
        out
    }

    /// The mechanical units (q is dimensionless: U_n is).
    pub fn mechanical_units(&self) -> Vec<String> {
        let n = self.n_modes;
        let mut out = vec!["-".to_owned(); n];
        out.extend(vec!["1/s".to_owned(); n]);
        out.extend(["m", "m/s", "m", "m/s"].map(String::from));
        out
    }

    /// Labels of the whole state, the filter's own labels last.
    pub fn labels(&self, filter_labels: &[String]) -> Vec<String> {
        let mut out = self.mechanical_labels();
        out.extend(filter_labels.iter().cloned());
        out
    }

    /// Units of the whole state.
    pub fn units(&self, filter_units: &[String]) -> Vec<String> {
        let mut out = self.mechanical_units();
        out.extend(filter_units.iter().cloned());
        out
    }

    /// The (i, j ≥ i) pairs of the packed covariance, in storage order (row by row).
    pub fn upper_triangle(&self) -> impl Iterator<Item = (usize, usize)> {
        let d = self.dim();
        (0..d).flat_map(move |i| (i..d).map(move |j| (i, j)))
    }

    /// Position of Σ_ij (any order of i, j) in the moment state.
    #[inline(always)]
    pub fn packed_index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        let d = self.dim();
        // Rows 0..i hold d + (d − 1) + … + (d − i + 1) = i d − i(i − 1)/2 entries.
        d + i * d - i * i.saturating_sub(1) / 2 + (j - i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_and_packing() {
        for (n, f) in [(1, 3), (2, 3), (4, 5), (32, 3)] {
            let l = Layout::stochastic(n, f);
            assert_eq!(l.dim(), 2 * n + 4 + f);
            assert_eq!(l.u_m_dot() + 1, l.filter(0));
            for (k, (i, j)) in l.upper_triangle().enumerate() {
                assert_eq!(l.packed_index(i, j), l.dim() + k);
                assert_eq!(l.packed_index(j, i), l.dim() + k);
            }
            assert_eq!(l.labels(&[]).len(), l.mechanical_dim());
        }
        let l = Layout::stochastic(1, 3);
        let labels = l.labels(&["v0".into(), "v0_dot".into(), "X".into()]);
        assert_eq!(
            labels,
            ["q", "q_dot", "z_d", "z_d_dot", "u_M", "u_M_dot", "v0", "v0_dot", "X"]
        );
        assert_eq!(
            Layout::deterministic(2).labels(&[])[..4],
            ["q1", "q2", "q1_dot", "q2_dot"]
        );
    }
}
