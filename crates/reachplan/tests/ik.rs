//! ① Analytic IK beyond OPW (#15): the UR closed form on URDFs written the way
//! Universal_Robots_ROS2_Description writes them, OPW detection with a base offset and 9-digit
//! constants, and the solver choice with its reasons.

use reachplan::glam::{DQuat, DVec3};
use reachplan::robot::{
    Arm, IkBackend, IkChoice, IkSolver, Iso3, Joints, OpwIk, OpwParams, SerialChain, UrIk, ik_candidates,
    joint_distance, random_joints, wrap_angle,
};
use std::f64::consts::{PI, TAU};

use crate::common::{read_numeric_csv, shared_or_skip};

/// UR DH values: d1, a2, a3, d4, d5, d6.
const UR5E: [f64; 6] = [0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996];
const UR10: [f64; 6] = [0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922];

/// A revolute `<joint>` element with limits ±`lim`, written as a URDF writes it.
#[allow(clippy::too_many_arguments)]
pub fn revolute_xml(
    name: &str,
    parent: &str,
    child: &str,
    xyz: &str,
    rpy: &str,
    axis: &str,
    lim: f64,
    velocity: &str,
    effort: &str,
) -> String {
    format!(
        r#"  <joint name="{name}" type="revolute">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/>
    <axis xyz="{axis}"/>
    <limit lower="{lo}" upper="{lim}" velocity="{velocity}" effort="{effort}"/>
  </joint>
"#,
        lo = -lim
    )
}

/// A UR arm as `ur_macro.xacro` expands it: `base_link → base_link_inertia` turned by π, six
/// joints about their frames' z with rpy rotations between them, fixed `flange` and `tool0`.
/// Constants are written as the description writes them (9-digit π/2, 3.14159265).
fn ur_urdf(name: &str, [d1, a2, a3, d4, d5, d6]: [f64; 6], elbow_limit: f64) -> String {
    let joint = |n: &str, parent: &str, child: &str, xyz: String, rpy: &str, lim: f64| {
        revolute_xml(n, parent, child, &xyz, rpy, "0 0 1", lim, "3.14159265", "150.0")
    };
    let full = 2.0 * PI;
    let mut s = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n");
    for l in [
        "base_link",
        "base_link_inertia",
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
        "flange",
        "tool0",
    ] {
        s += &format!("  <link name=\"{l}\"/>\n");
    }
    s += r#"  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.14159265"/>
  </joint>
"#;
    s += &joint(
        "shoulder_pan_joint",
        "base_link_inertia",
        "shoulder_link",
        format!("0 0 {d1}"),
        "0 0 0",
        full,
    );
    s += &joint(
        "shoulder_lift_joint",
        "shoulder_link",
        "upper_arm_link",
        "0 0 0".into(),
        "1.570796327 0 0",
        full,
    );
    s += &joint("elbow_joint", "upper_arm_link", "forearm_link", format!("{a2} 0 0"), "0 0 0", elbow_limit);
    s += &joint("wrist_1_joint", "forearm_link", "wrist_1_link", format!("{a3} 0 {d4}"), "0 0 0", full);
    s += &joint(
        "wrist_2_joint",
        "wrist_1_link",
        "wrist_2_link",
        format!("0 {} -2.0448e-11", -d5),
        "1.570796327 0 0",
        full,
    );
    s += &joint(
        "wrist_3_joint",
        "wrist_2_link",
        "wrist_3_link",
        format!("0 {d6} -2.0428e-11"),
        "1.570796326589793 3.141592653589793 3.141592653589793",
        full,
    );
    s += r#"  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.57079632679 -1.57079632679"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.57079632679 0 1.57079632679"/>
  </joint>
</robot>
"#;
    s
}

fn arm_from_urdf(name: &str, urdf: &str, choice: IkChoice) -> Arm {
    let chain = SerialChain::from_urdf_str(urdf, name, None).unwrap();
    Arm::new(name, chain, [PI; 6], [5.0; 6], choice).unwrap()
}

fn ur_arm(name: &str, dh: [f64; 6]) -> Arm {
    arm_from_urdf(name, &ur_urdf(name, dh, PI), IkChoice::Auto)
}

fn ur_arms() -> [Arm; 2] {
    [ur_arm("ur5e", UR5E), ur_arm("ur10", UR10)]
}

/// Whether `q` equals `s` joint by joint modulo 2π within `tol`.
fn same_modulo_turns(q: &Joints, s: &Joints, tol: f64) -> bool {
    q.iter().zip(s).all(|(a, b)| wrap_angle(a - b).abs() < tol)
}

fn assert_reproduces(arm: &Arm, sols: &[Joints], pose: &Iso3, what: &str) {
    for s in sols {
        assert!(s.iter().all(|v| v.is_finite()), "{what}: {s:?} is not finite");
        assert!(arm.within_limits(s), "{what}: {s:?} outside the limits");
        let (dp, dr) = arm.fk(s).distance(pose);
        assert!(dp <= 1e-10 && dr <= 1e-10, "{what}: {s:?} misses the pose by {dp:.1e} m / {dr:.1e} rad");
    }
}

/// The distinct branches (angles wrapped).
fn branches(sols: &[Joints]) -> Vec<Joints> {
    let mut b: Vec<Joints> = sols.iter().map(|q| q.map(wrap_angle)).collect();
    reachplan::robot::dedup_solutions(&mut b);
    // ±π are one angle.
    b.dedup_by(|a, b| same_modulo_turns(a, b, 1e-9));
    b
}

#[test]
fn ur_urdfs_are_solved_by_the_ur_closed_form() {
    for arm in ur_arms() {
        assert_eq!(arm.ik.kind(), "ur", "{}", arm.name);
        let c = ik_candidates(&arm.chain);
        let names: Vec<&str> = c.iter().map(|c| c.name).collect();
        assert_eq!(names, ["opw", "ur", "spherical", "search", "numeric"]);
        let opw = c[0].result.as_ref().unwrap_err();
        assert!(opw.contains("joint 4 is not perpendicular to joint 3"), "{}: {opw}", arm.name);
        assert_eq!(c[1].result, Ok(()), "{}", arm.name);
        // A UR wrist is not spherical, read from either end.
        let spherical = c[2].result.as_ref().unwrap_err();
        assert!(
            spherical.contains("do not") && spherical.contains("read from the tip"),
            "{}: {spherical}",
            arm.name
        );
        assert_eq!(c[4].result, Ok(()));
        let IkBackend::Ur(ik) = &arm.ik else { unreachable!() };
        assert!(ik.model_error() < 1e-7, "{}: model off by {:.1e}", arm.name, ik.model_error());
    }
}

#[test]
fn ur_ik_returns_the_original_configuration_on_every_trial() {
    for arm in ur_arms() {
        let qs = random_joints(&arm, 300, 15);
        for (t, q) in qs.iter().enumerate() {
            let pose = arm.fk(q);
            let sols = arm.ik(&pose);
            assert_reproduces(&arm, &sols, &pose, &format!("{} trial {t}", arm.name));
            assert!(
                sols.iter().any(|s| same_modulo_turns(q, s, 1e-9)),
                "{} trial {t}: {q:?} not among {} solutions",
                arm.name,
                sols.len()
            );
            // Every other turn within the limits is there too (±2π ranges).
            for s in &sols {
                for (i, v) in s.iter().enumerate() {
                    let [lo, hi] = arm.limits()[i];
                    for twin in [v - TAU, v + TAU] {
                        if twin >= lo + 1e-9 && twin <= hi - 1e-9 {
                            let mut o = *s;
                            o[i] = twin;
                            let found =
                                sols.iter().any(|x| x.iter().zip(&o).all(|(a, b)| (a - b).abs() < 1e-9));
                            assert!(found, "{}: turn twin {o:?} of {s:?} missing", arm.name);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_generic_pose_has_eight_branches() {
    for arm in ur_arms() {
        let q = [0.4, -1.1, 1.3, -0.7, 0.9, 0.3];
        let pose = arm.fk(&reachplan::robot::Joints::from(q));
        let sols = arm.ik(&pose);
        assert_reproduces(&arm, &sols, &pose, &arm.name);
        let b = branches(&sols);
        assert_eq!(b.len(), 8, "{}: {b:?}", arm.name);
        // Limits ±2π on five joints, ±π on the elbow: 2⁵ turns of each branch.
        assert_eq!(sols.len(), 8 * 32, "{}", arm.name);
    }
}

#[test]
fn the_closed_form_agrees_with_the_urdfs_own_fk_at_raw_branch_level() {
    // The unpolished closed form is already exact on a UR URDF: J2–J4 share one frame rotation.
    for arm in ur_arms() {
        let ik = UrIk::detect(&arm.chain).unwrap();
        for q in random_joints(&arm, 100, 4) {
            let pose = arm.fk(&q);
            let mut n = 0;
            ik.branches_with(&pose.matrix(), pose.translation, |s| {
                let (dp, dr) = arm.fk(&s).distance(&pose);
                assert!(dp < 1e-9 && dr < 1e-9, "{}: raw branch off by {dp:.1e} / {dr:.1e}", arm.name);
                n += 1;
            });
            assert!((1..=8).contains(&n));
        }
    }
}

#[test]
fn ur_singular_poses_give_finite_solutions_that_reproduce_the_pose() {
    for arm in ur_arms() {
        let cases: [(&str, Joints); 5] = [
            ("wrist q5 = 0", reachplan::robot::Joints::from([0.3, -1.0, 1.2, 0.4, 0.0, 0.7])),
            ("wrist q5 = π", Joints::from([0.3, -1.0, 1.2, 0.4, PI, 0.7])),
            ("elbow stretched q3 = 0", reachplan::robot::Joints::from([0.3, -1.0, 0.0, 0.4, 0.8, 0.7])),
            ("all zero", reachplan::robot::Joints::from([0.0; 6])),
            (
                "wrist over the shoulder",
                reachplan::robot::Joints::from([0.0, -PI / 2.0, 0.0, -PI / 2.0, 0.0, 0.0]),
            ),
        ];
        for (what, q) in cases {
            let pose = arm.fk(&q);
            let sols = arm.ik(&pose);
            let what = format!("{} {what}", arm.name);
            assert!(!sols.is_empty(), "{what}: no solution");
            assert_reproduces(&arm, &sols, &pose, &what);
            if q[4] == 0.0 || q[4] == PI {
                // J6 is then parallel to J2–J4: a planar 4R with one self-motion. The solver
                // takes the member with q6 = 0 (the original is another member of it). Where the
                // shoulder or the elbow is singular too, the acos loses half the digits (1e-8).
                let b = branches(&sols);
                assert!(
                    b.iter().any(|s| [s[0] - q[0], s[4] - q[4], s[5]]
                        .iter()
                        .all(|d| wrap_angle(*d).abs() < 1e-7)),
                    "{what}: no branch with q1 = {}, q5 = {}, q6 = 0 in {b:?}",
                    q[0],
                    q[4]
                );
            } else {
                assert!(sols.iter().any(|s| same_modulo_turns(s, &q, 1e-9)), "{what}: {q:?} missing");
            }
        }
        // Out of reach, and nonsense: nothing, no panic.
        let far = Iso3::from_translation(DVec3::new(3.0, 0.0, 0.5));
        assert!(arm.ik(&far).is_empty());
        let nan = Iso3 { rotation: DQuat::IDENTITY, translation: DVec3::new(f64::NAN, 0.0, 0.0) };
        assert!(arm.ik(&nan).is_empty());
    }
}

#[test]
fn ur_shoulder_singularity_where_the_wrist_lies_on_joint_1() {
    // A UR-like arm whose offsets along the parallel axes cancel (d4 = 0, d5 on the other side):
    // the wrist point can sit on J1's axis, where θ1 is free. The solver takes q1 = 0.
    let dh = [0.1625, -0.425, -0.3922, 0.0, 0.0997, 0.0996];
    let arm = ur_arm("ur-no-shoulder-offset", dh);
    assert_eq!(arm.ik.kind(), "ur");
    let ik = UrIk::detect(&arm.chain).unwrap();
    let (h1, o1) = arm.chain.axes(&reachplan::robot::Joints::from([0.0; 6]))[0];
    let tip0 = ik.tip_at_zero();
    let mut solved = 0;
    for (k, target) in reachplan::robot::random_reachable_poses(&arm, 20, 6).iter().enumerate() {
        // The same orientation, moved so that the wrist point is 0.3 m up J1's axis.
        let r06 = target.rotation * tip0.rotation.conjugate();
        let p = o1 + 0.3 * h1 + r06 * (tip0.translation - ik.wrist_point());
        let pose = Iso3::new(target.rotation, p);
        let sols = arm.ik(&pose);
        assert_reproduces(&arm, &sols, &pose, &format!("shoulder singularity {k}"));
        if !sols.is_empty() {
            solved += 1;
            assert!(sols.iter().any(|s| wrap_angle(s[0]).abs() < 1e-12), "q1 = 0 is the documented choice");
        }
    }
    assert!(solved >= 5, "only {solved} of 20 shoulder-singular poses solved");
}

#[test]
fn ur5e_reference_poses_are_solved_with_their_listed_joints() {
    let Some(dir) = shared_or_skip("ik::ur5e_reference_poses_are_solved_with_their_listed_joints") else {
        return;
    };
    let chain = SerialChain::from_urdf_file(&dir.join("robots/ur5e.urdf"), None).unwrap();
    let arm = Arm::new("ur5e", chain, [PI; 6], [5.0; 6], IkChoice::Auto).unwrap();
    assert_eq!(arm.ik.kind(), "ur");
    let rows = read_numeric_csv(&dir.join("robots/fk_reference_ur5e.csv"));
    assert!(rows.len() >= 100);
    for r in &rows {
        let q: Joints = reachplan::robot::Joints::from_fn(6, |i| r[i]);
        let pose = Iso3::new(DQuat::from_xyzw(r[10], r[11], r[12], r[9]), DVec3::new(r[6], r[7], r[8]));
        let sols = arm.ik(&pose);
        // The reference is pinocchio's FK, printed to 12 digits: 1e-9 against it.
        for s in &sols {
            let (dp, dr) = arm.fk(s).distance(&pose);
            assert!(dp < 1e-9 && dr < 1e-9, "{s:?} off the reference by {dp:.1e} / {dr:.1e}");
        }
        assert!(sols.iter().any(|s| same_modulo_turns(s, &q, 1e-7)), "{q:?} not among the solutions");
    }
}

#[test]
fn an_explicit_ur_choice_on_an_opw_arm_is_refused_with_the_reason() {
    let vs087 = reachplan::robot::presets::arm("vs087").unwrap();
    let e = Arm::new("vs087", vs087.chain.clone(), [1.0; 6], [1.0; 6], IkChoice::Ur).unwrap_err().to_string();
    assert!(e.contains("does not have the UR geometry") && e.contains("joint 4 is not parallel"), "{e}");
    let c = ik_candidates(&vs087.chain);
    assert_eq!(c[0].result, Ok(()));
    assert!(c[1].result.as_ref().unwrap_err().contains("not parallel"));
    // And the UR forced through its own closed form and through numeric agree.
    let ur = ur_arm("ur5e", UR5E);
    let forced = arm_from_urdf("ur5e", &ur_urdf("ur5e", UR5E, PI), IkChoice::Ur);
    assert_eq!(forced.ik.kind(), "ur");
    let numeric = arm_from_urdf("ur5e", &ur_urdf("ur5e", UR5E, PI), IkChoice::Numeric);
    for pose in reachplan::robot::random_reachable_poses(&ur, 5, 8) {
        let exact = ur.ik(&pose);
        for s in numeric.ik(&pose) {
            assert!(
                exact.iter().any(|e| same_modulo_turns(e, &s, 1e-6)),
                "numeric {s:?} is not a closed-form one"
            );
        }
    }
}

/// A KR 210-like OPW arm (lengths of the KR 210 R2700) whose joint 1 sits off the root frame,
/// turned about z and tilted a little, as a URDF would place `base_link` elsewhere.
fn offset_root_opw_chain(root: Iso3) -> SerialChain {
    let p = OpwParams {
        a1: 0.35,
        a2: 0.041,
        b: 0.0,
        c1: 0.675,
        c2: 1.15,
        c3: 1.2,
        c4: 0.215,
        offsets: [0.0, -PI / 2.0, 0.0, 0.0, 0.0, 0.0],
        sign_corrections: [-1, 1, 1, -1, 1, -1],
    };
    let deg = |a: f64, b: f64| [a.to_radians(), b.to_radians()];
    let limits = [
        deg(-185.0, 185.0),
        deg(-140.0, -5.0),
        deg(-120.0, 168.0),
        deg(-350.0, 350.0),
        deg(-122.5, 122.5),
        deg(-350.0, 350.0),
    ];
    let mut chain = p.chain(limits, [None; 6]);
    chain.joints[0].origin = root * chain.joints[0].origin;
    chain
}

#[test]
fn opw_is_detected_with_joint_1_off_the_root_frame() {
    for root in [
        Iso3::from_translation(DVec3::new(0.0, 0.0, 0.2)),
        Iso3::from_translation(DVec3::new(0.3, -0.2, 0.1)),
        Iso3::new(DQuat::from_rotation_z(0.7), DVec3::new(-0.1, 0.25, 0.05)),
        Iso3::new(DQuat::from_rotation_x(PI) * DQuat::from_rotation_z(0.2), DVec3::new(0.0, 0.1, 1.0)),
        Iso3::new(DQuat::from_rotation_y(0.3), DVec3::new(0.2, 0.0, 0.0)),
    ] {
        let chain = offset_root_opw_chain(root);
        let ik = OpwIk::detect(&chain).unwrap_or_else(|e| panic!("{root:?}: {e}"));
        let p = ik.params();
        assert!(
            (p.c2 - 1.15).abs() < 1e-9 && (p.c3 - 1.2).abs() < 1e-9 && (p.a1 - 0.35).abs() < 1e-9,
            "{p:?}"
        );
        let arm = Arm::new("kr210-offset", chain, [1.0; 6], [1.0; 6], IkChoice::Auto).unwrap();
        assert_eq!(arm.ik.kind(), "opw");
        for q in random_joints(&arm, 200, 3) {
            let pose = arm.fk(&q);
            let sols = arm.ik(&pose);
            assert_reproduces(&arm, &sols, &pose, "offset-root OPW");
            assert!(sols.iter().any(|s| same_modulo_turns(s, &q, 1e-9)), "{q:?} missing");
        }
    }
}

/// An OPW arm written ROS-style: J2 onwards in a frame turned by a 9-digit π/2 (1.570796327),
/// so the axes are off their ideal directions by 2e-10 rad, compounding over 2.5 m of arm.
fn nine_digit_opw_urdf() -> String {
    let j = |n: usize, xyz: &str, rpy: &str, axis: &str, lim: f64| {
        let (name, parent, child) = (format!("joint_{n}"), format!("link_{}", n - 1), format!("link_{n}"));
        revolute_xml(&name, &parent, &child, xyz, rpy, axis, lim, "2.0", "0")
    };
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"nine\">\n");
    for i in 0..=6 {
        s += &format!("  <link name=\"link_{i}\"/>\n");
    }
    s += "  <link name=\"tool0\"/>\n";
    s += &j(1, "0 0 0.675", "0 0 0", "0 0 1", 3.2);
    // Local frame of J2…: x forward, y up, z towards −y (Rx(π/2)).
    s += &j(2, "0.35 0 0", "1.570796327 0 0", "0 0 -1", 2.4);
    s += &j(3, "0 1.15 0", "0 0 0", "0 0 -1", 2.9);
    s += &j(4, "0.041 1.2 0", "0 0 1.570796327", "1 0 0", 6.0);
    s += &j(5, "0 0 0", "-1.570796327 0 0", "0 1 0", 2.1);
    s += &j(6, "0.215 0 0", "0 0 0", "1 0 0", 6.0);
    s += r#"  <joint name="tool" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.570796327 0"/>
  </joint>
</robot>
"#;
    s
}

#[test]
fn a_nine_digit_half_pi_chain_is_detected_as_opw_and_solved_exactly() {
    let arm = arm_from_urdf("nine", &nine_digit_opw_urdf(), IkChoice::Auto);
    let c = ik_candidates(&arm.chain);
    assert_eq!(c[0].result, Ok(()), "{c:?}");
    let IkBackend::Opw(ik) = &arm.ik else { panic!("not OPW: {c:?}") };
    // The fit is inexact by the URDF's rounding, and IK is exact to the chain all the same.
    assert!(ik.model_error() > 1e-12 && ik.model_error() < 1e-7, "model error {:.1e}", ik.model_error());
    for q in random_joints(&arm, 200, 9) {
        let pose = arm.fk(&q);
        let sols = arm.ik(&pose);
        assert_reproduces(&arm, &sols, &pose, "9-digit OPW");
        let best = sols
            .iter()
            .map(|s| s.iter().zip(&q).map(|(a, b)| wrap_angle(a - b).abs()).fold(0.0, f64::max))
            .fold(f64::INFINITY, f64::min);
        assert!(best < 1e-9, "{q:?} missing: nearest solution {best:.1e} rad away, {} solutions", sols.len());
    }
}

#[test]
fn opw_wrist_singularity_is_exact_after_polishing() {
    // The case a random proptest seed found: q5 = 0 with q2 = q4 = 0 was 3.1e-9 m off.
    for name in ["vs087", "kr6r900sixx", "irb2400"] {
        let arm = reachplan::robot::presets::arm(name).unwrap();
        for q in [
            [0.0; 6],
            [0.4, 0.0, 0.9, 0.0, 0.0, 0.5],
            [-1.2, 0.0, 0.3, 0.0, 1e-9, -0.8],
            [0.3, 0.2, 0.5, 0.1, 1e-6, 0.2],
        ] {
            let pose = arm.fk(&reachplan::robot::Joints::from(q));
            let sols = arm.ik(&pose);
            assert!(!sols.is_empty(), "{name} {q:?}");
            assert_reproduces(&arm, &sols, &pose, name);
        }
    }
}

#[test]
fn the_reach_database_of_a_ur_uses_the_closed_form_and_agrees_with_generic_ik() {
    use reachplan::reach::{ReachDatabase, ReachParams};
    let arm = ur_arm("ur5e", UR5E);
    let robot = reachplan::robot::Robot {
        name: "ur5e".into(),
        geometry: reachplan::robot::RobotGeometry::derived(&arm, &Iso3::IDENTITY),
        arm,
        mount: Iso3::from_translation(DVec3::new(0.0, 0.0, 0.4)),
        tool: Iso3::from_translation(DVec3::new(0.0, 0.0, 0.1)),
        base: None,
        home: reachplan::robot::Home {
            base: Default::default(),
            arm: reachplan::robot::Joints::from([0.0; 6]),
        },
        home_source: Default::default(),
    };
    let params = ReachParams { voxel_m: 0.2, samples: 3, roll_step_deg: 90.0, ..Default::default() };
    let db = ReachDatabase::build(&robot, &params, &|_, _| {}).unwrap();
    assert!(db.valid_count() > 0);
    // The same database through a user's IK back-end (the generic path): identical counts.
    #[derive(Debug)]
    struct Wrapped(IkBackend);
    impl reachplan::robot::IkSolver for Wrapped {
        fn solve(&self, chain: &SerialChain, tip: &Iso3) -> Vec<Joints> {
            self.0.solve(chain, tip)
        }
    }
    let mut generic = robot.clone();
    generic.arm = generic.arm.clone().with_ik(Wrapped(robot.arm.ik.clone()));
    let g = ReachDatabase::build(&generic, &params, &|_, _| {}).unwrap();
    // The generic path bounds the reach more loosely: compare voxel by voxel centre.
    let mut compared = 0;
    for k in 0..g.grid.nz {
        for j in 0..g.grid.ny {
            for i in 0..g.grid.nx {
                let gi = g.grid.index(i, j, k);
                let c = g.grid.center(i, j, k);
                match db.grid.locate(c) {
                    Some((a, b, e)) => {
                        let di = db.grid.index(a, b, e);
                        assert_eq!(
                            (db.reached[di], db.solutions[di]),
                            (g.reached[gi], g.solutions[gi]),
                            "at {c:?}"
                        );
                        compared += 1;
                    }
                    None => {
                        assert_eq!(g.reached[gi], 0, "the UR reach bound excludes a reached voxel at {c:?}")
                    }
                }
            }
        }
    }
    assert!(compared > 100);
}

/// `ik_nearest` against the nearest of every solution, at random tips and random `near`
/// configurations (and `near` the solution itself, nudged).
pub fn assert_nearest_is_the_nearest_of_all(
    solver: &dyn IkSolver,
    chain: &SerialChain,
    arm: &Arm,
    seed: u64,
) {
    let tips = random_joints(arm, 150, seed);
    let nears = random_joints(arm, 150, seed + 1);
    let mut found = 0;
    for (q, near) in tips.iter().zip(&nears) {
        let tip = chain.fk(q);
        let all = solver.solve(chain, &tip);
        for near in [*near, q.map(|v| v + 0.05)] {
            let d = |s: &Joints| joint_distance(s, &near);
            let want = all.iter().min_by(|a, b| d(a).total_cmp(&d(b)));
            let got = solver.solve_nearest(chain, &tip, &near);
            match (want, got) {
                (None, None) => {}
                (Some(w), Some(g)) => {
                    assert!(
                        (d(w) - d(&g)).abs() < 1e-9,
                        "near {near:?}: {g:?} at {}, the nearest {w:?} at {}",
                        d(&g),
                        d(w)
                    );
                    // One of the solutions (ties in the largest difference may pick another one).
                    let same = |s: &Joints| s.iter().zip(g.iter()).all(|(a, b)| (a - b).abs() < 1e-9);
                    assert!(all.iter().any(same), "{g:?} is not among the solutions");
                    found += 1;
                }
                (w, g) => panic!("near {near:?}: {g:?}, the nearest of all {w:?}"),
            }
        }
    }
    assert!(found > 250, "only {found} answers compared");
}

#[test]
fn the_nearest_solution_of_the_opw_and_ur_closed_forms_is_the_nearest_of_all() {
    // The OPW nearest comes from the bare closed form, the solutions from the crate's.
    for name in ["vs087", "kr6r900sixx", "irb2400"] {
        let arm = reachplan::robot::presets::arm(name).unwrap();
        assert_eq!(arm.ik.kind(), "opw");
        assert_nearest_is_the_nearest_of_all(&arm.ik, &arm.chain, &arm, 11);
    }
    for arm in ur_arms() {
        assert_eq!(arm.ik.kind(), "ur");
        assert_nearest_is_the_nearest_of_all(&arm.ik, &arm.chain, &arm, 12);
    }
}

/// Of every turn of a configuration within ±2π limits, the turn window around the home keeps
/// exactly one at a half-width of π (the turn nearest the home joint by joint) and, at the
/// configuration path's 5π/4, that one and no turn farther than 5π/4 from the home in any joint
/// (a joint of ±225° keeps every turn); whatever the configuration, at least one is kept.
#[test]
fn the_turn_window_keeps_the_turn_nearest_the_home_and_none_beyond_it() {
    use reachplan::robot::{expand_turns, in_turn_window};
    use reachplan::sequence::plan::TURN_WINDOW_RAD;
    let limits = vec![[-2.0 * PI, 2.0 * PI]; 6];
    let home = Joints::from_slice(&[0.3, -1.0, 2.0, 0.0, 3.0, -3.0]);
    let arm = ur_arm("ur10", UR10);
    let (mut kept_pi, mut kept_window, mut all) = (0, 0, 0);
    for q in reachplan::robot::random_joints(&arm, 200, 5) {
        let mut turns = Vec::new();
        expand_turns(&q.map(wrap_angle), &limits, &mut turns);
        all += turns.len();
        let at_pi: Vec<&Joints> = turns.iter().filter(|t| in_turn_window(t, &home, &limits, PI)).collect();
        assert_eq!(at_pi.len(), 1, "{q:?}");
        assert!(at_pi[0].iter().zip(home.iter()).all(|(v, h)| (v - h).abs() <= PI + 1e-12));
        let window: Vec<&Joints> =
            turns.iter().filter(|t| in_turn_window(t, &home, &limits, TURN_WINDOW_RAD)).collect();
        assert!(window.contains(&at_pi[0]));
        assert!(
            window.iter().all(|t| t.iter().zip(home.iter()).all(|(v, h)| (v - h).abs() <= TURN_WINDOW_RAD))
        );
        kept_pi += at_pi.len();
        kept_window += window.len();
    }
    // 2⁶ turns of each; the window keeps a few.
    assert_eq!(all, 200 * 64);
    assert!(kept_window > kept_pi && kept_window < all / 8, "{kept_window} of {all}");
    // A joint limited to ±225° (and a home at zero) keeps every turn; one limited to ±170° has
    // one turn, kept even where it lies beyond the window.
    let narrow = vec![[-1.25 * PI, 1.25 * PI]; 6];
    let zero = Joints::zeros(6);
    let mut turns = Vec::new();
    expand_turns(&Joints::from_slice(&[3.5, -3.5, 0.5, 1.0, 2.0, 3.9]), &narrow, &mut turns);
    assert!(turns.len() > 1 && turns.iter().all(|t| in_turn_window(t, &zero, &narrow, TURN_WINDOW_RAD)));
    let tight = vec![[-170f64.to_radians(), 170f64.to_radians()]; 6];
    let far = Joints::from_slice(&[2.9, -2.9, 0.0, 0.0, 0.0, 0.0]);
    assert!(in_turn_window(&far, &Joints::from_slice(&[-0.5, 0.5, 0.0, 0.0, 0.0, 0.0]), &tight, 0.1));
}

/// Where the arm faces at zero comes from its geometry, whatever way its base link is turned:
/// a UR as `ur_description` writes it (`base_link` facing the arm's front, `base_link_inertia`
/// turned by π) faces the mount's x; the same arm with that turn taken out faces back; an arm
/// upright at zero (the VS-087) keeps the root link's x.
#[test]
fn the_arm_front_is_where_the_arm_reaches_at_zero() {
    use reachplan::robot::{Iso3, Robot, RobotGeometry};
    let front = |urdf: &str| {
        let arm = arm_from_urdf("ur10", urdf, IkChoice::Auto);
        let geometry = RobotGeometry::derived(&arm, &Iso3::IDENTITY);
        let (yaw, how) = reachplan::reach::arm_front(&Robot::arm_alone(arm, geometry));
        (wrap_angle(yaw).to_degrees(), how)
    };
    let urdf = ur_urdf("ur10", UR10, PI);
    let (yaw, how) = front(&urdf);
    assert!(yaw.abs() < 1e-6 && how.contains("reaches"), "{yaw} {how}");
    let turned = urdf.replace(r#"rpy="0 0 3.14159265"/>"#, r#"rpy="0 0 0"/>"#);
    assert_ne!(turned, urdf);
    let (yaw, _) = front(&turned);
    assert!((yaw.abs() - 180.0).abs() < 1e-6, "{yaw}");
    let vs087 = reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap();
    let (yaw, how) = reachplan::reach::arm_front(&vs087);
    assert!(yaw.abs() < 1e-9 && how.contains("upright"), "{yaw} {how}");
}
