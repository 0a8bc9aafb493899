//! Runs the 3-pair solver in a loop, for profiling: `cargo run --release --example minimal_profile`.
use hyperfix::minimal::{MinimalSolver, PairObs, PairsSolver};
use hyperfix::synth::{frame_rng, random_sensors};
use hyperfix::Tdoa;
fn main() {
    let samples: Vec<Vec<PairObs<3>>> = (0..1000)
        .map(|t| {
            let mut rng = frame_rng(9, t);
            let r = random_sensors::<3>(&mut rng, 6, 5.0);
            let s = random_sensors::<3>(&mut rng, 1, 7.5)[0];
            [(0, 1), (2, 3), (4, 5)]
                .iter()
                .map(|&(i, j)| PairObs {
                    ri: r[i],
                    rj: r[j],
                    z: Tdoa::predict(&r, i, j, &s),
                })
                .collect()
        })
        .collect();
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
