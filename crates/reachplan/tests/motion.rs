//! ⑦ Motion: TOPP-RA against the Python toppra reference.

use reachplan::motion::spline::{CubicSpline, JointPath};
use reachplan::motion::topp;

use crate::common::shared_or_skip;

fn reference() -> Option<(CubicSpline, [f64; 6], [f64; 6], f64)> {
    let dir = shared_or_skip("motion::reference")?;
    let text = std::fs::read_to_string(dir.join("topp/reference_case.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pts: Vec<[f64; 6]> = v["waypoints_rad"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| {
            let a: Vec<f64> = w.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            std::array::from_fn(|i| a[i])
        })
        .collect();
    let arr = |k: &str| -> [f64; 6] {
        let a: Vec<f64> = v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        std::array::from_fn(|i| a[i])
    };
    let expected = v["toppra_duration_s"]["gridpoints_1000_const_accel"].as_f64().unwrap();
    Some((
        CubicSpline::uniform(&pts).unwrap(),
        arr("velocity_limits_rad_s"),
        arr("acceleration_limits_rad_s2"),
        expected,
    ))
}

#[test]
fn topp_ra_matches_toppra_within_one_percent() {
    let Some((path, vel, acc, expected)) = reference() else { return };
    let p = topp::parameterise(&path, &vel, &acc, 1000).unwrap();
    let d = p.duration();
    assert!((d - expected).abs() / expected < 0.01, "duration {d:.4} s, toppra {expected} s");
    // The limits hold at the grid points.
    for i in 0..p.grid.len() {
        let (_, dq, ddq) = path.eval(p.grid[i]);
        let sd = p.x[i].sqrt();
        let u = if i < p.u.len() { p.u[i] } else { p.u[i - 1] };
        for j in 0..6 {
            assert!((dq[j] * sd).abs() <= vel[j] * (1.0 + 1e-6), "velocity of joint {j} at grid point {i}");
            if i < p.u.len() {
                assert!(
                    (dq[j] * u + ddq[j] * p.x[i]).abs() <= acc[j] * (1.0 + 1e-6),
                    "acceleration of joint {j} at {i}"
                );
            }
        }
    }
}

#[test]
fn sampling_by_time_is_monotone_and_ends_at_rest() {
    let Some((path, vel, acc, _)) = reference() else { return };
    let p = topp::parameterise(&path, &vel, &acc, 500).unwrap();
    let mut last = -1.0;
    for k in 0..=1000 {
        let (s, sd) = p.state_at(p.duration() * k as f64 / 1000.0);
        assert!(s >= last - 1e-12 && sd >= 0.0);
        last = s;
    }
    assert!((last - path.length()).abs() < 1e-9);
    assert_eq!(p.state_at(0.0).1, 0.0);
}
