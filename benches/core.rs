//! Criterion benchmarks of the pure-Rust core (no Python involved).
//!
//! Sized for CI: 10 samples and about 2 s of measurement per benchmark. Run with
//! `cargo bench --bench core`; `cargo bench --no-run` only builds them.

use cablers::deterministic::{self, Deterministic};
use cablers::moments::{self, MomentSystem, Stochastic};
use cablers::monte_carlo;
use cablers::ode::{Atol, Method, OdeSystem, Options, Output};
use cablers::problem::Problem;
use cablers::solve::Cancel;
use cablers::{modes, Params};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

/// Time at which the right-hand-side states are taken [s] (mid-run, past the resonance).
const T_RHS_S: f64 = 40.0;
/// A typical accepted step near `T_RHS_S` at rtol = 1e-8 [s] (80 s / ~2700 steps).
const H_RHS_S: f64 = 0.03;
/// Dormand–Prince stage nodes c₁…c₇: the right-hand sides are evaluated at t + c h in turn, as
/// in a step, so that the root search (warm-started from the last root) sees nearby lengths.
const STAGE_NODES: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];

/// The stage times of 1000 consecutive steps of size `H_RHS_S` from `T_RHS_S`, in order (as a
/// solve visits them; the root search starts from the history of the last lengths).
fn stage_times() -> Vec<f64> {
    (0..1000)
        .flat_map(|n| STAGE_NODES.map(|c| T_RHS_S + (f64::from(n) + c) * H_RHS_S))
        .collect()
}

/// Options of the deterministic solve (the Python API's defaults).
fn deterministic_options() -> Options {
    Options {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        ..Options::default()
    }
}

/// Options of the moment solve (the Python API's defaults).
fn moment_options() -> Options {
    Options {
        rtol: 1e-8,
        atol: Atol::Scalar(moments::DEFAULT_ATOL),
        ..Options::default()
    }
}

/// (a) Modal properties of mode 1 at L = 161 m (root of the frequency equation + closed forms).
fn bench_modal_properties(c: &mut Criterion) {
    let p = Params::paper();
    c.bench_function("modal_properties", |b| {
        b.iter(|| modes::modal_properties(black_box(&p), black_box(161.0), black_box(1)).unwrap())
    });
}

/// (b) One evaluation of the deterministic right-hand side at a state taken from a solve
/// (the time cycles through the stage times of one step).
fn bench_deterministic_rhs(c: &mut Criterion) {
    let p = Params::paper();
    let problem = Problem::new(&p).unwrap();
    let system = Deterministic::<1>::new(&problem);
    let sol = deterministic::solve(
        &p,
        Output::Times(vec![T_RHS_S]),
        &deterministic_options(),
        &Cancel::default(),
    )
    .unwrap();
    let y = nalgebra::DVector::from_column_slice(sol.row(0));
    let mut dy = y.clone();
    let mut workspace = system.workspace();
    let times = stage_times();
    let mut k = 0;
    c.bench_function("deterministic_rhs", |b| {
        b.iter(|| {
            k = (k + 1) % times.len();
            system.rhs(&mut workspace, black_box(times[k]), black_box(&y), &mut dy);
            black_box(&dy);
        })
    });
}

/// (c) One evaluation of the moment right-hand side (E[c], B, BΣ + ΣBᵀ + bbᵀ) at a packed
/// state taken from a moment solve (the time cycles through the stage times of one step).
fn bench_moment_rhs(c: &mut Criterion) {
    let p = Params::paper();
    let sol = moments::solve(
        &p,
        None,
        None,
        Output::Times(vec![T_RHS_S]),
        &moment_options(),
        &Cancel::default(),
    )
    .unwrap();
    // (The state type of the solve: 9 + 45 packed moments.)
    let y = nalgebra::SVector::<f64, 54>::from_column_slice(sol.row(0));
    let model = Stochastic::new(&p).unwrap();
    let system = MomentSystem::<1, 9, 9, nalgebra::SVector<f64, 54>>::new(
        &model,
        vec![moments::DEFAULT_ATOL; 9],
    );
    let mut dy = y;
    let mut workspace = system.workspace();
    let times = stage_times();
    let mut k = 0;
    c.bench_function("moment_rhs", |b| {
        b.iter(|| {
            k = (k + 1) % times.len();
            system.rhs(&mut workspace, black_box(times[k]), black_box(&y), &mut dy);
            black_box(&dy);
        })
    });
}

/// (d) A full deterministic solve over the default 80 s, every accepted step reported.
fn bench_deterministic_solve(c: &mut Criterion) {
    let p = Params::paper();
    let opts = deterministic_options();
    c.bench_function("deterministic_solve", |b| {
        b.iter(|| {
            deterministic::solve(
                black_box(&p),
                Output::Steps,
                black_box(&opts),
                &Cancel::default(),
            )
            .unwrap()
        })
    });
}

/// (e) A full moment solve over the default 80 s, every accepted step reported.
fn bench_moment_solve(c: &mut Criterion) {
    let p = Params::paper();
    let opts = moment_options();
    c.bench_function("moment_solve", |b| {
        b.iter(|| {
            moments::solve(
                black_box(&p),
                None,
                None,
                Output::Steps,
                black_box(&opts),
                &Cancel::default(),
            )
            .unwrap()
        })
    });
}

/// (e′) The moment solve of (e) with `Method::Dop853`.
fn bench_moment_solve_dop853(c: &mut Criterion) {
    let p = Params::paper();
    let opts = Options {
        method: Method::Dop853,
        ..moment_options()
    };
    c.bench_function("moment_solve_dop853", |b| {
        b.iter(|| {
            moments::solve(
                black_box(&p),
                None,
                None,
                Output::Steps,
                black_box(&opts),
                &Cancel::default(),
            )
            .unwrap()
        })
    });
}

/// (f) A small single-threaded Monte Carlo: 256 paths, 10 s, h = 5 ms, output every 0.5 s.
fn bench_monte_carlo(c: &mut Criterion) {
    let p = Params {
        duration_s: 10.0,
        ..Params::paper()
    };
    let t_eval: Vec<f64> = (0..=20).map(|i| f64::from(i) * 0.5).collect();
    c.bench_function("monte_carlo_256_paths_10s", |b| {
        b.iter(|| {
            monte_carlo::run(black_box(&p), 256, 1, black_box(&t_eval), 5e-3, Some(1)).unwrap()
        })
    });
}

/// (g) Monte Carlo on 1 and 2 threads (1024 paths, 10 s): the parallel speed-up.
fn bench_monte_carlo_threads(c: &mut Criterion) {
    let p = Params {
        duration_s: 10.0,
        ..Params::paper()
    };
    let t_eval: Vec<f64> = (0..=20).map(|i| f64::from(i) * 0.5).collect();
    let mut group = c.benchmark_group("monte_carlo_1024_paths_10s");
    for threads in [1, 2] {
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| {
                monte_carlo::run(
                    black_box(&p),
                    1024,
                    1,
                    black_box(&t_eval),
                    5e-3,
                    Some(threads),
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

/// (h) Moment solves over 20 s against the number of modes N = 1, 2, 4, 8 (one generic core;
/// the cost per right-hand side should grow no faster than the covariance work, d³).
fn bench_moment_solve_modes(c: &mut Criterion) {
    let opts = moment_options();
    let mut group = c.benchmark_group("moment_solve_20s_modes");
    for n in [1, 2, 4, 8] {
        let p = Params {
            mode_count: n,
            duration_s: 20.0,
            ..Params::paper()
        };
        group.bench_function(format!("N{n}"), |b| {
            b.iter(|| {
                moments::solve(
                    black_box(&p),
                    None,
                    None,
                    Output::Steps,
                    &opts,
                    &Cancel::default(),
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

/// (h′) Monte Carlo per path against N (256 paths, 10 s, 1 thread).
fn bench_monte_carlo_modes(c: &mut Criterion) {
    let t_eval: Vec<f64> = (0..=20).map(|i| f64::from(i) * 0.5).collect();
    let mut group = c.benchmark_group("monte_carlo_256_paths_10s_modes");
    for n in [1, 2, 4] {
        let p = Params {
            mode_count: n,
            duration_s: 10.0,
            ..Params::paper()
        };
        group.bench_function(format!("N{n}"), |b| {
            b.iter(|| monte_carlo::run(black_box(&p), 256, 1, &t_eval, 5e-3, Some(1)).unwrap())
        });
    }
    group.finish();
}

/// (i) What `solve_moments_batch` does: 16 moment solves (0–20 s) in parallel on 1 and 2 threads.
fn bench_moment_batch(c: &mut Criterion) {
    use rayon::prelude::*;
    let configs: Vec<Params> = (0..16)
        .map(|i| Params {
            duration_s: 20.0,
            filter_damping_ratio: 0.001 + 0.001 * f64::from(i),
            ..Params::paper()
        })
        .collect();
    let opts = moment_options();
    let mut group = c.benchmark_group("moment_batch_16_configs_20s");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_function(format!("{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| {
                    configs
                        .par_iter()
                        .map(|p| {
                            moments::solve(
                                black_box(p),
                                None,
                                None,
                                Output::Steps,
                                &opts,
                                &Cancel::default(),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
        });
    }
    group.finish();
}

/// The CI-sized configuration shared by every benchmark.
fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets =
        bench_modal_properties,
        bench_deterministic_rhs,
        bench_moment_rhs,
        bench_deterministic_solve,
        bench_moment_solve,
        bench_moment_solve_dop853,
        bench_monte_carlo,
        bench_monte_carlo_threads,
        bench_moment_solve_modes,
        bench_monte_carlo_modes,
        bench_moment_batch
}
criterion_main!(benches);
