//! A fleet's plan (`reachplan::fleet::plan`) on the built-in panel with two robots: every target
//! in one share and reached, each robot's plan passing the independent verifier, the robots kept
//! apart on a fine grid by the tests' own rectangle geometry, waits that hold still, a makespan
//! under the one-robot motion time and above its own bound, and the same plan twice.

use std::io::Write as _;
use std::sync::OnceLock;

use reachplan::fleet::{self, FleetOutcome, FleetParams};
use reachplan::motion::trajectory::{Sample, SamplePhase};
use reachplan::plan::{CoverPlacement, PlanConfig};
use reachplan::robot::Robot;
use reachplan::task::Task;
use reachplan::{presets, scenarios};

use crate::verify::checks;

fn robot_on(task: &Task) -> Robot {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    reachplan::plan::config::resolve_home(robot, &task.scene, "panel", &Default::default()).unwrap()
}

fn panel() -> &'static (Task, Vec<Robot>, FleetOutcome) {
    static PLAN: OnceLock<(Task, Vec<Robot>, FleetOutcome)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let task = scenarios::panel(200).unwrap();
        let robot = robot_on(&task);
        let robots = fleet::spaced_homes(&robot, 2, fleet::default_spacing(&robot, 0.3));
        let out = fleet::plan(&robots, &task, &PlanConfig::default(), &FleetParams::default(), &|_, _, _| {})
            .expect("two robots plan the 200-hole panel");
        (task, robots, out)
    })
}

fn wing() -> &'static (Task, Vec<Robot>, FleetOutcome) {
    static PLAN: OnceLock<(Task, Vec<Robot>, FleetOutcome)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let task = scenarios::scenario("wing").unwrap();
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let robot =
            reachplan::plan::config::resolve_home(robot, &task.scene, "wing", &Default::default()).unwrap();
        let robots = fleet::spaced_homes(&robot, 2, fleet::default_spacing(&robot, 0.3));
        let out = fleet::plan(&robots, &task, &PlanConfig::default(), &FleetParams::default(), &|_, _, _| {})
            .expect("two robots plan the wing");
        (task, robots, out)
    })
}

#[test]
fn every_target_is_in_one_share_and_each_robot_plan_passes_the_verifier() {
    let (task, robots, out) = panel();
    shares_and_verifier(task, robots, out);
}

/// Every target in one share, each robot's plan passing the verifier, each at its own home.
fn shares_and_verifier(task: &Task, robots: &[Robot], out: &FleetOutcome) {
    let p = &out.plan;
    assert!(p.unreachable.is_empty());
    let mut seen = vec![0usize; task.targets.len()];
    for (k, e) in p.fleet.iter().enumerate() {
        for (local, &t) in e.task_targets.iter().enumerate() {
            seen[t] += 1;
            assert_eq!(e.plan.targets[local].name, task.targets[t].name, "robot {k}'s target {local}");
        }
        let visited: Vec<usize> = e.plan.visits.as_ref().unwrap().iter().map(|v| v.target).collect();
        assert_eq!(visited.len(), e.task_targets.len(), "robot {k} visits each of its targets once");
        let json = serde_json::to_value(&e.plan).unwrap();
        let urdf = reachplan::export::urdf::robot_urdf(&robots[k]);
        let violations = checks::verify(&json, &urdf, None, 4).unwrap();
        assert!(violations.is_empty(), "robot {k}: {:?}", &violations[..violations.len().min(5)]);
        // The robot starts and ends at its own home.
        let t = e.plan.trajectory.as_ref().unwrap();
        let home = robots[k].home.base;
        for s in [&t[0], t.last().unwrap()] {
            assert!((s.base[0] - home.x).abs() < 1e-9 && (s.base[1] - home.y).abs() < 1e-9, "{:?}", s.base);
        }
    }
    assert!(seen.iter().all(|&n| n == 1), "each target in exactly one share");
}

/// The tests' own footprint distance: the two rectangles' corners against each other's edges,
/// zero where a corner of one lies inside the other.
fn rectangle_distance(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    let inside = |w: [f64; 2], q: &[[f64; 2]; 4]| {
        (0..4).all(|i| {
            let (u, v) = (q[i], q[(i + 1) % 4]);
            (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]) >= 0.0
        })
    };
    let edge = |w: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        let d = [v[0] - u[0], v[1] - u[1]];
        let s = (((w[0] - u[0]) * d[0] + (w[1] - u[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
        (w[0] - u[0] - s * d[0]).hypot(w[1] - u[1] - s * d[1])
    };
    let mut best = f64::INFINITY;
    for (p, q) in [(a, b), (b, a)] {
        for &w in p {
            if inside(w, q) {
                return 0.0;
            }
            best = (0..4).map(|i| edge(w, q[i], q[(i + 1) % 4])).fold(best, f64::min);
        }
    }
    best
}

#[test]
fn the_robots_keep_apart_on_a_fine_grid_and_their_waits_hold_still() {
    let (_, robots, out) = panel();
    apart_and_still(robots, out);
}

/// The footprints never nearer than the separation on a 5 ms grid, by the tests' geometry;
/// each wait holds still.
fn apart_and_still(robots: &[Robot], out: &FleetOutcome) {
    let p = &out.plan;
    let t: Vec<&[Sample]> = p.fleet.iter().map(|e| e.plan.trajectory.as_deref().unwrap()).collect();
    let footprint = &robots[0].base.as_ref().unwrap().footprint;
    let end = t.iter().map(|s| s.last().unwrap().t).fold(0.0, f64::max);
    let mut nearest = f64::INFINITY;
    for k in 0..=((end / 0.005) as usize) {
        let at = |s: &[Sample]| footprint.corners(&fleet::state_at(s, k as f64 * 0.005).unwrap().0);
        nearest = nearest.min(rectangle_distance(&at(t[0]), &at(t[1])));
    }
    let m = &p.metrics;
    assert!(nearest >= 0.3 - 1e-3, "footprints {nearest} m apart");
    assert!(m.footprint_separation_m.unwrap() <= nearest + 1e-9, "the bound held is below the distance met");
    assert!(m.body_separation_m.unwrap() >= 0.01 - 1e-12);
    // Each wait sample holds still with the sample after it (a wait before a move) or the one
    // before it (a wait after a drilling cycle), and those still spans add up to the waits.
    for (k, samples) in t.iter().enumerate() {
        let same = |a: &Sample, b: &Sample| a.base == b.base && a.joints == b.joints;
        let mut held = 0.0;
        for j in (0..samples.len()).filter(|&j| samples[j].phase == SamplePhase::Wait) {
            let s = &samples[j];
            match (samples.get(j + 1), j.checked_sub(1).map(|i| &samples[i])) {
                (Some(next), _) if same(s, next) => held += next.t - s.t,
                (_, Some(prev)) if same(s, prev) => held += s.t - prev.t,
                _ => panic!("robot {k}'s wait at {} holds neither neighbour", s.t),
            }
        }
        let waited = p.fleet[k].waits.iter().map(|w| w.wait_s).fold(0.0, |a, b| a + b);
        assert!((held - waited).abs() < 1e-9, "robot {k}: held {held} s, waits {waited} s");
    }
    assert_eq!(m.wait_s, p.fleet.iter().flat_map(|e| &e.waits).map(|w| w.wait_s).fold(0.0, |a, b| a + b));
}

#[test]
fn the_makespan_lies_between_its_bound_and_the_one_robot_motion_and_the_plan_is_deterministic() {
    let (task, robots, out) = panel();
    let m = &out.plan.metrics;
    let makespan = m.makespan_s.unwrap();
    let finish = out.plan.fleet.iter().map(|e| e.plan.trajectory.as_ref().unwrap().last().unwrap().t);
    assert_eq!(makespan, finish.fold(0.0, f64::max));
    assert!(m.makespan_lower_bound_s.unwrap() <= makespan && m.balanced_lower_bound_s.unwrap() <= makespan);
    at_most_0_6_of_one_robot("panel 200", task, &robot_on(task), makespan);
    let again =
        fleet::plan(robots, task, &PlanConfig::default(), &FleetParams::default(), &|_, _, _| {}).unwrap();
    assert_eq!(again.plan.to_json(), out.plan.to_json());
}

/// Two robots' `makespan` at most 0.6 × the motion time of `robot` alone on `task`, planned now.
fn at_most_0_6_of_one_robot(label: &str, task: &Task, robot: &Robot, makespan: f64) {
    let one =
        reachplan::plan::run(robot, task, &PlanConfig::default(), &CoverPlacement, &|_, _, _| {}).unwrap();
    let alone = one.plan.metrics.motion.unwrap().motion_time_s;
    let _ = writeln!(
        std::io::stderr().lock(),
        "{label}, two robots: makespan {makespan:.1} s, one robot {alone:.1} s"
    );
    assert!(makespan <= 0.6 * alone, "{label}: makespan {makespan} against {alone} for one robot");
}

#[test]
fn the_wing_with_two_robots_keeps_them_apart_and_takes_at_most_0_6_of_one_robot_s_time() {
    let (task, robots, out) = wing();
    shares_and_verifier(task, robots, out);
    apart_and_still(robots, out);
    at_most_0_6_of_one_robot("wing", task, &robots[0], out.plan.metrics.makespan_s.unwrap());
    // The homes the other way round: the robots take each other's shares (their homes' nearest).
    let left = fleet::spaced_homes(&robots[0], 2, -fleet::default_spacing(&robots[0], 0.3));
    let swapped = fleet::plan(&left, task, &PlanConfig::default(), &FleetParams::default(), &|_, _, _| {})
        .expect("the homes to the left plan too");
    let shares = |o: &FleetOutcome| o.plan.fleet.iter().map(|e| e.task_targets.clone()).collect::<Vec<_>>();
    let (a, b) = (shares(out), shares(&swapped));
    assert_eq!((a[0].clone(), a[1].clone()), (b[1].clone(), b[0].clone()), "the shares swap with the homes");
    apart_and_still(&left, &swapped);
}

#[test]
fn a_fleet_without_robots_or_bases_is_refused() {
    let (task, robots, _) = panel();
    let config = PlanConfig::default();
    let e = fleet::plan(&[], task, &config, &FleetParams::default(), &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("a fleet needs 1 to 64 robots (at most 64, one target each at least), got 0"), "{e}");
    let mut fixed = robots[0].clone();
    fixed.base = None;
    let e =
        fleet::plan(&[fixed], task, &config, &FleetParams::default(), &|_, _, _| {}).unwrap_err().to_string();
    assert!(e.contains("has no mobile base"), "{e}");
}

#[test]
fn the_fleet_recording_holds_each_robot_under_its_name_in_time_order_its_tool_where_fk_puts_it() {
    use crate::export::{decoded, in_map, tf_edges};
    let (task, robots, out) = panel();
    let files =
        reachplan::export::fleet_files(&out.plan, &task.scene, robots, std::path::Path::new("out")).unwrap();
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["plan.json", "plan.mcap"]);
    let bytes = &files[1].bytes;
    // In time order across robots.
    let times: Vec<u64> = mcap::MessageStream::new(bytes).unwrap().map(|m| m.unwrap().log_time).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "messages out of time order");
    let by_topic = decoded(bytes);
    let own = ["robot_description", "markers", "joint_states", "joint_trajectory", "base_path"];
    let mut expected: Vec<String> = ["/markers", "/tf", "/tf_static"].map(String::from).to_vec();
    expected.extend((0..2).flat_map(|k| own.map(|t| format!("/robot_{k}/{t}"))));
    expected.sort();
    assert_eq!(by_topic.keys().cloned().collect::<Vec<_>>(), expected);
    // The scene once, each robot's targets and base poses under its own topic.
    let count = |topic: &str, ns: &str| {
        by_topic[topic][0].1["markers"].as_array().unwrap().iter().filter(|m| m["ns"] == ns).count()
    };
    assert_eq!(count("/markers", "obstacles"), task.scene.obstacles.len());
    assert_eq!(count("/markers", "targets"), 0);
    let edges = tf_edges(&by_topic["/tf_static"]);
    for (k, e) in out.plan.fleet.iter().enumerate() {
        let samples = e.plan.trajectory.as_ref().unwrap();
        assert_eq!(count(&format!("/robot_{k}/markers"), "targets"), e.plan.targets.len());
        assert_eq!(count(&format!("/robot_{k}/markers"), "base_poses"), e.plan.clusters.len());
        let states = &by_topic[&format!("/robot_{k}/joint_states")];
        assert_eq!(states.len(), samples.len(), "robot {k}: a joint state per sample");
        for ((t, _), s) in states.iter().zip(samples) {
            assert_eq!(*t, reachplan::export::nanoseconds(s.t));
        }
        // Robot k's transforms, its frames prefixed, put its tool where FK does.
        let prefix = format!("robot_{k}/");
        let by_time: std::collections::BTreeMap<u64, &Sample> =
            samples.iter().map(|s| (reachplan::export::nanoseconds(s.t), s)).collect();
        let mine: Vec<&(u64, serde_json::Value)> = by_topic["/tf"]
            .iter()
            .filter(|(_, m)| m["transforms"][0]["child_frame_id"].as_str().unwrap().starts_with(&prefix))
            .collect();
        assert!(mine.len() > samples.len() / 10, "robot {k}: {} transforms", mine.len());
        for (t, msg) in mine {
            let s = by_time[t];
            let pose = in_map(&edges, msg, &format!("{prefix}tool_tip"));
            let base = reachplan::robot::BasePose::new(s.base[0], s.base[1], s.base[2]);
            let (dp, da) = pose.distance(&robots[k].tool_pose(&base, &s.joints));
            assert!(dp < 1e-9 && da < 1e-9, "robot {k}'s recorded tool {dp} m, {da} rad from FK at {}", s.t);
        }
    }
}
