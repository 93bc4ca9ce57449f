//! Runs one solver of the pure-Rust core on the paper case, for profilers (no Python involved).
//!
//! ```text
//! cargo build --release --example profile
//! valgrind --tool=callgrind target/release/examples/profile moments 10
//! perf stat target/release/examples/profile deterministic 100
//! ```
//!
//! Cases: `deterministic`, `moments` (the Python API's default tolerances, every accepted step
//! reported, as `cablers.solve_deterministic`/`solve_moments` do), `monte-carlo` (paths per repeat
//! as the third argument, default 128; threads as the fourth, default 1), `monte-carlo-crossings`
//! (the same, counting 4 responses × 50 levels). Prints the wall time per repeat. The
//! environment variables `CABLERS_MODES` (default 1) and `CABLERS_METHOD` (`RK45`, the default,
//! or `DOP853`) choose the mode count and the stepper of the two solves; `CABLERS_OUTPUT` (any
//! value) makes the moment solve report 81 times (0, 1, …, 80 s) instead of every step.

use cablers::crossings::Crossing;
use cablers::deterministic;
use cablers::moments;
use cablers::monte_carlo;
use cablers::ode::{Atol, Method, Options, Output};
use cablers::responses::{step_rows, Response};
use cablers::solve::Cancel;
use cablers::Params;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = args.get(1).map_or("moments", String::as_str);
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let modes: usize = std::env::var("CABLERS_MODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let method = match std::env::var("CABLERS_METHOD").as_deref() {
        Ok("DOP853") => Method::Dop853,
        _ => Method::Rk45,
    };
    let p = Params {
        mode_count: modes,
        ..Params::paper()
    };
    let start = Instant::now();
    for _ in 0..repeats {
        match case {
            "deterministic" => {
                let options = Options {
                    method,
                    rtol: 1e-8,
                    atol: Atol::Scalar(1e-10),
                    ..Options::default()
                };
                black_box(
                    deterministic::solve(&p, Output::Steps, &options, &Cancel::default()).unwrap(),
                );
            }
            "moments" => {
                let options = Options {
                    method,
                    rtol: 1e-8,
                    atol: Atol::Scalar(moments::DEFAULT_ATOL),
                    ..Options::default()
                };
                // (`CABLERS_OUTPUT` set: the states at 0, 1, …, 80 s only.)
                let output = if std::env::var("CABLERS_OUTPUT").is_ok() {
                    Output::Times((0..=80).map(f64::from).collect())
                } else {
                    Output::Steps
                };
                black_box(
                    moments::solve(&p, None, None, output, &options, &Cancel::default()).unwrap(),
                );
            }
            "monte-carlo" => {
                let paths = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(128);
                let threads = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
                let t_eval: Vec<f64> = (0..=800).map(|i| i as f64 * 0.1).collect();
                black_box(monte_carlo::run(&p, paths, 1, &t_eval, 5e-3, Some(threads)).unwrap());
            }
            "monte-carlo-crossings" => {
                // As `monte-carlo`, counting 4 responses × 50 levels (rows from the core's
                // response definitions, docs/model §13).
                let paths = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(128);
                let threads = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
                let t_eval: Vec<f64> = (0..=800).map(|i| i as f64 * 0.1).collect();
                // The rows on the step grid, the mode roots once per step for the four (what
                // `cablers.monte_carlo(..., crossings=...)` computes).
                let rows = step_rows(
                    &p,
                    &[
                        Response::TmdStroke,
                        Response::VBarM,
                        Response::CarLateral,
                        Response::Rope { depth_m: 50.0 },
                    ],
                    16_000,
                    5e-3,
                )
                .unwrap();
                let crossings: Vec<Crossing> = rows
                    .into_iter()
                    .map(|rows| Crossing {
                        rows,
                        levels: (0..50).map(|i| i as f64 * 0.5 / 49.0).collect(),
                        two_sided: true,
                    })
                    .collect();
                black_box(
                    monte_carlo::run_with_crossings(
                        &p,
                        paths,
                        1,
                        &t_eval,
                        5e-3,
                        Some(threads),
                        &crossings,
                    )
                    .unwrap(),
                );
            }
            other => {
                eprintln!(
                    "unknown case {other:?}: deterministic | moments | monte-carlo | \
                     monte-carlo-crossings"
                );
                std::process::exit(2);
            }
        }
    }
    let per = start.elapsed().as_secs_f64() / repeats as f64;
    println!("{case}: {:.3} ms per repeat ({repeats} repeats)", per * 1e3);
}
