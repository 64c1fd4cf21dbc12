//! Time per IK call of the 1-D search (`SearchIk`) against `NumericIk::default()` on the same
//! seeded poses of a Fanuc CRX-10iA chain (FANUC's `crx10ia_urdf_macro.xacro` geometry):
//! `cargo run --release -p reachplan --example search_ik_timing`.

use reachplan::glam::DVec3;
use reachplan::robot::{IkSolver, Iso3, Joint, Joints, NumericIk, SearchIk, SerialChain};
use std::time::Instant;

fn main() {
    let spec: [([f64; 3], [f64; 3], f64); 6] = [
        ([0.0, 0.0, 0.245], [0.0, 0.0, 1.0], 190.0),
        ([0.0; 3], [0.0, 1.0, 0.0], 179.9),
        ([0.0, 0.0, 0.540], [0.0, -1.0, 0.0], 180.0),
        ([0.0; 3], [-1.0, 0.0, 0.0], 190.0),
        ([0.540, 0.0, 0.0], [0.0, -1.0, 0.0], 179.9),
        ([0.0, -0.150, 0.0], [-1.0, 0.0, 0.0], 225.0),
    ];
    let joints = spec
        .iter()
        .enumerate()
        .map(|(i, &(xyz, axis, lim))| Joint {
            name: format!("J{}", i + 1),
            origin: Iso3::from_xyz_rpy(xyz, [0.0; 3]),
            axis: DVec3::from_array(axis),
            limits: [-lim.to_radians(), lim.to_radians()],
            velocity: None,
        })
        .collect();
    let tip = Iso3::from_xyz_rpy([0.160, 0.0, 0.0], [0.0; 3]);
    let chain = SerialChain { joints, tip, root_link: "base_link".into(), tip_link: "flange".into() };
    let search = SearchIk::detect(&chain).expect("the CRX has axes 5 and 6 meeting");
    let numeric = NumericIk::default();
    // Seeded poses (a fixed LCG: no dependency beyond the crate).
    let mut s: u64 = 42;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let poses: Vec<Iso3> =
        (0..200).map(|_| chain.fk(&Joints::from_fn(6, |_| (2.0 * next() - 1.0) * 3.0))).collect();
    for (name, ik) in [("search", &search as &dyn IkSolver), ("numeric", &numeric as &dyn IkSolver)] {
        let start = Instant::now();
        let mut n = 0;
        for p in &poses {
            n += ik.solve(&chain, p).len();
        }
        let us = start.elapsed().as_secs_f64() * 1e6 / poses.len() as f64;
        println!("{name:<8} {us:8.1} µs per solve, {:.2} solutions per pose", n as f64 / poses.len() as f64);
    }
    assert!(!poses.is_empty());
}
