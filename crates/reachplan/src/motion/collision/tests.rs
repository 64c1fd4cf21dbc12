//! The pruned workpiece queries against a scan of every triangle, and the closed-form segment tests.

use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Triangle};

use super::shapes::Geom;
use super::*;
use crate::robot::{BasePose, Joints};
use crate::robot::{RollStep, presets, random_joints};
use crate::task::scenarios;

/// The paper's robot, the wing scene's model and the same scene's without its workpiece.
fn wing_models() -> (crate::robot::Robot, CollisionModel, CollisionModel) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let scene = scenarios::wing_scene();
    let mut bare = scene.clone();
    bare.workpiece = None;
    let model = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
    let without = CollisionModel::new(&robot, &bare, CollisionParams::default()).unwrap();
    (robot, model, without)
}

/// The workpiece part of [`CollisionModel::clearance`] the long way: every shape against
/// every triangle by parry's distance (no closed form, no bound, no pruning).
fn workpiece_clearance_by_scan(m: &CollisionModel, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> f64 {
    let world = m.in_world(&m.place(q, &m.mount), &base.iso());
    let (mesh, _) = m.mesh.as_ref().expect("a workpiece");
    let mut best = CLEARANCE_CAP_M;
    for (i, p) in world.iter().enumerate() {
        if m.drills(i, p, hole) {
            continue;
        }
        mesh.any(
            |_| true,
            |t| {
                best = best.min(m.shape_distance(i, p, &Pose::IDENTITY, t));
                false
            },
        );
    }
    best
}

#[test]
fn the_pruned_workpiece_clearance_is_the_scan_of_every_triangle() {
    let (robot, model, without) = wing_models();
    // Configurations near the wing: the tool on the holes' axes 0–6 cm out (at the hole
    // itself, drilling it), from a base facing the front; random ones around it.
    let task = scenarios::wing();
    let base = BasePose::new(-0.75, 0.0, 0.0);
    let mut cases: Vec<(Joints, Option<Hole>)> = Vec::new();
    for t in task.targets.iter().filter(|t| t.direction.x > 0.0).step_by(29) {
        let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
        for s in [0.0, 0.01, 0.03, 0.06] {
            let tip = t.position - s * t.direction;
            for c in robot.ik_target(&base, tip, t.direction, RollStep::with_samples(6)) {
                cases.push((c.joints, (s == 0.0).then_some(hole)));
            }
        }
    }
    cases.extend(random_joints(&robot.arm, 300, 7).into_iter().map(|q| (q, None)));
    let mut near = 0;
    for (q, hole) in &cases {
        let got = model.clearance(&base, q, hole.as_ref()).scene_m;
        let rest = without.clearance(&base, q, hole.as_ref()).scene_m;
        let scan = workpiece_clearance_by_scan(&model, &base, q, hole.as_ref());
        let want = rest.min(scan);
        assert!((got - want).abs() < 1e-9, "{q:?}: {got} m, the scan gives {want} m");
        near += usize::from(scan < rest && scan < CLEARANCE_CAP_M);
    }
    assert!(near > 500, "the workpiece decided only {near} of {} clearances", cases.len());
}

/// Whether the workpiece is hit, the long way: every shape (the bit as the model exempts it)
/// against every triangle by parry's intersection test (no node, no bound, no pruning).
fn workpiece_contact_by_scan(m: &CollisionModel, base: &BasePose, q: &Joints, hole: Option<&Hole>) -> bool {
    let world = m.in_world(&m.place(q, &m.mount), &base.iso());
    let (mesh, _) = m.mesh.as_ref().expect("a workpiece");
    world.iter().enumerate().any(|(i, p)| {
        let Some(p) = m.against_workpiece(i, p, hole, m.params.tip_exempt_m) else { return false };
        mesh.any(
            |_| true,
            |t| {
                match &m.shapes[i].geom {
                    Geom::Capsule => query::intersection_test(
                        &Pose::IDENTITY,
                        t,
                        &Pose::IDENTITY,
                        &Capsule::new(p.a, p.b, p.r),
                    ),
                    Geom::Convex { shape, .. } => {
                        query::intersection_test(&Pose::IDENTITY, t, &p.pose(), shape.as_ref())
                    }
                }
                .unwrap_or(true)
            },
        )
    })
}

#[test]
fn the_pruned_workpiece_test_is_the_scan_of_every_triangle() {
    // The tool on the holes' axes from 6 cm out to 2 cm past the surface (at the hole,
    // drilling it: the housing's flat face a bit's length above the surface), and random
    // configurations. A contact counts when the model without the workpiece has none.
    let (robot, model, without) = wing_models();
    let task = scenarios::wing();
    let mut cases: Vec<(BasePose, Joints, Option<Hole>)> = Vec::new();
    // The default plan's three base poses.
    let bases = [(-0.81, 0.31, -3.2f64), (-0.79, -0.59, 24.0), (1.11, -0.10, 180.0)];
    for base in bases.map(|(x, y, yaw)| BasePose::new(x, y, yaw.to_radians())) {
        for t in task.targets.iter().step_by(43) {
            let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
            for s in [-0.02, -0.005, 0.0, 0.002, 0.01, 0.03, 0.06] {
                let tip = t.position - s * t.direction;
                for c in robot.ik_target(&base, tip, t.direction, RollStep::with_samples(6)) {
                    cases.push((base, c.joints, (s <= 0.0).then_some(hole)));
                }
            }
        }
        cases.extend(random_joints(&robot.arm, 300, 8).into_iter().map(|q| (base, q, None)));
    }
    let (mut contacts, mut free) = (0, 0);
    for (base, q, hole) in &cases {
        if without.collides_at(base, q, hole.as_ref()).is_some() {
            continue;
        }
        let got = model.collides_at(base, q, hole.as_ref());
        let scan = workpiece_contact_by_scan(&model, base, q, hole.as_ref());
        assert_eq!(got.is_some(), scan, "{base:?} {q:?} {hole:?}: the model says {got:?}");
        if scan {
            contacts += 1;
        } else {
            free += 1;
        }
    }
    assert!(contacts > 300 && free > 300, "{contacts} workpiece contacts, {free} free of {}", cases.len());
}

#[test]
fn segment_triangle_within_agrees_with_the_distance() {
    let t = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.0
    };
    for _ in 0..20_000 {
        let a = DVec3::new(next(), next(), next());
        let b = DVec3::new(next(), next(), next());
        let reach = 0.5 * (next() + 1.0);
        assert_eq!(
            segment_triangle_within(a, b, &t, reach),
            segment_triangle_distance(a, b, &t) <= reach,
            "{a} {b} {reach}"
        );
    }
}
