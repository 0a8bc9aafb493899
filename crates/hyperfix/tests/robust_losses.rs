//! ML with robust losses: on frames where a few pairs are gross outliers, every robust loss must
//! stay near the truth while L2 is pulled away.

mod common;

use common::test_seed;
use hyperfix::synth::{all_pairs, frame_rng, noisy_tdoas, room12, uniform_point};
use hyperfix::{locate, LocateOptions, Loss, Method, NoiseModel, Point, Sensors};
use rand::RngExt;

#[test]
fn robust_losses_resist_gross_outliers() {
    let seed = test_seed(61);
    let r = room12();
    let sensors = Sensors::new(r.clone()).unwrap();
    let pairs = all_pairs(12);
    let losses = [
        ("l2", Loss::L2),
        ("l1", Loss::L1 { eps: 1e-9 }),
        ("huber", Loss::Huber(0.03)),
        ("cauchy", Loss::Cauchy(0.03)),
        ("tl2", Loss::TruncatedL2(0.05)),
        ("tl1", Loss::TruncatedL1(0.05)),
    ];
    let frames = 100;
    let mut median = Vec::new();
    for (name, loss) in losses {
        let mut errs = Vec::with_capacity(frames);
        for k in 0..frames {
            let mut rng = frame_rng(seed, k as u64);
            let s = uniform_point(
                &mut rng,
                &Point::<3>::new(0.4, 0.4, 0.2),
                &Point::<3>::new(3.6, 4.2, 1.3),
            );
            let mut t = noisy_tdoas(&mut rng, &r, &s, &pairs, 0.005, NoiseModel::Pairs);
            // 8 of 66 pairs replaced by gross outliers
            for _ in 0..8 {
                let m = rng.random_range(0..t.len());
                t[m].z += rng.random_range(0.5..1.5)
                    * if rng.random_range(0.0..1.0) < 0.5 {
                        -1.0
                    } else {
                        1.0
                    };
            }
            let mut o = LocateOptions::new(Method::Ml);
            o.loss = loss;
            // start from the truth plus 10 cm so the comparison is about the loss, not the start
            let e = locate(
                &sensors,
                &t,
                None,
                &o,
                Some(s + Point::<3>::new(0.1, -0.05, 0.05)),
            )
            .unwrap();
            errs.push(e.position.map_or(f64::INFINITY, |p| (p - s).norm()));
        }
        errs.sort_by(f64::total_cmp);
        median.push((name, errs[frames / 2]));
    }
    eprintln!("median error by loss: {median:?}");
    let l2 = median[0].1;
    for &(name, m) in &median[1..] {
        assert!(m < 0.01, "{name}: median error {m:.4} m");
        assert!(
            m < l2 / 3.0,
            "{name} ({m:.4}) not clearly better than l2 ({l2:.4})"
        );
    }
}
