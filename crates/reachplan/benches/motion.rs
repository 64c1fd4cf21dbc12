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
