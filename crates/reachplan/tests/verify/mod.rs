//! An independent verifier of plans (issue #16): it checks a plan with its own kinematics and
//! geometry, not with the collision model, forward or inverse kinematics that produced it.
//!
//! **Inputs** are documents, as a user of the plan has them: the plan as JSON
//! (`serde_json::to_value(&outcome.plan)` or a `plan.json`), the text of the URDF the plan names
//! (`plan.robot.urdf`; in a library test the text the CLI writes as `robot.urdf`, from
//! `SerialChain::to_urdf`), and the workpiece as plain vertex and triangle arrays.
//!
//! - [`kinematics`]: the URDF's serial chain read with `roxmltree` (joint origins `xyz`/`rpy`,
//!   axes, limits; fixed joints folded), forward kinematics with `glam`: world = base `(x, y, yaw)`
//!   (translate (x, y, 0), turn yaw about z) · `robot.mount` · chain · `robot.tool`; the tool tip
//!   is that frame's origin, the tool axis its z.
//! - [`mesh`]: signed distance to the workpiece — nearest triangle for the magnitude; the sign by
//!   ray parity when the mesh is closed (the built-in wing is: every edge in two triangles, once
//!   each way, checked below), by the nearest feature's angle-weighted pseudo-normal when it is
//!   an open sheet (the panel scenario has no workpiece: the tests use a sheet through its
//!   targets, front = against the approach direction; past the sheet's edges is outside).
//! - [`checks`]: the four checks, each a function returning its [`checks::Violation`]s with the
//!   sample, time and amount, and [`checks::verify`] running them all.
//! - [`bodies`]: check 5, every collision element of `robot.urdf` (meshes read from their STL
//!   files as triangles) against the scene, the base and each other, by the margins the plan
//!   records; `meshed` runs it on a robot of meshes written as a ROS package and on the public
//!   robot packages of `$REACHPLAN_ROBOT_PACKAGES`.
//!
//! **Assumptions** (the plan format as of issue #16): `trajectory[i] = {t, base: [x, y, yaw],
//! joints, visit?, phase?}`, linear in joints and base between samples (the sub-step checks
//! interpolate so); `targets[i].direction` is the unit approach direction, along which the tool
//! z points; today the visit's tip is at `position − standoff_m·direction`, in the drill-cycle
//! format the dwell is at `position` and the pre-pose at `position − standoff_m·direction`, and
//! a dwell sample of visit `k` holds `visits[k].joints`.
//!
//! **Tolerances**: below the surface by more than 1e-6 m; the own-hole exemption within
//! `metrics.hole_radius_m` (default 5 mm, the paper's bit) of the axis and ≤ 1e-4 m past the
//! target; joint limits 1e-9 rad; rates within the limits × 1.02 (see [`checks::RATE_TOL`]: finite
//! differences are weighted means of the true rates, so the sampling itself adds nothing); drill
//! cycle 1e-4 m and 1e-3 rad; a visit's pose 1e-6 m and 1e-6 rad.
//!
//! **Today's default wing plan** (before the drill cycle, standoff 0, 5505 samples, 4 sub-steps
//! per interval): no violation of checks 2–4 (largest finite-difference joint velocity and
//! acceleration 1.000 of the limits; every visit's tip on its target by this module's FK), but the
//! tip is below the wing's surface at 3119 samples (13 291 points with the sub-steps) in 283
//! moves (257 of them deeper than 0.1 mm), max 8.37 mm (move visit 294 → 295); deeper than 1 mm in 23 moves (164 samples), than 2 mm in 9
//! (65 samples), than 5 mm in 2 (294 → 295, 36 → 37; 10 samples). Most of the shallow ones
//! (< 0.1 mm) are the tip dragging along the surface between neighbouring holes under joint
//! interpolation. On a 288-target panel (no workpiece in its scene: the planner cannot see the
//! sheet the tests build, whose chords lie up to ≈ 0.2 mm inside the curved panel) the tip goes
//! up to 103 mm behind the sheet (move 228 → 229), deeper than 5 mm in 4 moves.

pub mod bodies;
pub mod checks;
pub mod kinematics;
pub mod mesh;
pub mod meshed;

use std::sync::OnceLock;

use reachplan::glam::{DMat3, DVec3};
use reachplan::plan::PlanConfig;
use reachplan::robot::Robot;
use reachplan::task::{Task, scenarios};
use serde_json::Value;

use checks::{Check, Violation};
use kinematics::{Chain, PlanRobot};
use mesh::Surface;

use crate::common::{cache_dir, drill_robot};

/// Sub-steps per sample interval of the dense checks (the trajectory is sampled at ≤ 0.02 s).
const SUBSTEPS: usize = 4;

/// The URDF text the CLI writes next to `plan.json` as `robot.urdf`.
fn urdf_of(robot: &Robot) -> String {
    reachplan::export::urdf::robot_urdf(robot)
}

/// A planned task as the verifier sees it: plan JSON, URDF text, workpiece arrays.
#[derive(Clone)]
struct Planned {
    plan: Value,
    urdf: String,
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// The scene's obstacle boxes (name, min, max).
    boxes: Vec<(String, DVec3, DVec3)>,
}

impl Planned {
    fn of(task: &Task, vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        let config = PlanConfig { cache_dir: Some(cache_dir()), ..PlanConfig::default() };
        Self::of_robot(&drill_robot(), task, &config, vertices, triangles)
    }

    fn of_robot(
        robot: &Robot,
        task: &Task,
        config: &PlanConfig,
        vertices: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
    ) -> Self {
        let outcome =
            reachplan::plan::run(robot, task, config, &reachplan::plan::CoverPlacement, &|_, _, _| {})
                .expect("the task plans");
        let plan = serde_json::to_value(&outcome.plan).unwrap();
        let boxes = task.scene.obstacles.iter().map(|o| (o.name.clone(), o.min, o.max)).collect();
        Self { plan, urdf: urdf_of(robot), vertices, triangles, boxes }
    }

    /// Check 5 on `plan` with the bodies of this plan's `robot.urdf` (meshes on `packages`).
    fn bodies(&self, plan: &Value, packages: &[std::path::PathBuf]) -> bodies::BodyReport {
        let (base, root) = bodies::frames(plan).unwrap();
        let b = bodies::Bodies::from_urdf(&self.urdf, &base, &root, packages, None).unwrap();
        let scene = bodies::SceneShapes::new(&self.boxes, Some((&self.vertices, &self.triangles)));
        let mut report = bodies::check_bodies(plan, &b, &scene, SUBSTEPS);
        report.closest = (0..3).map(|k| report.at_samples.pair(k, &b, &scene)).collect();
        report
    }

    fn robot(&self) -> PlanRobot {
        PlanRobot::from_plan(&self.plan, &self.urdf).unwrap()
    }

    fn surface(&self) -> Surface {
        Surface::new(&self.vertices, &self.triangles)
    }

    fn verify(&self, plan: &Value) -> Vec<Violation> {
        checks::verify(plan, &self.urdf, Some((&self.vertices, &self.triangles)), SUBSTEPS).unwrap()
    }
}

/// The default wing plan, planned once for every test of the module.
fn wing() -> &'static Planned {
    static PLAN: OnceLock<Planned> = OnceLock::new();
    PLAN.get_or_init(|| {
        let task = scenarios::scenario("wing").unwrap();
        let mesh = &task.scene.workpiece.as_ref().expect("the wing has a workpiece").mesh;
        let (v, t) = (mesh.vertices.clone(), mesh.triangles.clone());
        Planned::of(&task, v, t)
    })
}

/// Targets of the panel test.
const PANEL_TARGETS: usize = 288;

/// A plan of a 288-target panel, with a sheet through its targets as the workpiece.
fn panel() -> &'static Planned {
    static PLAN: OnceLock<Planned> = OnceLock::new();
    PLAN.get_or_init(|| {
        let task = scenarios::panel(PANEL_TARGETS).unwrap();
        let points: Vec<DVec3> = task.targets.iter().map(|t| t.position).collect();
        let (v, t) = mesh::grid_sheet(&points, 12, |i| -task.targets[i].direction);
        Planned::of(&task, v, t)
    })
}

/// Depth thresholds of the tip report, m.
const DEPTHS_M: [f64; 5] = [1e-6, 1e-4, 1e-3, 2e-3, 5e-3];

/// The tip check's violations by depth: for each threshold the points, samples and moves deeper,
/// then the eight deepest moves.
fn depth_report(plan: &Value, violations: &[Violation]) -> String {
    let tip: Vec<Violation> = violations.iter().filter(|v| v.check == Check::TipInside).cloned().collect();
    let mut out = String::new();
    for d in DEPTHS_M {
        let deeper: Vec<Violation> = tip.iter().filter(|v| v.amount > d).cloned().collect();
        let s = checks::summarize(plan, &deeper, Check::TipInside);
        let at_samples = deeper.iter().filter(|v| v.at == 0.0).count();
        out += &format!(
            "  deeper than {:.3} mm: {} points ({} at samples, the rest between), {} samples, {} moves\n",
            d * 1e3,
            s.points,
            at_samples,
            s.samples,
            s.moves.len()
        );
    }
    let s = checks::summarize(plan, &tip, Check::TipInside);
    let mut moves: Vec<_> = s.moves.into_iter().collect();
    moves.sort_by(|a, b| b.1.1.total_cmp(&a.1.1));
    for ((a, b), (n, m)) in moves.into_iter().take(8) {
        out += &format!("  move {a:?} → {b:?}: {n} points, max {:.3} mm\n", m * 1e3);
    }
    out
}

/// The other checks' violations, one line each: count and largest amount.
fn others_report(plan: &Value, violations: &[Violation]) -> String {
    let mut kinds: Vec<Check> =
        violations.iter().map(|v| v.check).filter(|c| *c != Check::TipInside).collect();
    kinds.sort();
    kinds.dedup();
    let mut out = String::new();
    for c in kinds {
        let s = checks::summarize(plan, violations, c);
        let first = violations.iter().find(|v| v.check == c).unwrap();
        out += &format!("  {c:?}: {} points, max {:.3e}; first: {}\n", s.points, s.max, first.detail);
    }
    out
}

/// The largest ratios of finite-difference joint velocity and acceleration to the limits.
fn rate_ratios(plan: &Value) -> (f64, f64) {
    let s = checks::samples(plan);
    let vel = kinematics::numbers(&plan["robot"]["velocity_limits"]).unwrap();
    let acc = kinematics::numbers(&plan["robot"]["acceleration_limits"]).unwrap();
    let (mut rv, mut ra) = (0.0f64, 0.0f64);
    for w in s.windows(3) {
        let (d0, d1) = (w[1].t - w[0].t, w[2].t - w[1].t);
        if d0 <= 1e-9 || d1 <= 1e-9 {
            continue;
        }
        for j in 0..6 {
            let (v0, v1) = ((w[1].joints[j] - w[0].joints[j]) / d0, (w[2].joints[j] - w[1].joints[j]) / d1);
            rv = rv.max(v1.abs() / vel[j]);
            ra = ra.max((v1 - v0).abs() / (0.5 * (d0 + d1)) / acc[j]);
        }
    }
    (rv, ra)
}

fn assert_clean(name: &str, p: &Planned) {
    assert_clean_with(name, p, &[]);
}

/// Checks 1–5 find nothing (check 5 with the meshes of `packages`).
fn assert_clean_with(name: &str, p: &Planned, packages: &[std::path::PathBuf]) {
    let bodies = p.bodies(&p.plan, packages);
    let c =
        |x: bodies::Clearances| format!("scene {:.4}, base {:.4}, self {:.4} m", x.scene, x.base, x.robot);
    eprintln!(
        "{name}: check 5: {} violations; clearances at the samples {} ({}), between them {} (the plan: {} / {}); {} pairs touching at the home",
        bodies.violations.len(),
        c(bodies.at_samples),
        bodies.closest.join("; "),
        c(bodies.between),
        p.plan["metrics"]["min_clearance"],
        p.plan["metrics"]["min_clearance_between_samples"],
        bodies.touching_at_home
    );
    let mut v = p.verify(&p.plan);
    v.extend(bodies.violations);
    let (rv, ra) = rate_ratios(&p.plan);
    let r = format!(
        "{name}: {} violations ({} samples); largest joint velocity {:.6} and acceleration {:.6} of the limits\n{}{}",
        v.len(),
        checks::samples(&p.plan).len(),
        rv,
        ra,
        depth_report(&p.plan, &v),
        others_report(&p.plan, &v)
    );
    eprintln!("{r}");
    assert!(v.is_empty(), "{r}");
}

#[test]
fn the_default_wing_plan_passes_every_check() {
    assert_clean("wing", wing());
}

/// A Franka Panda (the URDF as franka_description writes it, 7 joints) on the Ridgeback with the
/// paper's drill, its mount 0.40 m high, its redundant joint 7 held every 60°: the wing through
/// motion, checked like the default plan by this module's own kinematics and geometry.
#[test]
fn a_seven_axis_wing_plan_passes_every_check() {
    let robot = crate::redundant::panda_drill_robot(0.40, 60.0);
    let mut task = scenarios::scenario("wing").unwrap();
    task.scene.arm_home = None;
    let mesh = &task.scene.workpiece.as_ref().expect("the wing has a workpiece").mesh;
    let (v, t) = (mesh.vertices.clone(), mesh.triangles.clone());
    let config =
        PlanConfig { cache_dir: Some(cache_dir()), allow_unreachable: true, ..PlanConfig::default() };
    let p = Planned::of_robot(&robot, &task, &config, v, t);
    let visits = p.plan["visits"].as_array().unwrap();
    assert!(visits.len() >= 330, "{} of 336 holes planned", visits.len());
    assert!(visits.iter().all(|v| v["joints"].as_array().unwrap().len() == 7));
    assert_clean("panda wing", &p);
}

#[test]
#[ignore = "the panel scenario has no workpiece: the planner cannot see the surface the tests put through its targets (issue #16)"]
fn a_panel_plan_passes_every_check() {
    assert_clean("panel", panel());
}

/// Joints a small step from `q0` that put the tool tip at `goal` (damped least squares on this
/// module's forward kinematics, position only).
fn place_tip(robot: &PlanRobot, base: [f64; 3], q0: &[f64], goal: DVec3) -> Vec<f64> {
    let tip = |q: &[f64]| robot.tip_and_axis(base, q).0;
    let mut q = q0.to_vec();
    for _ in 0..50 {
        let e = goal - tip(&q);
        if e.length() < 1e-11 {
            break;
        }
        let cols: Vec<DVec3> = (0..q.len())
            .map(|j| {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[j] += 1e-6;
                b[j] -= 1e-6;
                (tip(&a) - tip(&b)) / 2e-6
            })
            .collect();
        let jjt = cols.iter().fold(DMat3::ZERO, |m, c| m + DMat3::from_cols(*c * c.x, *c * c.y, *c * c.z));
        let y = (jjt + DMat3::IDENTITY * 1e-12).inverse() * e;
        for (qj, c) in q.iter_mut().zip(&cols) {
            *qj += c.dot(y);
        }
    }
    assert!(tip(&q).distance(goal) < 1e-9, "the tip does not reach {goal}");
    q
}

/// Index of the sample marked with visit `k` (the first one).
fn marker(plan: &Value, k: usize) -> usize {
    checks::samples(plan).iter().position(|s| s.visit == Some(k)).unwrap()
}

fn set_joints(plan: &mut Value, i: usize, q: &[f64]) {
    plan["trajectory"][i]["joints"] = serde_json::json!(q);
}

#[test]
fn a_tip_pushed_5_mm_into_the_wing_between_two_holes_is_reported() {
    let p = wing();
    let robot = p.robot();
    let surface = p.surface();
    let holes = checks::holes(&p.plan);
    // From visit 100 on, the first whose hole and nearest neighbour have a point 5 mm under the
    // surface between them more than 1 cm from every hole's axis (outside every exemption).
    let (k, goal) = (100..holes.len())
        .find_map(|k| {
            let target = p.plan["visits"][k]["target"].as_u64().unwrap() as usize;
            let here = holes[target].position;
            let neighbour = holes
                .iter()
                .enumerate()
                .filter(|(t, _)| *t != target)
                .min_by(|a, b| a.1.position.distance(here).total_cmp(&b.1.position.distance(here)))
                .unwrap()
                .1
                .position;
            let on = surface.nearest(0.5 * (here + neighbour));
            let goal = on.point - 0.005 * surface.normal(on.triangle);
            let clear = holes.iter().map(|h| h.axis_coordinates(goal).1).fold(f64::INFINITY, f64::min);
            (clear > 0.01).then_some((k, goal))
        })
        .expect("a point between two holes away from every axis");
    let i = marker(&p.plan, k) + 1;
    let s = &checks::samples(&p.plan)[i];
    let mut bad = p.plan.clone();
    set_joints(&mut bad, i, &place_tip(&robot, s.base, &s.joints, goal));
    let at_i = |v: &[Violation]| {
        v.iter()
            .filter(|v| v.check == Check::TipInside && v.sample == i && v.at == 0.0)
            .map(|v| v.amount)
            .sum::<f64>()
    };
    let before = at_i(&checks::check_tip_clearance(&p.plan, &robot, &surface, SUBSTEPS));
    let after = at_i(&checks::check_tip_clearance(&bad, &robot, &surface, SUBSTEPS));
    assert!(before < 1e-3, "sample {i} was already {before} m deep");
    assert!((0.0045..=0.005 + 1e-9).contains(&after), "sample {i} reported {after} m deep, not 5 mm");
}

#[test]
fn broken_limits_and_visits_are_reported() {
    let p = wing();
    let robot = p.robot();
    let has = |plan: &Value, check: Check| -> Vec<Violation> {
        let v = [checks::check_limits(plan), checks::check_visits(plan, &robot)].concat();
        v.into_iter().filter(|v| v.check == check).collect()
    };
    assert!(checks::check_limits(&p.plan).is_empty() && checks::check_visits(&p.plan, &robot).is_empty());
    // A joint past its limit.
    let mut bad = p.plan.clone();
    let hi = bad["robot"]["joint_limits"][2][1].as_f64().unwrap();
    bad["trajectory"][10]["joints"][2] = (hi + 0.01).into();
    let v = has(&bad, Check::JointLimit);
    assert!(v.len() == 1 && v[0].sample == 10 && (v[0].amount - 0.01).abs() < 1e-9, "{v:?}");
    // Twice as fast: the velocity limits break somewhere, the acceleration limits too.
    let mut fast = p.plan.clone();
    for s in fast["trajectory"].as_array_mut().unwrap() {
        s["t"] = (0.5 * s["t"].as_f64().unwrap()).into();
    }
    assert!(!has(&fast, Check::JointVelocity).is_empty());
    assert!(!has(&fast, Check::JointAcceleration).is_empty());
    assert!(!has(&fast, Check::BaseSpeed).is_empty());
    // A visit marker dropped, a target visited twice, a visit's joints off its target.
    let mut bad = p.plan.clone();
    let i = marker(&bad, 5);
    bad["trajectory"][i].as_object_mut().unwrap().remove("visit");
    assert!(!has(&bad, Check::Visits).is_empty());
    let mut bad = p.plan.clone();
    bad["visits"][1]["target"] = bad["visits"][0]["target"].clone();
    assert_eq!(has(&bad, Check::Visits).len(), 2, "visited twice and never");
    // Visit 0 is entered from rest (after the leg), so its cycle's first sample holds its
    // configuration (with blended transfers the others are entered moving, on their axes).
    let mut bad = p.plan.clone();
    let q = bad["visits"][0]["joints"][0].as_f64().unwrap();
    bad["visits"][0]["joints"][0] = (q + 0.01).into();
    assert!(!has(&bad, Check::VisitPose).is_empty());
    assert!(!has(&bad, Check::Visits).is_empty(), "no sample holds the changed configuration");
}

#[test]
fn the_drill_cycle_checks_apply_to_phased_plans() {
    let p = wing();
    let robot = p.robot();
    let plan = &p.plan;
    let cycle = |plan: &Value| checks::check_drill_cycle(plan, &robot, SUBSTEPS);
    assert!(cycle(plan).is_empty(), "{:?}", cycle(plan).first());
    let kinds = |v: Vec<Violation>| {
        v.into_iter().map(|v| (v.check, v.sample)).collect::<std::collections::BTreeSet<_>>()
    };
    // Turn the wrist on a sample in the middle of visit 7's approach: off the axis, the tool
    // axis turned.
    let mut bad = plan.clone();
    let a = marker(&bad, 7) + 2;
    assert_eq!(bad["trajectory"][a]["phase"], "rapid_approach");
    let q = bad["trajectory"][a]["joints"][4].as_f64().unwrap();
    bad["trajectory"][a]["joints"][4] = (q + 0.01).into();
    let found = kinds(cycle(&bad));
    for c in [Check::CycleOffAxis, Check::CycleToolAxis] {
        assert!(found.contains(&(c, a)), "{c:?} at {a} not in {found:?}");
    }
    // The same on visit 0's first sample (entered from rest after the leg): not at the pre-pose
    // either.
    let mut bad = plan.clone();
    let a = marker(&bad, 0);
    let q = bad["trajectory"][a]["joints"][4].as_f64().unwrap();
    bad["trajectory"][a]["joints"][4] = (q + 0.01).into();
    assert!(kinds(cycle(&bad)).contains(&(Check::PrePose, a)));
    // Visit 8 without its dwell; the claim of a cycle without phases.
    let mut bad = plan.clone();
    let d =
        checks::samples(&bad).iter().position(|s| s.visit == Some(8) && s.phase.as_deref() == Some("dwell"));
    bad["trajectory"][d.unwrap()]["phase"] = "feed".into();
    assert!(cycle(&bad).iter().any(|v| v.check == Check::CycleShape), "{:?}", cycle(&bad));
    // Visit 9's first feed sample moved to the next one's configuration: the tip twice as fast
    // over one interval; a feed sample named rapid; a dwell shorter than the cycle's.
    let feeds: Vec<usize> = (0..bad["trajectory"].as_array().unwrap().len())
        .filter(|&i| plan["trajectory"][i]["visit"] == 9 && plan["trajectory"][i]["phase"] == "feed")
        .collect();
    assert!(feeds.len() >= 2, "visit 9 feeds over {} samples", feeds.len());
    let mut bad = plan.clone();
    bad["trajectory"][feeds[0]]["joints"] = plan["trajectory"][feeds[0] + 1]["joints"].clone();
    assert!(kinds(cycle(&bad)).contains(&(Check::Feed, feeds[0])), "{:?}", cycle(&bad));
    let mut bad = plan.clone();
    bad["trajectory"][feeds[1]]["phase"] = "rapid_approach".into();
    assert!(kinds(cycle(&bad)).contains(&(Check::Feed, feeds[1])), "{:?}", cycle(&bad));
    let mut bad = plan.clone();
    bad["visits"][9]["cycle"]["dwell_s"] = 0.5.into();
    assert!(cycle(&bad).iter().any(|v| v.check == Check::Dwell), "{:?}", cycle(&bad));
    let mut bad = plan.clone();
    for s in bad["trajectory"].as_array_mut().unwrap() {
        s.as_object_mut().unwrap().remove("phase");
    }
    assert!(cycle(&bad).iter().any(|v| v.check == Check::CycleShape));
}

/// Each canned cycle on a 96-target panel, 3 mm deep with a dwell: the verifier finds nothing
/// (feed held from the R-plane in, on the axis, at rest for the dwell, the tip in its own hole
/// only), and each cycle's time lies above its bound.
#[test]
fn every_canned_cycle_passes_the_verifier() {
    use reachplan::motion::trajectory::{DrillCycle, MotionParams};
    let task = scenarios::panel(96).unwrap();
    let points: Vec<DVec3> = task.targets.iter().map(|t| t.position).collect();
    let (v, t) = mesh::grid_sheet(&points, 12, |i| -task.targets[i].direction);
    let mut times = Vec::new();
    for cycle in [DrillCycle::Drill, DrillCycle::Dwell, DrillCycle::Peck, DrillCycle::Ream] {
        let motion =
            MotionParams { drill_cycle: cycle, depth_m: 0.003, dwell_s: 0.2, ..MotionParams::default() };
        let config = PlanConfig { cache_dir: Some(cache_dir()), motion, ..PlanConfig::default() };
        let p = Planned::of_robot(&drill_robot(), &task, &config, v.clone(), t.clone());
        let found = p.verify(&p.plan);
        assert!(found.is_empty(), "{cycle}: {:?}", &found[..found.len().min(3)]);
        let visits = p.plan["visits"].as_array().unwrap();
        assert!(visits.iter().all(|v| v["cycle"]["kind"] == cycle.name()), "{cycle}");
        let phases: std::collections::BTreeSet<&str> =
            p.plan["trajectory"].as_array().unwrap().iter().filter_map(|s| s["phase"].as_str()).collect();
        assert_eq!(phases.contains("feed_retract"), cycle == DrillCycle::Ream, "{cycle}: {phases:?}");
        let m = &p.plan["metrics"];
        let (time, bound, feed) = (
            m["motion_time_s"].as_f64().unwrap(),
            m["motion_lower_bound_s"].as_f64().unwrap(),
            m["feed_time_s"].as_f64().unwrap(),
        );
        // 8 mm of feed per hole at 0.1 m/s (16 mm reaming): the least the feed can take.
        let fed = if cycle == DrillCycle::Ream { 0.016 } else { 0.008 } * visits.len() as f64 / 0.1;
        assert!(
            feed >= fed - 1e-9 && bound >= fed + 0.2 * visits.len() as f64 - 1e-9,
            "{cycle}: {feed} {bound}"
        );
        assert!(bound <= time, "{cycle}: bound {bound} above {time}");
        times.push(time);
    }
    // Pecking and reaming take longer than drilling; the dwell cycle dwells as drilling does.
    assert!(times[2] > times[0] && times[3] > times[0], "{times:?}");
    assert!((times[1] - times[0]).abs() < 1e-9, "{times:?}");
}

/// Blended transfers on a 96-target panel: quicker than stopping at every pre-pose, most
/// moves between holes blended (a transfer sample running into a moving approach), and both
/// plans pass the verifier.
#[test]
fn blended_transfers_are_quicker_and_pass_the_verifier() {
    use reachplan::motion::trajectory::MotionParams;
    let task = scenarios::panel(96).unwrap();
    let points: Vec<DVec3> = task.targets.iter().map(|t| t.position).collect();
    let (v, t) = mesh::grid_sheet(&points, 12, |i| -task.targets[i].direction);
    let plan = |blend: bool| {
        let motion = MotionParams { blend_transfers: blend, ..MotionParams::default() };
        let config = PlanConfig { cache_dir: Some(cache_dir()), motion, ..PlanConfig::default() };
        Planned::of_robot(&drill_robot(), &task, &config, v.clone(), t.clone())
    };
    let (on, off) = (plan(true), plan(false));
    // Visits whose cycle starts elsewhere than at rest at their configuration (the pre-pose).
    let blended = |p: &Planned| {
        let s = checks::samples(&p.plan);
        let visits = p.plan["visits"].as_array().unwrap();
        (0..visits.len())
            .filter(|&k| {
                let first = s.iter().find(|x| x.visit == Some(k)).unwrap();
                let q: Vec<f64> =
                    visits[k]["joints"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
                first.joints.iter().zip(&q).any(|(a, b)| (a - b).abs() > 1e-9)
            })
            .count()
    };
    let clusters = on.plan["clusters"].as_array().unwrap().len();
    assert_eq!(blended(&off), 0);
    assert!(blended(&on) * 10 >= (96 - clusters) * 9, "{} of {} moves blended", blended(&on), 96 - clusters);
    let time = |p: &Planned| p.plan["metrics"]["motion_time_s"].as_f64().unwrap();
    assert!(time(&on) < time(&off), "{} against {}", time(&on), time(&off));
    for p in [&on, &off] {
        let found = p.verify(&p.plan);
        assert!(found.is_empty(), "{:?}", &found[..found.len().min(3)]);
    }
}

#[test]
fn the_tip_may_enter_the_workpiece_only_in_its_own_hole() {
    let p = wing();
    let robot = p.robot();
    let surface = p.surface();
    let plan = p.plan.clone();
    let holes = checks::holes(&plan);
    let k = 40;
    let hole = holes[plan["visits"][k]["target"].as_u64().unwrap() as usize];
    let dwell = checks::samples(&plan)
        .iter()
        .position(|s| s.visit == Some(k) && s.phase.as_deref() == Some("dwell"))
        .unwrap();
    let s = &checks::samples(&plan)[dwell];
    let at = |plan: &Value| {
        checks::check_tip_clearance(plan, &robot, &surface, SUBSTEPS)
            .into_iter()
            .any(|v| v.sample == dwell && v.at == 0.0)
    };
    // 0.05 mm past the target on its axis: allowed in the cycle, not in a transfer.
    let mut ok = plan.clone();
    set_joints(&mut ok, dwell, &place_tip(&robot, s.base, &s.joints, hole.position + 5e-5 * hole.direction));
    assert!(!at(&ok), "0.05 mm into its own hole is reported");
    let mut transfer = ok.clone();
    transfer["trajectory"][dwell]["phase"] = "transfer".into();
    assert!(at(&transfer), "0.05 mm deep in a transfer is not reported");
    // 1 mm past the target, or 0.05 mm deep 8 mm off the axis: reported.
    let mut deep = plan.clone();
    set_joints(
        &mut deep,
        dwell,
        &place_tip(&robot, s.base, &s.joints, hole.position + 1e-3 * hole.direction),
    );
    assert!(at(&deep), "1 mm past the target is not reported");
    let on = surface.nearest(hole.position + 0.008 * hole.direction.any_orthonormal_vector());
    let mut off = plan.clone();
    let goal = on.point - 5e-5 * surface.normal(on.triangle);
    assert!(hole.axis_coordinates(goal).1 > 0.006);
    set_joints(&mut off, dwell, &place_tip(&robot, s.base, &s.joints, goal));
    assert!(at(&off), "0.05 mm deep, 8 mm off the axis is not reported");
}

/// Uniform random joints within `limits` and a random base pose.
fn random_states(limits: &[[f64; 2]], n: usize, seed: u64) -> Vec<([f64; 3], Vec<f64>)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let base =
                [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-3.2..3.2)];
            (base, limits.iter().map(|[lo, hi]| rng.random_range(*lo..*hi)).collect())
        })
        .collect()
}

fn assert_same_frame(a: &reachplan::glam::DAffine3, b: &reachplan::robot::Iso3, what: &str) {
    let r = DMat3::from_quat(b.rotation);
    let e = (a.translation - b.translation)
        .abs()
        .max_element()
        .max((a.matrix3.x_axis - r.x_axis).abs().max_element())
        .max((a.matrix3.y_axis - r.y_axis).abs().max_element())
        .max((a.matrix3.z_axis - r.z_axis).abs().max_element());
    assert!(e < 1e-9, "{what}: frames differ by {e:e}");
}

#[test]
fn the_forward_kinematics_agree_with_the_library_on_random_joints() {
    // The paper's robot through the plan file's robot section and the CLI's URDF.
    let robot = drill_robot();
    let plan = serde_json::json!({ "robot": reachplan::plan::PlanRobot::of(&robot) });
    let mine = PlanRobot::from_plan(&plan, &urdf_of(&robot)).unwrap();
    let limits = robot.arm.limits();
    for (i, (j, lib)) in mine.chain.joints.iter().zip(&robot.arm.chain.joints).enumerate() {
        assert_eq!((j.name.as_str(), j.limits), (lib.name.as_str(), lib.limits), "joint {i}");
    }
    for (base, q) in random_states(&limits, 1000, 16) {
        let lib = robot.tool_pose(
            &reachplan::robot::BasePose::new(base[0], base[1], base[2]),
            &reachplan::robot::Joints::from_slice(&q),
        );
        assert_same_frame(&mine.tool_frame(base, &q), &lib, &format!("base {base:?}, joints {q:?}"));
    }
    // The arms' own URDFs (fixed joints before and after the movable ones).
    for arm in ["vs087", "kr6r900sixx", "irb2400", "ur5e"] {
        let (text, tip) = reachplan::robot::presets::builtin_urdf(arm).unwrap();
        let chain = Chain::from_urdf(text, Some(tip)).unwrap();
        let lib = reachplan::robot::presets::preset(arm).unwrap().arm;
        for (_, q) in random_states(&lib.limits(), 200, 7) {
            assert_same_frame(&chain.fk(&q), &lib.fk(&reachplan::robot::Joints::from_slice(&q)), arm);
        }
    }
}

/// The closed unit cube `[0, 1]³`, counter-clockwise from outside.
fn cube() -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let v: Vec<DVec3> =
        (0..8).map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    (v, quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect())
}

#[test]
fn signed_distances_to_a_cube_and_a_plane() {
    let (v, t) = cube();
    let cube = Surface::new(&v, &t);
    assert!(cube.is_closed());
    let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
    for (p, d) in [
        ([0.5, 0.5, 0.5], -0.5),
        ([0.5, 0.5, 1.2], 0.2),
        ([0.5, 0.5, 0.9], -0.1),
        ([0.1, 0.5, 0.5], -0.1),
        ([1.5, 1.5, 0.5], 0.5f64.sqrt()),
        ([2.0, 2.0, 2.0], 3.0f64.sqrt()),
        ([-0.3, 0.5, 0.5], 0.3),
    ] {
        let got = cube.signed_distance(DVec3::from_array(p));
        assert!(near(got, d), "{p:?}: {got}, expected {d}");
    }
    // Pseudo-normals and parity agree off the surface.
    for (i, (b, _)) in random_states(&[], 2000, 3).into_iter().enumerate() {
        let p = DVec3::new(b[0] / 2.0 + 0.5, b[1] / 2.0 + 0.5, (i as f64 / 2000.0) * 2.0 - 0.5);
        if cube.signed_distance(p).abs() > 1e-9 {
            assert_eq!(cube.contains(p), cube.inside_by_pseudo_normal(p), "{p}");
        }
    }
    // An open 5 × 5 sheet in z = 0, front +z: behind it is inside, past its edge is not.
    let pts: Vec<DVec3> = (0..25).map(|i| DVec3::new((i / 5) as f64, (i % 5) as f64, 0.0)).collect();
    let (v, t) = mesh::grid_sheet(&pts, 5, |_| DVec3::Z);
    let sheet = Surface::new(&v, &t);
    assert!(!sheet.is_closed());
    for (p, d) in [
        ([2.0, 2.0, 0.3], 0.3),
        ([2.0, 2.0, -0.3], -0.3),
        ([1.5, 2.5, -0.01], -0.01),
        ([7.0, 2.0, -3.0], 18f64.sqrt()),
    ] {
        let got = sheet.signed_distance(DVec3::from_array(p));
        assert!(near(got, d), "{p:?}: {got}, expected {d}");
    }
}

#[test]
fn the_wing_mesh_is_closed_and_every_target_lies_on_it() {
    let task = scenarios::wing();
    let mesh = &task.scene.workpiece.as_ref().unwrap().mesh;
    let wing = Surface::new(&mesh.vertices, &mesh.triangles);
    assert!(wing.is_closed(), "the wing mesh is not closed: ray parity does not apply");
    for t in &task.targets {
        assert!(wing.signed_distance(t.position).abs() < 1e-12);
        assert!(
            wing.signed_distance(t.position - 1e-3 * t.direction) > 1e-4,
            "{}: outside is inside",
            t.name
        );
        assert!(
            wing.signed_distance(t.position + 1e-3 * t.direction) < -1e-4,
            "{}: inside is outside",
            t.name
        );
    }
    let (lo, hi) = (DVec3::new(0.0, -0.6, 0.7), DVec3::new(0.4, 0.6, 1.2));
    for (b, _) in random_states(&[], 3000, 5) {
        let f = DVec3::new(b[0] / 4.0 + 0.5, b[1] / 4.0 + 0.5, b[2] / 6.4 + 0.5);
        let p = lo + (hi - lo) * f;
        if wing.signed_distance(p).abs() > 1e-9 {
            assert_eq!(wing.contains(p), wing.inside_by_pseudo_normal(p), "{p}");
        }
    }
}
