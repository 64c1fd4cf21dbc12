//! ⑦ Collision checks per call on the paper's robot in the wing scene: random configurations at
//! the home base and at a drilling base in front of the wing, and IK configurations for the wing
//! targets (the planner's common case); one segment check and one RRT-Connect run.

use reachplan::motion::collision::{CollisionModel, CollisionParams};
use reachplan::motion::rrt::{RrtParams, rrt_connect};
use reachplan::robot::{BasePose, Joints, Robot, presets, random_joints};
use reachplan::task::scenarios;

fn main() {
    divan::main();
}

fn setup() -> (Robot, CollisionModel) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let model = CollisionModel::new(&robot, &scenarios::wing_scene(), CollisionParams::default()).unwrap();
    (robot, model)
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

#[divan::bench(args = ["home base, random q", "drill base, random q", "drill base, wing IK q"])]
fn collides(bencher: divan::Bencher, case: &str) {
    let (robot, model) = setup();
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
