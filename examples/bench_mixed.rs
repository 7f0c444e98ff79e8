//! Time of the random-intercept REML fit (`ndrisk::stats::mixed::fit_random_intercept`) on many onsets, one
//! thread; the figure goes to docs/performance.md "Mixed model". Run in release:
//!
//!     cargo run --release --example bench_mixed -- [ONSETS] [DRIVERS] [REPEATS]     (default 100000 1000 5)
//!
//! Onsets are drawn like `synth --profile paper` at onset: v ~ U(4, 25) m/s, 1/TTC = 1.1 − 0.0717·v + u_i + ε
//! with u_i ~ N(0, 0.2²) and ε ~ N(0, 0.38²), drivers assigned round robin. Prints the fit (as a check that it
//! recovers τ = 0.2 and σ = 0.38) and the best and median wall time of REPEATS fits, each including the LR test
//! and both profile-likelihood intervals.

use ndrisk::stats::mixed::fit_random_intercept;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (n, drivers, repeats) = (
        args.first().copied().unwrap_or(100_000),
        args.get(1).copied().unwrap_or(1000).max(2),
        args.get(2).copied().unwrap_or(5).max(1),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (between, within) = match (Normal::new(0.0, 0.2), Normal::new(0.0, 0.38)) {
        (Ok(b), Ok(w)) => (b, w),
        _ => return,
    };
    let offsets: Vec<f64> = (0..drivers).map(|_| between.sample(&mut rng)).collect();
    let (mut x, mut y, mut g) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let v = rng.random_range(4.0..25.0);
        x.push(v);
        y.push(1.1 - 0.0717 * v + offsets[k % drivers] + within.sample(&mut rng));
        g.push(k % drivers);
    }
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats {
        let start = Instant::now();
        let fit = fit_random_intercept(&x, &y, &g);
        times.push(start.elapsed().as_secs_f64());
        last = Some(fit);
    }
    times.sort_by(f64::total_cmp);
    match last {
        Some(Ok(f)) => println!(
            "{n} onsets, {drivers} drivers: a {:.4} b {:.5} tau {:.4} [{:.4}, {:.4}] sigma {:.4} icc {:.4} LR p {:.2e}",
            f.a, f.b, f.tau, f.tau_ci.0, f.tau_ci.1, f.sigma, f.icc, f.lrt_p
        ),
        Some(Err(e)) => println!("fit failed: {e}"),
        None => {}
    }
    println!("fit time: best {:.4} s, median {:.4} s of {repeats}", times[0], times[times.len() / 2]);
}
