//! ① Kinematics: FK and IK per call on seeded random reachable poses.

use reachplan::robot::{self, Iso3, presets};

fn main() {
    divan::main();
}

fn poses(name: &str) -> (robot::Arm, Vec<Iso3>) {
    let arm = presets::arm(name).unwrap();
    let poses = robot::random_reachable_poses(&arm, 1024, 42);
    (arm, poses)
}

#[divan::bench(args = ["vs087", "kr6r900sixx", "irb2400"])]
fn ik_opw(bencher: divan::Bencher, name: &str) {
    let (arm, poses) = poses(name);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        arm.ik(divan::black_box(&poses[i])).len()
    });
}

/// The raw analytic branches (no limit filtering or turn expansion): the crate's own cost.
#[divan::bench]
fn ik_opw_branches_only(bencher: divan::Bencher) {
    let (arm, poses) = poses("vs087");
    let robot::IkBackend::Opw(ik) = &arm.ik else { unreachable!() };
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        ik.branches(divan::black_box(&poses[i])).len()
    });
}

/// The UR closed form through `Arm::ik` (branches verified on the chain, all turns within the
/// UR5e's ±2π: 8 branches × 32 turns per pose).
#[divan::bench]
fn ik_ur_ur5e(bencher: divan::Bencher) {
    let (arm, poses) = poses("ur5e");
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        arm.ik(divan::black_box(&poses[i])).len()
    });
}

/// The UR closed form's distinct branches, verified on the chain, no turns.
#[divan::bench]
fn ik_ur_branches_verified(bencher: divan::Bencher) {
    let (arm, poses) = poses("ur5e");
    let robot::IkBackend::Ur(ik) = &arm.ik else { unreachable!() };
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        ik.branches(&arm.chain, divan::black_box(&poses[i])).len()
    });
}

/// The raw closed form (the reachability database's path): up to 8 branches, no checks.
#[divan::bench]
fn ik_ur_branches_only(bencher: divan::Bencher) {
    let (arm, poses) = poses("ur5e");
    let robot::IkBackend::Ur(ik) = &arm.ik else { unreachable!() };
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % poses.len();
        let p = divan::black_box(&poses[i]);
        let mut n = 0;
        ik.branches_with(&p.matrix(), p.translation, |_| n += 1);
        n
    });
}

#[divan::bench(sample_count = 20)]
fn ik_numeric_ur5e(bencher: divan::Bencher) {
    let (ur, poses) = poses("ur5e");
    let arm = robot::Arm::new(
        "ur5e",
        ur.chain,
        ur.velocity_limits.expect("a preset's"),
        ur.acceleration_limits.expect("a preset's"),
        robot::IkChoice::Numeric,
    )
    .unwrap();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % 64;
        arm.ik(divan::black_box(&poses[i])).len()
    });
}

#[divan::bench]
fn fk_chain(bencher: divan::Bencher) {
    let arm = presets::arm("vs087").unwrap();
    let qs = robot::random_joints(&arm, 1024, 1);
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        arm.fk(divan::black_box(&qs[i]))
    });
}
