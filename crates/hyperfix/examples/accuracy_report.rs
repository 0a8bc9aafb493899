//! Prints the Foundation accuracy tables of docs/accuracy.md:
//! `cargo run --release -p hyperfix --example accuracy_report [seed]`.
//!
//! 12 microphones of the paper-000 room (4.0 x 4.6 x 1.5 m), sigma = 1 cm, all 66 pairs,
//! 40 random sources inside the room x 250 noise draws = 10,000 frames per row.

use hyperfix::synth::{all_pairs, frame_rng, noisy_tdoas, room12, uniform_point};
use hyperfix::{crb_all, locate, LocateOptions, Method, MlFormulation, NoiseModel, Point, Sensors};

fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2026);
    let r = room12();
    let sensors = Sensors::new(r.clone()).expect("room12 is valid");
    let pairs = all_pairs(r.len());
    let sigma = 0.01;
    let (n_src, draws) = (40, 250);
    println!("seed {seed}; {n_src} sources x {draws} draws; sigma = {sigma} m\n");
    for noise in [NoiseModel::Pairs, NoiseModel::Arrivals] {
        println!("noise model: {noise:?}");
        println!("| method | RMSE (mm) | sqrt(mean tr CRB) (mm) | RMSE / CRB | median error (mm) | failed |");
        println!("|---|---|---|---|---|---|");
        let configs: Vec<(String, LocateOptions)> = Method::CLASSICAL
            .iter()
            .filter(|m| **m != Method::Minimal)
            .map(|&m| {
                let mut o = LocateOptions::new(m);
                o.noise = noise;
                (m.name().to_string(), o)
            })
            .chain(std::iter::once({
                let mut o = LocateOptions::new(Method::Ml);
                o.noise = noise;
                o.formulation = MlFormulation::Reference;
                ("ml (reference formulation)".to_string(), o)
            }))
            .collect();
        for (name, opts) in configs {
            let (mut se, mut tr, mut n, mut failed) = (0.0, 0.0, 0usize, 0usize);
            let mut errs = Vec::new();
            for k in 0..n_src {
                let mut rng = frame_rng(seed, k as u64);
                let s = uniform_point(
                    &mut rng,
                    &Point::<3>::new(0.4, 0.4, 0.2),
                    &Point::<3>::new(3.6, 4.2, 1.3),
                );
                let crb = crb_all(&sensors, &s, sigma, noise).expect("valid");
                let t_crb = crb.matrix.map(|m| m.trace()).unwrap_or(f64::INFINITY);
                for d in 0..draws {
                    let mut rng = frame_rng(seed ^ 0xABCD, (k * 100_000 + d) as u64);
                    let t = noisy_tdoas(&mut rng, &r, &s, &pairs, sigma, noise);
                    match locate(&sensors, &t, None, &opts, None)
                        .expect("valid")
                        .position
                    {
                        Some(p) => {
                            se += (p - s).norm_squared();
                            errs.push((p - s).norm());
                            tr += t_crb;
                            n += 1;
                        }
                        None => failed += 1,
                    }
                }
            }
            errs.sort_by(f64::total_cmp);
            let rmse = (se / n as f64).sqrt();
            let bound = (tr / n as f64).sqrt();
            println!(
                "| {name} | {:.2} | {:.2} | {:.3} | {:.2} | {failed} |",
                rmse * 1e3,
                bound * 1e3,
                rmse / bound,
                errs[errs.len() / 2] * 1e3
            );
        }
        println!();
    }
}
