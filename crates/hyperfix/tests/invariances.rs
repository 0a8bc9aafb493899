//! Property tests: every estimator is equivariant under translation and rotation of the whole
//! scene, under scaling of the units, and invariant to writing a pair as (j, i, -z).

mod common;

use hyperfix::synth::{frame_rng, normal, random_sensors};
use hyperfix::{locate, LocateOptions, Method, Point, Sensors, Tdoa};
use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

/// A noisy 3D scene from a seed: 8 sensors in a 5 m box, a source inside, 1 cm pair noise.
fn noisy_scene(seed: u64) -> (Vec<Point<3>>, Vec<Tdoa>) {
    let mut rng = frame_rng(seed, 0);
    let r = random_sensors::<3>(&mut rng, 8, 2.5);
    let s = random_sensors::<3>(&mut rng, 1, 2.0)[0];
    let mut pairs = Vec::new();
    for i in 0..8 {
        for j in (i + 1)..8 {
            pairs.push(Tdoa::new(
                i,
                j,
                Tdoa::predict(&r, i, j, &s) + 0.01 * normal(&mut rng),
            ));
        }
    }
    (r, pairs)
}

fn run(r: &[Point<3>], pairs: &[Tdoa], m: Method) -> Option<Point<3>> {
    locate(
        &Sensors::new(r.to_vec()).unwrap(),
        pairs,
        None,
        &LocateOptions::new(m),
        None,
    )
    .unwrap()
    .position
}

/// Exactly equivariant methods: (method, absolute tolerance in metres on a ~5 m scene).
/// Chan-Ho's Stage 2 squares coordinates, so a rotation changes it at second order in the noise
/// (the test adds half its distance from ML to its tolerance).
const METHODS: [(Method, f64); 5] = [
    (Method::Spherical, 1e-9),
    (Method::Srls, 1e-8),
    (Method::Plane, 1e-9),
    (Method::Ml, 1e-7),
    (Method::ChanHo, 2e-3),
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn translation_and_rotation(seed in 0u64..1_000_000, ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0,
                                angle in 0.0f64..std::f64::consts::TAU, tx in -100.0f64..100.0, ty in -100.0f64..100.0, tz in -100.0f64..100.0) {
        let (r, pairs) = noisy_scene(seed);
        let axis = Vector3::new(ax, ay, az);
        prop_assume!(axis.norm() > 0.1);
        let rot: Matrix3<f64> = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).into_inner();
        let t = Vector3::new(tx, ty, tz);
        let r2: Vec<Point<3>> = r.iter().map(|p| rot * p + t).collect();
        let ml = run(&r, &pairs, Method::Ml);
        for (m, tol) in METHODS {
            let a = run(&r, &pairs, m);
            let b = run(&r2, &pairs, m);
            prop_assert_eq!(a.is_some(), b.is_some(), "{} status changed", m.name());
            if let (Some(a), Some(b)) = (a, b) {
                // Chan-Ho's frame dependence is second order in its own error: allow half of
                // its distance from the (equivariant) ML estimate on top of the absolute part.
                let tol = match (m, ml) {
                    (Method::ChanHo, Some(ml)) => tol + 0.5 * (a - ml).norm(),
                    _ => tol,
                };
                let d = (rot * a + t - b).norm();
                prop_assert!(d < tol, "{}: moved by {:.3e} m (tol {:.0e})", m.name(), d, tol);
            }
        }
    }

    #[test]
    fn swapping_pairs_changes_nothing(seed in 0u64..1_000_000, mask in 0u64..(1u64 << 28)) {
        let (r, pairs) = noisy_scene(seed);
        let swapped: Vec<Tdoa> = pairs.iter().enumerate()
            .map(|(k, t)| if (mask >> (k % 28)) & 1 == 1 { t.swapped() } else { *t })
            .collect();
        for (m, _) in METHODS {
            let a = run(&r, &pairs, m);
            let b = run(&r, &swapped, m);
            prop_assert_eq!(a.is_some(), b.is_some());
            if let (Some(a), Some(b)) = (a, b) {
                prop_assert!((a - b).norm() < 1e-9, "{}: {:.3e}", m.name(), (a - b).norm());
            }
        }
    }

    #[test]
    fn scaling_the_units(seed in 0u64..1_000_000, exp in -3.0f64..3.0) {
        let (r, pairs) = noisy_scene(seed);
        let k = 10f64.powf(exp);
        let r2: Vec<Point<3>> = r.iter().map(|p| p * k).collect();
        let p2: Vec<Tdoa> = pairs.iter().map(|t| Tdoa::new(t.i, t.j, t.z * k)).collect();
        for (m, tol) in METHODS {
            if let (Some(a), Some(b)) = (run(&r, &pairs, m), run(&r2, &p2, m)) {
                let d = (a * k - b).norm() / k;
                prop_assert!(d < tol.max(1e-9), "{}: {:.3e}", m.name(), d);
            }
        }
    }
}
