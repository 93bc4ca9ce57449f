//! The one error type of the core.

/// Every way a core computation can fail on valid-looking input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CablersError {
    /// A parameter or argument is outside its documented range.
    #[error("invalid `{name}` = {value}: {constraint}")]
    InvalidParameter {
        /// Field or argument name, exactly as the public API spells it.
        name: String,
        /// The offending value (as printed).
        value: String,
        /// The rule it breaks.
        constraint: String,
    },
    /// The frequency equation has no sign change in the expected bracket (should never happen
    /// for valid parameters; reported rather than hidden).
    #[error(
        "frequency equation: no root of mode {mode} in its bracket at L = {length_m} m \
         (the parameters make the cable degenerate)"
    )]
    RootNotBracketed {
        /// Mode number n ≥ 1.
        mode: usize,
        /// Cable length \[m\].
        length_m: f64,
    },
    /// A Monte Carlo path became non-finite (the SDE integrator diverged).
    #[error("Monte Carlo path {path} became non-finite at t = {t_s} s (try a smaller step_s)")]
    PathDiverged {
        /// Path index.
        path: usize,
        /// Time \[s\].
        t_s: f64,
    },
    /// The run was cancelled (e.g. Ctrl-C) before it finished.
    #[error("cancelled")]
    Cancelled,
}

impl CablersError {
    /// Shorthand for [`CablersError::InvalidParameter`].
    pub fn invalid(
        name: &str,
        value: impl std::fmt::Display,
        constraint: impl Into<String>,
    ) -> Self {
        CablersError::InvalidParameter {
            name: name.to_owned(),
            value: value.to_string(),
            constraint: constraint.into(),
        }
    }
}

/// Result with [`CablersError`] as the default error.
pub type Result<T, E = CablersError> = std::result::Result<T, E>;
