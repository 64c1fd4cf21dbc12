//! The fleet verifier (`reachplan::fleet`): distances on the shared clock against the tests' own
//! rectangle geometry, waits that clear a crossing (checked again on a fine grid by that
//! geometry), and a conflict no wait clears refused with both robots named.

use reachplan::fleet::{self, Member, SeparationParams};
use reachplan::motion::collision::{CollisionModel, CollisionParams};
use reachplan::motion::trajectory::{Sample, SamplePhase};
use reachplan::robot::{BasePose, Joints, Robot};
use reachplan::{presets, scenarios};

fn robot_and_model() -> (Robot, CollisionModel) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let scene = scenarios::scenario("wing").unwrap().scene;
    let model = CollisionModel::new(&robot, &scene, CollisionParams::default()).unwrap();
    (robot, model)
}

fn sample(robot: &Robot, t: f64, base: [f64; 3], phase: SamplePhase) -> Sample {
    let n = robot.home.arm.len();
    Sample {
        t,
        base,
        joints: robot.home.arm,
        velocities: Joints::zeros(n),
        accelerations: Joints::zeros(n),
        phase,
        visit: None,
    }
}

/// A base drive from `a` to `b` over `[t0, t1]`, sampled every 0.02 s, parked at `a` from 0 on
/// and at `b` until `end`.
fn drive(robot: &Robot, a: [f64; 3], b: [f64; 3], (t0, t1, end): (f64, f64, f64)) -> Vec<Sample> {
    let mut out = vec![sample(robot, 0.0, a, SamplePhase::Transfer)];
    let n = ((t1 - t0) / 0.02).round() as usize;
    for k in 0..=n {
        let s = k as f64 / n as f64;
        let p = std::array::from_fn(|i| a[i] + s * (b[i] - a[i]));
        out.push(sample(robot, t0 + s * (t1 - t0), p, SamplePhase::Base));
    }
    out.push(sample(robot, end, b, SamplePhase::Transfer));
    out
}

/// The tests' own distance between two rectangles on the floor: zero where no edge of either
/// has the other on its outer side (overlap), else the smallest corner-to-edge distance.
fn polygon_distance(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    let separated = |p: &[[f64; 2]; 4], q: &[[f64; 2]; 4]| {
        (0..4).any(|i| {
            let (u, v) = (p[i], p[(i + 1) % 4]);
            let n = [v[1] - u[1], u[0] - v[0]];
            let side = |w: [f64; 2]| (w[0] - u[0]) * n[0] + (w[1] - u[1]) * n[1];
            p.iter().all(|&w| side(w) <= 1e-12) && q.iter().all(|&w| side(w) > 0.0)
        })
    };
    if !separated(a, b) && !separated(b, a) {
        return 0.0;
    }
    let point_edge = |w: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        let d = [v[0] - u[0], v[1] - u[1]];
        let s = (((w[0] - u[0]) * d[0] + (w[1] - u[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])).clamp(0.0, 1.0);
        ((w[0] - u[0] - s * d[0]).powi(2) + (w[1] - u[1] - s * d[1]).powi(2)).sqrt()
    };
    let one_way = |p: &[[f64; 2]; 4], q: &[[f64; 2]; 4]| {
        p.iter()
            .flat_map(|&w| (0..4).map(move |i| point_edge(w, q[i], q[(i + 1) % 4])))
            .fold(f64::INFINITY, f64::min)
    };
    one_way(a, b).min(one_way(b, a))
}

fn footprint_corners(robot: &Robot, s: &Sample) -> [[f64; 2]; 4] {
    robot.base.as_ref().unwrap().footprint.corners(&BasePose::new(s.base[0], s.base[1], s.base[2]))
}

/// Brute force: the smallest distance between points 2 mm apart along the two boundaries (zero
/// where they overlap, by [`polygon_distance`]'s test).
fn sampled_distance(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    if polygon_distance(a, b) == 0.0 {
        return 0.0;
    }
    let points = |p: &[[f64; 2]; 4]| -> Vec<[f64; 2]> {
        (0..4)
            .flat_map(|i| {
                let (u, v) = (p[i], p[(i + 1) % 4]);
                (0..500).map(move |k| {
                    let s = k as f64 / 500.0;
                    [u[0] + s * (v[0] - u[0]), u[1] + s * (v[1] - u[1])]
                })
            })
            .collect()
    };
    let (pa, pb) = (points(a), points(b));
    pa.iter()
        .flat_map(|p| pb.iter().map(move |q| (p[0] - q[0]).hypot(p[1] - q[1])))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn parked_footprint_distances_match_the_tests_own_geometry() {
    let (robot, model) = robot_and_model();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = |lo: f64, hi: f64| {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        lo + (hi - lo) * (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let params = SeparationParams::default();
    let mut apart = 0;
    for _ in 0..60 {
        let a = [uniform(-2.0, 2.0), uniform(-2.0, 2.0), uniform(-3.2, 3.2)];
        let b = [uniform(-2.0, 2.0), uniform(-2.0, 2.0), uniform(-3.2, 3.2)];
        let (sa, sb) = (
            [sample(&robot, 0.0, a, SamplePhase::Transfer)],
            [sample(&robot, 0.0, b, SamplePhase::Transfer)],
        );
        let members = [
            Member { robot: &robot, model: &model, samples: &sa },
            Member { robot: &robot, model: &model, samples: &sb },
        ];
        let got = fleet::separation(&members, &params);
        let want = sampled_distance(&footprint_corners(&robot, &sa[0]), &footprint_corners(&robot, &sb[0]));
        // Sampled 2 mm apart: at most 1 mm over the exact distance.
        assert!(
            got.footprint_m <= want + 1e-9 && got.footprint_m > want - 1e-3,
            "{a:?} {b:?}: {} against {want}",
            got.footprint_m
        );
        // The bodies stand on the footprints: never farther apart than them plus the arms' reach.
        assert!(got.body_m >= 0.0);
        assert_eq!(got.conflict.is_some(), want < params.footprint_m || got.body_m < params.body_m);
        apart += usize::from(want > 0.0);
    }
    assert!(apart > 10 && apart < 60, "{apart} of 60 pairs apart: both cases are exercised");
}

#[test]
fn a_wait_clears_a_crossing_and_the_fine_grid_agrees() {
    let (robot, model) = robot_and_model();
    // Robot 0 stands at the origin until 10 s, then drives 5 m along x (10–15 s). Robot 1 comes
    // from 3 m away in y to 1 m (1–3 s): its footprint 0.2 m from robot 0's, below 0.3 m.
    let r0 = drive(&robot, [0.0, 0.0, 0.0], [5.0, 0.0, 0.0], (10.0, 15.0, 20.0));
    let r1 = drive(&robot, [0.0, 3.0, 0.0], [0.0, 1.0, 0.0], (1.0, 3.0, 20.0));
    let params = SeparationParams::default();
    let pair = [(&robot, &model), (&robot, &model)];
    let before = {
        let m = [
            Member { robot: &robot, model: &model, samples: &r0 },
            Member { robot: &robot, model: &model, samples: &r1 },
        ];
        fleet::separation(&m, &params)
    };
    let c = before.conflict.expect("the crossing conflicts");
    assert_eq!(c.robots, [0, 1]);
    assert!(c.t > 1.0 && c.t < 3.0, "{}", c.t);
    let (out, waits) = fleet::resolve_waits(&pair, &[r0.clone(), r1.clone()], &params).unwrap();
    assert_eq!(out[0], r0, "the first robot never waits");
    assert!(!waits.is_empty() && waits.iter().all(|w| w.robot == 1));
    let total: f64 = waits.iter().map(|w| w.wait_s).sum();
    // It must wait until robot 0 has driven far enough: at least ~7 s, and not the whole day.
    assert!(total > 6.0 && total < 15.0, "waited {total} s");
    // The waits hold still: the wait samples repeat the sample before them.
    for w in out[1].windows(2).filter(|w| w[1].phase == SamplePhase::Wait) {
        assert_eq!((w[0].base, w[0].joints), (w[1].base, w[1].joints));
    }
    // The tests' own check on a 5 ms grid: the footprints never nearer than 0.3 m (less the
    // distance a footprint corner moves in half a grid step at this drive's speed).
    let end = out.iter().map(|s| s.last().unwrap().t).fold(0.0, f64::max);
    let mut t = 0.0;
    let mut nearest = f64::INFINITY;
    while t <= end {
        let at = |s: &[Sample]| {
            let (b, q, i) = fleet::state_at(s, t).unwrap();
            let _ = (q, i);
            robot.base.as_ref().unwrap().footprint.corners(&b)
        };
        nearest = nearest.min(polygon_distance(&at(&out[0]), &at(&out[1])));
        t += 0.005;
    }
    assert!(nearest >= params.footprint_m - 1e-3, "{nearest}");
    let after = {
        let m = [
            Member { robot: &robot, model: &model, samples: &out[0] },
            Member { robot: &robot, model: &model, samples: &out[1] },
        ];
        fleet::separation(&m, &params)
    };
    assert!(after.conflict.is_none() && after.footprint_m >= params.footprint_m);
}

#[test]
fn the_earlier_robot_waits_where_the_later_cannot() {
    let (robot, model) = robot_and_model();
    // The crossing the other way round: robot 1 stands at the origin until 10 s, then drives
    // off; robot 0 comes within 0.2 m of it at 1–3 s. Robot 1 waiting clears nothing (it
    // stands where robot 0 comes); robot 0 waiting at its start does.
    let r1 = drive(&robot, [0.0, 0.0, 0.0], [5.0, 0.0, 0.0], (10.0, 15.0, 20.0));
    let r0 = drive(&robot, [0.0, 3.0, 0.0], [0.0, 1.0, 0.0], (1.0, 3.0, 20.0));
    let pair = [(&robot, &model), (&robot, &model)];
    let params = SeparationParams::default();
    let (out, waits) = fleet::resolve_waits(&pair, &[r0, r1.clone()], &params).unwrap();
    assert_eq!(out[1], r1, "robot 1 never waits");
    assert!(!waits.is_empty() && waits.iter().all(|w| w.robot == 0), "{waits:?}");
    let m = [
        Member { robot: &robot, model: &model, samples: &out[0] },
        Member { robot: &robot, model: &model, samples: &out[1] },
    ];
    assert!(fleet::separation(&m, &params).conflict.is_none());
}

#[test]
fn a_conflict_no_wait_clears_names_both_robots() {
    let (robot, model) = robot_and_model();
    // Both parked 0.5 m apart all day: nothing to wait for.
    let r0 = vec![
        sample(&robot, 0.0, [0.0, 0.0, 0.0], SamplePhase::Transfer),
        sample(&robot, 5.0, [0.0, 0.0, 0.0], SamplePhase::Transfer),
    ];
    let r1 = vec![
        sample(&robot, 0.0, [0.0, 0.5, 0.0], SamplePhase::Transfer),
        sample(&robot, 5.0, [0.0, 0.5, 0.0], SamplePhase::Transfer),
    ];
    let pair = [(&robot, &model), (&robot, &model)];
    let e = fleet::resolve_waits(&pair, &[r0, r1], &SeparationParams::default()).unwrap_err().to_string();
    assert!(e.contains("robots 0 and 1 meet at t = 0.00 s") && e.contains("footprints"), "{e}");
}

/// The built-in wing's targets split at y = 0, each half planned through motion for its own
/// robot (robot 1's home 1.2 m along x from the scene's), then put on one clock.
fn wing_halves() -> (Vec<(Robot, CollisionModel)>, Vec<Vec<Sample>>) {
    let task = scenarios::scenario("wing").unwrap();
    let config = reachplan::PlanConfig::default();
    let mut robots = Vec::new();
    let mut trajectories = Vec::new();
    for (k, keep) in [(0usize, true), (1, false)] {
        let mut half = task.clone();
        half.targets.retain(|t| (t.position.y >= 0.0) == keep);
        if k == 1 {
            let home = half.scene.base_home.unwrap();
            half.scene.base_home = Some(BasePose::new(home.x + 1.2, home.y, home.yaw));
        }
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let robot =
            reachplan::plan::config::resolve_home(robot, &half.scene, "wing", &Default::default()).unwrap();
        let out =
            reachplan::plan::run(&robot, &half, &config, &reachplan::CoverPlacement, &|_, _, _| {}).unwrap();
        let model = CollisionModel::new(&robot, &half.scene, config.collision).unwrap();
        trajectories.push(out.plan.trajectory.clone().unwrap());
        robots.push((robot, model));
    }
    (robots, trajectories)
}

#[test]
fn the_wing_halves_planned_apart_meet_and_are_refused() {
    // Robot 0's base tour starts on the wing's far side: its first drive crosses robot 1's
    // home, where robot 1 stands from the start. No wait of robot 1 clears that.
    let (robots, trajectories) = wing_halves();
    let params = SeparationParams::default();
    let pair: Vec<(&Robot, &CollisionModel)> = robots.iter().map(|(r, m)| (r, m)).collect();
    let members: Vec<Member> = pair
        .iter()
        .zip(&trajectories)
        .map(|(&(robot, model), samples)| Member { robot, model, samples })
        .collect();
    let found = fleet::separation(&members, &params);
    let c = found.conflict.expect("the halves meet");
    assert_eq!((c.robots, c.between), ([0, 1], fleet::Between::Footprints));
    assert!(found.footprint_m < params.footprint_m);
    // The tests' own geometry agrees: the bound held is at most the distance at the conflict's
    // time, and within a second of it the footprints do come nearer than the separation.
    let at = |s: &[Sample], t: f64| {
        let (b, _, _) = fleet::state_at(s, t).unwrap();
        robots[0].0.base.as_ref().unwrap().footprint.corners(&b)
    };
    let gap = |t: f64| polygon_distance(&at(&trajectories[0], t), &at(&trajectories[1], t));
    assert!(c.distance_m <= gap(c.t) + 1e-9, "{} against {}", c.distance_m, gap(c.t));
    let nearest = (0..200).map(|k| gap(c.t + 0.005 * k as f64)).fold(f64::INFINITY, f64::min);
    assert!(nearest < params.footprint_m, "{nearest}");
    let e = fleet::resolve_waits(&pair, &trajectories, &params).unwrap_err().to_string();
    assert!(e.contains("robots 0 and 1 meet") && e.contains("whole_body"), "{e}");
}
