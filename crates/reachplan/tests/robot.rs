//! ① Robot model: FK against pinocchio, OPW detection, IK round trips, numeric IK, 5-D targets.

use proptest::prelude::*;
use reachplan::glam::{DQuat, DVec3};
use reachplan::robot::{IkBackend, Iso3, Joints, Robot, ShapeKind, presets};

use crate::common::{read_numeric_csv, shared_or_skip};

const ROBOTS: [(&str, &str); 4] = [
    ("vs087", "denso_vs087"),
    ("kr6r900sixx", "kuka_kr6r900sixx"),
    ("irb2400", "abb_irb2400"),
    ("ur5e", "ur5e"),
];

fn reference(file: &str) -> Option<Vec<(Joints, Iso3)>> {
    let dir = shared_or_skip(&format!("robot::reference({file})"))?;
    let rows = read_numeric_csv(&dir.join(format!("robots/fk_reference_{file}.csv")));
    Some(
        rows.iter()
            .map(|r| {
                let q: Joints = reachplan::robot::Joints::from_fn(6, |i| r[i]);
                let rot = DQuat::from_xyzw(r[10], r[11], r[12], r[9]);
                (q, Iso3::new(rot, DVec3::new(r[6], r[7], r[8])))
            })
            .collect(),
    )
}

#[test]
fn fk_matches_pinocchio_for_all_four_robots() {
    for (preset, file) in ROBOTS {
        let Some(rows) = reference(file) else { return };
        assert_eq!(rows.len(), 200);
        let arm = presets::arm(preset).unwrap();
        let mut worst = (0.0f64, 0.0f64);
        for (q, pose) in &rows {
            let (dp, dr) = arm.fk(q).distance(pose);
            worst = (worst.0.max(dp), worst.1.max(dr));
        }
        assert!(worst.0 < 1e-9 && worst.1 < 1e-9, "{preset}: FK off by {worst:?}");
    }
}

#[test]
fn opw_is_detected_with_the_documented_lengths() {
    // (preset, a1, a2, b, c1, c2, c3, c4) from ../shared/data/robots/README.md
    let expected = [
        ("vs087", [0.030, -0.020, 0.0, 0.395, 0.445, 0.430, 0.080]),
        ("kr6r900sixx", [0.025, -0.035, 0.0, 0.400, 0.455, 0.420, 0.080]),
        ("irb2400", [0.100, -0.135, 0.0, 0.615, 0.705, 0.755, 0.085]),
    ];
    for (name, lengths) in expected {
        let arm = presets::arm(name).unwrap();
        let IkBackend::Opw(ik) = &arm.ik else { panic!("{name} was not detected as OPW") };
        let p = ik.params();
        let got = [p.a1, p.a2, p.b, p.c1, p.c2, p.c3, p.c4];
        for (g, e) in got.iter().zip(lengths) {
            assert!((g - e).abs() < 1e-9, "{name}: {got:?} vs {lengths:?}");
        }
    }
    let ur = presets::arm("ur5e").unwrap();
    assert_eq!(ur.ik.kind(), "ur", "the UR5e has an offset wrist: not OPW, but the UR closed form");
}

fn contains(sols: &[Joints], q: &Joints, tol: f64) -> bool {
    sols.iter().any(|s| s.iter().zip(q).all(|(a, b)| (a - b).abs() < tol))
}

#[test]
fn ik_round_trip_on_reference_poses() {
    for (preset, file) in ROBOTS {
        let Some(rows) = reference(file) else { return };
        let arm = presets::arm(preset).unwrap();
        let mut found = 0;
        for (q, pose) in &rows {
            let sols = arm.ik(pose);
            for s in &sols {
                assert!(arm.within_limits(s), "{preset}: solution outside limits {s:?}");
                let (dp, dr) = arm.fk(s).distance(pose);
                assert!(
                    dp < 1e-9 && dr < 1e-9,
                    "{preset}: solution {s:?} misses the pose by {dp:.1e} m {dr:.1e} rad"
                );
            }
            if contains(&sols, q, 1e-6) {
                found += 1;
            }
        }
        if arm.ik.kind() != "numeric" {
            assert_eq!(found, rows.len(), "{preset}: the listed joints must be among the IK solutions");
        } else {
            // Numeric IK need not find every branch; it must find most of the listed ones.
            assert!(
                found * 100 >= rows.len() * 60,
                "{preset}: only {found}/{} listed solutions found",
                rows.len()
            );
        }
    }
}

fn opw_round_trip(arm: &reachplan::robot::Arm, q: &Joints) -> Result<(), TestCaseError> {
    let pose = arm.fk(q);
    let sols = arm.ik(&pose);
    prop_assert!(contains(&sols, q, 1e-7), "{}: {q:?} not among {} solutions", arm.name, sols.len());
    for s in &sols {
        prop_assert!(arm.within_limits(s));
        let (dp, dr) = arm.fk(s).distance(&pose);
        prop_assert!(dp < 1e-9 && dr < 1e-9, "{}: {s:?} off by {dp:.1e} m / {dr:.1e} rad", arm.name);
    }
    Ok(())
}

fn joints_within(arm: &reachplan::robot::Arm) -> impl Strategy<Value = Joints> {
    let l = arm.limits();
    // Stay 1e-6 rad inside the limits: a turn variant exactly at a limit is a rounding question.
    let r = |i: usize| (l[i][0] + 1e-6)..(l[i][1] - 1e-6);
    (r(0), r(1), r(2), r(3), r(4), r(5)).prop_map(|(a, b, c, d, e, f)| Joints::from([a, b, c, d, e, f]))
}

proptest! {
    // Random seeds again (#15): the wrist singularity (q5 = 0, q2 = q4 = 0) that was answered
    // 3.1e-9 m off is now polished on the chain (`ik::opw_wrist_singularity_is_exact_after_polishing`).
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn vs087_ik_returns_every_joint_vector(q in joints_within(&presets::arm("vs087").unwrap())) {
        opw_round_trip(&presets::arm("vs087").unwrap(), &q)?;
    }
    #[test]
    fn kr6_ik_returns_every_joint_vector(q in joints_within(&presets::arm("kr6r900sixx").unwrap())) {
        opw_round_trip(&presets::arm("kr6r900sixx").unwrap(), &q)?;
    }
    #[test]
    fn irb2400_ik_returns_every_joint_vector(q in joints_within(&presets::arm("irb2400").unwrap())) {
        opw_round_trip(&presets::arm("irb2400").unwrap(), &q)?;
    }
    #[test]
    fn paper_robot_ik_returns_every_joint_vector(q in joints_within(&presets::preset("vs087-ridgeback-drill").unwrap().arm)) {
        opw_round_trip(&presets::preset("vs087-ridgeback-drill").unwrap().arm, &q)?;
    }
}

#[test]
fn wide_joints_get_their_other_turns() {
    // VS-087: J4 ±270°, J6 ±360°. q4 = 10° also exists as 10° − 360° = −350°? No: −350° < −270°.
    // q4 = 100° has the twin −260°; q6 = 30° has −330°.
    let arm = presets::arm("vs087").unwrap();
    let q = [0.3, 0.2, 0.9, 100f64.to_radians(), 0.7, 30f64.to_radians()];
    let sols = arm.ik(&arm.fk(&reachplan::robot::Joints::from(q)));
    let tau = std::f64::consts::TAU;
    for twin in [
        [q[0], q[1], q[2], q[3] - tau, q[4], q[5]],
        [q[0], q[1], q[2], q[3], q[4], q[5] - tau],
        [q[0], q[1], q[2], q[3] - tau, q[4], q[5] - tau],
    ] {
        assert!(
            contains(&sols, &reachplan::robot::Joints::from(twin), 1e-7),
            "missing turn variant {twin:?}"
        );
    }
    let q4_small = [0.3, 0.2, 0.9, 10f64.to_radians(), 0.7, 30f64.to_radians()];
    let sols = arm.ik(&arm.fk(&reachplan::robot::Joints::from(q4_small)));
    assert!(
        !sols.iter().any(|s| (s[3] - (10f64.to_radians() - tau)).abs() < 1e-6),
        "−350° is outside J4's range"
    );
}

#[test]
fn numeric_ik_solves_95_percent_of_random_ur5e_poses() {
    let ur = presets::arm("ur5e").unwrap();
    let arm = reachplan::robot::Arm::new(
        "ur5e-numeric",
        ur.chain,
        ur.velocity_limits.unwrap(),
        ur.acceleration_limits.unwrap(),
        reachplan::robot::IkChoice::Numeric,
    )
    .unwrap();
    let poses = reachplan::robot::random_reachable_poses(&arm, 300, 2026);
    let mut solved = 0;
    for pose in &poses {
        let sols = arm.ik(pose);
        assert!(sols.iter().all(|s| {
            let (dp, dr) = arm.fk(s).distance(pose);
            dp < 1e-9 && dr < 1e-9 && arm.within_limits(s)
        }));
        if !sols.is_empty() {
            solved += 1;
        }
    }
    assert!(solved * 100 >= poses.len() * 95, "numeric IK solved {solved}/{}", poses.len());
}

#[test]
fn numeric_ik_agrees_with_opw_on_the_vs087() {
    // The same trait, two back-ends: every numeric solution must be one of the analytic ones.
    let arm = presets::arm("vs087").unwrap();
    let numeric = reachplan::robot::Arm::new(
        "vs087-numeric",
        arm.chain.clone(),
        arm.velocity_limits.unwrap(),
        arm.acceleration_limits.unwrap(),
        reachplan::robot::IkChoice::Numeric,
    )
    .unwrap();
    for pose in reachplan::robot::random_reachable_poses(&arm, 40, 5) {
        let exact = arm.ik(&pose);
        let approx = numeric.ik(&pose);
        assert!(!approx.is_empty());
        for s in &approx {
            assert!(contains(&exact, s, 1e-6), "numeric solution {s:?} is not an analytic one");
        }
    }
}

#[test]
fn five_d_targets_reach_point_and_direction_for_every_roll() {
    let robot: Robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let base = reachplan::robot::BasePose::new(-0.7, 0.1, 0.2);
    let frame = robot.arm_base(&base);
    let point = frame.transform_point(DVec3::new(0.62, 0.05, 0.55));
    let dir = frame.transform_vector(DVec3::new(0.6, 0.1, -0.79)).normalize();
    let configs = robot.ik_target(&base, point, dir, crate::common::ROLL_30);
    assert!(configs.len() > 12, "only {} configurations", configs.len());
    let rolls: std::collections::BTreeSet<i64> =
        configs.iter().map(|c| (c.roll.to_degrees().round()) as i64).collect();
    assert!(rolls.len() >= 6, "rolls sampled: {rolls:?}");
    for c in &configs {
        let tool = robot.tool_pose(&base, &c.joints);
        assert!((tool.translation - point).length() < 1e-9);
        assert!(tool.z_axis().angle_between(dir) < 1e-8);
        assert!(robot.arm.within_limits(&c.joints));
    }
    // Out of reach: no configuration, and no error.
    let far = frame.transform_point(DVec3::new(3.0, 0.0, 0.5));
    assert!(robot.ik_target(&base, far, dir, crate::common::ROLL_30).is_empty());
}

#[test]
fn paper_robot_limits_are_95_percent_of_the_hardware() {
    let hw = presets::arm("vs087").unwrap().limits();
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    for (a, b) in robot.arm.limits().iter().zip(hw) {
        assert!((a[0] - 0.95 * b[0]).abs() < 1e-12 && (a[1] - 0.95 * b[1]).abs() < 1e-12);
    }
    assert!((robot.arm.limits()[0][1].to_degrees() - 161.5).abs() < 1e-3);
    assert!(robot.arm.within_limits(&robot.home.arm));
}

fn example_file() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/robot.toml")
}

#[test]
fn the_annotated_robot_file_builds_the_papers_robot() {
    let from_file = reachplan::robot::description::load(&example_file()).unwrap();
    let preset = presets::preset("vs087-ridgeback-drill").unwrap();
    assert_eq!(from_file.arm.ik.kind(), "opw");
    for (a, b) in from_file.arm.limits().iter().zip(preset.arm.limits()) {
        assert!((a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4, "{a:?} vs {b:?}");
    }
    for (a, b) in
        from_file.arm.acceleration_limits.unwrap().iter().zip(preset.arm.acceleration_limits.unwrap())
    {
        assert!((a - b).abs() < 1e-3);
    }
    let base = reachplan::robot::BasePose::new(0.3, -0.2, 0.4);
    for q in reachplan::robot::random_joints(&preset.arm, 100, 11) {
        let (dp, dr) = from_file.tool_pose(&base, &q).distance(&preset.tool_pose(&base, &q));
        assert!(dp < 1e-12 && dr < 1e-12);
    }
    assert_eq!(from_file.home.arm, preset.home.arm);
    assert_eq!(from_file.base, preset.base);
}

fn robot_file_error(edit: impl Fn(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(example_file()).unwrap());
    let dir = example_file().parent().unwrap().to_path_buf();
    match reachplan::robot::description::RobotFile::parse(&text, "r.toml")
        .and_then(|f| f.build("r.toml", &dir))
    {
        Ok(_) => panic!("accepted a bad robot file"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_robot_files_are_refused_with_the_field() {
    let e = robot_file_error(|t| t.replace("[-100, 135]", "[135, -100]"));
    assert!(e.contains("joint 2") && e.contains("lower must not exceed upper"), "{e}");
    let e = robot_file_error(|t| t.replace("a2 = -0.020", "a2 = -0.020\nd7 = 1"));
    assert!(e.starts_with("r.toml:") && e.contains("d7"), "{e}");
    let e = robot_file_error(|t| t.replace("limit_scale = 0.95", "limit_scale = 1.5"));
    assert!(e.contains("arm.limit_scale"), "{e}");
    let e = robot_file_error(|t| t.replace("footprint_x_m = [-0.48, 0.48]", "footprint_x_m = [0.48, -0.48]"));
    assert!(e.contains("base.footprint_x_m"), "{e}");
    let e = robot_file_error(|t| {
        t.replace("arm_deg = [0, -20, 130, 0, 70, -45]", "arm_deg = [0, -20, 170, 0, 70, -45]")
    });
    assert!(e.contains("home.arm_deg"), "{e}");
    let e = robot_file_error(|t| t.replace("ik = \"opw\"", "preset = \"vs087\"\nik = \"opw\""));
    assert!(e.contains("exactly one of"), "{e}");
    let e =
        robot_file_error(|t| t.replace("ik = \"opw\"", "preset = \"nope\"").replace("[arm.opw]", "[unused]"));
    assert!(e.contains("unknown field") || e.contains("unknown"), "{e}");
}

#[test]
fn a_non_opw_urdf_claimed_as_opw_is_refused() {
    let Some(dir) = shared_or_skip("robot::a_non_opw_urdf_claimed_as_opw_is_refused") else { return };
    let text = format!(
        "name = \"ur\"\n[arm]\nurdf = \"{}\"\nik = \"opw\"\nacceleration_limits_deg_s2 = [300, 300, 300, 300, 300, 300]\n",
        dir.join("robots/ur5e.urdf").display()
    );
    let f = reachplan::robot::description::RobotFile::parse(&text, "ur.toml").unwrap();
    let e = f.build("ur.toml", std::path::Path::new(".")).unwrap_err().to_string();
    assert!(e.contains("not an OPW arm") && e.contains("joint 4 is not perpendicular to joint 3"), "{e}");
    // Without the claim, the same file gets the UR closed form.
    let f = reachplan::robot::description::RobotFile::parse(&text.replace("ik = \"opw\"", ""), "ur.toml")
        .unwrap();
    assert_eq!(f.build("ur.toml", std::path::Path::new(".")).unwrap().arm.ik.kind(), "ur");
}

/// The lean closed form (every OPW IK answer comes from it) against the crate's solver: the same
/// solutions at random poses; at the wrist singularity and beside it, where the crate picks its
/// own split of q4 + q6 (and beside it adds one), every arm branch of the crate's.
#[test]
fn lean_opw_branches_agree_with_the_full_solver() {
    use reachplan::robot::{turn_within, wrap_angle};
    // Each joint within `tol` rad (a whole turn apart counts as the same).
    let close =
        |a: &Joints, b: &Joints, tol: f64| a.iter().zip(b.iter()).all(|(x, y)| wrap_angle(x - y).abs() < tol);
    let within = |a: &[Joints], b: &[Joints], tol: f64| a.iter().all(|q| b.iter().any(|p| close(q, p, tol)));
    for name in ["vs087", "kr6r900sixx", "irb2400"] {
        let arm = presets::arm(name).unwrap();
        let IkBackend::Opw(ik) = &arm.ik else { unreachable!() };
        let limits = arm.limits();
        let in_limits = |q: &Joints| q.iter().zip(&limits).all(|(v, l)| turn_within(*v, *l));
        // The crate's own solver, within the limits, wrapped and deduplicated.
        let crate_solutions = |pose: &Iso3| {
            let mut v: Vec<Joints> =
                ik.branches(pose).into_iter().filter(|q| in_limits(q)).map(|q| q.map(wrap_angle)).collect();
            reachplan::robot::dedup_solutions(&mut v);
            v
        };
        let mut same_count = 0;
        let poses = reachplan::robot::random_reachable_poses(&arm, 2000, 77);
        for pose in &poses {
            let flange = *pose * ik.post().inverse();
            let wrist = flange.translation - ik.params().c4 * flange.z_axis();
            let mut lean = Vec::new();
            ik.lean_branches(&flange.matrix(), wrist, |q| {
                if in_limits(&q) {
                    lean.push(q.map(wrap_angle));
                }
            });
            for q in &lean {
                let (dp, dr) = arm.fk(q).distance(pose);
                assert!(dp < 1e-9 && dr < 1e-9, "{name}: lean branch {q:?} off by {dp:.1e} / {dr:.1e}");
            }
            reachplan::robot::dedup_solutions(&mut lean);
            let full = crate_solutions(pose);
            if full.len() == lean.len() && within(&full, &lean, 1e-9) && within(&lean, &full, 1e-9) {
                same_count += 1;
            }
        }
        assert_eq!(same_count, poses.len(), "{name}: the same solutions on {same_count}/{}", poses.len());
        for (k, mut q) in reachplan::robot::random_joints(&arm, 200, 78).into_iter().enumerate() {
            q[4] = [0.0, 1e-9, -1e-6, 1e-4][k % 4];
            let pose = arm.fk(&q);
            let answers = arm.ik(&pose);
            assert!(!answers.is_empty(), "{name}: no answer at {q:?}");
            for a in &answers {
                let (dp, dr) = arm.fk(a).distance(&pose);
                assert!(dp < 1e-9 && dr < 1e-9, "{name}: {a:?} off by {dp:.1e} / {dr:.1e} at {q:?}");
            }
            let mut ours: Vec<Joints> = answers.iter().map(|q| q.map(wrap_angle)).collect();
            reachplan::robot::dedup_solutions(&mut ours);
            let theirs = crate_solutions(&pose);
            if q[4].abs() >= 1e-4 {
                assert!(within(&ours, &theirs, 1e-6) && within(&theirs, &ours, 1e-6), "{name}: at {q:?}");
                continue;
            }
            let same_arm = |a: &Joints, b: &Joints| (0..3).all(|j| wrap_angle(a[j] - b[j]).abs() < 1e-6);
            for c in &theirs {
                let found = if c[4].abs() > 1e-3 {
                    ours.iter().any(|o| close(o, c, 1e-6))
                } else {
                    ours.iter().any(|o| same_arm(o, c))
                };
                assert!(found, "{name}: the crate's {c:?} is not among {ours:?}");
            }
        }
    }
}

/// `to_urdf` writes a chain that reads back with the same kinematics, also when the chain's own
/// links are named like the written ones (an ABB URDF read up to `link_6`).
#[test]
fn written_urdf_reads_back_whatever_the_link_names() {
    use reachplan::robot::SerialChain;
    let abb = include_str!("../data/robots/abb_irb2400.urdf");
    let kuka = include_str!("../data/robots/kuka_kr6r900sixx.urdf");
    for (text, tip) in [(abb, "tool0"), (abb, "link_6"), (kuka, "flange"), (kuka, "link_6")] {
        let c = SerialChain::from_urdf_str(text, "arm.urdf", Some(tip)).unwrap();
        let back =
            SerialChain::from_urdf_str(&c.to_urdf("arm", Some(&[1.0; 6].into())), "back.urdf", Some(tip))
                .unwrap_or_else(|e| panic!("tip {tip}: {e}"));
        assert_eq!((back.root_link.as_str(), back.tip_link.as_str()), (c.root_link.as_str(), tip));
        assert_eq!(back.limits(), c.limits());
        for q in [[0.0; 6], [0.3, -0.5, 0.7, 1.1, -0.9, 2.0]] {
            let (a, b) =
                (c.fk(&reachplan::robot::Joints::from(q)), back.fk(&reachplan::robot::Joints::from(q)));
            assert!((a.translation - b.translation).length() < 1e-9, "tip {tip}: {q:?}");
        }
    }
}

/// A user's IK back-end, plugged into an arm: it keeps only the configurations with joint 1 ≥ 0
/// and counts its calls.
#[derive(Debug)]
struct HalfPlaneIk {
    inner: reachplan::robot::IkBackend,
    calls: std::sync::atomic::AtomicUsize,
}

impl reachplan::robot::IkSolver for HalfPlaneIk {
    fn solve(&self, chain: &reachplan::robot::SerialChain, tip: &Iso3) -> Vec<Joints> {
        self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.solve(chain, tip).into_iter().filter(|q| q[0] >= 0.0).collect()
    }

    fn name(&self) -> &str {
        "half-plane"
    }
}

#[test]
fn a_users_ik_back_end_is_the_one_every_query_uses() {
    use reachplan::robot::IkSolver;
    let mut robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let opw = robot.arm.ik.clone();
    let solver = std::sync::Arc::new(HalfPlaneIk { inner: opw.clone(), calls: Default::default() });
    robot.arm.ik = IkBackend::Custom(solver.clone());
    assert_eq!(robot.arm.ik.kind(), "half-plane");
    let base = robot.home.base;
    let mut some_negative = false;
    for (k, tip) in reachplan::robot::random_reachable_poses(&robot.arm, 200, 7).iter().enumerate() {
        let all = opw.solve(&robot.arm.chain, tip);
        let mine = robot.arm.ik(tip);
        assert_eq!(mine, all.iter().copied().filter(|q| q[0] >= 0.0).collect::<Vec<_>>(), "pose {k}");
        some_negative |= mine.len() < all.len();
    }
    assert!(some_negative, "the filter never mattered: the test would not see the back-end");
    assert_eq!(solver.calls.load(std::sync::atomic::Ordering::Relaxed), 200);
    // The 5-D queries go through it too.
    let p = robot.arm_base(&base).transform_point(reachplan::glam::DVec3::new(0.6, 0.0, 0.5));
    let d = reachplan::glam::DVec3::new(0.5, 0.0, -0.866).normalize();
    let configs = robot.ik_target(&base, p, d, crate::common::ROLL_30);
    assert!(configs.iter().all(|c| c.joints[0] >= 0.0));
    assert!(solver.calls.load(std::sync::atomic::Ordering::Relaxed) >= 212);
    // `Arm::with_ik` is the same plug.
    let arm = presets::preset("vs087-ridgeback-drill")
        .unwrap()
        .arm
        .with_ik(HalfPlaneIk { inner: opw, calls: Default::default() });
    assert_eq!(arm.ik.kind(), "half-plane");
}

#[test]
fn presets_keep_their_collision_geometry() {
    let radii = [
        ("vs087", [0.08, 0.07, 0.06, 0.05, 0.045, 0.04]),
        ("kr6r900sixx", [0.09, 0.08, 0.065, 0.05, 0.045, 0.035]),
        ("irb2400", [0.20, 0.15, 0.10, 0.08, 0.06, 0.05]),
        ("ur5e", [0.075, 0.075, 0.06, 0.05, 0.045, 0.045]),
        ("vs087-ridgeback-drill", [0.08, 0.07, 0.06, 0.05, 0.045, 0.04]),
    ];
    for (name, r) in radii {
        let robot = presets::preset(name).unwrap();
        assert_eq!(robot.geometry.link_radii_m, r, "{name}");
        robot.geometry.validate().unwrap();
        if name != "vs087-ridgeback-drill" {
            assert!(robot.geometry.tool.is_empty(), "{name}");
        }
    }
    // The paper's drill: bracket, housing, bit, built from the tool offset.
    let drill = presets::preset("vs087-ridgeback-drill").unwrap();
    let tool = &drill.geometry.tool;
    let names: Vec<&str> = tool.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["drill bracket", "drill housing", "drill bit"]);
    let (bracket, bit) = (tool[0].capsule().unwrap(), tool[2].capsule().unwrap());
    assert_eq!((bracket.2, bit.2), (0.02, 0.005));
    let tip = drill.tool.translation;
    assert_eq!(bit.1, tip);
    assert!((bit.0 - (tip - 0.05 * DVec3::Z)).length() < 1e-15);
    assert_eq!(bracket.0, DVec3::new(0.0, 0.0, 0.02));
    assert_eq!(bracket.1, DVec3::new(tip.x, tip.y, 0.02));
    // The housing is a flat-nosed cylinder from 0.25 m to 0.05 m behind the tip.
    assert_eq!(tool[1].kind, ShapeKind::Cylinder { radius_m: 0.04, half_length_m: 0.10 });
    assert!((tool[1].pose.translation - (tip - 0.15 * DVec3::Z)).length() < 1e-15);
    assert!((tool[1].pose.rotation * DVec3::Z - DVec3::Z).length() < 1e-15);
}

/// A fixed VS-087 (preset arm) with `geometry` appended to its description.
fn vs087_file(geometry: &str) -> reachplan::Result<Robot> {
    let text = format!("name = \"g\"\n[arm]\npreset = \"vs087\"\n[tool]\nxyz = [0.0, 0.0, 0.1]\n{geometry}");
    reachplan::robot::description::RobotFile::parse(&text, "g.toml")?
        .build("g.toml", std::path::Path::new("."))
}

#[test]
fn a_robot_file_without_geometry_takes_the_preset_arms_radii_or_the_derived_default() {
    let r = vs087_file("").unwrap();
    assert_eq!(r.geometry.link_radii_m, presets::VS087_LINK_RADII_M);
    assert_eq!(r.geometry.tool.len(), 1);
    assert_eq!(r.geometry.tool[0].capsule(), Some((DVec3::ZERO, DVec3::new(0.0, 0.0, 0.1), 0.02)));
    assert_eq!(r.geometry.tool, reachplan::robot::RobotGeometry::derived_tool(&r.tool));
    // The annotated file's OPW arm names no preset: the derived default, whatever its name.
    let from_file = reachplan::robot::description::load(&example_file()).unwrap();
    assert_eq!(from_file.geometry, reachplan::robot::RobotGeometry::derived(&from_file.arm, &from_file.tool));
    // Its commented-out section is the paper's geometry.
    let text = std::fs::read_to_string(example_file()).unwrap();
    let (head, section) = text.split_at(text.find("# [geometry]").unwrap());
    let uncommented = format!("{head}{}", section.replace("\n# ", "\n").trim_start_matches("# "));
    let f = reachplan::robot::description::RobotFile::parse(&uncommented, "r.toml").unwrap();
    let with = f.build("r.toml", example_file().parent().unwrap()).unwrap();
    let paper = presets::preset("vs087-ridgeback-drill").unwrap().geometry;
    assert_eq!(with.geometry.link_radii_m, paper.link_radii_m);
    assert_eq!(with.geometry.tool.len(), 3);
    for (a, b) in with.geometry.tool.iter().zip(&paper.tool) {
        assert_eq!(a.name, b.name);
        match (a.capsule(), b.capsule()) {
            (Some((a0, a1, ar)), Some((b0, b1, br))) => {
                assert_eq!(ar, br);
                assert!((a0 - b0).length() < 1e-12 && (a1 - b1).length() < 1e-12, "{a:?} vs {b:?}");
            }
            _ => {
                assert_eq!(a.kind, b.kind);
                assert!((a.pose.translation - b.pose.translation).length() < 1e-12, "{a:?} vs {b:?}");
                assert!(a.pose.rotation.angle_between(b.pose.rotation) < 1e-12, "{a:?} vs {b:?}");
            }
        }
    }
}

fn geometry_section(radius: f64) -> String {
    format!(
        "[geometry]\nlink_radii_m = [{radius}, {radius}, {radius}, {radius}, {radius}, {radius}]\n\
         [[geometry.tool]]\nname = \"probe\"\na = [0.0, 0.0, 0.0]\nb = [0.0, 0.0, 0.1]\nradius_m = 0.01\n"
    )
}

#[test]
fn a_robot_file_geometry_section_is_what_the_collision_model_uses() {
    use reachplan::motion::collision::{Body, CollisionModel, CollisionParams};
    use reachplan::task::{BoxObstacle, FloorRegion, Scene};
    let thin = vs087_file(&geometry_section(0.05)).unwrap();
    let thick = vs087_file(&geometry_section(0.25)).unwrap();
    assert_eq!(thin.geometry.link_radii_m, [0.05; 6]);
    assert_eq!(thick.geometry.link_radii_m, [0.25; 6]);
    assert_eq!(thin.geometry.tool.len(), 1);
    assert_eq!(
        (thin.geometry.tool[0].name.as_str(), thin.geometry.tool[0].capsule()),
        ("probe", Some((DVec3::ZERO, DVec3::new(0.0, 0.0, 0.1), 0.01)))
    );
    // A small box 0.18 m beside the upper arm's axis at the zero configuration.
    let q = [0.0; 6];
    let frames = thin.arm.link_frames(&reachplan::robot::Joints::from(q));
    let (f1, f2) = (frames[1].translation, frames[2].translation);
    let side = (f2 - f1).cross(DVec3::X).normalize();
    let centre = 0.5 * (f1 + f2) + 0.2 * side;
    let scene = Scene {
        floor: FloorRegion { x_m: [-1.0, 1.0], y_m: [-1.0, 1.0], grid_m: 0.1 },
        obstacles: vec![BoxObstacle {
            name: "post".into(),
            min: centre - DVec3::splat(0.02),
            max: centre + DVec3::splat(0.02),
            yaw: 0.0,
        }],
        keep_out: Vec::new(),
        workpiece: None,
        base_home: None,
        arm_home: None,
    };
    let base = reachplan::robot::BasePose::default();
    let free = CollisionModel::new(&thin, &scene, CollisionParams::default()).unwrap();
    assert_eq!(free.geometry(), &thin.geometry);
    assert_eq!(free.collides(&base, &reachplan::robot::Joints::from(q)), None);
    assert_eq!(free.name(Body::Tool(0)), "probe");
    let hit = CollisionModel::new(&thick, &scene, CollisionParams::default()).unwrap();
    let c = hit.collides(&base, &reachplan::robot::Joints::from(q)).expect("0.25 m links reach the post");
    assert_eq!((c.a, c.b), (Body::Link(2), Body::Obstacle(0)), "{}", hit.describe(&c));
}

#[test]
fn bad_robot_file_geometry_is_refused_with_the_field() {
    let err = |geometry: &str| vs087_file(geometry).unwrap_err().to_string();
    let capsule =
        |a: &str, b: &str, r: &str| format!("[[geometry.tool]]\na = {a}\nb = {b}\nradius_m = {r}\n");
    let e = err("[geometry]\nlink_radii_m = [0.08, 0.07, -0.06, 0.05, 0.045, 0.04]\n");
    assert!(e.starts_with("g.toml") && e.contains("geometry.link_radii_m") && e.contains("link 3"), "{e}");
    let e = err("[geometry]\nlink_radii_m = [0.08, 0.07, 0.06, 0.05, 0.045, nan]\n");
    assert!(e.contains("geometry.link_radii_m") && e.contains("link 6"), "{e}");
    let e = err(&capsule("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.1]", "0.0"));
    assert!(e.starts_with("g.toml") && e.contains("geometry.tool[0].radius_m"), "{e}");
    let e = err(&format!(
        "{}{}",
        capsule("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.1]", "0.01"),
        capsule("[0.0, 0.0, 0.0]", "[0.0, inf, 0.1]", "0.01")
    ));
    assert!(e.contains("geometry.tool[1].b") && e.contains("tool 2"), "{e}");
    let e = err(&capsule("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.1]", "0.01").repeat(11));
    assert!(e.contains("geometry.tool") && e.contains("at most 10"), "{e}");
    let e = err("[geometry]\nlink_radius_m = 0.1\n");
    assert!(e.starts_with("g.toml") && e.contains("link_radius_m"), "{e}");
    let e = err("[[geometry.tool]]\na = [0.0, 0.0, 0.0]\nb = [0.0, 0.0, 0.1]\nradius = 0.01\n");
    assert!(e.contains("radius"), "{e}");
    // An empty tool list is no tool capsule; ten are allowed.
    assert!(vs087_file("[geometry]\ntool = []\n").unwrap().geometry.tool.is_empty());
    let ten = vs087_file(&capsule("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.1]", "0.01").repeat(10)).unwrap();
    assert_eq!(ten.geometry.tool.len(), 10);
    assert_eq!(ten.geometry.link_radii_m, presets::VS087_LINK_RADII_M);
}

/// The home's precedence: given (flag, run configuration) first; the scene's base over the
/// robot's, the robot's own arm over the scene's (which a robot with a derived home takes, or
/// skips where it does not fit); an arm home outside the limits is named by where it came from.
mod home {
    use reachplan::plan::config::resolve_home;
    use reachplan::robot::home::derived_arm_home;
    use reachplan::robot::{BasePose, HomeOverride, HomeSource, HomeSources, Robot, presets};

    /// A folded home: within the limits and within ±180°, free of the robot itself, its base,
    /// the floor and the scene (checked at the margins of the plan's defaults), and more
    /// compact than the arm at zero (its farthest shape nearer the base centre).
    fn assert_folded(r: &Robot, scene: &reachplan::task::Scene) {
        use reachplan::motion::collision::{CollisionModel, CollisionParams};
        let q = r.home.arm;
        assert!(
            r.arm.first_outside_limits(&q).is_none() && q.iter().all(|v| v.abs() <= std::f64::consts::PI)
        );
        let model = CollisionModel::new(r, scene, CollisionParams::default()).unwrap();
        assert_eq!(model.collides(&r.home.base, &q), None, "{q:?}");
        let zero = model.horizontal_reach_m(&reachplan::robot::Joints::zeros(q.len()));
        let slack = reachplan::motion::collision::FOLD_SLACK_M;
        assert!(model.horizontal_reach_m(&q) <= zero + slack, "{} > {zero}", model.horizontal_reach_m(&q));
    }

    /// The preset with no arm home of its own (as a robot file without `[home]` makes it).
    fn without_own_arm_home(robot: &Robot) -> Robot {
        let mut r = robot.clone();
        (r.home.arm, r.home_source.arm) = derived_arm_home(&r.arm);
        r
    }
    use reachplan::task::scenarios::wing_scene;

    #[test]
    fn a_flag_is_over_the_scene_which_is_over_the_robot_for_the_base_the_robot_over_the_scene_for_the_arm() {
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let mut scene = wing_scene();
        (scene.base_home, scene.arm_home) = (None, None);
        let none = HomeOverride::default();
        // Neither the scene nor a flag: the robot's own.
        let r = resolve_home(robot.clone(), &scene, "s.json", &none).unwrap();
        assert_eq!((r.home, r.home_source), (robot.home, HomeSources::default()));
        // The scene's base only: the arm stays the robot's.
        let scene_base = BasePose::new(0.5, -1.8, 0.3);
        scene.base_home = Some(scene_base);
        let r = resolve_home(robot.clone(), &scene, "s.json", &none).unwrap();
        assert_eq!((r.home.base, r.home.arm), (scene_base, robot.home.arm));
        assert_eq!(r.home_source.base, HomeSource::scene("s.json", "base_home"));
        assert_eq!(r.home_source.arm, HomeSource::Robot);
        // Both of the scene's; a flag's base over the scene's; the robot's own arm over the
        // scene's, which only a robot without one takes.
        let scene_arm = reachplan::robot::Joints::from([0.1, -0.3, 2.2, 0.0, 1.2, -0.8]);
        scene.arm_home = Some(scene_arm);
        let flag_base = BasePose::new(1.0, -2.5, -0.5);
        let given = HomeOverride { base: Some((flag_base, HomeSource::flag("--home-base"))), arm: None };
        let r = resolve_home(robot.clone(), &scene, "s.json", &given).unwrap();
        assert_eq!((r.home.base, r.home.arm), (flag_base, robot.home.arm));
        assert_eq!(r.home_source.arm, HomeSource::Robot);
        let r = resolve_home(without_own_arm_home(&robot), &scene, "s.json", &given).unwrap();
        assert_eq!((r.home.base, r.home.arm), (flag_base, scene_arm));
        assert_eq!(r.home_source.base, HomeSource::flag("--home-base"));
        assert_eq!(r.home_source.arm, HomeSource::scene("s.json", "arm_home_deg"));
        // The summary's wording.
        assert_eq!(r.home_source.arm.to_string(), "scene `s.json` (`arm_home_deg`)");
        assert_eq!(r.home_source.base.to_string(), "`--home-base`");
    }

    #[test]
    fn an_arm_home_outside_the_limits_is_named_by_its_source() {
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let mut scene = wing_scene();
        // Joint 3 at 170°: its limit is 0.95 · 153° ≈ 145.4°.
        let bad = [0.0, -20.0, 170.0, 0.0, 70.0, -45.0].map(f64::to_radians);
        scene.arm_home = Some(reachplan::robot::Joints::from(bad));
        // The robot's own home is not the scene's to replace; a robot without one skips the
        // scene's (it does not fit), the derived home saying why, folded compact and free.
        let r = resolve_home(robot.clone(), &scene, "s.json", &HomeOverride::default()).unwrap();
        assert_eq!((r.home.arm, r.home_source.arm), (robot.home.arm, HomeSource::Robot));
        let r =
            resolve_home(without_own_arm_home(&robot), &scene, "s.json", &HomeOverride::default()).unwrap();
        let why = r.home_source.arm.to_string();
        assert!(
            why.starts_with("derived: no home given: ")
                && why.ends_with("scene `s.json` (`arm_home_deg`) skipped: puts joint `joint_3` at 170.000°, outside its limits"),
            "{why}"
        );
        assert_folded(&r, &scene);
        // Under a low ceiling over the home base the upright zero collides: the fold is another
        // configuration, free and compact, the same every time.
        let mut low = scene.clone();
        let home = r.home.base;
        low.obstacles.push(reachplan::task::BoxObstacle {
            name: "ceiling".into(),
            min: reachplan::glam::DVec3::new(home.x - 1.5, home.y - 1.5, 1.0),
            max: reachplan::glam::DVec3::new(home.x + 1.5, home.y + 1.5, 1.2),
            yaw: 0.0,
        });
        let r = resolve_home(without_own_arm_home(&robot), &low, "s.json", &HomeOverride::default()).unwrap();
        assert_ne!(r.home.arm, reachplan::robot::Joints::zeros(6));
        assert!(
            r.home_source.arm.to_string().starts_with(
                "derived: no home given: the most compact collision-free of 2000 seeded configurations"
            ),
            "{}",
            r.home_source.arm
        );
        assert_folded(&r, &low);
        let again =
            resolve_home(without_own_arm_home(&robot), &low, "s.json", &HomeOverride::default()).unwrap();
        assert_eq!(again.home.arm, r.home.arm);
        // The wrist folded into the drill: skipped, naming the pair.
        let folded = [0.0, 0.0, 140.0, 0.0, -100.0, 0.0].map(f64::to_radians);
        scene.arm_home = Some(reachplan::robot::Joints::from(folded));
        let r =
            resolve_home(without_own_arm_home(&robot), &scene, "s.json", &HomeOverride::default()).unwrap();
        let why = r.home_source.arm.to_string();
        assert!(
            why.ends_with("skipped: the arm touches itself or its base there (wrist ↔ drill housing)"),
            "{why}"
        );
        // The arm stretched out sideways (free, but standing out of the base): skipped for the
        // fold, naming how far it reaches; the scene's own home (within the footprint) is kept.
        let out = [90.0, 90.0, 90.0, 0.0, 0.0, 0.0].map(f64::to_radians);
        let stretched = reachplan::robot::Joints::from(out);
        let model = reachplan::motion::collision::CollisionModel::new(
            &robot,
            &scene,
            reachplan::motion::collision::CollisionParams::default(),
        )
        .unwrap();
        assert!(model.collides(&robot.home.base, &stretched).is_none());
        scene.arm_home = Some(stretched);
        let r =
            resolve_home(without_own_arm_home(&robot), &scene, "s.json", &HomeOverride::default()).unwrap();
        let why = r.home_source.arm.to_string();
        assert!(why.contains("skipped: the arm stands out of its base there ("), "{why}");
        assert!(why.ends_with(" m from the base centre, the footprint 0.625 m)"), "{why}");
        assert_folded(&r, &scene);
        scene.arm_home = Some(robot.home.arm);
        let r =
            resolve_home(without_own_arm_home(&robot), &scene, "s.json", &HomeOverride::default()).unwrap();
        assert_eq!(r.home_source.arm, HomeSource::scene("s.json", "arm_home_deg"));
        // Seven values for six joints: skipped too.
        scene.arm_home = Some(reachplan::robot::Joints::zeros(7));
        let r =
            resolve_home(without_own_arm_home(&robot), &scene, "s.json", &HomeOverride::default()).unwrap();
        assert!(r.home_source.arm.to_string().ends_with("skipped: gives 7 joint values, the arm has 6"));
        // A valid arm given over it wins, and is the one checked.
        let good = robot.home.arm;
        let given = HomeOverride { base: None, arm: Some((good, HomeSource::flag("--home-deg"))) };
        let r = resolve_home(robot.clone(), &scene, "s.json", &given).unwrap();
        assert_eq!(r.home.arm, good);
        // A bad one given is named: the flag, the configuration's key.
        let flag = HomeOverride {
            base: None,
            arm: Some((reachplan::robot::Joints::from(bad), HomeSource::flag("--home-deg"))),
        };
        let e = robot.clone().with_home(&flag).unwrap_err().to_string();
        assert!(e.starts_with("invalid parameter `--home-deg`: the home pose puts joint `joint_3`"), "{e}");
        let config = HomeOverride {
            base: None,
            arm: Some((reachplan::robot::Joints::from(bad), HomeSource::config("run.toml", "home.arm_deg"))),
        };
        let e = robot.with_home(&config).unwrap_err().to_string();
        assert!(e.starts_with("run.toml: field `home.arm_deg`: the home pose puts joint `joint_3`"), "{e}");
    }
}

/// Per-axis base limits in the robot file: optional, each defaulting to its path limit.
#[test]
fn per_axis_base_limits_read_from_the_robot_file_and_default_to_the_path_limits() {
    use reachplan::robot::BaseLimits;
    let dir = example_file().parent().unwrap().to_path_buf();
    let build = |text: &str| {
        reachplan::robot::description::RobotFile::parse(text, "r.toml").and_then(|f| f.build("r.toml", &dir))
    };
    let text = std::fs::read_to_string(example_file()).unwrap();
    // Without the keys (the example's are commented out): per axis = path.
    let l = build(&text).unwrap().base.unwrap().limits;
    assert_eq!(l, BaseLimits::new(1.1, 2.5, 2.0, 1.0));
    assert_eq!((l.x_velocity_m_s, l.y_velocity_m_s, l.yaw_velocity_rad_s), (1.1, 1.1, 2.0));
    assert_eq!((l.x_acceleration_m_s2, l.y_acceleration_m_s2, l.yaw_acceleration_rad_s2), (2.5, 2.5, 1.0));
    // Some keys given: those set, the rest default.
    let with = |keys: &str| text.replace("# x_velocity_m_s = 1.1\n", &format!("{keys}\n"));
    let l = build(&with("x_velocity_m_s = 0.5\nyaw_acceleration_rad_s2 = 0.2")).unwrap().base.unwrap().limits;
    assert_eq!(l, BaseLimits::new(1.1, 2.5, 2.0, 1.0).with_axes([0.5, 1.1, 2.0], [2.5, 2.5, 0.2]));
    // A bad value names the file and the field; a wrong type the line too.
    let e = build(&with("y_velocity_m_s = 0")).unwrap_err().to_string();
    assert_eq!(e, "r.toml: field `base.y_velocity_m_s`: must be positive, got 0");
    let line =
        with("y_acceleration_m_s2 = \"fast\"").lines().position(|l| l.starts_with("y_acceleration")).unwrap()
            + 1;
    let e = build(&with("y_acceleration_m_s2 = \"fast\"")).unwrap_err().to_string();
    assert!(e.starts_with(&format!("r.toml:{line}:")), "{e}");
    // Serialised limits of earlier versions (no per-axis keys) read with the default.
    let old = r#"{"linear_velocity_m_s": 1.1, "linear_acceleration_m_s2": 2.5, "angular_velocity_rad_s": 2.0, "angular_acceleration_rad_s2": 1.0}"#;
    assert_eq!(serde_json::from_str::<BaseLimits>(old).unwrap(), BaseLimits::new(1.1, 2.5, 2.0, 1.0));
    let l = BaseLimits::new(1.0, 1.0, 1.0, 1.0).with_axes([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]);
    assert_eq!(serde_json::from_str::<BaseLimits>(&serde_json::to_string(&l).unwrap()).unwrap(), l);
}

/// The paper's code's arm velocities are data of the paper's robot, not 10 % of the URDF's.
#[test]
fn the_papers_robot_carries_the_paper_codes_velocity_limits() {
    use reachplan::motion::trajectory::{MotionLimits, limits_for};
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let (vel, acc, base) = limits_for(&robot, MotionLimits::PaperCode).unwrap();
    let deg_s = vel.map(f64::to_degrees);
    for (v, want) in deg_s.iter().zip([28.5, 25.25, 30.3, 37.9, 37.9, 60.6]) {
        assert!((v - want).abs() < 1e-9, "{deg_s:?}");
    }
    // 10 % of the URDF's would be 18, 16.5, 19.8, 24.75, 24.75, 39.6 °/s.
    let urdf = robot.arm.velocity_limits.unwrap().map(|v| 0.1 * v.to_degrees());
    assert!((urdf[0] - 18.0).abs() < 1e-6 && (urdf[5] - 39.6).abs() < 1e-6, "{urdf:?}");
    assert_eq!(acc, reachplan::robot::Joints::from([1.0; 6]));
    let b = base.unwrap();
    assert_eq!((b.axis_velocity(), b.axis_acceleration()), ([0.3; 3], [0.05; 3]));
    assert_eq!(b.linear_velocity_m_s, robot.base.unwrap().limits.linear_velocity_m_s);
    // Any other arm: 10 % of its own.
    let ur = presets::preset("ur5e").unwrap();
    assert_eq!(
        limits_for(&ur, MotionLimits::PaperCode).unwrap().0,
        ur.arm.velocity_limits.unwrap().map(|v| 0.1 * v)
    );
}

/// [`Robot::reaching_with`] with a hint (the configuration found from a nearby base) answers
/// as without one, with a configuration that `accept` takes and that reaches the target.
#[test]
fn a_hinted_reach_answers_as_the_full_roll_scan() {
    use reachplan::robot::{BasePose, RollStep};
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let roll = RollStep::new(30f64.to_radians()).unwrap();
    let base = BasePose::new(0.0, 0.0, 0.0);
    let near = BasePose::new(0.02, -0.02, 1f64.to_radians());
    let (mut reached, mut refused) = (0, 0);
    for q in reachplan::robot::random_joints(&robot.arm, 300, 5) {
        let tool = robot.tool_pose(&base, &q);
        let (point, dir) = (tool.translation, tool.rotation * DVec3::Z);
        // A restriction of joint 1 that refuses some targets outright.
        for limit in [f64::INFINITY, 0.4] {
            let accept = |q: &Joints| q[0].abs() <= limit;
            let hint = robot.reaching_with(&near, point, dir, roll, accept, None);
            let full = robot.reaching_with(&base, point, dir, roll, accept, None);
            let hinted = robot.reaching_with(&base, point, dir, roll, accept, hint.as_ref());
            assert_eq!(hinted.is_some(), full.is_some(), "{q:?} limit {limit}");
            match hinted {
                Some(c) => {
                    reached += 1;
                    assert!(accept(&c.joints));
                    let t = robot.tool_pose(&base, &c.joints);
                    assert!((t.translation - point).length() < 1e-6, "{q:?}");
                    assert!((t.rotation * DVec3::Z).dot(dir) > 1.0 - 1e-9, "{q:?}");
                }
                None => refused += 1,
            }
        }
    }
    assert!(reached > 300 && refused > 20, "reached {reached}, refused {refused}");
}
