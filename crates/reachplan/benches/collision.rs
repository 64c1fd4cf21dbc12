//! ⑦ Collision checks per call on the paper's robot in the wing scene: random configurations at
//! the home base and at a drilling base in front of the wing, and IK configurations for the wing
//! targets (the planner's common case); one segment check and one RRT-Connect run. The same
//! calls on a convex-hull robot: the paper's robot with each of its seven frames a hull of 98
//! points around its link capsule (the shape a URDF mesh becomes) and the drill's capsules.

use reachplan::glam::DVec3;
use reachplan::motion::collision::{CollisionModel, CollisionParams};
use reachplan::motion::rrt::{RrtParams, rrt_connect};
use reachplan::robot::geometry::{Shape, ShapeKind};
use reachplan::robot::{BasePose, Iso3, Joints, Robot, RobotGeometry, presets, random_joints};
use reachplan::task::scenarios;

fn main() {
    divan::main();
}

fn setup() -> (Robot, CollisionModel) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let model = CollisionModel::new(&robot, &scenarios::wing_scene(), CollisionParams::default()).unwrap();
    (robot, model)
}

/// Points on the capsule `a`–`b` of radius `r`: 12 rings of 8 and the two end points.
fn capsule_points(a: DVec3, b: DVec3, r: f64) -> Vec<DVec3> {
    let d = b - a;
    let axis = if d.length() > 1e-9 { d.normalize() } else { DVec3::Z };
    let u = axis.any_orthonormal_vector();
    let v = axis.cross(u);
    let mut pts = vec![a - r * axis, b + r * axis];
    for i in 0..12 {
        let c = a + d * (i as f64 / 11.0);
        for k in 0..8 {
            let t = (k as f64 + 0.5 * (i % 2) as f64) * std::f64::consts::TAU / 8.0;
            pts.push(c + r * (t.cos() * u + t.sin() * v));
        }
    }
    pts
}

/// The paper's robot with a 98-point hull per frame (0–6) around its link capsule.
fn hull_robot() -> Robot {
    let mut robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let chain = &robot.arm.chain;
    let radii = robot.geometry.link_radii_m;
    let links = (0..7)
        .map(|f| {
            let end = if f < 6 { chain.joints[f].origin.translation } else { chain.tip.translation };
            Shape {
                name: format!("link {f}"),
                frame: f,
                pose: Iso3::IDENTITY,
                kind: ShapeKind::ConvexHull {
                    points: capsule_points(DVec3::ZERO, end, radii[f.min(5)]),
                    mesh: None,
                },
            }
        })
        .collect();
    let names = (0..7).map(|f| format!("link {f}")).collect();
    let tool = robot.geometry.tool.clone();
    robot.geometry = RobotGeometry::from_shapes(names, links, tool, radii).unwrap().0;
    robot
}

/// The base in front of the wing that the plan's largest cluster uses.
const DRILL_BASE: BasePose = BasePose { x: -0.8115, y: 0.0, yaw: 0.0 };

fn wing_configs(robot: &Robot) -> Vec<Joints> {
    let task = scenarios::wing();
    let mut out = Vec::new();
    for t in task.targets.iter().take(288) {
        let tip = t.position - 0.04 * t.direction;
        out.extend(
            robot
                .ik_target(
                    &DRILL_BASE,
                    tip,
                    t.direction,
                    reachplan::robot::RollStep::from_degrees(30.0).unwrap(),
                )
                .into_iter()
                .map(|c| c.joints),
        );
    }
    out
}

#[divan::bench(args = [
    "home base, random q",
    "drill base, random q",
    "drill base, wing IK q",
    "hulls: home base, random q",
    "hulls: drill base, random q",
    "hulls: drill base, wing IK q",
    "hulls, no scene: drill base, wing IK q",
    "no scene: drill base, wing IK q",
])]
fn collides(bencher: divan::Bencher, case: &str) {
    let (robot, model) = setup();
    let (robot, model, case) = match case.strip_prefix("hulls: ") {
        Some(c) => {
            let hulls = hull_robot();
            let m =
                CollisionModel::new(&hulls, &scenarios::wing_scene(), CollisionParams::default()).unwrap();
            (hulls, m, c)
        }
        None => (robot, model, case),
    };
    let (base, qs) = match case {
        "home base, random q" => (robot.home.base, random_joints(&robot.arm, 4096, 1)),
        "drill base, random q" => (DRILL_BASE, random_joints(&robot.arm, 4096, 1)),
        _ => (DRILL_BASE, wing_configs(&robot)),
    };
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        model.collides(&base, &qs[i]).is_some()
    });
}

/// The clearance measurement of a plan's samples: collision-free IK configurations for the
/// wing's targets at the drilling base (within centimetres of the wing), and random ones.
#[divan::bench(args = ["drill base, wing IK q", "drill base, random q"])]
fn clearance(bencher: divan::Bencher, case: &str) {
    let (robot, model) = setup();
    let qs: Vec<Joints> = match case {
        "drill base, random q" => random_joints(&robot.arm, 4096, 1),
        _ => wing_configs(&robot),
    };
    let qs: Vec<Joints> = qs.into_iter().filter(|q| model.collides(&DRILL_BASE, q).is_none()).collect();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        model.clearance(&DRILL_BASE, &qs[i], None)
    });
}

#[divan::bench]
fn segment_home_to_wing(bencher: divan::Bencher) {
    let (robot, model) = setup();
    let qs: Vec<Joints> = wing_configs(&robot)
        .into_iter()
        .filter(|q| model.collides(&DRILL_BASE, q).is_none())
        .take(64)
        .collect();
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % qs.len();
        model.first_collision_on_segment(&DRILL_BASE, &robot.home.arm, &qs[i]).is_some()
    });
}

#[divan::bench(sample_count = 20)]
fn rrt_connect_home_to_wing(bencher: divan::Bencher) {
    let (robot, model) = setup();
    let goal = wing_configs(&robot).into_iter().find(|q| model.collides(&DRILL_BASE, q).is_none()).unwrap();
    bencher.bench_local(|| {
        rrt_connect(&model, &DRILL_BASE, &robot.home.arm, &goal, &RrtParams::default()).unwrap()
    });
}

/// Building the model, with the sampled self-collision matrix.
#[divan::bench(args = ["capsules", "hulls"], sample_count = 10)]
fn build_model(bencher: divan::Bencher, case: &str) {
    let robot =
        if case == "hulls" { hull_robot() } else { presets::preset("vs087-ridgeback-drill").unwrap() };
    let scene = scenarios::wing_scene();
    bencher.bench_local(|| CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap());
}
