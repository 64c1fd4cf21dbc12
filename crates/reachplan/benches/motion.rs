//! ⑦ TOPP-RA per call on the toppra reference case (`../shared/data/topp/reference_case.json`,
//! or seeded random waypoints with the same limits when the shared data is absent).

use reachplan::motion::{spline::JointSpline, topp};
use reachplan::robot::Joints;

fn main() {
    divan::main();
}

fn case() -> (JointSpline, [f64; 6], [f64; 6]) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/topp/reference_case.json");
    let waypoints: Vec<Joints> = match std::fs::read_to_string(&path) {
        Ok(text) => {
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            v["waypoints_rad"]
                .as_array()
                .unwrap()
                .iter()
                .map(|w| Joints::from_fn(6, |i| w[i].as_f64().unwrap()))
                .collect()
        }
        Err(_) => {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            (0..10).map(|_| Joints::from_fn(6, |_| rng.random_range(-1.5..1.5))).collect()
        }
    };
    let spline = JointSpline::uniform(&waypoints).unwrap();
    (spline, [2.0, 2.0, 2.0, 3.0, 3.0, 3.0], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0])
}

#[divan::bench(args = [100, 500, 1000])]
fn toppra(bencher: divan::Bencher, grid: usize) {
    let (path, v, a) = case();
    bencher.bench(|| topp::parameterise(&path, &v, &a, grid).unwrap().duration());
}

/// A drilling stroke as the cycle times it: a 60 mm line of the tool on 13 waypoints (a joint
/// path close to straight, bent a little, as a straight tool line is in joint space), the feed
/// speed held over its last 20 mm, on the default 100 grid points.
#[divan::bench]
fn stroke(bencher: divan::Bencher) {
    let knots: Vec<f64> = (0..=12).map(|k| 0.005 * k as f64).collect();
    let bent =
        |s: f64, j: usize| 0.3 * j as f64 + (1.0 + 0.2 * j as f64) * s + 4.0 * s * s * (j as f64 - 2.5);
    let waypoints: Vec<Joints> = knots.iter().map(|&s| Joints::from_fn(6, |j| bent(s, j))).collect();
    let spline = JointSpline::new(&knots, &waypoints).unwrap();
    let (v, a) = ([2.0, 2.0, 2.0, 3.0, 3.0, 3.0], [5.0, 5.0, 5.0, 8.0, 8.0, 8.0]);
    let zone = [(0.04, 0.06)];
    bencher.bench(|| {
        topp::parameterise_with_speed_in(&spline, &v, &a, 100, Some((0.01, &zone[..]))).unwrap().duration()
    });
}
