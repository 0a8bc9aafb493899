//! Paper 004 reproductions, reduced to test size (the full runs are the examples
//! `paper004_outdoor` and `examples/paper004_simulation.py`, recorded in docs/accuracy.md).
//!
//! Seeds: every scene comes from `frame_rng(seed, trial)`; set `HYPERFIX_TEST_SEED` to rerun
//! with another seed. Each failure message prints the seed.

use hyperfix::calibrate::{
    ellipse_network, farfield_calibrate, fit_ellipse, procrustes, Arrivals, EllipseMethod,
    EllipseOptions, FarFieldOptions, NetworkOptions, SelfCalOptions,
};
use hyperfix::synth::{frame_rng, normal};
use hyperfix::{Point, Status};
use rand::RngExt;

const C: f64 = 343.0;

fn seed(default: u64) -> u64 {
    std::env::var("HYPERFIX_TEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Section 2.3: an equilateral triangle on a 2.3 m circle (edges 3.98 m), 8 sources at random
/// angles on a circle of radius `r`, Gaussian timing noise `sigma` (s) on every arrival.
/// Returns (d1 error, d2 error, alpha error in degrees) or None for a failed fit.
fn section23_trial(
    seed: u64,
    trial: u64,
    r: f64,
    sigma: f64,
    method: EllipseMethod,
) -> Option<[f64; 3]> {
    let mut rng = frame_rng(seed, trial);
    let rot: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let mics: Vec<Point<2>> = (0..3)
        .map(|k| {
            let a = rot + k as f64 * std::f64::consts::TAU / 3.0;
            Point::<2>::new(2.3 * a.cos(), 2.3 * a.sin())
        })
        .collect();
    let pts: Vec<[f64; 2]> = (0..8)
        .map(|_| {
            let th: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let s = Point::<2>::new(r * th.cos(), r * th.sin());
            let t: Vec<f64> = mics
                .iter()
                .map(|m| (s - m).norm() / C + sigma * normal(&mut rng))
                .collect();
            [C * (t[1] - t[0]), C * (t[2] - t[0])]
        })
        .collect();
    let f = fit_ellipse(&pts, &EllipseOptions::new(method)).ok()?;
    if !f.status.is_ok() {
        return None;
    }
    let d1 = (mics[1] - mics[0]).norm();
    let d2 = (mics[2] - mics[0]).norm();
    let u = (mics[1] - mics[0]) / d1;
    let v = (mics[2] - mics[0]) / d2;
    let alpha = u.dot(&v).clamp(-1.0, 1.0).acos();
    Some([f.d1 - d1, f.d2 - d2, (f.alpha - alpha).to_degrees()])
}

struct Stats {
    mean: [f64; 3],
    std: [f64; 3],
    failure_rate: f64,
}

fn section23(seed: u64, r: f64, sigma: f64, trials: u64, method: EllipseMethod) -> Stats {
    let res: Vec<[f64; 3]> = (0..trials)
        .filter_map(|t| section23_trial(seed, t, r, sigma, method))
        .collect();
    let n = res.len() as f64;
    let mut mean = [0.0; 3];
    let mut std = [0.0; 3];
    for k in 0..3 {
        mean[k] = res.iter().map(|e| e[k]).sum::<f64>() / n;
        std[k] = (res.iter().map(|e| (e[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt();
    }
    Stats {
        mean,
        std,
        failure_rate: 1.0 - n / trials as f64,
    }
}

/// Paper: beyond about 5 m the distance errors are below 0.1 m, the angle errors below 2°, and
/// fewer than 1 % of the runs fail; inside the receiver circle the distances are under-estimated.
#[test]
fn section_2_3_simulation_thresholds() {
    let seed = seed(2023);
    let sigma = 0.2e-3;
    for &r in &[5.0, 10.0, 20.0] {
        let s = section23(seed, r, sigma, 300, EllipseMethod::Algebraic);
        println!(
            "R = {r}: mean {:?} std {:?} failures {}",
            s.mean, s.std, s.failure_rate
        );
        assert!(
            s.mean[0].abs() < 0.1 && s.mean[1].abs() < 0.1,
            "seed {seed}, R = {r}: {:?}",
            s.mean
        );
        assert!(
            s.mean[2].abs() < 2.0,
            "seed {seed}, R = {r}: angle {:?}",
            s.mean
        );
        assert!(
            s.failure_rate < 0.01,
            "seed {seed}, R = {r}: failures {}",
            s.failure_rate
        );
    }
    let near = section23(seed, 3.0, sigma, 300, EllipseMethod::Algebraic);
    println!("R = 3: mean {:?} failures {}", near.mean, near.failure_rate);
    assert!(
        near.mean[0] < -0.03 && near.mean[1] < -0.03,
        "seed {seed}: no near-field under-estimation {:?}",
        near.mean
    );
}

/// The outdoor scene of §3.2: 8 nodes in 30 m x 30 m, 50 sounds 40-80 m from the centre at random
/// bearings, 0.2 ms timing noise.
fn outdoor(seed: u64, trial: u64) -> (Vec<Point<2>>, Arrivals) {
    let mut rng = frame_rng(seed, trial);
    let nodes: Vec<Point<2>> = (0..8)
        .map(|_| Point::<2>::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)))
        .collect();
    let centre = Point::<2>::new(15.0, 15.0);
    let mut t = Vec::new();
    for k in 0..50 {
        let th: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r: f64 = rng.random_range(40.0..80.0);
        let s = centre + Point::<2>::new(r * th.cos(), r * th.sin());
        for p in &nodes {
            t.push(10.0 + 3.0 * k as f64 + (s - p).norm() / C + 0.2e-3 * normal(&mut rng));
        }
    }
    (nodes, Arrivals::new(50, 8, t).unwrap())
}

#[test]
fn outdoor_scene_far_field_and_refined() {
    let seed = seed(4);
    let trials = 6;
    let mut mean = [0.0; 2];
    let mut refined_rms = Vec::new();
    for trial in 0..trials {
        let (nodes, arr) = outdoor(seed, trial);
        for (k, m) in [EllipseMethod::Algebraic, EllipseMethod::Geometric]
            .into_iter()
            .enumerate()
        {
            let opts = NetworkOptions {
                ellipse: EllipseOptions::new(m),
                refine: (k == 1).then(SelfCalOptions::default),
                ..NetworkOptions::default()
            };
            let rep = ellipse_network(&arr, &opts).unwrap();
            assert!(
                rep.status.is_ok(),
                "seed {seed} trial {trial}: {:?}",
                rep.note
            );
            // 336 ordered triplets, 168 distinct fits, 12 estimates per pair.
            assert_eq!(rep.triplets.len(), 168);
            assert_eq!(rep.counts[(0, 1)], 12);
            assert!(
                rep.removed.is_empty(),
                "clean data lost arrivals: {:?}",
                rep.removed
            );
            let a = procrustes(&rep.farfield_positions, &nodes, true, false).unwrap();
            mean[k] += a.mean / trials as f64;
            if let Some(s) = &rep.selfcal {
                assert_eq!(s.status, Status::Ok, "seed {seed} trial {trial}");
                refined_rms.push(procrustes(&s.receivers, &nodes, true, false).unwrap().rms);
            }
        }
    }
    println!(
        "far-field mean error: algebraic {:.3} m, geometric {:.3} m; refined RMS {refined_rms:?}",
        mean[0], mean[1]
    );
    assert!(mean[0] < 0.38 && mean[1] < 0.38, "seed {seed}: {mean:?}");
    assert!(
        mean[1] <= mean[0],
        "seed {seed}: geometric {} worse than algebraic {}",
        mean[1],
        mean[0]
    );
    assert!(
        refined_rms.iter().all(|&r| r < 0.05),
        "seed {seed}: {refined_rms:?}"
    );
}

#[test]
fn implausible_arrivals_are_filtered_automatically() {
    let seed = seed(5);
    let (nodes, arr) = outdoor(seed, 0);
    let mut t = arr.times().to_vec();
    // Three mismatched onsets, 0.15-0.25 s off (51-86 m, more than any pair's distance can
    // explain), as when a node picks an echo or the previous sound. Smaller offsets that some
    // source position could explain are not "implausible" and stay (the median absorbs them).
    let bad = [(3usize, 2usize, 0.15), (17, 5, 0.25), (40, 0, -0.2)];
    for &(e, r, dt) in &bad {
        t[e * 8 + r] += dt;
    }
    let arr = Arrivals::new(50, 8, t).unwrap();
    let opts = NetworkOptions {
        ellipse: EllipseOptions::new(EllipseMethod::Geometric),
        ..NetworkOptions::default()
    };
    let rep = ellipse_network(&arr, &opts).unwrap();
    for &(e, r, _) in &bad {
        assert!(
            rep.removed.contains(&(e, r)),
            "seed {seed}: ({e}, {r}) kept; removed {:?}",
            rep.removed
        );
    }
    assert!(rep.removed.len() <= 6, "seed {seed}: {:?}", rep.removed);
    let a = procrustes(&rep.positions, &nodes, true, false).unwrap();
    assert!(a.mean < 0.38, "seed {seed}: {}", a.mean);
    let off = NetworkOptions {
        implausible_margin: None,
        ..opts
    };
    let raw = ellipse_network(&arr, &off).unwrap();
    assert!(raw.removed.is_empty());
}

#[test]
fn collinear_network_is_degenerate_status() {
    let nodes: Vec<Point<2>> = (0..5)
        .map(|k| Point::<2>::new(3.0 * k as f64, 0.0))
        .collect();
    let mut t = Vec::new();
    for k in 0..20 {
        let th = k as f64 * 0.9;
        let s = Point::<2>::new(1e5 * th.cos(), 1e5 * th.sin());
        t.extend(nodes.iter().map(|p| (s - p).norm() / C));
    }
    let rep = ellipse_network(
        &Arrivals::new(20, 5, t).unwrap(),
        &NetworkOptions::default(),
    )
    .unwrap();
    assert_eq!(
        rep.status,
        Status::Degenerate,
        "{:?} {:?} {:?}",
        rep.note,
        rep.positions,
        rep.triplets[0]
    );
    assert!(rep.positions.is_empty());
}

#[test]
fn bad_arrival_tables_are_errors() {
    // Fewer than three events, fewer than three receivers, an event heard by two.
    assert!(Arrivals::new(2, 4, vec![0.0; 8]).is_err());
    assert!(Arrivals::new(5, 2, vec![0.0; 10]).is_err());
    let mut t = vec![0.0; 12];
    t[0] = f64::NAN;
    t[1] = f64::NAN;
    let e = Arrivals::new(3, 4, t).unwrap_err();
    assert!(e.to_string().contains("event row 0"), "{e}");
    assert!(Arrivals::new(3, 4, vec![f64::INFINITY; 12]).is_err());
}

/// A 3D array with point sources 4 m away (not quite far field), 20 µs noise and five gross
/// outliers: the far-field factorisation still recovers the geometry to millimetres.
#[test]
fn farfield_3d_with_near_sources_and_outliers() {
    let seed = seed(48);
    let mut rng = frame_rng(seed, 0);
    let mics: Vec<Point<3>> = (0..24)
        .map(|_| Point::<3>::new(normal(&mut rng), normal(&mut rng), normal(&mut rng)) * 0.1)
        .collect();
    let mut t = Vec::new();
    let m = 120;
    for _ in 0..m {
        let d =
            Point::<3>::new(normal(&mut rng), normal(&mut rng), 0.5 * normal(&mut rng)).normalize();
        let s = d * 4.0;
        for p in &mics {
            t.push((s - p).norm() / C + 2e-5 * normal(&mut rng));
        }
    }
    for k in 0..5 {
        let len = t.len();
        t[k * 577 % len] += 2e-3;
    }
    let arr = Arrivals::new(m, 24, t).unwrap();
    let rep = farfield_calibrate::<3>(&arr, &FarFieldOptions::default()).unwrap();
    assert!(rep.status.is_ok(), "{:?}", rep.note);
    for k in 0..5 {
        assert!(!rep.inliers[k * 577 % (m * 24)]);
    }
    let a = procrustes(&rep.receivers, &mics, true, false).unwrap();
    println!(
        "3D far-field RMS {:.4} m, sigma {:.2e} s, outliers {}",
        a.rms, rep.sigma, rep.n_outliers
    );
    assert!(a.rms < 0.01, "seed {seed}: {}", a.rms);
}
