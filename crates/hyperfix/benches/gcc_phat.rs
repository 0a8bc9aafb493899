//! Criterion micro-benchmarks of GCC-PHAT with paper 000's parameters: one 12-channel frame
//! (2048 samples, ±800 lags, 4 peaks, 66 pairs) on one thread, and one second of 96 kHz audio
//! (96 frames) on the global rayon pool. `cargo bench -p hyperfix --bench gcc_phat`.
//! The end-to-end real-time factor is measured by benches/bench_gcc.py (docs/benchmarks.md).

use criterion::{criterion_group, criterion_main, Criterion};
use hyperfix::audio::{GccOptions, GccPhat};
use hyperfix::synth::{frame_rng, normal};
use std::hint::black_box;

const FS: f64 = 96_000.0;
const CHANNELS: usize = 12;

fn recording(seconds: f64) -> Vec<f32> {
    let n = (seconds * FS) as usize;
    let mut rng = frame_rng(3, 0);
    (0..n * CHANNELS)
        .map(|_| 0.1 * normal(&mut rng) as f32)
        .collect()
}

fn gcc(c: &mut Criterion) {
    let g = GccPhat::new(CHANNELS, FS, None, &[800], GccOptions::default()).unwrap();
    let x = recording(1.0);
    let mut scratch = g.scratch();
    let mut out = Vec::new();
    let mut k = 0usize;
    c.bench_function("gcc_phat/frame_12ch_66pairs", |b| {
        b.iter(|| {
            k = (k + 1) % 90;
            out.clear();
            g.frame_into(black_box(&x), k * 1000, &mut scratch, &mut out)
                .unwrap();
            out.len()
        })
    });
    let mut group = c.benchmark_group("gcc_phat");
    group.sample_size(10);
    group.bench_function("one_second_96k_12ch", |b| {
        b.iter(|| g.process(black_box(&x)).unwrap().len())
    });
    group.finish();
}

criterion_group!(benches, gcc);
criterion_main!(benches);
