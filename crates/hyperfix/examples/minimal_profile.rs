//! Runs the 3-pair solver in a loop, for profiling: `cargo run --release --example minimal_profile`.
use hyperfix::minimal::{MinimalSolver, PairsSolver};
use hyperfix::synth::minimal_samples;
fn main() {
    let samples = minimal_samples::<3>(9, 1000, 6, &[(0, 1), (2, 3), (4, 5)]);
    let mut out = Vec::with_capacity(8);
    let t0 = std::time::Instant::now();
    let mut total = 0;
    for rep in 0..500 {
        for s in &samples {
            PairsSolver.solve_into(s, &mut out);
            total += out.len() + rep % 2;
        }
    }
    println!(
        "{:.3} us per solve ({total})",
        t0.elapsed().as_secs_f64() * 1e6 / 500_000.0
    );
}
