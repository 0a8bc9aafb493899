//! Frames per second of every method on 12 sensors in 3D with all 66 pairs:
//! `cargo run --release -p hyperfix --example throughput [frames] [threads]`.

use hyperfix::synth::{all_pairs, frame_rng, noisy_tdoas, room12, uniform_point};
use hyperfix::{locate_batch, Frames, LocateOptions, Method, NoiseModel, Point, Sensors};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let threads: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let r = room12();
    let sensors = Sensors::new(r.clone()).expect("valid");
    let pairs = all_pairs(r.len());
    let mut tdoas = Vec::with_capacity(n * pairs.len());
    let mut offsets = vec![0];
    for k in 0..n {
        let mut rng = frame_rng(1, k as u64);
        let s = uniform_point(
            &mut rng,
            &Point::<3>::new(0.4, 0.4, 0.2),
            &Point::<3>::new(3.6, 4.2, 1.3),
        );
        tdoas.extend(noisy_tdoas(
            &mut rng,
            &r,
            &s,
            &pairs,
            0.01,
            NoiseModel::Pairs,
        ));
        offsets.push(tdoas.len());
    }
    let frames = Frames::new(offsets, tdoas, None).expect("valid");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    println!("{n} frames, {threads} thread(s)");
    let only = std::env::var("HYPERFIX_METHOD").ok();
    for m in Method::CLASSICAL
        .into_iter()
        .filter(|m| only.as_deref().is_none_or(|o| o == m.name()))
    {
        let opts = LocateOptions::new(m);
        let t0 = Instant::now();
        let est = pool
            .install(|| locate_batch(&sensors, &frames, &opts, None))
            .expect("valid");
        let dt = t0.elapsed().as_secs_f64();
        let ok = est.iter().filter(|e| e.status.is_ok()).count();
        println!(
            "{:10} {:>10.0} frames/s  ({ok} ok)",
            m.name(),
            n as f64 / dt
        );
    }
}
