//! The workpiece at CAD resolution: the wing's mesh subdivided is the same surface, and the
//! collision model and the plan give the same answers on it (issue #16; timed by
//! `reachplan bench cad`).

use parry3d_f64::shape::Triangle;
use reachplan::glam::DVec3;
use reachplan::motion::collision::{
    Body, CLEARANCE_CAP_M, CollisionModel, CollisionParams, Hole, segment_triangle_distance,
};
use reachplan::plan::Stage;
use reachplan::robot::{BasePose, RollStep, presets, random_joints};
use reachplan::task::{TriMesh, scenarios};

use crate::collision::point_triangle_distance;
use crate::common::{config_to, plan};

fn corners(m: &TriMesh, t: &[u32; 3]) -> [DVec3; 3] {
    t.map(|i| m.vertices[i as usize])
}

fn area(m: &TriMesh) -> f64 {
    m.triangles.iter().map(|t| corners(m, t)).map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length()).sum()
}

/// Edges with how many triangles hold each.
fn edge_counts(m: &TriMesh) -> std::collections::HashMap<(u32, u32), u32> {
    let mut edges = std::collections::HashMap::new();
    for &[a, b, c] in &m.triangles {
        for (i, j) in [(a, b), (b, c), (c, a)] {
            *edges.entry((i.min(j), i.max(j))).or_insert(0) += 1;
        }
    }
    edges
}

#[test]
fn the_subdivided_wing_is_the_same_closed_surface() {
    let coarse = scenarios::wing_mesh();
    let (n, area0) = (coarse.triangles.len(), area(&coarse));
    assert!(edge_counts(&coarse).values().all(|&k| k == 2), "the wing is closed");
    for levels in 1..=3 {
        let fine = coarse.subdivided(levels);
        assert_eq!(fine.triangles.len(), n << (2 * levels));
        assert_eq!(fine.bounds(), coarse.bounds());
        assert!(
            (area(&fine) - area0).abs() <= 1e-9 * area0,
            "{levels} levels: area {} vs {area0}",
            area(&fine)
        );
        // Closed, one midpoint per shared edge: V − E + F = 2 (a sphere's).
        let edges = edge_counts(&fine);
        assert!(edges.values().all(|&k| k == 2), "{levels} levels: an edge not shared by two triangles");
        let euler = fine.vertices.len() as i64 - edges.len() as i64 + fine.triangles.len() as i64;
        assert_eq!(euler, 2);
        // Same winding: each fine triangle's normal points as its coarse parent's (triangles are
        // split in order, 4^levels children per parent).
        for (k, t) in fine.triangles.iter().enumerate() {
            let [a, b, c] = corners(&fine, t);
            let [p, q, r] = corners(&coarse, &coarse.triangles[k >> (2 * levels)]);
            assert!(
                (b - a).cross(c - a).dot((q - p).cross(r - p)) > 0.0,
                "{levels} levels: triangle {k} flipped"
            );
        }
    }
    // Every vertex lies on a coarse triangle.
    let fine = coarse.subdivided(2);
    for v in &fine.vertices {
        let d = coarse
            .triangles
            .iter()
            .map(|t| point_triangle_distance(*v, corners(&coarse, t)))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-12, "vertex {v} is {d} m off the coarse surface");
    }
}

/// The drill robot with the wing scene's collision models on its coarse mesh and on that mesh
/// subdivided 4 times (212 992 triangles).
fn coarse_and_fine_models() -> (reachplan::robot::Robot, [CollisionModel; 2]) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let coarse = scenarios::wing_scene();
    let mut fine = coarse.clone();
    let w = fine.workpiece.as_mut().unwrap();
    w.mesh = w.mesh.subdivided(4);
    let models =
        [&coarse, &fine].map(|s| CollisionModel::new(&robot, s, CollisionParams::default()).unwrap());
    (robot, models)
}

#[test]
fn collision_answers_do_not_depend_on_the_mesh_resolution() {
    let (robot, [a, b]) = coarse_and_fine_models();
    // Base poses facing the wing's front and back, near enough for the arm to reach it.
    let bases = [
        BasePose::new(-0.75, 0.0, 0.0),
        BasePose::new(-0.70, -0.3, 0.2),
        BasePose::new(-0.80, 0.3, -0.3),
        BasePose::new(0.0, -1.05, std::f64::consts::FRAC_PI_2),
    ];
    let mut workpiece = 0;
    for (k, base) in bases.iter().enumerate() {
        for q in random_joints(&robot.arm, 4000, k as u64) {
            let (x, y) = (a.collides(base, &q), b.collides(base, &q));
            assert_eq!(x, y, "at {base:?}, {q:?}");
            workpiece += usize::from(x.is_some_and(|c| c.b == Body::Workpiece));
        }
    }
    assert!(workpiece > 80, "only {workpiece} workpiece contacts: the test tests little");
}

/// The clearance is a distance to the surface, whatever its triangles: the pruned search on
/// the fine mesh (its nodes left out by their oriented boxes, the shapes' projections and GJK)
/// finds what it finds on the coarse one, which a unit test checks against a scan of every
/// triangle. The configurations are the drilling cycle's: the tool on a hole's axis from 6 cm
/// out to the hole itself (and on through it, 1 and 4 cm), where the drill housing's end face
/// is parallel to the surface; the collision test within the margins answers the same on both.
#[test]
fn clearances_do_not_depend_on_the_mesh_resolution() {
    let (robot, [a, b]) = coarse_and_fine_models();
    let task = scenarios::wing();
    let (mut cases, mut near, mut contacts) = (0, 0, 0);
    // Near the default plan's base poses, one facing the wing's front, one its back.
    let bases = [
        (BasePose::new(-0.81, 0.31, -0.056), true),
        (BasePose::new(1.11, -0.1, std::f64::consts::PI), false),
    ];
    for (base, front) in bases {
        for t in task.targets.iter().filter(|t| (t.direction.x > 0.0) == front).step_by(11) {
            let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
            for s in [-0.04, -0.01, 0.0, 0.005, 0.02, 0.04, 0.06] {
                let tip = t.position - s * t.direction;
                for c in robot.ik_target(&base, tip, t.direction, RollStep::with_samples(4)) {
                    let h = (s <= 0.0).then_some(&hole);
                    let (x, y) = (a.clearance(&base, &c.joints, h), b.clearance(&base, &c.joints, h));
                    assert!(
                        (x.scene_m - y.scene_m).abs() < 1e-7 && x.self_m == y.self_m,
                        "at {base:?}, {:?}: {x:?} on the coarse mesh, {y:?} on the fine one",
                        c.joints
                    );
                    // And so does a collision within the margins (the same search, a yes/no).
                    let (p, q) = (a.collides_at(&base, &c.joints, h), b.collides_at(&base, &c.joints, h));
                    assert_eq!(p, q, "at {base:?}, {:?}", c.joints);
                    cases += 1;
                    near += usize::from(x.scene_m < CLEARANCE_CAP_M);
                    contacts += usize::from(p.is_some_and(|c| c.b == Body::Workpiece));
                }
            }
        }
    }
    assert!(near > 300 && near * 2 > cases, "only {near} of {cases} clearances near the wing");
    eprintln!(
        "{cases} configurations: {near} within {CLEARANCE_CAP_M} m of the wing, {contacts} within the margin"
    );
    assert!(contacts > 20, "only {contacts} configurations within the margin of the wing");
}

#[test]
fn the_subdivided_wing_plans_as_the_coarse_one() {
    let coarse = scenarios::wing();
    let mut fine = coarse.clone();
    let w = fine.scene.workpiece.as_mut().unwrap();
    w.mesh = w.mesh.subdivided(3);
    let config = config_to(Stage::Motion);
    let [a, b] = [&coarse, &fine].map(|t| plan(t, &config).plan);
    let bases = |p: &reachplan::plan::Plan| p.clusters.iter().map(|c| c.base).collect::<Vec<_>>();
    assert_eq!(bases(&a), bases(&b));
    assert_eq!(a.visits, b.visits);
    assert_eq!(a.trajectory, b.trajectory);
}

#[test]
fn segment_triangle_distances() {
    let t = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
    let d = |a: [f64; 3], b: [f64; 3]| segment_triangle_distance(DVec3::from(a), DVec3::from(b), &t);
    assert_eq!(d([0.2, 0.2, -1.0], [0.2, 0.2, 1.0]), 0.0);
    assert!((d([0.2, 0.2, 0.5], [0.3, 0.2, 2.0]) - 0.5).abs() < 1e-15);
    assert!((d([2.0, 0.0, 0.0], [3.0, 0.0, 0.0]) - 1.0).abs() < 1e-15);
    assert!((d([-1.0, -1.0, 0.0], [-1.0, -1.0, 0.0]) - 2f64.sqrt()).abs() < 1e-15);
    // Passing over an edge, above the plane.
    assert!((d([0.5, 0.5, 0.3], [0.5, 0.5, 0.3]) - 0.3).abs() < 1e-15);
    assert!((d([1.0, 1.0, -1.0], [1.0, 1.0, 1.0]) - 0.5f64.sqrt()).abs() < 1e-15);
    // A degenerate triangle: its edges.
    let line = Triangle::new(DVec3::ZERO, DVec3::X, 2.0 * DVec3::X);
    assert!((segment_triangle_distance(DVec3::Y, DVec3::Y, &line) - 1.0).abs() < 1e-15);
}
