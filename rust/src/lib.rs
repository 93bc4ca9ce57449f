//! # cablers — stochastic dynamics of moving hoist cables
//!
//! A cable of `n_r` ropes carries a car of mass `M` down a tall building at speed `V`; its length
//! `L(t)` grows. Wind sways the building, which excites the cable's lateral modes and, through the
//! stretching nonlinearity, the car's vertical motion. A tuned mass damper (TMD) on the car fights
//! the lateral resonance that the car passes through.
//!
//! This crate is the pure-Rust core; it knows nothing of Python. The equations are those of
//! `docs/model` (Weber, Kaczmarczyk & Iwankiewicz, Meccanica 2020), cited by section (§) and by the
//! paper's equation numbers (eq. N). All quantities are SI: metres, seconds, kilograms, newtons;
//! field names carry their unit as a suffix (`length_m`, `speed_m_per_s`).
//!
//! Layers, bottom to top:
//! - [`params`]: the model parameters and their validation (§1);
//! - [`modes`]: the frequency equation, mode shapes and Galerkin integrals (§3), TMD tuning (§5.4);
//! - [`model`]: the length-dependent coefficients and the equations of motion, written once (§4–§6);
//! - [`ode`]: an adaptive Dormand–Prince 5(4) stepper with dense output, generic over the state;
//! - [`deterministic`]: the response to harmonic sway (§4);
//! - [`moments`]: equivalent (Gaussian) linearization, the mean and covariance equations (§7);
//! - [`monte_carlo`]: Monte Carlo simulation of the nonlinear SDE (§8);
//! - [`parking`]: the lateral linear system of the car at rest, for the parking map (§11);
//! - [`responses`], [`rice`], [`crossings`]: named linear responses, their crossing rates and
//!   first-passage curves from the moments, and their level crossings on the Monte Carlo paths
//!   (§13); [`special`]: the normal distribution.

pub mod crossings;
pub mod deterministic;
pub mod error;
pub mod excitation;
pub mod filter;
pub mod galerkin;
pub mod isa;
pub mod layout;
pub mod model;
pub mod modes;
pub mod moments;
pub mod monte_carlo;
pub mod ode;
pub mod parallel;
pub mod params;
pub mod parking;
pub mod problem;
pub mod real;
pub mod responses;
pub mod rice;
pub mod rng;
pub mod solve;
pub mod special;
pub mod travel;

pub use error::{CablersError, Result};
pub use params::{Formulation, Params};

#[cfg(feature = "python")]
mod python;
