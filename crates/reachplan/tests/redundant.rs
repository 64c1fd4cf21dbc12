//! ① 7-axis arms (#15): URDFs written the way kuka_description (iiwa) and franka_description
//! (Panda) write them; the redundant joint held on a grid with a closed-form six-joint solver
//! (the spherical-wrist case of IK-Geo) on the rest; every solution checked against the
//! 7-joint chain's own FK and limits.

use reachplan::glam::{DQuat, DVec3};
use reachplan::robot::spherical::SphericalIk;
use reachplan::robot::{
    Arm, IkBackend, IkChoice, IkSolver, Iso3, Joints, SerialChain, ik_candidates, random_joints, redundant,
    wrap_angle,
};
use std::f64::consts::{FRAC_PI_2, PI};

use crate::ik::revolute_xml;
use crate::urdf::panda_urdf;

/// A KUKA LBR iiwa 14 R820 as kuka_description's `lbr_iiwa_14_r820` macro expands it: links
/// `…_link_0` … `_link_7`, joints about their frames' z with rpy turns between them, a fixed
/// `tool0`.
pub fn iiwa14_urdf() -> String {
    let d = |v: f64| v.to_radians();
    let j = [
        ("0 0 0.1575", "0 0 0", 170.0, 85.0),
        ("0 0 0.2025", &*format!("{FRAC_PI_2} 0 {PI}"), 120.0, 85.0),
        ("0 0.2045 0", &*format!("{FRAC_PI_2} 0 {PI}"), 170.0, 100.0),
        ("0 0 0.2155", &*format!("{FRAC_PI_2} 0 0"), 120.0, 75.0),
        ("0 0.1845 0", &*format!("{} {PI} 0", -FRAC_PI_2), 170.0, 130.0),
        ("0 0 0.2155", &*format!("{FRAC_PI_2} 0 0"), 120.0, 135.0),
        ("0 0.081 0", &*format!("{} {PI} 0", -FRAC_PI_2), 175.0, 135.0),
    ]
    .iter()
    .enumerate()
    .map(|(i, (xyz, rpy, lim, v))| {
        revolute_xml(
            &format!("iiwa_joint_{}", i + 1),
            &format!("iiwa_link_{i}"),
            &format!("iiwa_link_{}", i + 1),
            xyz,
            rpy,
            "0 0 1",
            d(*lim),
            &d(*v).to_string(),
            "300",
        )
    })
    .collect::<String>();
    let links: String = (0..=7).map(|i| format!("  <link name=\"iiwa_link_{i}\"/>\n")).collect();
    format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"iiwa14\">\n  <link name=\"world\"/>\n{links}  <link name=\"tool0\"/>\n  \
         <joint name=\"world_iiwa_joint\" type=\"fixed\">\n    <parent link=\"world\"/>\n    <child link=\"iiwa_link_0\"/>\n    \
         <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n  </joint>\n{j}  <joint name=\"iiwa_joint_ee\" type=\"fixed\">\n    \
         <parent link=\"iiwa_link_7\"/>\n    <child link=\"tool0\"/>\n    <origin xyz=\"0 0 0.045\" rpy=\"0 0 0\"/>\n  </joint>\n</robot>\n"
    )
}

fn arm(name: &str, urdf: &str, tip: &str) -> Arm {
    let chain = SerialChain::from_urdf_str(urdf, name, Some(tip)).unwrap();
    assert_eq!(chain.dof(), 7, "{name}: the chain's joints");
    let vel: Vec<f64> = chain.joints.iter().map(|j| j.velocity.unwrap()).collect();
    Arm::new(name, chain, Joints::from_slice(&vel), [5.0; 7], IkChoice::Auto).unwrap()
}

fn redundancy(arm: &Arm) -> &reachplan::robot::RedundantIk {
    let IkBackend::Redundant(r) = &arm.ik else {
        panic!("{}: not the redundant solver but {}", arm.name, arm.ik.kind())
    };
    r
}

/// Every solution within the limits and on the pose; the configuration asked for among them
/// when its held joint is on the grid; and for most poses solutions at several of the held
/// joint's values (the self motion is sampled; the limits may leave one).
fn round_trips(arm: &Arm, trials: usize, seed: u64) {
    let r = redundancy(arm);
    let values: Vec<f64> = r.values().collect();
    let mut several = 0;
    for (k, mut q) in random_joints(arm, trials, seed).into_iter().enumerate() {
        q[r.joint()] = values[k % values.len()];
        let pose = arm.fk(&q);
        let sols = arm.ik(&pose);
        for s in &sols {
            assert_eq!(s.len(), 7);
            assert!(arm.within_limits(s), "{}: {s:?} outside the limits", arm.name);
            let (dp, dr) = arm.fk(s).distance(&pose);
            assert!(dp <= 1e-9 && dr <= 1e-9, "{}: {s:?} misses by {dp:.1e} m / {dr:.1e} rad", arm.name);
        }
        assert!(
            sols.iter().any(|s| s.iter().zip(&q).all(|(a, b)| wrap_angle(a - b).abs() < 1e-7)),
            "{}: {q:?} not among its {} solutions",
            arm.name,
            sols.len()
        );
        let held: std::collections::BTreeSet<i64> =
            sols.iter().map(|s| (s[r.joint()] * 1e6).round() as i64).collect();
        several += usize::from(held.len() > 1);
    }
    assert!(2 * several > trials, "{}: several held values for only {several} of {trials} poses", arm.name);
}

#[test]
fn an_iiwa_is_solved_with_joint_3_held_and_the_spherical_closed_form() {
    let a = arm("iiwa14", &iiwa14_urdf(), "tool0");
    let r = redundancy(&a);
    assert_eq!((a.chain.joints[r.joint()].name.as_str(), r.inner_kind()), ("iiwa_joint_3", "spherical"));
    // 340° in steps of at most 30°: 12 values, none at the limits.
    assert_eq!(r.values().count(), 12);
    assert!(r.values().all(|v| v.abs() < 170f64.to_radians()));
    round_trips(&a, 200, 1);
}

#[test]
fn a_panda_is_solved_with_joint_7_held_its_chain_read_from_the_tip() {
    let a = arm("panda", &panda_urdf(), "panda_hand");
    let r = redundancy(&a);
    assert_eq!((a.chain.joints[r.joint()].name.as_str(), r.inner_kind()), ("panda_joint7", "spherical"));
    // The held chain (joints 1–6, the hand's offset folded) has its spherical triple at the root.
    let sub = redundant::held_chain(&a.chain, 6, 0.3);
    assert!(SphericalIk::detect(&sub).unwrap().reversed());
    round_trips(&a, 200, 2);
    // The candidates say why the six-joint solvers do not apply and that the redundant one does.
    let c = ik_candidates(&a.chain);
    assert_eq!((c[0].name, c[0].result.is_ok()), ("redundant", true));
    assert!(c.iter().filter(|c| ["opw", "ur", "spherical"].contains(&c.name)).all(|c| c.result.is_err()));
}

#[test]
fn the_spherical_closed_form_returns_all_eight_branches_of_a_six_joint_arm() {
    // The iiwa with joint 3 held at 0.4 rad: axes 2 and 4 are not parallel, so it is not OPW.
    let a = arm("iiwa14", &iiwa14_urdf(), "tool0");
    let sub = redundant::held_chain(&a.chain, 2, 0.4);
    assert!(reachplan::robot::OpwIk::detect(&sub).is_err());
    let ik = SphericalIk::detect(&sub).unwrap();
    assert!(!ik.reversed());
    // Off every singularity, the eight branches are distinct and each reproduces the pose.
    let q = Joints::from([0.3, 0.7, 1.1, 0.4, -0.9, 0.2]);
    let pose = sub.fk(&q);
    let b = ik.branches(&sub, &pose);
    assert_eq!(b.len(), 8, "{b:?}");
    for s in &b {
        let (dp, dr) = sub.fk(s).distance(&pose);
        assert!(dp < 1e-10 && dr < 1e-10, "{s:?}");
    }
    assert!(b.iter().any(|s| s.iter().zip(&q).all(|(x, y)| (x - y).abs() < 1e-9)));
    // Out of reach: nothing, never NaN.
    let far = Iso3::new(DQuat::IDENTITY, DVec3::new(3.0, 0.0, 0.5));
    assert!(ik.solve(&sub, &far).is_empty());
}

#[test]
fn the_held_joint_and_its_step_come_from_the_description_and_bad_ones_are_named() {
    let a = arm("iiwa14", &iiwa14_urdf(), "tool0");
    let b = a.clone().with_redundancy(Some("iiwa_joint_1"), 20.0, IkChoice::Auto).unwrap();
    let r = redundancy(&b);
    assert_eq!((r.joint(), r.values().count()), (0, 17));
    round_trips(&b, 40, 3);
    // Narrowed limits remake the grid and hold every solution to them.
    let mut half = a.clone();
    half.scale_limits(0.5).unwrap();
    assert!(redundancy(&half).values().all(|v| v.abs() < 85f64.to_radians()));
    round_trips(&half, 40, 4);
    let e = a.clone().with_redundancy(Some("joint_9"), 20.0, IkChoice::Auto).unwrap_err().to_string();
    assert!(e.contains("no joint `joint_9`") && e.contains("iiwa_joint_7"), "{e}");
    let e = a.clone().with_redundancy(None, 0.0, IkChoice::Auto).unwrap_err().to_string();
    assert!(e.contains("step"), "{e}");
    // Holding the Panda's joint 3 leaves no analytic chain (its wrist is offset): asked for, it
    // is refused with the reason.
    let p = arm("panda", &panda_urdf(), "panda_hand");
    let e = p.with_redundancy(Some("panda_joint3"), 30.0, IkChoice::Spherical).unwrap_err().to_string();
    assert!(e.contains("panda_joint3") && e.contains("do not"), "{e}");
    let six = reachplan::robot::presets::arm("vs087").unwrap();
    assert!(six.with_redundancy(None, 30.0, IkChoice::Auto).unwrap_err().to_string().contains("6 joints"));
}

/// A Franka Panda (the test URDF, 7 joints, 300 °/s² each) on the Ridgeback with the paper's drill,
/// its base link `mount_z` m above the floor, joint 7 held every `step_deg`, home folded.
pub fn panda_drill_robot(mount_z: f64, step_deg: f64) -> reachplan::robot::Robot {
    use reachplan::robot::{BasePose, Home, Robot, RobotGeometry, presets};
    let chain = SerialChain::from_urdf_str(&panda_urdf(), "panda", Some("panda_hand")).unwrap();
    let vel: Vec<f64> = chain.joints.iter().map(|j| j.velocity.unwrap()).collect();
    let arm = Arm::new("panda", chain, Joints::from_slice(&vel), [300f64.to_radians(); 7], IkChoice::Auto)
        .unwrap()
        .with_redundancy(None, step_deg, IkChoice::Auto)
        .unwrap();
    let tool = Iso3::from_translation(DVec3::new(-0.08485, 0.08485, 0.15155));
    let geometry =
        RobotGeometry::capsules(RobotGeometry::derived_link_radii(&arm.chain), presets::paper_drill(&tool));
    let home = Joints::from([0.0, -90.0, 0.0, -150.0, 0.0, 100.0, -45.0].map(f64::to_radians));
    Robot {
        name: "panda-ridgeback-drill".into(),
        mount: Iso3::from_translation(DVec3::new(0.2115, 0.0, mount_z)),
        tool,
        base: Some(presets::ridgeback()),
        home: Home { base: BasePose::new(0.0, -2.0, 90f64.to_radians()), arm: home },
        home_source: Default::default(),
        geometry,
        arm,
    }
}

/// The Panda with its base link 0.32 m high: two holes are reached only from floor points whose
/// footprint, in every azimuth window, meets the wing's stand. That is an error naming them, and
/// with `allow_unreachable` the two are listed as unreachable (no free floor point) and the rest
/// placed.
#[test]
fn holes_the_footprint_leaves_uncoverable_are_dropped_when_unreachable_targets_are_allowed() {
    use reachplan::plan::{CoverPlacement, PlanConfig, Stage};
    let robot = panda_drill_robot(0.32, 60.0);
    let mut task = reachplan::task::scenarios::scenario("wing").unwrap();
    task.scene.arm_home = None;
    let config = PlanConfig { allow_unreachable: true, ..crate::common::config_to(Stage::Cluster) };
    let out = reachplan::plan::run(&robot, &task, &config, &CoverPlacement, &|_, _, _| {}).unwrap();
    let named = |t: usize| task.targets[t].name.clone();
    let blocked: Vec<String> = out
        .plan
        .unreachable_reasons
        .iter()
        .filter(|u| u.why == reachplan::error::Unreachable::NoFloorPoint)
        .map(|u| u.name.clone())
        .collect();
    assert!(
        blocked.contains(&"hole0006".to_string()) && blocked.contains(&"hole0007".to_string()),
        "{blocked:?}"
    );
    let placed: Vec<String> =
        out.plan.clusters.iter().flat_map(|c| c.targets.iter().map(|&t| named(t))).collect();
    assert!(!placed.contains(&"hole0006".to_string()) && placed.len() + out.plan.unreachable.len() == 336);
    // Without the flag, after the bigraph's own unreachable targets are dropped from the task: the
    // cover's error names the two.
    let keep: Vec<usize> = (0..task.targets.len())
        .filter(|&t| {
            !out.plan.unreachable.contains(&t) || ["hole0006", "hole0007"].contains(&named(t).as_str())
        })
        .collect();
    task.targets = keep.iter().map(|&t| task.targets[t].clone()).collect();
    let strict = PlanConfig { allow_unreachable: false, ..config };
    let e =
        reachplan::plan::run(&robot, &task, &strict, &CoverPlacement, &|_, _, _| {}).unwrap_err().to_string();
    assert!(
        e.contains("where the footprint clears the obstacles")
            && e.contains("hole0006")
            && e.contains("hole0007"),
        "{e}"
    );
}

#[test]
fn the_nearest_solution_of_the_spherical_closed_form_is_the_nearest_of_all() {
    let a = arm("iiwa14", &iiwa14_urdf(), "tool0");
    let sub = redundant::held_chain(&a.chain, 2, 0.4);
    let held = Arm::new("iiwa14 held", sub, [PI; 6], [5.0; 6], IkChoice::Auto).unwrap();
    assert_eq!(held.ik.kind(), "spherical");
    crate::ik::assert_nearest_is_the_nearest_of_all(&held.ik, &held.chain, &held, 21);
}
