//! Shared helpers of the integration tests.
#![allow(dead_code)]

use hyperfix::synth::{self, Rng};
use hyperfix::{Point, Tdoa};

/// Seed for the seeded tests; `HYPERFIX_TEST_SEED` overrides it to rerun with another stream.
pub fn test_seed(default: u64) -> u64 {
    std::env::var("HYPERFIX_TEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Multiplier for the instance counts; `HYPERFIX_STRESS=10` runs ten times more.
pub fn stress() -> usize {
    std::env::var("HYPERFIX_STRESS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// A random well-posed scene: sensors in a box of half-width `half`, source inside a box 1.5x
/// larger, at least `min_clear` * half from every sensor.
pub fn scene<const D: usize>(rng: &mut Rng, n: usize, half: f64) -> (Vec<Point<D>>, Point<D>) {
    let r = synth::random_sensors::<D>(rng, n, half);
    loop {
        let s = synth::random_sensors::<D>(rng, 1, 1.5 * half)[0];
        if r.iter().all(|p| (p - s).norm() > 0.05 * half) {
            return (r, s);
        }
    }
}

/// Noise-free measurements of all pairs.
pub fn exact_all_pairs<const D: usize>(r: &[Point<D>], s: &Point<D>) -> Vec<Tdoa> {
    synth::all_pairs(r.len())
        .into_iter()
        .map(|(i, j)| Tdoa::new(i, j, Tdoa::predict(r, i, j, s)))
        .collect()
}
