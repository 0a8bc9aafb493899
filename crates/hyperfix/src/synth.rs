//! Seeded scene and measurement generators, shared by tests, benches and `hyperfix simulate`.
//!
//! Every generator takes an explicit RNG; [`frame_rng`] derives an independent, reproducible
//! stream per frame (`splitmix64(seed, frame)`), so results never depend on the thread count.

use crate::model::{NoiseModel, Point, Tdoa};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// The RNG used everywhere (PCG64, a named algorithm so streams stay stable across versions).
pub type Rng = rand_pcg::Pcg64;

/// SplitMix64 finaliser of `seed` and `stream`: decorrelated 64-bit seeds from consecutive ids.
pub fn splitmix64(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The RNG of frame `frame` for run seed `seed`.
pub fn frame_rng(seed: u64, frame: u64) -> Rng {
    Rng::seed_from_u64(splitmix64(seed, frame))
}

/// A standard normal draw.
pub fn normal(rng: &mut Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A point uniform in `[lo, hi]` per axis.
pub fn uniform_point<const D: usize>(rng: &mut Rng, lo: &Point<D>, hi: &Point<D>) -> Point<D> {
    Point::<D>::from_fn(|k, _| rng.random_range(lo[k]..=hi[k]))
}

/// `n` sensors uniform in the cube `[-half, half]^D`.
pub fn random_sensors<const D: usize>(rng: &mut Rng, n: usize, half: f64) -> Vec<Point<D>> {
    let lo = Point::<D>::from_element(-half);
    let hi = Point::<D>::from_element(half);
    (0..n).map(|_| uniform_point(rng, &lo, &hi)).collect()
}

/// The 12-microphone room of paper 000 (a 4.0 x 4.6 x 1.5 m volume): microphones on the walls of
/// the box at two heights, a fixed layout so every run sees the same array.
pub fn room12() -> Vec<Point<3>> {
    let (x, y, z) = (4.0, 4.6, 1.5);
    vec![
        Point::<3>::new(0.0, 0.0, 0.0),
        Point::<3>::new(x, 0.0, 0.2),
        Point::<3>::new(x, y, 0.0),
        Point::<3>::new(0.0, y, 0.3),
        Point::<3>::new(0.5 * x, 0.0, z),
        Point::<3>::new(x, 0.5 * y, z),
        Point::<3>::new(0.5 * x, y, z),
        Point::<3>::new(0.0, 0.5 * y, z),
        Point::<3>::new(0.0, 0.0, z),
        Point::<3>::new(x, y, z),
        Point::<3>::new(0.3 * x, 0.0, 0.6 * z),
        Point::<3>::new(x, 0.7 * y, 0.4 * z),
    ]
}

/// Every pair `(i, j)`, `i < j`, of `n` sensors.
pub fn all_pairs(n: usize) -> Vec<(usize, usize)> {
    (0..n)
        .flat_map(|i| ((i + 1)..n).map(move |j| (i, j)))
        .collect()
}

/// Noisy TDOAs for `pairs` of a source at `s`: independent `N(0, sigma²)` per pair, or per-sensor
/// arrival errors (pairs are then their differences).
pub fn noisy_tdoas<const D: usize>(
    rng: &mut Rng,
    sensors: &[Point<D>],
    s: &Point<D>,
    pairs: &[(usize, usize)],
    sigma: f64,
    noise: NoiseModel,
) -> Vec<Tdoa> {
    match noise {
        NoiseModel::Pairs => pairs
            .iter()
            .map(|&(i, j)| Tdoa::new(i, j, Tdoa::predict(sensors, i, j, s) + sigma * normal(rng)))
            .collect(),
        NoiseModel::Arrivals => {
            let n: Vec<f64> = (0..sensors.len()).map(|_| sigma * normal(rng)).collect();
            pairs
                .iter()
                .map(|&(i, j)| Tdoa::new(i, j, Tdoa::predict(sensors, i, j, s) + n[i] - n[j]))
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_streams_are_reproducible_and_distinct() {
        let a: f64 = frame_rng(7, 3).random();
        let b: f64 = frame_rng(7, 3).random();
        let c: f64 = frame_rng(7, 4).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
