//! Seeded Monte Carlo against the Cramér-Rao bound: 12 microphones of the paper-000 room,
//! sigma = 1 cm. ML must reach the bound within 10 %.

mod common;

use common::{stress, test_seed};
use hyperfix::synth::{all_pairs, frame_rng, noisy_tdoas, room12, uniform_point};
use hyperfix::{crb_all, locate, LocateOptions, Method, MlFormulation, NoiseModel, Point, Sensors};

/// (RMSE / sqrt(mean trace CRB), failures) for `method` over `sources x draws` frames.
fn ratio(method: Method, noise: NoiseModel, formulation: MlFormulation, seed: u64) -> (f64, usize) {
    let r = room12();
    let sensors = Sensors::new(r.clone()).unwrap();
    let pairs = all_pairs(r.len());
    let sigma = 0.01;
    let (n_src, draws) = (20, 50 * stress());
    let mut se = 0.0;
    let mut tr = 0.0;
    let mut n = 0;
    let mut failed = 0;
    let mut opts = LocateOptions::new(method);
    opts.noise = noise;
    opts.formulation = formulation;
    for k in 0..n_src {
        let mut rng = frame_rng(seed, k as u64);
        let s = uniform_point(
            &mut rng,
            &Point::<3>::new(0.4, 0.4, 0.2),
            &Point::<3>::new(3.6, 4.2, 1.3),
        );
        let crb = crb_all(&sensors, &s, sigma, noise).unwrap();
        for d in 0..draws {
            let mut rng = frame_rng(seed ^ 0xABCD, (k * 100_000 + d) as u64);
            let t = noisy_tdoas(&mut rng, &r, &s, &pairs, sigma, noise);
            let e = locate(&sensors, &t, None, &opts, None).unwrap();
            match e.position {
                Some(p) => {
                    se += (p - s).norm_squared();
                    tr += crb.matrix.unwrap().trace();
                    n += 1;
                }
                None => failed += 1,
            }
        }
    }
    ((se / n as f64).sqrt() / (tr / n as f64).sqrt(), failed)
}

#[test]
fn ml_attains_the_crb_with_independent_pair_noise() {
    let seed = test_seed(7);
    let (q, failed) = ratio(Method::Ml, NoiseModel::Pairs, MlFormulation::Pairs, seed);
    assert_eq!(failed, 0);
    assert!(
        (0.9..=1.1).contains(&q),
        "ML RMSE / CRB = {q:.3}, seed {seed}"
    );
}

#[test]
fn ml_attains_the_crb_with_arrival_noise_both_formulations() {
    let seed = test_seed(8);
    for f in [MlFormulation::Pairs, MlFormulation::Reference] {
        let (q, failed) = ratio(Method::Ml, NoiseModel::Arrivals, f, seed);
        assert_eq!(failed, 0);
        assert!(
            (0.9..=1.1).contains(&q),
            "ML ({f:?}) RMSE / CRB = {q:.3}, seed {seed}"
        );
    }
}

#[test]
fn chan_ho_is_near_efficient_and_srls_is_not_worse_than_spherical() {
    let seed = test_seed(9);
    let (ch, f1) = ratio(
        Method::ChanHo,
        NoiseModel::Arrivals,
        MlFormulation::Pairs,
        seed,
    );
    let (sr, f2) = ratio(
        Method::Srls,
        NoiseModel::Arrivals,
        MlFormulation::Pairs,
        seed,
    );
    let (sp, f3) = ratio(
        Method::Spherical,
        NoiseModel::Arrivals,
        MlFormulation::Pairs,
        seed,
    );
    assert_eq!(f1 + f2 + f3, 0);
    assert!(ch < 1.15, "Chan-Ho RMSE / CRB = {ch:.3}");
    assert!(sr <= sp * 1.02, "SR-LS {sr:.3} vs spherical {sp:.3}");
}
