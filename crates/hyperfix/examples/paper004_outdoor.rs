//! Paper 004 §3.2, simulated: 8 nodes in a 30 m x 30 m square, 50 sounds around the perimeter at
//! varying distances, 0.2 ms Gaussian timing noise. Prints, per fit, the mean (std) and RMS
//! position error after Procrustes of the far-field network and of the near-field refinement.
//!
//! `cargo run --release -p hyperfix --example paper004_outdoor -- [trials] [seed] [r_min] [r_max]`

use hyperfix::calibrate::{
    ellipse_network, procrustes, Arrivals, EllipseMethod, EllipseOptions, NetworkOptions,
    SelfCalOptions,
};
use hyperfix::synth::{frame_rng, normal};
use hyperfix::Point;
use rand::RngExt;

/// One outdoor scene: nodes, arrival table.
pub fn scene(seed: u64, trial: u64, r_min: f64, r_max: f64) -> (Vec<Point<2>>, Arrivals) {
    let mut rng = frame_rng(seed, trial);
    let nodes: Vec<Point<2>> = (0..8)
        .map(|_| Point::<2>::new(rng.random_range(0.0..30.0), rng.random_range(0.0..30.0)))
        .collect();
    let centre = Point::<2>::new(15.0, 15.0);
    let (c, sigma) = (343.0, 0.2e-3);
    let mut t = Vec::with_capacity(8 * 50);
    for k in 0..50 {
        let th: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r: f64 = rng.random_range(r_min..r_max);
        let s = centre + Point::<2>::new(r * th.cos(), r * th.sin());
        let t0 = 10.0 + k as f64 * 3.0;
        for p in &nodes {
            t.push(t0 + (s - p).norm() / c + sigma * normal(&mut rng));
        }
    }
    (nodes, Arrivals::new(50, 8, t).expect("valid scene"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let trials: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(4);
    let r_min: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(40.0);
    let r_max: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(80.0);
    let margin: Option<f64> = match args.get(5).and_then(|s| s.parse::<f64>().ok()) {
        Some(m) if m > 0.0 => Some(m),
        Some(_) => None,
        None => NetworkOptions::default().implausible_margin,
    };
    println!("# paper004_outdoor: trials {trials}, seed {seed}, sources at {r_min}-{r_max} m from the centre");
    println!("| fit | far-field mean (std) | far-field RMS | refined mean (std) | refined RMS | failures |");
    println!("|---|---|---|---|---|---|");
    for method in [
        EllipseMethod::Algebraic,
        EllipseMethod::Direct,
        EllipseMethod::Geometric,
    ] {
        let mut ff = Vec::new();
        let mut rf = Vec::new();
        let mut ff_rms = Vec::new();
        let mut rf_rms = Vec::new();
        let mut failures = 0;
        for trial in 0..trials {
            let (nodes, arr) = scene(seed, trial, r_min, r_max);
            let opts = NetworkOptions {
                ellipse: EllipseOptions::new(method),
                refine: Some(SelfCalOptions::default()),
                implausible_margin: margin,
                ..NetworkOptions::default()
            };
            let rep = ellipse_network(&arr, &opts).expect("valid options");
            if std::env::var("VERBOSE").is_ok() {
                eprintln!(
                    "trial {trial}: {} removed {} ok {} selfcal {:?}",
                    rep.status,
                    rep.removed.len(),
                    rep.n_triplets_ok(),
                    rep.selfcal.as_ref().map(|s| (
                        s.status,
                        s.iterations,
                        s.residual_rms,
                        s.used.iter().filter(|u| **u).count()
                    ))
                );
            }
            if !rep.status.is_ok() {
                failures += 1;
                continue;
            }
            let a = procrustes(&rep.farfield_positions, &nodes, true, false).expect("aligned");
            ff.extend(a.errors.iter().copied());
            ff_rms.push(a.rms);
            match &rep.selfcal {
                Some(s) if s.status.is_ok() => {
                    let b = procrustes(&s.receivers, &nodes, true, false).expect("aligned");
                    rf.extend(b.errors.iter().copied());
                    rf_rms.push(b.rms);
                }
                _ => failures += 1,
            }
        }
        let ms = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let s = (v.iter().map(|e| (e - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt();
            (m, s)
        };
        let med = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            if v.is_empty() {
                f64::NAN
            } else {
                v[v.len() / 2]
            }
        };
        let (fm, fs) = ms(&ff);
        let (rm, rs) = ms(&rf);
        println!(
            "| {} | {:.1} ({:.1}) cm | median {:.1} cm | {:.2} ({:.2}) cm | median {:.2} cm | {failures} |",
            method.name(),
            100.0 * fm,
            100.0 * fs,
            100.0 * med(&mut ff_rms),
            100.0 * rm,
            100.0 * rs,
            100.0 * med(&mut rf_rms)
        );
    }
}
