//! Criterion micro-benchmarks: minimal solvers, every estimator on one 12-microphone frame, and
//! RANSAC on one paper-000 (c)-shaped pool. `cargo bench -p hyperfix --bench estimators`.
//! Figures go to docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hyperfix::minimal::{MinimalSolver, PairsSolver, ReferenceSolver};
use hyperfix::synth::{
    all_pairs, frame_rng, minimal_samples, noisy_tdoas, pool_frame, room12, room_path, PoolScene,
};
use hyperfix::{locate, LocateOptions, Method, NoiseModel, Point, Sensors, Tdoa};
use std::hint::black_box;

fn minimal(c: &mut Criterion) {
    // noise-free samples: disjoint pairs (3D, 2D) and a reference star (3D)
    let s3 = minimal_samples::<3>(9, 1000, 6, &[(0, 1), (2, 3), (4, 5)]);
    let mut out = Vec::with_capacity(8);
    let mut k = 0;
    c.bench_function("minimal/pairs3_3d", |b| {
        b.iter(|| {
            k = (k + 1) % s3.len();
            PairsSolver.solve_into(black_box(&s3[k]), &mut out);
            out.len()
        })
    });
    let s2 = minimal_samples::<2>(10, 1000, 4, &[(0, 1), (2, 3)]);
    let mut out2 = Vec::with_capacity(4);
    c.bench_function("minimal/pairs2_2d", |b| {
        b.iter(|| {
            k = (k + 1) % s2.len();
            PairsSolver.solve_into(black_box(&s2[k]), &mut out2);
            out2.len()
        })
    });
    let sr = minimal_samples::<3>(11, 1000, 4, &[(1, 0), (2, 0), (3, 0)]);
    c.bench_function("minimal/reference_3d", |b| {
        b.iter(|| {
            k = (k + 1) % sr.len();
            ReferenceSolver.solve_into(black_box(&sr[k]), &mut out);
            out.len()
        })
    });
}

fn estimators(c: &mut Criterion) {
    let r = room12();
    let sensors = Sensors::new(r.clone()).expect("valid");
    let pairs = all_pairs(12);
    let frames: Vec<Vec<Tdoa>> = (0..256)
        .map(|k| {
            let mut rng = frame_rng(12, k);
            let s = hyperfix::synth::uniform_point(
                &mut rng,
                &Point::<3>::new(0.4, 0.4, 0.2),
                &Point::<3>::new(3.6, 4.2, 1.3),
            );
            noisy_tdoas(&mut rng, &r, &s, &pairs, 0.01, NoiseModel::Pairs)
        })
        .collect();
    let mut k = 0;
    for m in Method::CLASSICAL {
        let opts = LocateOptions::new(m);
        c.bench_function(&format!("frame66/{}", m.name()), |b| {
            b.iter(|| {
                k = (k + 1) % frames.len();
                locate(&sensors, black_box(&frames[k]), None, &opts, None)
                    .expect("valid")
                    .status
            })
        });
    }
}

fn ransac(c: &mut Criterion) {
    let r = room12();
    let sensors = Sensors::new(r.clone()).expect("valid");
    let scene = PoolScene::paper_c();
    let pools: Vec<(Vec<Tdoa>, Vec<f64>)> = room_path(64, 0.5)
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut rng = frame_rng(13, k as u64);
            let (t, sc, _) = pool_frame(&mut rng, &scene, &r, s);
            (t, sc)
        })
        .collect();
    let mut opts = LocateOptions::new(Method::Ransac);
    opts.ransac.threshold = 3.0 * scene.sigma_m();
    let mut group = c.benchmark_group("ransac");
    group.sample_size(30);
    let mut k = 0;
    group.bench_function("pool_c_frame", |b| {
        b.iter_batched(
            || {
                k = (k + 1) % pools.len();
                k
            },
            |k| {
                locate(&sensors, &pools[k].0, Some(&pools[k].1), &opts, None)
                    .expect("valid")
                    .status
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, minimal, estimators, ransac);
criterion_main!(benches);
