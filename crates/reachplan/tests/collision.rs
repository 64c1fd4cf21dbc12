//! ⑦ Collision model and RRT-Connect on the paper's robot and the wing scene.

use std::collections::BTreeMap;
use std::io::Write;

use reachplan::glam::DVec3;
use reachplan::motion::collision::{Body, CollisionModel, CollisionParams, Hole, lerp, segment_distance};
use reachplan::motion::rrt::{RrtParams, RrtStatus, rrt_connect};
use reachplan::plan::{self, PlanConfig};
use reachplan::robot::{BasePose, Joints, Robot, presets};
use reachplan::task::scenarios;
use reachplan::task::{BoxObstacle, FloorRegion, Scene, TriMesh, Workpiece};

const STANDOFF_M: f64 = 0.04;

fn robot() -> Robot {
    presets::preset("vs087-ridgeback-drill").unwrap()
}

fn wing_model(robot: &Robot) -> CollisionModel {
    CollisionModel::new(robot, &scenarios::wing_scene(), CollisionParams::default()).unwrap()
}

/// The wing scene's model without its workpiece (the table alone).
fn bare_wing_model(robot: &Robot) -> CollisionModel {
    let mut bare = scenarios::wing_scene();
    bare.workpiece = None;
    CollisionModel::new(robot, &bare, CollisionParams::default()).unwrap()
}

fn deg(q: [f64; 6]) -> Joints {
    reachplan::robot::Joints::from(q.map(f64::to_radians))
}

/// Reported past the harness's capture, so that `cargo test` shows the measured numbers.
fn report(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

#[test]
fn the_home_pose_is_free_in_the_wing_scene() {
    let robot = robot();
    let m = wing_model(&robot);
    let c = m.collides(&robot.home.base, &robot.home.arm);
    assert_eq!(c, None, "{:?}", c.map(|c| m.describe(&c)));
    // The zero configuration (arm straight up) is free too, and far from the wing.
    assert_eq!(m.collides(&robot.home.base, &reachplan::robot::Joints::from([0.0; 6])), None);
}

#[test]
fn the_checked_self_pairs_exclude_adjacent_links_and_the_column_on_the_base() {
    let m = wing_model(&robot());
    let pairs = m.self_pairs();
    // 9 capsules and the base: 45 pairs, less 5 link–link, 3 flange–tool and 3 tool–tool
    // neighbours and the column on the base; none overlaps at the zero configuration.
    assert_eq!(pairs.len(), 33);
    for (a, b) in &pairs {
        if let (Body::Link(i), Body::Link(j)) = (a, b) {
            assert!(i.abs_diff(*j) >= 2, "{a:?}–{b:?} are adjacent");
        }
        assert_ne!((*a, *b), (Body::Link(0), Body::Base));
    }
    // The drill can hit the forearm and the upper arm; the wrist can hit the base.
    for want in [(Body::Link(3), Body::Tool(1)), (Body::Link(2), Body::Tool(1)), (Body::Link(4), Body::Base)]
    {
        assert!(pairs.contains(&want), "{want:?} is not checked: {pairs:?}");
    }
}

#[test]
fn an_arm_folded_down_into_the_base_collides_with_the_base() {
    let robot = robot();
    let m = wing_model(&robot);
    // Upper arm bent back to horizontal, forearm folded down: the wrist drops onto the base top.
    let q = deg([0.0, -90.0, -90.0, 0.0, 0.0, 0.0]);
    let c = m.collides(&robot.home.base, &q).expect("folded arm must collide");
    assert_eq!(c.b, Body::Base, "{}", m.describe(&c));
}

#[test]
fn an_arm_driven_into_the_table_collides_with_the_table() {
    let robot = robot();
    let scene = scenarios::wing_scene();
    let m = wing_model(&robot);
    let table = scene.obstacles.iter().position(|b| b.name == "table").unwrap() as u32;
    // Base facing the table (+x), 0.10 m from its front edge; the arm reaches forward and down.
    let base = BasePose::new(-0.25 - 0.48 - 0.10, 0.0, 0.0);
    assert_eq!(m.collides(&base, &reachplan::robot::Joints::from([0.0; 6])), None);
    let q = deg([0.0, 75.0, 45.0, 0.0, 30.0, 0.0]);
    let c = m.collides(&base, &q).expect("arm in the table must collide");
    assert_eq!(c.b, Body::Obstacle(table), "{}", m.describe(&c));
}

#[test]
fn the_wing_mesh_holds_every_target_and_is_closed() {
    let task = scenarios::wing();
    let mesh = scenarios::wing_mesh();
    let tri = |t: &[u32; 3]| t.map(|i| mesh.vertices[i as usize]);
    for target in &task.targets {
        let d = mesh
            .triangles
            .iter()
            .map(|t| point_triangle_distance(target.position, tri(t)))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-6, "{} is {d} m off the mesh", target.name);
    }
    // Closed and outward: every edge in two triangles, once each way; positive volume.
    let mut edges = std::collections::HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!((n, edges.get(&(b, a)).copied()), (1, Some(1)), "edge {a}–{b}");
    }
    let volume: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = tri(t);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    assert!(volume > 0.0, "volume {volume}");
    let (lo, hi) = mesh.bounds().unwrap();
    assert!((lo.z - 0.75).abs() < 1e-12 && hi.z < 1.11 && lo.x > -0.01 && hi.x <= 0.30 + 1e-12, "{lo} {hi}");
    assert_eq!(mesh.triangles.len(), 832);
    assert!(task.scene.workpiece.is_some());
}

/// Distance from a point to a triangle (Ericson, Real-Time Collision Detection, 5.1.5), written
/// here apart from the library's.
pub(crate) fn point_triangle_distance(p: DVec3, [a, b, c]: [DVec3; 3]) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (p - a).length();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (p - b).length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (p - (a + ab * (d1 / (d1 - d3)))).length();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (p - c).length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (p - (a + ac * (d2 / (d2 - d6)))).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))))).length();
    }
    let denom = 1.0 / (va + vb + vc);
    (p - (a + ab * (vb * denom) + ac * (vc * denom))).length()
}

/// The clusters only: these tests look at the cluster stage's base poses.
/// Without a standoff, the paper's composition (no drilling cycle: the bit's end is exempt).
fn plan_config(standoff_m: f64) -> PlanConfig {
    let c = crate::common::config_to(plan::Stage::Cluster);
    let motion = reachplan::motion::trajectory::MotionParams {
        drill_cycle: if standoff_m > 0.0 {
            reachplan::motion::trajectory::DrillCycle::Drill
        } else {
            reachplan::motion::trajectory::DrillCycle::Off
        },
        ..c.motion
    };
    PlanConfig { standoff_m, motion, ..c }
}

/// For every target of a plan's clusters, the IK configurations at the standoff tip from its
/// cluster's base: (collision-free, all, targets with none free, contacts by name).
fn wing_ik_census(plan_standoff_m: f64) -> (usize, usize, usize, Vec<String>, BTreeMap<String, usize>) {
    let robot = robot();
    let task = scenarios::wing();
    let o = crate::common::plan(&task, &plan_config(plan_standoff_m));
    let m = wing_model(&robot);
    let (mut total, mut free) = (0usize, 0usize);
    let mut reasons = BTreeMap::<String, usize>::new();
    let mut lost = Vec::new();
    for c in &o.plan.clusters {
        for &t in &c.targets {
            let target = &task.targets[t];
            let tip = target.position - STANDOFF_M * target.direction;
            let configs = robot.ik_target(&c.base, tip, target.direction, crate::common::ROLL_30);
            let mut any = false;
            for q in &configs {
                total += 1;
                match m.collides(&c.base, &q.joints) {
                    None => {
                        free += 1;
                        any = true;
                    }
                    Some(contact) => *reasons.entry(m.describe(&contact)).or_default() += 1,
                }
            }
            if !any {
                lost.push(target.name.clone());
            }
        }
    }
    (o.plan.clusters.len(), free, total, lost, reasons)
}

#[test]
fn every_wing_target_keeps_a_free_configuration_at_its_cluster_base() {
    // Clusters planned for the standoff tips, and the default plan (tips on the holes).
    for plan_standoff in [STANDOFF_M, 0.0] {
        let (clusters, free, total, lost, reasons) = wing_ik_census(plan_standoff);
        report(&format!(
            "wing (plan standoff {plan_standoff} m, {clusters} clusters): {free} of {total} IK configurations \
             at the {STANDOFF_M} m standoff are collision-free ({:.1} %); contacts: {reasons:?}",
            100.0 * free as f64 / total as f64
        ));
        assert!(lost.is_empty(), "{} targets have no collision-free configuration: {lost:?}", lost.len());
    }
}

#[test]
fn the_wing_mesh_does_not_change_the_plan() {
    let with = scenarios::wing();
    let mut without = with.clone();
    without.scene.workpiece = None;
    // The clusters only: the motion stage does see the mesh.
    let config = plan_config(0.0);
    let run = |task| crate::common::plan(task, &config).plan;
    let (a, b) = (run(&with), run(&without));
    assert_eq!(a.clusters, b.clusters);
    assert_eq!(a.metrics, b.metrics);
    // The robust cover of the IK-exact bigraph (the default).
    assert_eq!(a.clusters.len(), 3);
}

pub fn box_scene(obstacles: Vec<BoxObstacle>) -> Scene {
    Scene {
        floor: FloorRegion { x_m: [-1.0, 1.0], y_m: [-1.0, 1.0], grid_m: 0.1 },
        obstacles,
        keep_out: Vec::new(),
        workpiece: None,
        base_home: None,
        arm_home: None,
    }
}

/// Two free configurations on either side of a thin plate in front of the robot.
fn plate_case() -> (Robot, Scene, BasePose, Joints, Joints) {
    let robot = robot();
    let plate = BoxObstacle {
        name: "plate".into(),
        min: DVec3::new(0.55, -0.005, 0.6),
        max: DVec3::new(1.2, 0.005, 1.6),
        yaw: 0.0,
    };
    let base = BasePose::default();
    let q0 = deg([-40.0, 30.0, 60.0, 0.0, 60.0, 0.0]);
    let q1 = deg([40.0, 30.0, 60.0, 0.0, 60.0, 0.0]);
    (robot, box_scene(vec![plate]), base, q0, q1)
}

#[test]
fn the_segment_check_catches_a_thin_plate_between_two_free_configurations() {
    let (robot, scene, base, q0, q1) = plate_case();
    let m = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
    assert_eq!(m.collides(&base, &q0), None);
    assert_eq!(m.collides(&base, &q1), None);
    let hit = m.first_collision_on_segment(&base, &q0, &q1).expect("the plate lies across the segment");
    assert_eq!(hit.contact.b, Body::Obstacle(0));
    assert!(hit.s > 0.0 && hit.s < 1.0);
    assert!(!m.segment_is_free(&base, &q0, &q1));
    // Every sample before the hit is free, and the samples are as fine as the bound says.
    let n = m.segment_steps(&q0, &q1).unwrap();
    assert!(m.swept_bound_m(&q0, &q1) / n as f64 <= m.params().resolution_m + 1e-12);
    let first = (hit.s * n as f64).round() as usize;
    for i in 0..first {
        assert_eq!(m.collides(&base, &lerp(&q0, &q1, i as f64 / n as f64)), None);
    }
    // Without the plate the segment is free.
    let free = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    assert!(free.segment_is_free(&base, &q0, &q1));
    assert_eq!(free.first_collision_on_segment(&base, &q0, &q1), None);
}

/// The longest path any of `points(q)` travels along the straight joint segment `q0`–`q1`,
/// summed over `steps` equal steps.
fn longest_travel(points: &dyn Fn(&Joints) -> Vec<DVec3>, q0: &Joints, q1: &Joints, steps: usize) -> f64 {
    let mut prev = points(q0);
    let mut travelled = vec![0.0; prev.len()];
    for i in 1..=steps {
        let p = points(&lerp(q0, q1, i as f64 / steps as f64));
        for k in 0..p.len() {
            travelled[k] += (p[k] - prev[k]).length();
        }
        prev = p;
    }
    travelled.iter().copied().fold(0.0, f64::max)
}

#[test]
fn the_swept_bound_holds_for_every_robot_point() {
    // Sampled check of the bound: FK of link and tool end points at fine steps never move
    // farther between samples than the bound allows.
    let robot = robot();
    let m = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    let qs = reachplan::robot::random_joints(&robot.arm, 40, 7);
    for w in qs.windows(2) {
        let bound = m.swept_bound_m(&w[0], &w[1]);
        let points = |q: &Joints| -> Vec<DVec3> {
            let f = robot.arm.link_frames(q);
            let mut v: Vec<DVec3> = f.iter().map(|t| t.translation).collect();
            for c in &m.geometry().tool {
                // A capsule's ends; a cylinder's (the drill housing's) ends on its axis.
                let (a, b) = match (c.capsule(), &c.kind) {
                    (Some((a, b, _)), _) => (a, b),
                    (None, ShapeKind::Cylinder { half_length_m: h, .. }) => {
                        (c.pose.transform_point(-h * DVec3::Z), c.pose.transform_point(h * DVec3::Z))
                    }
                    (None, _) => (c.pose.translation, c.pose.translation),
                };
                v.push(f[6].transform_point(a));
                v.push(f[6].transform_point(b));
            }
            v
        };
        let longest = longest_travel(&points, &w[0], &w[1], 200);
        assert!(longest <= bound + 1e-9, "a point travels {longest} m, bound {bound} m");
    }
}

#[test]
fn rrt_connect_goes_around_a_plate_and_is_deterministic() {
    let (robot, scene, base, q0, q1) = plate_case();
    let m = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
    let params = RrtParams { seed: 3, ..RrtParams::default() };
    let t = std::time::Instant::now();
    let r = rrt_connect(&m, &base, &q0, &q1, &params).unwrap();
    let elapsed = t.elapsed().as_secs_f64();
    assert_eq!(r.status, RrtStatus::Found);
    assert_eq!((r.path[0], *r.path.last().unwrap()), (q0, q1));
    for w in r.path.windows(2) {
        assert!(m.segment_is_free(&base, &w[0], &w[1]));
        assert_eq!(m.first_collision_on_segment(&base, &w[0], &w[1]), None);
    }
    for q in &r.path {
        assert!(robot.arm.within_limits(q));
    }
    assert!(r.length_rad <= r.raw_length_rad + 1e-12);
    report(&format!(
        "rrt (plate): {} iterations, {} nodes, {} → {} points, {:.2} → {:.2} rad, {:.1} ms",
        r.iterations,
        r.nodes,
        r.raw_points,
        r.path.len(),
        r.raw_length_rad,
        r.length_rad,
        1e3 * elapsed
    ));
    let again = rrt_connect(&m, &base, &q0, &q1, &params).unwrap();
    assert_eq!(again, r);
    let other = rrt_connect(&m, &base, &q0, &q1, &RrtParams { seed: 4, ..params }).unwrap();
    assert_eq!(other.status, RrtStatus::Found);
}

#[test]
fn rrt_connect_reports_why_it_fails() {
    let (robot, scene, base, q0, q1) = plate_case();
    let m = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
    let p = RrtParams::default();
    let mut out = q0;
    out[1] = 10.0;
    assert_eq!(rrt_connect(&m, &base, &out, &q1, &p).unwrap().status, RrtStatus::StartOutOfLimits);
    assert_eq!(rrt_connect(&m, &base, &q0, &out, &p).unwrap().status, RrtStatus::GoalOutOfLimits);
    let inside = deg([0.0, 30.0, 60.0, 0.0, 60.0, 0.0]);
    assert!(matches!(
        rrt_connect(&m, &base, &inside, &q1, &p).unwrap().status,
        RrtStatus::StartInCollision(_)
    ));
    assert!(matches!(
        rrt_connect(&m, &base, &q0, &inside, &p).unwrap().status,
        RrtStatus::GoalInCollision(_)
    ));
    let tiny = RrtParams { max_iterations: 1, shortcut_iterations: 0, ..p };
    let r = rrt_connect(&m, &base, &q0, &q1, &tiny).unwrap();
    assert_eq!((r.status, r.path.len(), r.iterations), (RrtStatus::BudgetExhausted, 0, 1));
    assert!(rrt_connect(&m, &base, &q0, &q1, &RrtParams { step_rad: 0.0, ..p }).is_err());
    assert!(rrt_connect(&m, &base, &q0, &q1, &RrtParams { step_rad: f64::NAN, ..p }).is_err());
}

#[test]
fn degenerate_input_is_refused_or_reported_never_a_panic() {
    let robot = robot();
    let scene = scenarios::wing_scene();
    for bad in [
        CollisionParams { margin_m: -0.01, ..CollisionParams::default() },
        CollisionParams { margin_m: f64::NAN, ..CollisionParams::default() },
        CollisionParams { resolution_m: 0.0, ..CollisionParams::default() },
        CollisionParams { tip_exempt_m: f64::INFINITY, ..CollisionParams::default() },
    ] {
        assert!(CollisionModel::new(&robot, &scene, bad).is_err(), "{bad:?}");
    }
    let mesh_scene = |mesh: TriMesh| Scene {
        workpiece: Some(Workpiece { source: "bad.stl".into(), mesh }),
        ..box_scene(vec![])
    };
    let out_of_range = TriMesh { vertices: vec![DVec3::ZERO, DVec3::X], triangles: vec![[0, 1, 2]] };
    let e = CollisionModel::new(&robot, &mesh_scene(out_of_range), CollisionParams::default()).unwrap_err();
    assert!(e.to_string().contains("bad.stl"), "{e}");
    let nan = TriMesh { vertices: vec![DVec3::ZERO, DVec3::X, DVec3::NAN], triangles: vec![[0, 1, 2]] };
    assert!(CollisionModel::new(&robot, &mesh_scene(nan), CollisionParams::default()).is_err());
    // Empty and zero-area meshes, inverted and flat boxes are accepted.
    let m = CollisionModel::new(&robot, &mesh_scene(TriMesh::default()), CollisionParams::default()).unwrap();
    assert_eq!(m.collides(&robot.home.base, &robot.home.arm), None);
    let flat = TriMesh { vertices: vec![DVec3::splat(0.5); 3], triangles: vec![[0, 1, 2]] };
    let m = CollisionModel::new(&robot, &mesh_scene(flat), CollisionParams::default()).unwrap();
    let _ = m.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6]));
    let boxes = vec![
        BoxObstacle { name: "inverted".into(), min: DVec3::splat(1.0), max: DVec3::splat(0.5), yaw: 0.0 },
        BoxObstacle {
            name: "flat".into(),
            min: DVec3::new(0.5, 0.5, 0.0),
            max: DVec3::new(0.5, 0.6, 0.1),
            yaw: 0.0,
        },
    ];
    let m = CollisionModel::new(&robot, &box_scene(boxes), CollisionParams::default()).unwrap();
    let _ = m.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6]));
    // Non-finite joints and base poses are contacts of InvalidInput; so are endless segments.
    let m = wing_model(&robot);
    let invalid =
        Some(reachplan::motion::collision::Contact { a: Body::InvalidInput, b: Body::InvalidInput });
    assert_eq!(m.collides(&robot.home.base, &reachplan::robot::Joints::from([f64::NAN; 6])), invalid);
    assert_eq!(
        m.collides(&BasePose::new(f64::INFINITY, 0.0, 0.0), &reachplan::robot::Joints::from([0.0; 6])),
        invalid
    );
    let far = reachplan::robot::Joints::from([1e300; 6]);
    assert_eq!(
        m.first_collision_on_segment(&robot.home.base, &reachplan::robot::Joints::from([0.0; 6]), &far)
            .map(|h| h.contact),
        invalid
    );
    assert!(!m.segment_is_free(&robot.home.base, &reachplan::robot::Joints::from([0.0; 6]), &far));
    // A zero-length segment is one sample.
    assert_eq!(m.segment_steps(&robot.home.arm, &robot.home.arm), Some(1));
    assert!(m.segment_is_free(&robot.home.base, &robot.home.arm, &robot.home.arm));
    // Arms without a base or tool work too.
    for name in ["vs087", "kr6r900sixx", "irb2400", "ur5e"] {
        let r = presets::preset(name).unwrap();
        let m = CollisionModel::new(&r, &box_scene(vec![]), CollisionParams::default()).unwrap();
        assert_eq!(m.collides(&r.home.base, &reachplan::robot::Joints::from([0.0; 6])), None, "{name}");
        // The sampled matrix checks what the old rule (not adjacent, apart at the zero
        // configuration) checked: whatever always touches touches at zero too (the KR 6's short
        // links: J2 sits 2.5 cm off J1, the elbow link is 3.5 cm long).
        for p in m.self_pair_matrix() {
            assert!(p.rule != PairRule::AlwaysTouching || p.touching_at_zero, "{name}: {p:?}");
        }
    }
}

#[test]
fn segment_distance_handles_parallel_and_degenerate_segments() {
    let d = segment_distance(DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1.0, 0.0), DVec3::new(1.0, 1.0, 0.0));
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(DVec3::ZERO, DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0));
    assert!((d - 2.0).abs() < 1e-12);
    let d = segment_distance(DVec3::ZERO, DVec3::X, DVec3::new(0.5, -1.0, 1.0), DVec3::new(0.5, 1.0, 1.0));
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(DVec3::ZERO, DVec3::X, DVec3::new(3.0, 0.0, 0.0), DVec3::new(4.0, 0.0, 0.0));
    assert!((d - 2.0).abs() < 1e-12);
}

#[test]
fn the_bit_touches_the_workpiece_only_at_its_own_hole() {
    let robot = robot();
    let task = scenarios::wing();
    // The default plan's first base pose (0.75 m would bring the base within 2 cm of the table).
    let base = BasePose::new(-0.81, 0.0, 0.0);
    let target = &task.targets[9 * 24 + 12]; // row 10, middle of the span
    let neighbour = &task.targets[9 * 24 + 13];
    // The default margins: the flat-nosed housing ends 5 cm behind the tip, clear of a 1 cm margin.
    let params = CollisionParams::default();
    let m = CollisionModel::new(&robot, &scenarios::wing_scene(), params).unwrap();
    let exempt = CollisionModel::new(
        &robot,
        &scenarios::wing_scene(),
        CollisionParams { tip_exempt_m: 0.03, ..params },
    )
    .unwrap();
    let hole = |t: &reachplan::task::Target| Hole {
        point: t.position,
        direction: t.direction,
        radius_m: params.hole_radius_m,
    };
    // The tool tip on the hole itself: every configuration touches the workpiece (the bit),
    // unless the bit drills that hole (or its end is exempt everywhere); the neighbouring hole's
    // cylinder does not exempt it.
    let configs = robot.ik_target(&base, target.position, target.direction, crate::common::ROLL_30);
    assert!(!configs.is_empty());
    let contacts: Vec<String> = configs
        .iter()
        .filter_map(|q| m.collides_at(&base, &q.joints, Some(&hole(target))))
        .map(|c| m.describe(&c))
        .collect();
    assert!(contacts.len() < configs.len(), "every configuration collides at its own hole: {contacts:?}");
    assert!(configs.iter().all(|q| m.collides(&base, &q.joints).is_some()));
    assert!(configs.iter().all(|q| m.collides_at(&base, &q.joints, Some(&hole(neighbour))).is_some()));
    assert!(configs.iter().any(|q| m.collides(&base, &q.joints).map(|c| c.b) == Some(Body::Workpiece)));
    assert!(configs.iter().any(|q| exempt.collides(&base, &q.joints).is_none()));
    // A move that never drills tests the whole bit, whatever the exemption.
    assert!(configs.iter().all(|q| exempt.collides_strict(&base, &q.joints).is_some()));
    // Clearance at its own hole: the bit left out, the rest keeps the margin.
    let free =
        configs.iter().find(|q| m.collides_at(&base, &q.joints, Some(&hole(target))).is_none()).unwrap();
    let c = m.clearance(&base, &free.joints, Some(&hole(target)));
    assert!(c.scene_m >= params.margin_m && c.self_m >= params.self_margin_m, "{c:?}");
    assert_eq!(m.clearance(&base, &free.joints, None).scene_m, 0.0, "the bit touches the surface");
}

// ---- General shapes (#15): a robot built from shapes on a simple chain ----

use reachplan::motion::collision::{PairRule, SELF_PAIR_SAMPLES};
use reachplan::robot::geometry::{FLANGE, Shape, ShapeKind};
use reachplan::robot::{Arm, Home, IkChoice, Iso3, OpwParams, RobotGeometry};

/// A vertical arm: J2 0.4 m up, upper arm 0.5 m, forearm 0.4 m, flange 0.1 m past the wrist.
pub fn simple_arm() -> Arm {
    let opw = OpwParams {
        a1: 0.0,
        a2: 0.0,
        b: 0.0,
        c1: 0.4,
        c2: 0.5,
        c3: 0.4,
        c4: 0.1,
        offsets: [0.0; 6],
        sign_corrections: [1; 6],
    };
    let limits = [
        [-170f64, 170.0],
        [-170.0, 170.0],
        [-170.0, 170.0],
        [-180.0, 180.0],
        [-120.0, 120.0],
        [-360.0, 360.0],
    ];
    let chain = opw.chain(limits.map(|l| l.map(f64::to_radians)), [None; 6]);
    Arm::new("simple", chain, [1.0; 6], [5.0; 6], IkChoice::Auto).unwrap()
}

fn shape(name: &str, frame: usize, at: DVec3, kind: ShapeKind) -> Shape {
    Shape { name: name.into(), frame, pose: Iso3::from_translation(at), kind }
}

/// A box of half extents `h` as hull points (8 corners).
fn box_points(h: DVec3) -> Vec<DVec3> {
    (0..8)
        .map(|i| {
            let s = |b: usize| if i & b == 0 { -1.0 } else { 1.0 };
            DVec3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
        })
        .collect()
}

fn frame_names() -> Vec<String> {
    [
        "base_link",
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
    ]
    .map(String::from)
    .to_vec()
}

/// Shapes on frames 0–3 and 6 (frames 4 and 5 get capsules), a box and a capsule on the tool.
fn shape_robot() -> (Robot, Vec<String>) {
    let links = vec![
        shape(
            "base_link",
            0,
            DVec3::new(0.0, 0.0, 0.15),
            ShapeKind::Cylinder { radius_m: 0.12, half_length_m: 0.15 },
        ),
        shape("shoulder_link", 1, DVec3::new(0.0, 0.0, 0.4), ShapeKind::Sphere { radius_m: 0.1 }),
        shape(
            "upper_arm_link",
            2,
            DVec3::new(0.0, 0.0, 0.25),
            ShapeKind::Cuboid { half_extents_m: DVec3::new(0.05, 0.05, 0.25) },
        ),
        shape(
            "forearm_link",
            3,
            DVec3::new(0.0, 0.0, 0.2),
            ShapeKind::ConvexHull { points: box_points(DVec3::new(0.04, 0.04, 0.18)), mesh: None },
        ),
        // Two spheres at the wrist centre, on frames 4 and 6: they overlap whatever the joints.
        shape("wrist_3_link", 6, DVec3::ZERO, ShapeKind::Sphere { radius_m: 0.04 }),
        shape("wrist_1_link", 4, DVec3::ZERO, ShapeKind::Sphere { radius_m: 0.05 }),
    ];
    let tool = vec![
        Shape {
            name: "probe body".into(),
            frame: FLANGE,
            pose: Iso3::from_translation(DVec3::new(0.0, 0.0, 0.05)),
            kind: ShapeKind::Cuboid { half_extents_m: DVec3::new(0.02, 0.02, 0.05) },
        },
        Shape::tool_capsule("probe tip", DVec3::new(0.0, 0.0, 0.1), DVec3::new(0.0, 0.0, 0.15), 0.005),
    ];
    let (geometry, notes) =
        RobotGeometry::from_shapes(frame_names(), links, tool, [0.08, 0.07, 0.06, 0.05, 0.045, 0.04])
            .unwrap();
    let robot = Robot {
        name: "shapes".into(),
        arm: simple_arm(),
        mount: Iso3::IDENTITY,
        tool: Iso3::from_translation(DVec3::new(0.0, 0.0, 0.15)),
        base: None,
        home: Home { base: BasePose::default(), arm: reachplan::robot::Joints::from([0.0; 6]) },
        home_source: Default::default(),
        geometry,
    };
    (robot, notes)
}

#[test]
fn a_robot_of_shapes_collides_where_its_shapes_meet_and_not_elsewhere() {
    let (robot, notes) = shape_robot();
    // Only wrist_2 (frame 5) has no shape: its capsule stands in, said once.
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].contains("wrist_2_link") && notes[0].contains("frame 5"), "{notes:?}");
    let m = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    // Straight up, and bent forward: free.
    assert_eq!(m.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6])), None);
    let bent = deg([30.0, 45.0, 60.0, 0.0, 30.0, 0.0]);
    let c = m.collides(&BasePose::default(), &bent);
    assert_eq!(c, None, "{:?}", c.map(|c| m.describe(&c)));
    // Forearm folded back down along the upper arm: the wrist (its hull, named after its URDF
    // link) meets the shoulder sphere within the 5 mm self margin.
    let folded = deg([0.0, 0.0, 165.0, 0.0, 0.0, 0.0]);
    let c = m.collides(&BasePose::default(), &folded).expect("folded arm collides");
    assert_eq!(m.describe(&c), "shoulder_link ↔ wrist_1_link");
    assert!(m.self_pairs().contains(&(c.a, c.b)));
    // An obstacle beside the forearm's hull.
    let m = CollisionModel::new(&robot, &box_scene(vec![post_box()]), CollisionParams::default()).unwrap();
    let c = m
        .collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6]))
        .expect("1 cm margin reaches the post");
    assert_eq!(m.describe(&c), "forearm_link ↔ post");
    let bare = CollisionModel::new(
        &robot,
        &box_scene(vec![post_box()]),
        CollisionParams { margin_m: 0.0, ..CollisionParams::default() },
    )
    .unwrap();
    assert_eq!(
        bare.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6])),
        None,
        "5 mm from the post without a margin"
    );
}

fn post_box() -> BoxObstacle {
    BoxObstacle::new("post", DVec3::new(0.045, -0.02, 1.0), DVec3::new(0.2, 0.02, 1.1))
}

/// A robot whose one shape (of `kind`, at (1, 0, 1) in the arm root, turned by `turn`) faces a
/// box obstacle `gap` beyond x = 1.1.
fn margin_case(kind: ShapeKind, turn: reachplan::glam::DQuat, gap: f64, margin: f64) -> Option<Body> {
    let mut s = shape("probe", 0, DVec3::new(1.0, 0.0, 1.0), kind);
    s.pose.rotation = turn;
    let (geometry, _) = RobotGeometry::from_shapes(frame_names(), vec![s], vec![], [0.05; 6]).unwrap();
    let robot = Robot { geometry, ..shape_robot().0 };
    let wall = BoxObstacle {
        name: "wall".into(),
        min: DVec3::new(1.1 + gap, -0.05, 0.95),
        max: DVec3::new(1.3, 0.05, 1.05),
        yaw: 0.0,
    };
    let m = CollisionModel::new(
        &robot,
        &box_scene(vec![wall]),
        CollisionParams { margin_m: margin, ..Default::default() },
    )
    .unwrap();
    m.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6])).map(|c| {
        assert_eq!((m.name(c.a), c.b), ("probe", Body::Obstacle(0)));
        c.a
    })
}

#[test]
fn every_shape_kind_keeps_its_margin_from_a_box() {
    use reachplan::glam::DQuat;
    let quarter = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    // Each reaches x = 1.1 in the arm root frame (the hull and the box turned a quarter about z).
    let kinds = [
        ("sphere", ShapeKind::Sphere { radius_m: 0.1 }, DQuat::IDENTITY),
        ("box", ShapeKind::Cuboid { half_extents_m: DVec3::new(0.2, 0.1, 0.3) }, quarter),
        ("cylinder", ShapeKind::Cylinder { radius_m: 0.1, half_length_m: 0.2 }, DQuat::IDENTITY),
        (
            "hull",
            ShapeKind::ConvexHull { points: box_points(DVec3::new(0.2, 0.1, 0.1)), mesh: None },
            quarter,
        ),
        (
            "capsule",
            ShapeKind::Capsule { a: DVec3::new(0.0, 0.0, -0.1), b: DVec3::new(0.0, 0.0, 0.1), radius_m: 0.1 },
            DQuat::IDENTITY,
        ),
    ];
    let eps = 1e-5;
    for (name, kind, turn) in kinds {
        for margin in [0.0, 0.02] {
            if margin > 0.0 {
                assert!(
                    margin_case(kind.clone(), turn, margin - eps, margin).is_some(),
                    "{name}: gap margin − ε"
                );
            }
            assert!(
                margin_case(kind.clone(), turn, margin + eps, margin).is_none(),
                "{name}: gap margin + ε"
            );
        }
        assert!(margin_case(kind.clone(), turn, -eps, 0.0).is_some(), "{name}: overlapping by ε");
    }
}

/// A 0.1 m sphere at (1, 0, 1) against a 0.30 × 0.04 × 0.2 m box whose near face is `gap`
/// beyond x = 1.1 once the box is turned by `yaw` (a quarter turn stands it across the x axis):
/// the clearance, and whether the model finds a collision.
fn turned_box_case(yaw: f64, gap: f64) -> (f64, bool) {
    let kind = ShapeKind::Sphere { radius_m: 0.1 };
    let s = shape("probe", 0, DVec3::new(1.0, 0.0, 1.0), kind);
    let (geometry, _) = RobotGeometry::from_shapes(frame_names(), vec![s], vec![], [0.05; 6]).unwrap();
    let robot = Robot { geometry, ..shape_robot().0 };
    let centre = DVec3::new(1.1 + gap + 0.02, 0.0, 1.0);
    let half = DVec3::new(0.15, 0.02, 0.1);
    let wall = BoxObstacle { yaw, ..BoxObstacle::new("wall", centre - half, centre + half) };
    let params = CollisionParams { margin_m: 0.0, ..Default::default() };
    let m = CollisionModel::new(&robot, &box_scene(vec![wall]), params).unwrap();
    let (base, q) = (BasePose::default(), reachplan::robot::Joints::from([0.0; 6]));
    (m.clearance(&base, &q, None).scene_m, m.collides(&base, &q).is_some())
}

#[test]
fn a_turned_box_is_an_obstacle_where_it_stands_turned() {
    let quarter = std::f64::consts::FRAC_PI_2;
    // Turned, its near face is 1 cm from the sphere; unturned, its 0.3 m side would reach into it.
    let (d, hit) = turned_box_case(quarter, 0.01);
    assert!((d - 0.01).abs() < 1e-6 && !hit, "turned: clearance {d}, collides {hit}");
    assert!(turned_box_case(0.0, 0.01).1, "the same box unturned reaches 0.13 m past the sphere's face");
    assert!(turned_box_case(quarter, -0.005).1, "turned, overlapping by 5 mm");
    // On the floor: a footprint beside the turned box's corner region is free where its
    // axis-aligned bounds would block it.
    let b = BoxObstacle {
        yaw: std::f64::consts::FRAC_PI_4,
        ..BoxObstacle::new("post", DVec3::new(-0.5, -0.5, 0.0), DVec3::new(0.5, 0.5, 1.0))
    };
    let (lo, hi) = b.bounds();
    let r2 = std::f64::consts::SQRT_2 / 2.0;
    assert!((hi.x - r2).abs() < 1e-12 && (lo.y + r2).abs() < 1e-12 && hi.z == 1.0);
    let scene = box_scene(vec![b]);
    let square = |x: f64, y: f64, h: f64| [[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]];
    // A 0.1 m square in the bounds' corner, 0.6 m out along both axes: outside the diamond.
    assert_eq!(scene.footprint_collision(&square(0.6, 0.6, 0.05), 0.3), None);
    assert_eq!(scene.footprint_collision(&square(0.3, 0.3, 0.05), 0.3), Some("post"));
    // The scene file takes the turn, radians.
    let text = r#"{"floor_region": {"x": [-1, 1], "y": [-1, 1], "grid_m": 0.1},
        "obstacles_boxes": [{"name": "post", "min": [-0.5, -0.5, 0], "max": [0.5, 0.5, 1], "yaw": 0.7853981633974483}]}"#;
    let parsed = Scene::parse(text, "s.json", std::path::Path::new(".")).unwrap();
    assert_eq!(parsed.obstacles, scene.obstacles);
}

/// Points of a shape's core in its frame (corners, rim points, ends, centre).
fn core_points(s: &Shape) -> Vec<DVec3> {
    let local = match &s.kind {
        ShapeKind::Capsule { a, b, .. } => vec![*a, *b],
        ShapeKind::Sphere { .. } => vec![DVec3::ZERO],
        ShapeKind::Cuboid { half_extents_m } => box_points(*half_extents_m),
        ShapeKind::Cylinder { radius_m, half_length_m } => (0..16)
            .map(|i| {
                let t = i as f64 * std::f64::consts::TAU / 8.0;
                let z = if i < 8 { -half_length_m } else { *half_length_m };
                DVec3::new(radius_m * t.cos(), radius_m * t.sin(), z)
            })
            .collect(),
        ShapeKind::ConvexHull { points, .. } => points.clone(),
    };
    local.into_iter().map(|p| s.pose.transform_point(p)).collect()
}

#[test]
fn the_swept_bound_holds_for_every_shape_point() {
    let (robot, _) = shape_robot();
    let m = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    let g = m.geometry();
    let points = |q: &Joints| -> Vec<DVec3> {
        let f = robot.arm.link_frames(q);
        let mut v = Vec::new();
        for s in &g.links {
            let frame = if s.frame == 0 { Iso3::IDENTITY } else { f[s.frame - 1] };
            v.extend(core_points(s).into_iter().map(|p| frame.transform_point(p)));
        }
        for s in &g.tool {
            v.extend(core_points(s).into_iter().map(|p| f[6].transform_point(p)));
        }
        v
    };
    let qs = reachplan::robot::random_joints(&robot.arm, 30, 11);
    for w in qs.windows(2) {
        let bound = m.swept_bound_m(&w[0], &w[1]);
        let longest = longest_travel(&points, &w[0], &w[1], 300);
        assert!(longest <= bound + 1e-9, "a point travels {longest} m, bound {bound} m");
        assert!(longest > 0.0);
    }
}

#[test]
fn the_sampled_pair_matrix_disables_always_touching_pairs_and_keeps_sometimes_touching_ones() {
    let (robot, _) = shape_robot();
    let m = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    let matrix = m.self_pair_matrix();
    let find = |a: &str, b: &str| {
        *matrix.iter().find(|p| m.name(p.a) == a && m.name(p.b) == b).unwrap_or_else(|| panic!("{a}–{b}"))
    };
    let checked = m.self_pairs();
    // The two wrist-centre spheres overlap in every sample: not checked.
    let wrist = find("wrist_3_link", "wrist_1_link");
    assert_eq!((wrist.rule, wrist.touching_samples as usize), (PairRule::AlwaysTouching, SELF_PAIR_SAMPLES));
    assert!(!checked.contains(&(wrist.a, wrist.b)));
    // The probe meets the shoulder only when folded: checked.
    let probe = find("shoulder_link", "probe body");
    assert_eq!(probe.rule, PairRule::Checked);
    assert!(probe.touching_samples > 0 && (probe.touching_samples as usize) < SELF_PAIR_SAMPLES);
    assert!(checked.contains(&(probe.a, probe.b)));
    // Neighbours are never checked; the matrix is the same every time.
    let upper = find("shoulder_link", "upper_arm_link");
    assert_eq!(upper.rule, PairRule::Adjacent);
    let again = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    assert_eq!(again.self_pair_matrix(), matrix);
    report(&format!(
        "shape robot: {} pairs, {} checked: {:?}",
        matrix.len(),
        checked.len(),
        matrix
            .iter()
            .map(|p| (m.name(p.a).to_string(), m.name(p.b).to_string(), p.rule, p.touching_samples))
            .collect::<Vec<_>>()
    ));
}

#[test]
fn the_tip_exemption_needs_a_capsule_at_the_tip() {
    let (mut robot, _) = shape_robot();
    robot.geometry.tool.reverse();
    let p = CollisionParams { tip_exempt_m: 0.01, ..CollisionParams::default() };
    let e = CollisionModel::new(&robot, &box_scene(vec![]), p).unwrap_err().to_string();
    assert!(e.contains("tip_exempt_m") && e.contains("probe body"), "{e}");
    assert!(CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).is_ok());
    // Bad shapes are errors naming the field.
    let (mut bad, _) = shape_robot();
    bad.geometry.links[3].kind = ShapeKind::ConvexHull {
        points: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::X + DVec3::Y],
        mesh: None,
    };
    let e =
        CollisionModel::new(&bad, &box_scene(vec![]), CollisionParams::default()).unwrap_err().to_string();
    assert!(e.contains("links[3].points") && e.contains("forearm_link"), "{e}");
    bad.geometry.links[3].frame = 9;
    assert!(CollisionModel::new(&bad, &box_scene(vec![]), CollisionParams::default()).is_err());
    let (mut bad, _) = shape_robot();
    bad.geometry.links[0].kind = ShapeKind::Cylinder { radius_m: f64::NAN, half_length_m: 0.1 };
    let e =
        CollisionModel::new(&bad, &box_scene(vec![]), CollisionParams::default()).unwrap_err().to_string();
    assert!(e.contains("links[0].radius_m"), "{e}");
}

#[test]
fn a_robot_file_tool_takes_boxes_cylinders_and_spheres() {
    use reachplan::robot::description::RobotFile;
    let file = |tool: &str| {
        let text = format!("name = \"g\"\n[arm]\npreset = \"vs087\"\n[tool]\nxyz = [0.0, 0.0, 0.1]\n{tool}");
        RobotFile::parse(&text, "g.toml").and_then(|f| f.build("g.toml", std::path::Path::new(".")))
    };
    let r = file(
        "[[geometry.tool]]\nname = \"housing\"\nkind = \"box\"\nsize_m = [0.04, 0.06, 0.08]\nxyz = [0.0, 0.0, 0.04]\n\
         [[geometry.tool]]\nkind = \"cylinder\"\nradius_m = 0.02\nlength_m = 0.1\nrpy = [0.0, 1.5707963267948966, 0.0]\n\
         [[geometry.tool]]\nkind = \"sphere\"\nradius_m = 0.01\nxyz = [0.0, 0.0, 0.1]\n\
         [[geometry.tool]]\na = [0.0, 0.0, 0.05]\nb = [0.0, 0.0, 0.1]\nradius_m = 0.005\n",
    )
    .unwrap();
    let t = &r.geometry.tool;
    assert_eq!(t.len(), 4);
    assert_eq!(t[0].kind, ShapeKind::Cuboid { half_extents_m: DVec3::new(0.02, 0.03, 0.04) });
    assert_eq!(t[0].pose.translation, DVec3::new(0.0, 0.0, 0.04));
    assert_eq!(t[1].kind, ShapeKind::Cylinder { radius_m: 0.02, half_length_m: 0.05 });
    assert!((t[1].pose.rotation * DVec3::Z - DVec3::X).length() < 1e-12);
    assert_eq!((t[2].name.as_str(), &t[2].kind), ("tool 3", &ShapeKind::Sphere { radius_m: 0.01 }));
    assert_eq!(t[3].capsule(), Some((DVec3::new(0.0, 0.0, 0.05), DVec3::new(0.0, 0.0, 0.1), 0.005)));
    let m = CollisionModel::new(&r, &box_scene(vec![]), CollisionParams::default()).unwrap();
    assert_eq!(m.collides(&BasePose::default(), &reachplan::robot::Joints::from([0.0; 6])), None);
    // A key of another kind, a missing key, a bad size: errors at the field.
    let e = file("[[geometry.tool]]\nkind = \"sphere\"\nradius_m = 0.01\nsize_m = [1.0, 1.0, 1.0]\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("geometry.tool[0].size_m"), "{e}");
    let e = file("[[geometry.tool]]\nkind = \"cylinder\"\nradius_m = 0.01\n").unwrap_err().to_string();
    assert!(e.contains("geometry.tool[0].length_m"), "{e}");
    let e = file("[[geometry.tool]]\nkind = \"box\"\nsize_m = [0.1, 0.0, 0.1]\n").unwrap_err().to_string();
    assert!(e.contains("geometry.tool[0].half_extents_m"), "{e}");
    let e = file("[[geometry.tool]]\nkind = \"cone\"\nradius_m = 0.01\n").unwrap_err().to_string();
    assert!(e.contains("cone"), "{e}");
}

#[test]
fn is_free_answers_as_collides_for_every_turn_and_keeps_models_apart() {
    let r = robot();
    let with = wing_model(&r);
    let without = bare_wing_model(&r);
    // The default wing plan's first base pose (its footprint clear of the table).
    let base = BasePose::new(-0.81, 0.31, -0.056);
    let task = scenarios::wing();
    let (mut turned, mut apart) = (0, 0);
    for t in task.targets.iter().filter(|t| t.direction.x > 0.0).step_by(11) {
        let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
        // At the hole (drilling it), 2 cm out, and 2 cm into the wing (not drilling: the wing
        // decides there).
        for s in [0.0, 0.02, -0.02] {
            let tip = t.position - s * t.direction;
            let hole = (s == 0.0).then_some(&hole);
            for c in r.ik_target(&base, tip, t.direction, reachplan::robot::RollStep::with_samples(6)) {
                let q = c.joints;
                let want = with.collides_at(&base, &q, hole).is_none();
                // Asked twice in a row (the second from the memo), then with a whole turn on
                // joint 6, then of the other model (which must not get this one's answer).
                assert_eq!(with.is_free(&base, &q, hole), want, "{q:?}");
                assert_eq!(with.is_free(&base, &q, hole), want, "{q:?} again");
                let mut q6 = q;
                q6[5] += if q6[5] > 0.0 { -std::f64::consts::TAU } else { std::f64::consts::TAU };
                assert_eq!(with.is_free(&base, &q6, hole), want, "{q6:?}");
                turned += 1;
                let other = without.collides_at(&base, &q, hole).is_none();
                assert_eq!(without.is_free(&base, &q, hole), other, "{q:?} without the wing");
                apart += usize::from(other != want);
            }
        }
    }
    assert!(turned > 1000 && apart > 200, "{turned} configurations, {apart} where the wing decides");
}

/// The placement of the last joints is remembered per thread (a base path asks of one arm pose
/// at every base pose): the same joints at other base poses, and other models, get the answer a
/// fresh thread (nothing remembered) gives.
#[test]
fn collides_answers_as_a_fresh_thread_whatever_was_asked_before() {
    let r = robot();
    let with = wing_model(&r);
    let without = bare_wing_model(&r);
    let bases =
        [BasePose::new(-0.81, 0.31, -0.056), BasePose::new(-0.9, 0.2, 0.1), BasePose::new(0.0, -2.0, 1.57)];
    let qs = reachplan::robot::random_joints(&r.arm, 120, 3);
    let fresh = |m: &CollisionModel, b: &BasePose, q: &Joints| {
        std::thread::scope(|s| s.spawn(|| m.collides(b, q)).join().unwrap())
    };
    let mut differ = 0;
    for q in &qs {
        for b in &bases {
            for m in [&with, &without] {
                let here = m.collides(b, q);
                assert_eq!(here, fresh(m, b, q), "{q:?} at {b:?}");
                differ += usize::from(here != m.collides(&bases[0], q));
            }
        }
    }
    // The base poses matter for some of them (the memo must not answer for the joints alone).
    assert!(differ > 20, "{differ}");
}
