//! The instruction sets of the run-time dispatch.

/// The instruction sets the hot kernels are compiled for (Monte Carlo, the moment right-hand
/// side, the steppers' stage sums), chosen at run time. Every one gives bitwise the same
/// results: the wider ones do the same operations, in the same order, on more entries at once
/// (fused multiply-add is never used: Rust does not contract a·b + c).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (x86-64: SSE2).
    Baseline,
    /// AVX2 + FMA.
    Avx2,
    /// AVX-512 F/DQ/VL.
    Avx512,
}

impl Isa {
    /// The widest supported on this machine.
    pub fn detect() -> Self {
        [Isa::Avx512, Isa::Avx2]
            .into_iter()
            .find(|isa| isa.is_supported())
            .unwrap_or(Isa::Baseline)
    }

    /// [`Isa::detect`], detected once per process, or the narrower one the environment
    /// variable `CABLERS_ISA` names (`baseline`, `avx2`, `avx512`; for benchmarks and for
    /// ruling the wide kernels out; a name this machine does not support, or none, keeps the
    /// detected one). The results are bitwise the same on each.
    pub fn detected() -> Self {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            let asked = std::env::var("CABLERS_ISA").ok();
            Isa::from_name(asked.as_deref().unwrap_or(""))
                .filter(|isa| isa.is_supported())
                .unwrap_or_else(Isa::detect)
        })
    }

    /// Its `CABLERS_ISA` name.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The instruction set of a `CABLERS_ISA` name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name.trim().to_ascii_lowercase().as_str() {
            "baseline" => Some(Isa::Baseline),
            "avx2" => Some(Isa::Avx2),
            "avx512" => Some(Isa::Avx512),
            _ => None,
        }
    }

    /// Whether this machine supports it.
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

/// Runs one of three expressions by the instruction set `$isa`: `baseline` on
/// [`Isa::Baseline`] (and on every target but x86-64), `avx2` / `avx512` — calls of
/// `#[target_feature]` copies of the same inlined body — on the others.
///
/// `$isa` must come from [`Isa::detected`] or have passed [`Isa::is_supported`]: that is the
/// safety precondition of calling a `#[target_feature]` function, which is what the two wide
/// arms do.
macro_rules! dispatch {
    ($isa:expr, baseline: $baseline:expr, avx2: $avx2:expr, avx512: $avx512:expr $(,)?) => {
        match $isa {
            // SAFETY: the macro's precondition — this machine supports `$isa`, so every feature
            // the called function enables.
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            $crate::isa::Isa::Avx2 => unsafe { $avx2 },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            $crate::isa::Isa::Avx512 => unsafe { $avx512 },
            _ => $baseline,
        }
    };
}
pub(crate) use dispatch;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_of_the_environment_variable() {
        assert_eq!(Isa::from_name("baseline"), Some(Isa::Baseline));
        assert_eq!(Isa::from_name(" AVX2\n"), Some(Isa::Avx2));
        assert_eq!(Isa::from_name("Avx512"), Some(Isa::Avx512));
        for other in ["", "sse2", "avx", "avx-512", "native"] {
            assert_eq!(Isa::from_name(other), None, "{other:?}");
        }
        for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert!(Isa::detected().is_supported());
        assert!(Isa::detect().is_supported());
    }
}
