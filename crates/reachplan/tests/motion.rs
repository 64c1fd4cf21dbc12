//! ⑦ Motion: TOPP-RA against the Python toppra reference.

use reachplan::motion::spline::{JointPath, JointSpline};
use reachplan::motion::topp;
use reachplan::robot::Joints;

use crate::common::shared_or_skip;

fn reference() -> Option<(JointSpline, [f64; 6], [f64; 6], f64)> {
    let dir = shared_or_skip("motion::reference")?;
    let text = std::fs::read_to_string(dir.join("topp/reference_case.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pts: Vec<Joints> = v["waypoints_rad"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| {
            let a: Vec<f64> = w.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            Joints::from_slice(&a[..6])
        })
        .collect();
    let arr = |k: &str| -> [f64; 6] {
        let a: Vec<f64> = v[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        std::array::from_fn(|i| a[i])
    };
    let expected = v["toppra_duration_s"]["gridpoints_1000_const_accel"].as_f64().unwrap();
    Some((
        JointSpline::uniform(&pts).unwrap(),
        arr("velocity_limits_rad_s"),
        arr("acceleration_limits_rad_s2"),
        expected,
    ))
}

#[test]
fn topp_ra_matches_toppra_within_one_percent() {
    let Some((path, vel, acc, expected)) = reference() else { return };
    let p = topp::parameterise(&path, &vel, &acc, 1000).unwrap();
    let d = p.duration();
    assert!((d - expected).abs() / expected < 0.01, "duration {d:.4} s, toppra {expected} s");
    // The limits hold at the grid points.
    for i in 0..p.grid.len() {
        let (_, dq, ddq) = path.eval(p.grid[i]);
        let sd = p.x[i].sqrt();
        let u = if i < p.u.len() { p.u[i] } else { p.u[i - 1] };
        for j in 0..6 {
            assert!((dq[j] * sd).abs() <= vel[j] * (1.0 + 1e-6), "velocity of joint {j} at grid point {i}");
            if i < p.u.len() {
                assert!(
                    (dq[j] * u + ddq[j] * p.x[i]).abs() <= acc[j] * (1.0 + 1e-6),
                    "acceleration of joint {j} at {i}"
                );
            }
        }
    }
}

#[test]
fn sampling_by_time_is_monotone_and_ends_at_rest() {
    let Some((path, vel, acc, _)) = reference() else { return };
    let p = topp::parameterise(&path, &vel, &acc, 500).unwrap();
    let mut last = -1.0;
    for k in 0..=1000 {
        let (s, sd) = p.state_at(p.duration() * k as f64 / 1000.0);
        assert!(s >= last - 1e-12 && sd >= 0.0);
        last = s;
    }
    assert!((last - path.length()).abs() < 1e-9);
    assert_eq!(p.state_at(0.0).1, 0.0);
}

/// Random splines through 2–6 waypoints with random limits: TOPP-RA goes from rest to rest,
/// keeps every joint's velocity and acceleration within its limit at every grid point, and
/// its time sampling runs forward along the whole path.
mod topp_properties {
    use proptest::prelude::*;
    use reachplan::motion::spline::{JointPath, JointSpline};
    use reachplan::motion::topp;
    use reachplan::robot::Joints;

    fn case() -> impl Strategy<Value = (Vec<[f64; 6]>, [f64; 6], [f64; 6], usize)> {
        (
            prop::collection::vec(prop::array::uniform6(-2.0f64..2.0), 2..=6),
            prop::array::uniform6(0.2f64..4.0),
            prop::array::uniform6(0.5f64..20.0),
            20usize..300,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn topp_ra_respects_the_limits_from_rest_to_rest((pts, vel, acc, grid) in case()) {
            let pts: Vec<Joints> = pts.iter().map(|p| Joints::from(*p)).collect();
            let path = JointSpline::uniform(&pts).unwrap();
            let p = topp::parameterise(&path, &vel, &acc, grid).unwrap();
            let n = p.grid.len();
            prop_assert_eq!(n, grid);
            prop_assert_eq!(p.x.len(), n);
            prop_assert_eq!(p.u.len(), n - 1);
            prop_assert!(p.x[0].abs() < 1e-12 && p.x[n - 1].abs() < 1e-12, "not rest to rest: {} {}", p.x[0], p.x[n - 1]);
            for i in 0..n {
                prop_assert!(p.x[i] >= 0.0);
                let (_, dq, ddq) = path.eval(p.grid[i]);
                let sd = p.x[i].sqrt();
                for j in 0..6 {
                    let v = (dq[j] * sd).abs();
                    prop_assert!(v <= vel[j] * (1.0 + 1e-6) + 1e-9, "joint {} velocity {} > {} at grid point {}", j, v, vel[j], i);
                    if i + 1 < n {
                        let a = (dq[j] * p.u[i] + ddq[j] * p.x[i]).abs();
                        prop_assert!(a <= acc[j] * (1.0 + 1e-6) + 1e-9, "joint {} acceleration {} > {} at grid point {}", j, a, acc[j], i);
                    }
                }
                if i + 1 < n {
                    // x_{i+1} = x_i + 2·Δ·u_i: the segment's acceleration is the one applied.
                    let delta = p.grid[i + 1] - p.grid[i];
                    prop_assert!((p.x[i + 1] - p.x[i] - 2.0 * delta * p.u[i]).abs() < 1e-9);
                }
            }
            prop_assert!(p.times.windows(2).all(|w| w[1] >= w[0]), "times go backwards");
            let d = p.duration();
            prop_assert!(d.is_finite() && d > 0.0, "duration {}", d);
            let mut last = 0.0;
            for k in 0..=50 {
                let (s, sd) = p.state_at(d * k as f64 / 50.0);
                prop_assert!(s >= last - 1e-12 && sd >= 0.0);
                last = s;
            }
            prop_assert!((last - path.length()).abs() < 1e-9, "ends at s = {}, not {}", last, path.length());
        }
    }
}

mod trajectory {
    use reachplan::motion::collision::Hole;
    use reachplan::motion::trajectory::{DrillCycle, MotionLimits, MotionParams, SamplePhase, limits_for};
    use reachplan::plan::{self, PlanConfig, Stage};
    use reachplan::robot::{BaseLimits, BasePose, presets, wrap_angle};
    use reachplan::task::scenarios;

    use crate::common::{config_to, plan as run_plan};

    fn config(limits: MotionLimits, dwell_s: f64) -> PlanConfig {
        PlanConfig {
            motion: MotionParams { limits, dwell_s, ..MotionParams::default() },
            ..config_to(Stage::Motion)
        }
    }

    /// Every base sample pair within the per-axis velocity limits, every pair of consecutive
    /// finite-difference velocities within the per-axis acceleration limits (a rest-to-rest
    /// trapezoid sampled at any steps keeps both averages within the bounds).
    fn assert_base_within_axis_limits(
        s: &[reachplan::motion::trajectory::Sample],
        l: &BaseLimits,
        what: &str,
    ) {
        let velocity = |a: &reachplan::motion::trajectory::Sample,
                        b: &reachplan::motion::trajectory::Sample| {
            let dt = b.t - a.t;
            [
                (b.base[0] - a.base[0]) / dt,
                (b.base[1] - a.base[1]) / dt,
                wrap_angle(b.base[2] - a.base[2]) / dt,
            ]
        };
        let (vmax, amax) = (l.axis_velocity(), l.axis_acceleration());
        let mut moved = [false; 3];
        for w in s.windows(3) {
            let (v1, v2) = (velocity(&w[0], &w[1]), velocity(&w[1], &w[2]));
            let dt = 0.5 * (w[2].t - w[0].t);
            for axis in 0..3 {
                moved[axis] |= v1[axis].abs() > 1e-9;
                assert!(
                    v1[axis].abs() <= vmax[axis] * (1.0 + 1e-6) + 1e-9,
                    "{what}: axis {axis} at {:.3} s: velocity {} > {}",
                    w[0].t,
                    v1[axis],
                    vmax[axis]
                );
                let a = (v2[axis] - v1[axis]) / dt;
                assert!(
                    a.abs() <= amax[axis] * (1.0 + 1e-6) + 1e-6,
                    "{what}: axis {axis} at {:.3} s: acceleration {a} > {}",
                    w[1].t,
                    amax[axis]
                );
            }
        }
        assert_eq!(moved, [true; 3], "{what}: every axis moves");
    }

    #[test]
    fn the_wing_trajectory_keeps_the_bases_per_axis_limits_with_full_and_paper_limits() {
        let mut robot = presets::preset("vs087-ridgeback-drill").unwrap();
        // Per axis slower than the path limits, so that they bind.
        let mut base = robot.base.unwrap();
        base.limits = base.limits.with_axes([0.4, 0.25, 0.5], [0.3, 0.2, 0.4]);
        robot.base = Some(base);
        let task = scenarios::wing();
        let mut times = Vec::new();
        for limits in [MotionLimits::Full, MotionLimits::PaperCode] {
            let o =
                plan::run(&robot, &task, &config(limits, 0.0), &plan::CoverPlacement, &|_, _, _| {}).unwrap();
            let s = o.plan.trajectory.as_ref().unwrap();
            let (_, _, l) = limits_for(&robot, limits).unwrap();
            assert_base_within_axis_limits(s, &l.unwrap(), &format!("{limits:?}"));
            let m = o.plan.metrics.motion.as_ref().unwrap();
            times.push(m.base_time_s + m.whole_body_time_s);
        }
        // The paper's 0.3 / 0.05 per axis are slower still (the base moves alone or with the
        // arm, whichever the legs allow under each).
        assert!(times[1] > times[0], "{times:?}");
    }

    #[test]
    fn the_wing_trajectory_visits_every_target_in_order_within_the_limits() {
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let task = scenarios::wing();
        for (limits, dwell) in [(MotionLimits::Full, 0.0), (MotionLimits::PaperCode, 0.5)] {
            let o = run_plan(&task, &config(limits, dwell));
            let visits = o.plan.visits.as_ref().unwrap();
            let s = o.plan.trajectory.as_ref().unwrap();
            // Every visit's drilling cycle appears, in order, starting from a sample holding its
            // (pre-pose) configuration at its cluster's base.
            let mut order: Vec<usize> = s.iter().filter_map(|x| x.visit).collect();
            order.dedup();
            assert_eq!(order, (0..visits.len()).collect::<Vec<_>>());
            for (k, v) in visits.iter().enumerate() {
                let first = s.iter().position(|x| x.visit == Some(k)).unwrap();
                // From rest at the pre-pose, or (a blended transfer) moving on from a transfer.
                let blended_in =
                    s[first - 1].phase == SamplePhase::Transfer && s[first - 1].joints != s[first].joints;
                assert!(s[first].joints == v.joints || blended_in, "visit {k}");
                assert_eq!(s[first].phase, SamplePhase::RapidApproach, "visit {k}");
                // Rapid to the R-plane, feed to the hole, dwell, rapid back: in that order.
                let phases: Vec<SamplePhase> =
                    s.iter().filter(|x| x.visit == Some(k)).map(|x| x.phase).collect();
                let mut runs = phases.clone();
                runs.dedup();
                use SamplePhase::{Dwell, Feed, RapidApproach, Retract};
                assert_eq!(runs, [RapidApproach, Feed, Dwell, Retract], "visit {k}");
                let last = s.iter().rposition(|x| x.visit == Some(k)).unwrap();
                let blended_out =
                    s[last + 1].phase == SamplePhase::Transfer && s[last + 1].joints != s[last].joints;
                assert!(s[last].joints == v.joints || blended_out, "visit {k} ends at its pre-pose");
                let c = &o.plan.clusters[v.cluster].base;
                assert_eq!(s[first].base, [c.x, c.y, c.yaw]);
            }
            // Dense sampling, finite differences within the limits, footprints clear.
            let (vel, _, base_limits) = limits_for(&robot, limits).unwrap();
            let bl = base_limits.unwrap();
            let base = robot.base.unwrap();
            for w in s.windows(2) {
                let dt = w[1].t - w[0].t;
                assert!(dt > 0.0 && dt <= 0.02 + 1e-9, "dt {dt}");
                for (j, vmax) in vel.iter().enumerate() {
                    let v = (w[1].joints[j] - w[0].joints[j]).abs() / dt;
                    assert!(v <= vmax * (1.0 + 1e-6), "joint {j} at {:.3} s: {v} > {vmax}", w[0].t);
                }
                let d = (w[1].base[0] - w[0].base[0]).hypot(w[1].base[1] - w[0].base[1]) / dt;
                assert!(d <= bl.linear_velocity_m_s * (1.0 + 1e-6));
            }
            for x in s.iter().step_by(10) {
                let p = BasePose::new(x.base[0], x.base[1], x.base[2]);
                assert!(
                    task.scene.footprint_collision(&base.footprint.corners(&p), base.height_m).is_none(),
                    "base at {:?}",
                    x.base
                );
            }
            let m = o.plan.metrics.motion.as_ref().unwrap();
            assert!(
                (m.motion_time_s
                    - (m.arm_time_s
                        + m.base_time_s
                        + m.whole_body_time_s
                        + m.dwell_time_s
                        + m.approach_time_s))
                    .abs()
                    < 1e-6
            );
            assert!(m.drill_cycle && m.approach_time_s > m.feed_time_s && m.feed_time_s > 0.0);
            // Every hole feeds its 5 mm from the R-plane at no more than 0.1 m/s, and the bound
            // counts that, below the plan's time.
            assert!(m.feed_time_s >= visits.len() as f64 * 0.005 / 0.1 - 1e-9, "feed {}", m.feed_time_s);
            assert!(m.motion_lower_bound_s >= m.feed_time_s.min(visits.len() as f64 * 0.05) - 1e-9);
            assert!(m.motion_lower_bound_s > 0.0 && m.motion_lower_bound_s <= m.motion_time_s + 1e-9);
            assert!((m.dwell_time_s - dwell * visits.len() as f64).abs() < 1e-9);
            assert!(m.unplanned_moves.is_empty(), "{:?}", m.unplanned_moves);
            // No sample collides with the margins (the bit at its own hole only in its cycle).
            let config = PlanConfig::default();
            let model =
                reachplan::motion::collision::CollisionModel::new(&robot, &task.scene, config.collision)
                    .unwrap();
            for x in s {
                let p = BasePose::new(x.base[0], x.base[1], x.base[2]);
                let hole = x.visit.map(|k| {
                    let t = &task.targets[visits[k].target];
                    Hole {
                        point: t.position,
                        direction: t.direction,
                        radius_m: config.collision.hole_radius_m,
                    }
                });
                if let Some(c) = model.collides_at(&p, &x.joints, hole.as_ref()) {
                    panic!("sample at {:.2} s collides: {}", x.t, model.describe(&c));
                }
            }
            let margins = m.margins;
            assert!(m.min_clearance.scene_m >= margins.scene_m, "{:?}", m.min_clearance);
            assert!(m.min_clearance.self_m >= margins.self_m, "{:?}", m.min_clearance);
            assert!(m.min_clearance.base_m >= margins.base_m, "{:?}", m.min_clearance);
            // Starts and ends at home, at rest.
            assert_eq!(s[0].joints, robot.home.arm);
            assert_eq!(s.last().unwrap().joints, robot.home.arm);
            let h = robot.home.base;
            assert!(
                (s.last().unwrap().base[0] - h.x).abs() < 1e-9
                    && (s.last().unwrap().base[1] - h.y).abs() < 1e-9
            );
        }
    }

    #[test]
    fn whole_body_moves_drive_base_and_arm_together_where_free_and_save_time() {
        let robot = presets::preset("vs087-ridgeback-drill").unwrap();
        let task = scenarios::wing();
        // Under the paper code's limits: with full limits the wing's default plan (since the
        // LK tours of #19 turned its largest cluster's tour the other way, an equal length) has
        // no leg that is collision-free with the arm moving.
        // On the task-space tour's sequence: after the configuration-space search (#36) the
        // whole-body legs no longer pay here (696.4 s on against 693.8 s off, measured): the
        // search shortens each cluster's tour through home, which the fold home serves.
        let with = |whole_body: bool| {
            let mut c = config(MotionLimits::PaperCode, 0.0);
            c.motion.whole_body = whole_body;
            c.sequence.config_search_per_target = 0;
            run_plan(&task, &c)
        };
        let (on, off) = (with(true), with(false));
        let (m_on, m_off) =
            (on.plan.metrics.motion.as_ref().unwrap(), off.plan.metrics.motion.as_ref().unwrap());
        let (s_on, s_off) = (on.plan.trajectory.as_ref().unwrap(), off.plan.trajectory.as_ref().unwrap());
        // Off: the arm is at home whenever the base moves, and nothing moves together.
        assert_eq!(m_off.whole_body_time_s, 0.0);
        assert!(s_off.iter().all(|x| x.phase != SamplePhase::WholeBody));
        for x in s_on.iter().chain(s_off).filter(|x| x.phase == SamplePhase::Base) {
            assert_eq!(x.joints, robot.home.arm, "a base sample at {:.2} s away from home", x.t);
        }
        // On: some legs move base and arm in the same samples, and the plan is faster.
        assert!(m_on.whole_body_time_s > 0.0, "{m_on:?}");
        let together = s_on
            .windows(2)
            .filter(|w| w[1].phase == SamplePhase::WholeBody)
            .filter(|w| {
                let base = (w[1].base[0] - w[0].base[0]).hypot(w[1].base[1] - w[0].base[1]) > 1e-6;
                let arm = (0..6).any(|j| (w[1].joints[j] - w[0].joints[j]).abs() > 1e-6);
                base && arm
            })
            .count();
        assert!(together > 10, "{together} samples move base and arm together");
        assert!(
            m_on.motion_time_s < m_off.motion_time_s,
            "{} vs {}",
            m_on.motion_time_s,
            m_off.motion_time_s
        );
        // A whole-body leg ends exactly at the next cluster's base with the arm at the first
        // visit's pre-pose: the cycle's first sample (or at home, at the end), and the margins
        // hold on it as elsewhere.
        let visits = on.plan.visits.as_ref().unwrap();
        for (i, w) in s_on.windows(2).enumerate() {
            if w[0].phase == SamplePhase::WholeBody && w[1].phase != SamplePhase::WholeBody {
                let k = w[1].visit.expect("a cycle follows a whole-body leg");
                let c = &on.plan.clusters[visits[k].cluster].base;
                assert_eq!(w[1].phase, SamplePhase::RapidApproach);
                assert_eq!((w[1].base, w[1].joints), ([c.x, c.y, c.yaw], visits[k].joints), "sample {i}");
            }
        }
        let last = s_on.last().unwrap();
        let h = robot.home.base;
        assert_eq!((last.base, last.joints), ([h.x, h.y, h.yaw], robot.home.arm));
        for m in [m_on, m_off] {
            assert!(m.min_clearance.scene_m >= m.margins.scene_m, "{:?}", m.min_clearance);
            assert!(m.min_clearance.base_m >= m.margins.base_m, "{:?}", m.min_clearance);
            assert!(m.min_clearance.self_m >= m.margins.self_m, "{:?}", m.min_clearance);
        }
    }

    #[test]
    fn the_paper_limits_are_slower_than_the_full_ones() {
        // The paper's composition (no drilling cycle, whose feed speed both limits share).
        let task = scenarios::wing_one_side();
        let off = |c: PlanConfig| PlanConfig {
            motion: MotionParams { drill_cycle: DrillCycle::Off, ..c.motion },
            ..c
        };
        let full = run_plan(&task, &off(config(MotionLimits::Full, 0.0)));
        let paper = run_plan(&task, &off(config(MotionLimits::PaperCode, 0.0)));
        let t = |o: &plan::Outcome| o.plan.metrics.motion.as_ref().unwrap().motion_time_s;
        assert!(t(&paper) > 2.0 * t(&full), "{} vs {}", t(&paper), t(&full));
    }
}

mod home {
    use reachplan::Error;
    use reachplan::motion::collision::CollisionModel;
    use reachplan::plan::{self, CoverPlacement, Stage};
    use reachplan::task::scenarios;

    use crate::common::{config_to, drill_robot};

    #[test]
    fn a_home_outside_the_limits_is_refused_naming_the_joint() {
        let mut robot = drill_robot();
        robot.home.arm[2] = robot.arm.limits()[2][1] + 0.1;
        let e = robot.check_home_limits().unwrap_err();
        let joint = &robot.arm.chain.joints[2].name;
        assert!(
            matches!(e, Error::BadHome { .. }) && e.to_string().contains(&format!("joint `{joint}`")),
            "{e}"
        );
        let task = scenarios::wing_one_side();
        let e =
            plan::run(&robot, &task, &config_to(Stage::Cluster), &CoverPlacement, &|_, _, _| {}).unwrap_err();
        assert!(matches!(e, Error::BadHome { .. }), "{e}");
    }

    #[test]
    fn a_self_colliding_home_is_refused_naming_the_pair_before_planning() {
        let mut robot = drill_robot();
        let task = scenarios::wing_one_side();
        // The model the pipeline builds (its margin).
        let params = config_to(Stage::Cluster).collision;
        let model = CollisionModel::new(&robot, &task.scene, params).unwrap();
        model.check_home(&robot, true).expect("the preset's home is free");
        // A configuration within the limits where the robot hits itself (seeded search).
        let hit = reachplan::robot::random_joints(&robot.arm, 5000, 3)
            .into_iter()
            .find_map(|q| {
                let c = model.collides(&robot.home.base, &q)?;
                model.self_pairs().contains(&(c.a, c.b)).then_some((q, c))
            })
            .expect("some random configuration collides with the robot itself");
        robot.home.arm = hit.0;
        let e = model.check_home(&robot, true).unwrap_err();
        let pair = model.describe(&hit.1);
        assert!(e.to_string().contains(&pair), "`{e}` does not name {pair}");
        let e =
            plan::run(&robot, &task, &config_to(Stage::Cluster), &CoverPlacement, &|_, _, _| {}).unwrap_err();
        assert!(matches!(e, Error::BadHome { .. }) && e.to_string().contains(&pair), "{e}");
    }
}

/// A robot whose tool is the derived stand-in (one capsule from the flange centre to the tip,
/// off the tool's axis) cannot drill: the error, given before any placement, says so and what to
/// give; the paper's drill on the same robot drills the same holes.
#[test]
fn a_stand_in_tool_that_cannot_drill_is_named_in_the_error() {
    use reachplan::robot::{RobotGeometry, presets};
    let mut task = reachplan::task::scenarios::scenario("wing").unwrap();
    task.targets.truncate(4);
    let config = crate::common::config_to(reachplan::plan::Stage::Motion);
    let drill = presets::preset("vs087-ridgeback-drill").unwrap();
    let planned =
        reachplan::plan::run(&drill, &task, &config, &reachplan::plan::CoverPlacement, &|_, _, _| {});
    assert_eq!(planned.expect("the drill drills them").plan.visits.map(|v| v.len()), Some(4));
    let mut stand_in = drill.clone();
    stand_in.geometry = RobotGeometry::derived(&stand_in.arm, &stand_in.tool);
    let e = reachplan::plan::run(&stand_in, &task, &config, &reachplan::plan::CoverPlacement, &|_, _, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the drilling cycle needs the tool's shapes")
            && e.contains("a stand-in tool")
            && e.contains("[[geometry.tool]]")
            && e.contains("--drill BIT_LENGTH_M"),
        "{e}"
    );
    // Without the cycle the stand-in plans.
    let mut off = config.clone();
    off.motion.drill_cycle = reachplan::motion::trajectory::DrillCycle::Off;
    let planned =
        reachplan::plan::run(&stand_in, &task, &off, &reachplan::plan::CoverPlacement, &|_, _, _| {});
    assert_eq!(planned.expect("no cycle, no hole").plan.visits.map(|v| v.len()), Some(4));
}

/// The drilling test plans the line from a pre-pose's canonical turn (remembered per thread)
/// and turns it to the pre-pose: over every IK solution of the wing's targets (a branch's turns
/// in a row, as IK lists them) and the same solutions asked in reverse order, it answers as
/// planning each line afresh from the pre-pose itself does.
#[test]
fn the_drilling_test_answers_turned_pre_poses_as_a_fresh_line() {
    use reachplan::motion::collision::{CollisionModel, CollisionParams, Hole};
    use reachplan::motion::drill::{QUICK_STEPS, drills, hole_steps};
    use reachplan::robot::{BasePose, RollStep, presets};
    use reachplan::task::scenarios;
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let model = CollisionModel::new(&robot, &scenarios::wing_scene(), CollisionParams::default()).unwrap();
    let base = BasePose::new(-0.81, 0.31, -0.056);
    let (mut asked, mut turns, mut refused) = (0, 0, 0);
    for t in scenarios::wing().targets.iter().filter(|t| t.direction.x > 0.0).step_by(7) {
        let hole = Hole { point: t.position, direction: t.direction, radius_m: 0.01 };
        let pre = t.position - 0.04 * t.direction;
        let configs: Vec<Joints> = robot
            .ik_target(&base, pre, t.direction, RollStep::with_samples(12))
            .into_iter()
            .map(|c| c.joints)
            .collect();
        let fresh = |q: &Joints| {
            hole_steps(&robot, &base, q, hole.point)
                .is_some_and(|s| model.is_free(&base, &s[QUICK_STEPS - 1], Some(&hole)))
        };
        for order in [configs.clone(), configs.iter().rev().copied().collect()] {
            for w in order.windows(2) {
                let want = fresh(&w[1]);
                // The first asked, then the second (a turn of it, often) from the memo.
                drills(&robot, &model, &base, &w[0], &hole);
                assert_eq!(drills(&robot, &model, &base, &w[1], &hole), want, "{:?}", w[1]);
                asked += 1;
                turns += usize::from(
                    w[0].iter().zip(w[1].iter()).all(|(a, b)| {
                        let k = (b - a) / std::f64::consts::TAU;
                        (k - k.round()).abs() < 1e-9
                    }) && w[0] != w[1],
                );
                refused += usize::from(!want);
            }
        }
    }
    assert!(asked > 1000 && turns > 200 && refused > 50, "{asked} asked, {turns} turns, {refused} refused");
}
