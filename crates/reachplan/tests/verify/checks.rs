//! The checks: each reads the plan's JSON and returns its violations.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use reachplan::glam::DVec3;
use serde_json::Value;

use super::kinematics::{PlanRobot, numbers};
use super::mesh::Surface;

/// What a violation breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Check {
    /// The tool tip below the workpiece surface away from its own hole (amount: depth, m).
    TipInside,
    /// A joint outside its position limits (amount: rad past the limit).
    JointLimit,
    /// A joint faster than its limit (amount: rad/s over the limit).
    JointVelocity,
    /// A joint accelerating harder than its limit (amount: rad/s² over the limit).
    JointAcceleration,
    /// The base's path speed over its limit (amount: m/s over).
    BaseSpeed,
    /// The base's yaw rate over its limit (amount: rad/s over).
    BaseYawRate,
    /// The base's linear acceleration over its limit (amount: m/s² over).
    BaseAcceleration,
    /// The base's yaw acceleration over its limit (amount: rad/s² over).
    BaseYawAcceleration,
    /// A sample at the same time as the previous one with another configuration (amount: the
    /// largest coordinate change).
    Jump,
    /// A cycle's tip off the hole's axis, or past the hole's bottom (amount: m).
    CycleOffAxis,
    /// The tool axis off the hole's direction during a drill cycle (amount: rad).
    CycleToolAxis,
    /// A dwell sample off the hole's bottom or moving, or a dwell shorter than the cycle's
    /// (amount: m, rad or s).
    Dwell,
    /// A cycle's first or last sample off the pre-pose (amount: m).
    PrePose,
    /// A visit's cycle not one contiguous run in, dwell, out (amount: 1).
    CycleShape,
    /// The tip faster than the feed in the feed zone, or moving in there outside a `feed`
    /// sample (amount: m/s over, or 1).
    Feed,
    /// A target visited not exactly once, a visit without its sample, visits out of order (amount: 1).
    Visits,
    /// A visit's configuration that does not place the tool at its target (amount: m or rad).
    VisitPose,
    /// A minimum clearance reported below its margin (amount: m below).
    Clearance,
    /// A body of the robot closer to the scene, the base or another body than the plan's
    /// margins allow (check 5, [`super::bodies`]; amount: m below the bound).
    Bodies,
}

/// One violation.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// What it breaks.
    pub check: Check,
    /// The sample (for an in-between sub-step, the sample before it).
    pub sample: usize,
    /// Where between `sample` and the next one, `[0, 1)` (0 = at the sample).
    pub at: f64,
    /// Time, s.
    pub t: f64,
    /// How far past the limit, in the check's unit (see [`Check`]).
    pub amount: f64,
    /// What, in words.
    pub detail: String,
}

/// A trajectory sample as the plan file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Base `[x, y, yaw]`.
    pub base: [f64; 3],
    /// Arm joints, rad.
    pub joints: Vec<f64>,
    /// `visit`, when present.
    pub visit: Option<usize>,
    /// `phase`, when present.
    pub phase: Option<String>,
}

impl Sample {
    /// Whether the sample is in visit `k`'s drill cycle (a phase of [`CYCLE_PHASES`]).
    pub fn cycle_visit(&self) -> Option<usize> {
        CYCLE_PHASES.contains(&self.phase.as_deref()?).then_some(self.visit?)
    }
}

/// The phases of a drill cycle's samples.
pub const CYCLE_PHASES: [&str; 5] = ["rapid_approach", "feed", "dwell", "retract", "feed_retract"];

/// A visit's drill cycle as the plan names it (`visits[k].cycle`).
#[derive(Debug, Clone, PartialEq)]
pub struct VisitCycle {
    /// `drill`, `dwell`, `peck` or `ream`.
    pub kind: String,
    /// The R-plane above the surface, m.
    pub r_plane_m: f64,
    /// The hole's depth below the surface, m.
    pub depth_m: f64,
    /// The feed, m/s.
    pub feed_m_s: f64,
    /// The dwell at the bottom, s.
    pub dwell_s: f64,
}

/// Each visit's cycle (`None` where the visit names none).
pub fn visit_cycles(plan: &Value) -> Vec<Option<VisitCycle>> {
    let f = |c: &Value, k: &str| c[k].as_f64().expect("a cycle's number");
    plan["visits"]
        .as_array()
        .map(|l| {
            l.iter()
                .map(|v| {
                    let c = v.get("cycle")?;
                    Some(VisitCycle {
                        kind: c["kind"].as_str().expect("a cycle's kind").to_string(),
                        r_plane_m: f(c, "r_plane_m"),
                        depth_m: f(c, "depth_m"),
                        feed_m_s: f(c, "feed_m_s"),
                        dwell_s: f(c, "dwell_s"),
                    })
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The trajectory's samples (empty when the plan has none).
pub fn samples(plan: &Value) -> Vec<Sample> {
    let Some(list) = plan["trajectory"].as_array() else { return Vec::new() };
    list.iter()
        .map(|s| {
            let b = numbers(&s["base"]).expect("sample base");
            Sample {
                t: s["t"].as_f64().expect("sample t"),
                base: [b[0], b[1], b[2]],
                joints: numbers(&s["joints"]).expect("sample joints"),
                visit: s["visit"].as_u64().map(|k| k as usize),
                phase: s["phase"].as_str().map(str::to_string),
            }
        })
        .collect()
}

/// Whether any sample carries a `phase` (the drill-cycle format).
pub fn has_phases(plan: &Value) -> bool {
    plan["trajectory"].as_array().is_some_and(|l| l.iter().any(|s| s.get("phase").is_some()))
}

/// The indices of the samples that follow an unplanned move's jump (`metrics.unplanned_moves`):
/// the interval before each is no motion and is not checked.
fn jumps(plan: &Value) -> HashSet<usize> {
    plan["metrics"]["unplanned_moves"]
        .as_array()
        .map(|l| l.iter().filter_map(|m| m["sample"].as_u64().map(|s| s as usize)).collect())
        .unwrap_or_default()
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

/// Base and joints a fraction `f` of the way from `a` to `b` (yaw the short way round).
pub fn lerp(a: &Sample, b: &Sample, f: f64) -> ([f64; 3], Vec<f64>) {
    let l = |x: f64, y: f64| x + f * (y - x);
    let base =
        [l(a.base[0], b.base[0]), l(a.base[1], b.base[1]), a.base[2] + f * wrap(b.base[2] - a.base[2])];
    (base, a.joints.iter().zip(&b.joints).map(|(&x, &y)| l(x, y)).collect())
}

/// Every sample and `substeps − 1` linearly interpolated points between each sample and the next
/// (none across an unplanned move's jump): `(sample, fraction, time, base, joints)`.
fn dense<'a>(
    plan: &'a Value,
    s: &'a [Sample],
    substeps: usize,
) -> impl Iterator<Item = (usize, f64, f64, [f64; 3], Vec<f64>)> + 'a {
    let jumps = jumps(plan);
    let substeps = substeps.max(1);
    (0..s.len()).flat_map(move |i| {
        let steps = if i + 1 < s.len() && !jumps.contains(&(i + 1)) { substeps } else { 1 };
        (0..steps).map(move |k| {
            let f = k as f64 / steps as f64;
            let (base, q) = if k == 0 { (s[i].base, s[i].joints.clone()) } else { lerp(&s[i], &s[i + 1], f) };
            let t = if k == 0 { s[i].t } else { s[i].t + f * (s[i + 1].t - s[i].t) };
            (i, f, t, base, q)
        })
    })
}

/// A target's position and unit direction.
#[derive(Debug, Clone, Copy)]
pub struct Hole {
    /// Target position, m.
    pub position: DVec3,
    /// Unit approach direction (the tool z points along it).
    pub direction: DVec3,
}

impl Hole {
    /// `(along, radial)`: the point's coordinate along the direction from the position (positive
    /// = past the target, into the workpiece) and its distance from the axis line.
    pub fn axis_coordinates(&self, p: DVec3) -> (f64, f64) {
        let d = p - self.position;
        let along = d.dot(self.direction);
        (along, (d - along * self.direction).length())
    }
}

/// The plan's targets.
pub fn holes(plan: &Value) -> Vec<Hole> {
    plan["targets"]
        .as_array()
        .map(|l| {
            l.iter()
                .map(|t| {
                    let v = |k: &str| DVec3::from_slice(&numbers(&t[k]).expect("target vector"));
                    Hole { position: v("position"), direction: v("direction").normalize() }
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The target of each visit (`plan.visits[k].target`).
fn visit_targets(plan: &Value) -> Vec<usize> {
    plan["visits"]
        .as_array()
        .map(|l| l.iter().map(|v| v["target"].as_u64().expect("visit target") as usize).collect())
        .unwrap_or_default()
}

/// Radius of the cylinder about a hole's axis in which the bit may touch the workpiece, when the
/// plan does not give `metrics.hole_radius_m`: the paper's bit, 5 mm.
pub const DEFAULT_HOLE_RADIUS_M: f64 = 0.005;
/// Depth below the surface that counts (m): rounding, not penetration.
pub const SURFACE_TOL_M: f64 = 1e-6;
/// How far past its target along the direction the tip may go in its own hole, m.
pub const PAST_TARGET_TOL_M: f64 = 1e-4;

/// Check 1: the tool tip never below the workpiece surface (signed distance < −[`SURFACE_TOL_M`])
/// away from its own hole, at every sample and `substeps − 1` interpolated points between
/// samples. A point is exempt only in the drill cycle of visit `k` (phase approach / dwell /
/// retract; for a sub-step, of the sample before it or else after it) and within
/// `metrics.hole_radius_m` (default [`DEFAULT_HOLE_RADIUS_M`]) of target `k`'s axis and at most
/// [`PAST_TARGET_TOL_M`] past the hole's depth (its cycle's `depth_m`, 0 without). Plans without
/// phases have no exemption.
pub fn check_tip_clearance(
    plan: &Value,
    robot: &PlanRobot,
    surface: &Surface,
    substeps: usize,
) -> Vec<Violation> {
    let s = samples(plan);
    let holes = holes(plan);
    let targets = visit_targets(plan);
    let radius = plan["metrics"]["hole_radius_m"].as_f64().unwrap_or(DEFAULT_HOLE_RADIUS_M);
    let depth = |k: usize| visit_cycles(plan).get(k).cloned().flatten().map_or(0.0, |c| c.depth_m);
    let depths: Vec<f64> = (0..targets.len()).map(depth).collect();
    let mut out = Vec::new();
    for (i, f, t, base, q) in dense(plan, &s, substeps) {
        let (tip, _) = robot.tip_and_axis(base, &q);
        let d = surface.signed_distance(tip);
        if d >= -SURFACE_TOL_M {
            continue;
        }
        let own = s[i].cycle_visit().or_else(|| if f > 0.0 { s[i + 1].cycle_visit() } else { None });
        let exempt =
            own.and_then(|k| Some((holes.get(*targets.get(k)?)?, depths[k]))).is_some_and(|(hole, depth)| {
                let (along, radial) = hole.axis_coordinates(tip);
                radial <= radius && along <= depth + PAST_TARGET_TOL_M
            });
        if !exempt {
            out.push(Violation {
                check: Check::TipInside,
                sample: i,
                at: f,
                t,
                amount: -d,
                detail: format!("tip {:.1} mm below the surface at {tip:.4}", -d * 1e3),
            });
        }
    }
    out
}

/// Relative slack on every rate limit: TOPP-RA enforces its limits at grid points only, and the
/// joint velocity and acceleration between them differ by the path's curvature over one grid step.
pub const RATE_TOL: f64 = 0.02;

/// Check 2: joint limits at every sample (1e-9 rad of slack); joint velocities, joint
/// accelerations, base path speed, yaw rate, base linear and yaw acceleration by finite
/// differences within `plan.robot`'s limits times `1 + RATE_TOL`.
///
/// A first difference is the mean velocity over its interval and a second divided difference
/// `2·(v₊ − v₋)/(dt₋ + dt₊)` a B-spline-weighted mean of the acceleration over the two intervals
/// (its Peano kernel is positive), so neither exceeds the true maximum for any sampling, even
/// across the switch points of a piecewise-constant acceleration: the sampling adds nothing but
/// the rounding of the samples (an absolute 1e-9 plus 1e-13·(1 + |q|)/(dt₋·dt₊)). The base's
/// acceleration is the (x, y) vector's; the yaw's differences go the short way round.
pub fn check_limits(plan: &Value) -> Vec<Violation> {
    let s = samples(plan);
    let r = &plan["robot"];
    let pos: Vec<Vec<f64>> =
        r["joint_limits"].as_array().map(|l| l.iter().filter_map(numbers).collect()).unwrap_or_default();
    let vel = numbers(&r["velocity_limits"]).unwrap_or_default();
    let acc = numbers(&r["acceleration_limits"]).unwrap_or_default();
    let bl = &r["base_limits"];
    let base_lim = |k: &str| bl[k].as_f64().unwrap_or(f64::INFINITY);
    let (bv, ba, bw, bwa) = (
        base_lim("linear_velocity_m_s"),
        base_lim("linear_acceleration_m_s2"),
        base_lim("angular_velocity_rad_s"),
        base_lim("angular_acceleration_rad_s2"),
    );
    let jumps = jumps(plan);
    let mut out = Vec::new();
    let mut push = |check, i: usize, amount: f64, detail: String| {
        out.push(Violation { check, sample: i, at: 0.0, t: s[i].t, amount, detail });
    };
    for (i, x) in s.iter().enumerate() {
        for (j, (&q, lim)) in x.joints.iter().zip(&pos).enumerate() {
            let over = (lim[0] - q).max(q - lim[1]);
            if over > 1e-9 || !q.is_finite() {
                push(Check::JointLimit, i, over, format!("joint {j} at {q:.6} rad, limits {lim:?}"));
            }
        }
    }
    let over = |v: f64, max: f64| v - max * (1.0 + RATE_TOL) - 1e-9;
    // Velocities of the interval ending at each sample: joints, base (x, y), yaw.
    let mut rates: Vec<Option<(Vec<f64>, DVec3, f64)>> = vec![None; s.len()];
    for i in 1..s.len() {
        if jumps.contains(&i) {
            continue;
        }
        let (a, b) = (&s[i - 1], &s[i]);
        let dt = b.t - a.t;
        let dq: Vec<f64> = a.joints.iter().zip(&b.joints).map(|(x, y)| y - x).collect();
        let db = DVec3::new(b.base[0] - a.base[0], b.base[1] - a.base[1], 0.0);
        let dyaw = wrap(b.base[2] - a.base[2]);
        if dt <= 1e-12 {
            let m = dq.iter().map(|d| d.abs()).fold(db.length().max(dyaw.abs()), f64::max);
            if m > 1e-12 {
                push(Check::Jump, i, m, format!("{dt:e} s after the previous sample, moved {m:e}"));
            }
            continue;
        }
        for (j, d) in dq.iter().enumerate() {
            let v = d.abs() / dt;
            if over(v, vel[j]) > 0.0 {
                push(
                    Check::JointVelocity,
                    i,
                    v - vel[j],
                    format!("joint {j}: {v:.4} rad/s, limit {}", vel[j]),
                );
            }
        }
        let (v, w) = (db.length() / dt, dyaw.abs() / dt);
        if over(v, bv) > 0.0 {
            push(Check::BaseSpeed, i, v - bv, format!("base {v:.4} m/s, limit {bv}"));
        }
        if over(w, bw) > 0.0 {
            push(Check::BaseYawRate, i, w - bw, format!("yaw {w:.4} rad/s, limit {bw}"));
        }
        rates[i] = Some((dq.iter().map(|d| d / dt).collect(), db / dt, dyaw / dt));
    }
    for i in 1..s.len().saturating_sub(1) {
        let (Some(r0), Some(r1)) = (&rates[i], &rates[i + 1]) else { continue };
        let (dt0, dt1) = (s[i].t - s[i - 1].t, s[i + 1].t - s[i].t);
        let h = 0.5 * (dt0 + dt1);
        let rounding = |x: f64| 1e-13 * (1.0 + x.abs()) / (dt0 * dt1);
        for (j, &max) in acc.iter().enumerate().take(r0.0.len()) {
            let a = (r1.0[j] - r0.0[j]).abs() / h;
            if over(a, max) - rounding(s[i].joints[j]) > 0.0 {
                push(Check::JointAcceleration, i, a - max, format!("joint {j}: {a:.3} rad/s², limit {max}"));
            }
        }
        let a = (r1.1 - r0.1).length() / h;
        if over(a, ba) - rounding(s[i].base[0].abs().max(s[i].base[1].abs())) > 0.0 {
            push(Check::BaseAcceleration, i, a - ba, format!("base {a:.4} m/s², limit {ba}"));
        }
        let a = (r1.2 - r0.2).abs() / h;
        if over(a, bwa) - rounding(std::f64::consts::PI) > 0.0 {
            push(Check::BaseYawAcceleration, i, a - bwa, format!("yaw {a:.4} rad/s², limit {bwa}"));
        }
    }
    out
}

/// Tolerances of the drill cycle: tip to the axis / the target / the pre-pose, m; tool axis to
/// the direction, rad.
pub const CYCLE_TOL_M: f64 = 1e-4;
/// See [`CYCLE_TOL_M`].
pub const CYCLE_TOL_RAD: f64 = 1e-3;

/// Check 3 (plans with `phase` fields; nothing to check otherwise, unless `metrics.drill_cycle`
/// is true, which then needs them). Each visit's cycle is one contiguous run of samples marked
/// with the visit in [`CYCLE_PHASES`]: moves in (`rapid_approach`, `feed`, and a peck's
/// `retract` to the R-plane), one contiguous `dwell` run, moves out (`feed_retract`,
/// `retract`). On every sample of the run and `substeps − 1` interpolated points between
/// consecutive ones the tip stays within [`CYCLE_TOL_M`] of the hole's axis and at most the
/// cycle's `depth_m` (+ the tolerance) past the target, the tool axis within [`CYCLE_TOL_RAD`] of
/// the direction; the first and last samples are at the pre-pose, `position −
/// standoff_m·direction`. Per visit naming its cycle ([`VisitCycle`]), [`check_cycle_motion`]
/// too. With `metrics.drill_cycle` true every visit has a cycle.
pub fn check_drill_cycle(plan: &Value, robot: &PlanRobot, substeps: usize) -> Vec<Violation> {
    let s = samples(plan);
    let mut out = Vec::new();
    let claimed = plan["metrics"]["drill_cycle"].as_bool() == Some(true);
    if !has_phases(plan) {
        if claimed {
            out.push(Violation {
                check: Check::CycleShape,
                sample: 0,
                at: 0.0,
                t: 0.0,
                amount: 1.0,
                detail: "metrics.drill_cycle is true but no sample has a phase".into(),
            });
        }
        return out;
    }
    let holes = holes(plan);
    let targets = visit_targets(plan);
    let cycles = visit_cycles(plan);
    let standoff = plan["standoff_m"].as_f64().unwrap_or(0.0);
    let mut runs: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for (i, x) in s.iter().enumerate() {
        if let Some(k) = x.cycle_visit() {
            runs.entry(k).or_default().push(i);
        }
    }
    let viol = |check, i: usize, at: f64, amount: f64, detail: String| Violation {
        check,
        sample: i,
        at,
        t: if at == 0.0 { s[i].t } else { s[i].t + at * (s[i + 1].t - s[i].t) },
        amount,
        detail,
    };
    if claimed {
        for k in (0..targets.len()).filter(|k| !runs.contains_key(k)) {
            out.push(viol(Check::CycleShape, 0, 0.0, 1.0, format!("visit {k} has no drill cycle")));
        }
    }
    for (&k, idx) in &runs {
        let Some(hole) = targets.get(k).and_then(|&t| holes.get(t)).copied() else {
            out.push(viol(Check::CycleShape, idx[0], 0.0, 1.0, format!("visit {k} does not exist")));
            continue;
        };
        if let Some(detail) = cycle_shape(&s, idx) {
            out.push(viol(Check::CycleShape, idx[0], 0.0, 1.0, format!("visit {k}: {detail}")));
        }
        let cycle = cycles.get(k).cloned().flatten();
        let depth = cycle.as_ref().map_or(0.0, |c| c.depth_m);
        for (n, &i) in idx.iter().enumerate() {
            let last = n + 1 == idx.len();
            let steps = if !last && idx[n + 1] == i + 1 { substeps.max(1) } else { 1 };
            for step in 0..steps {
                let f = step as f64 / steps as f64;
                let (base, q) =
                    if step == 0 { (s[i].base, s[i].joints.clone()) } else { lerp(&s[i], &s[i + 1], f) };
                let (tip, axis) = robot.tip_and_axis(base, &q);
                let angle = axis.angle_between(hole.direction);
                if angle > CYCLE_TOL_RAD {
                    let detail = format!("visit {k}: tool axis {angle:.2e} rad off");
                    out.push(viol(Check::CycleToolAxis, i, f, angle, detail));
                }
                let (along, radial) = hole.axis_coordinates(tip);
                let past = along - depth;
                if radial > CYCLE_TOL_M || past > CYCLE_TOL_M {
                    let detail = format!(
                        "visit {k}: tip {:.3} mm off the axis, {:.3} mm past the hole's bottom",
                        radial * 1e3,
                        past * 1e3
                    );
                    out.push(viol(Check::CycleOffAxis, i, f, radial.max(past), detail));
                }
            }
        }
        let pre = hole.position - standoff * hole.direction;
        for i in [idx[0], idx[idx.len() - 1]] {
            let (tip, _) = robot.tip_and_axis(s[i].base, &s[i].joints);
            let e = tip.distance(pre);
            // A cycle entered or left through a blended transfer starts or ends on its axis
            // (checked above) between the pre-pose and the R-plane.
            let along = hole.axis_coordinates(tip).0;
            let blended = cycle.as_ref().is_some_and(|c| {
                along >= -standoff - CYCLE_TOL_M
                    && along <= -c.r_plane_m + CYCLE_TOL_M
                    && moving_across(&s, i, idx)
            });
            if e > CYCLE_TOL_M && !blended {
                let detail = format!("visit {k}: the cycle ends {:.3} mm from the pre-pose", e * 1e3);
                out.push(viol(Check::PrePose, i, 0.0, e, detail));
            }
        }
        if let Some(c) = &cycle {
            out.extend(check_cycle_motion(&s, idx, robot, (&hole, c), k));
        }
    }
    out
}

/// Whether the cycle of samples `idx` is entered (at its first, `i`) or left (at its last) by a
/// transfer sample beside it with other joints: a blended transfer, which does not stop.
fn moving_across(s: &[Sample], i: usize, idx: &[usize]) -> bool {
    let other = if i == idx[0] { i.checked_sub(1) } else { Some(i + 1).filter(|&j| j < s.len()) };
    other.is_some_and(|j| s[j].phase.as_deref() == Some("transfer") && s[j].joints != s[i].joints)
}

/// Why the samples `idx` (a visit's, in order) are not one contiguous cycle: moves in, one
/// dwell run, moves out (`None` when they are).
fn cycle_shape(s: &[Sample], idx: &[usize]) -> Option<String> {
    if !idx.windows(2).all(|w| w[1] == w[0] + 1) {
        return Some(format!("cycle samples {}..={} not contiguous", idx[0], idx[idx.len() - 1]));
    }
    let phase = |i: usize| s[i].phase.as_deref().unwrap_or("");
    let dwell: Vec<usize> = idx.iter().copied().filter(|&i| phase(i) == "dwell").collect();
    let (Some(&first), Some(&last)) = (dwell.first(), dwell.last()) else {
        return Some("no dwell sample at the hole".into());
    };
    if last - first + 1 != dwell.len() {
        return Some("the dwell is not one run".into());
    }
    let wrong = idx.iter().copied().find(|&i| {
        let p = phase(i);
        (i < first && !matches!(p, "rapid_approach" | "feed" | "retract"))
            || (i > last && !matches!(p, "retract" | "feed_retract"))
    });
    wrong.map(|i| format!("sample {i} in phase {:?} on the wrong side of the dwell", phase(i)))
}

/// Relative slack on the feed (the samples' rounding; TOPP-RA holds it at its grid points and
/// the speed is monotone between them).
pub const FEED_TOL: f64 = 1e-3;

/// Check 3's motion of a visit's named cycle (samples `idx`): in the feed zone (from the
/// R-plane, `r_plane_m` above the surface, to the bottom), the tip's mean speed between
/// consecutive samples at most the feed × (1 + [`FEED_TOL`]) where it cuts (goes deeper than
/// it has been in the cycle, from there), and where it moves out too for `ream`; every interval
/// that cuts ends on a `feed` sample (or the dwell's first, which ends the feed); the dwell
/// samples
/// hold the tip at the bottom (`position + depth_m·direction`) in one configuration (1e-12 rad:
/// at rest) for at least `dwell_s`.
pub fn check_cycle_motion(
    s: &[Sample],
    idx: &[usize],
    robot: &PlanRobot,
    (hole, cycle): (&Hole, &VisitCycle),
    k: usize,
) -> Vec<Violation> {
    let mut out = Vec::new();
    let viol = |check, i: usize, amount: f64, detail: String| Violation {
        check,
        sample: i,
        at: 0.0,
        t: s[i].t,
        amount,
        detail,
    };
    let tips: Vec<(DVec3, f64)> = idx
        .iter()
        .map(|&i| {
            let tip = robot.tip_and_axis(s[i].base, &s[i].joints).0;
            (tip, hole.axis_coordinates(tip).0)
        })
        .collect();
    let in_zone = |along: f64| along >= -cycle.r_plane_m - CYCLE_TOL_M;
    // How deep the tip has been in this cycle (the R-plane at first): deeper is new material,
    // fed; a peck goes back down to it at the joints' pace.
    let mut deepest = -cycle.r_plane_m;
    for n in 1..idx.len() {
        let ((p0, a0), (p1, a1)) = (tips[n - 1], tips[n]);
        let dt = s[idx[n]].t - s[idx[n - 1]].t;
        if !(in_zone(a0) && in_zone(a1)) || dt <= 0.0 {
            deepest = deepest.max(a1);
            continue;
        }
        let speed = p0.distance(p1) / dt;
        let cutting = a1 > deepest + CYCLE_TOL_M;
        let limited = (cutting && a0 >= deepest - CYCLE_TOL_M) || (cycle.kind == "ream" && a1 < a0 - 1e-9);
        if limited && speed > cycle.feed_m_s * (1.0 + FEED_TOL) {
            let detail =
                format!("visit {k}: tip at {:.4} m/s in the feed zone, feed {}", speed, cycle.feed_m_s);
            out.push(viol(Check::Feed, idx[n], speed - cycle.feed_m_s, detail));
        }
        // The dwell's first sample is the feed's last.
        if cutting && !matches!(s[idx[n]].phase.as_deref(), Some("feed" | "dwell")) {
            let detail =
                format!("visit {k}: cutting past {:.2} mm in phase {:?}", deepest * 1e3, s[idx[n]].phase);
            out.push(viol(Check::Feed, idx[n], 1.0, detail));
        }
        deepest = deepest.max(a1);
    }
    let dwell: Vec<usize> = (0..idx.len()).filter(|&n| s[idx[n]].phase.as_deref() == Some("dwell")).collect();
    let bottom = hole.position + cycle.depth_m * hole.direction;
    for &n in &dwell {
        let e = tips[n].0.distance(bottom);
        let moved = s[idx[n]]
            .joints
            .iter()
            .zip(&s[idx[dwell[0]]].joints)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if e > CYCLE_TOL_M || moved > 1e-12 {
            let detail = format!(
                "visit {k}: dwell tip {:.3} mm from the bottom, {moved:.1e} rad from the dwell's first",
                e * 1e3
            );
            out.push(viol(Check::Dwell, idx[n], e.max(moved), detail));
        }
    }
    if let (Some(&a), Some(&b)) = (dwell.first(), dwell.last()) {
        let held = s[idx[b]].t - s[idx[a]].t;
        if held < cycle.dwell_s - 1e-9 {
            let detail = format!("visit {k}: dwells {held:.4} s of {} s", cycle.dwell_s);
            out.push(viol(Check::Dwell, idx[a], cycle.dwell_s - held, detail));
        }
    }
    out
}

/// Tolerance of a visit's tool pose, m and rad (IK answers are exact to far better).
pub const VISIT_TOL_M: f64 = 1e-6;
/// See [`VISIT_TOL_M`].
pub const VISIT_TOL_RAD: f64 = 1e-6;

/// Check 4: every target not in `plan.unreachable` is visited exactly once, none of those is;
/// the visits' markers run 0, 1, … in trajectory order; visit `k` has a sample (marked `k`, and
/// in a cycle phase — the cycle's first sample, at the pre-pose — when phases exist) holding its joints (1e-9 rad) at its cluster's base pose
/// (1e-9); that configuration puts the tool tip at `position − standoff_m·direction` (or, with
/// phases, at the position itself) to [`VISIT_TOL_M`] with the tool axis along the direction to
/// [`VISIT_TOL_RAD`] — by this module's forward kinematics; `metrics.min_clearance.*` is not
/// below `metrics.margins.*` when both are given.
pub fn check_visits(plan: &Value, robot: &PlanRobot) -> Vec<Violation> {
    let s = samples(plan);
    let holes = holes(plan);
    let phases = has_phases(plan);
    let standoff = plan["standoff_m"].as_f64().unwrap_or(0.0);
    let mut out = Vec::new();
    let mut plan_level = |check, amount: f64, detail: String| {
        out.push(Violation { check, sample: 0, at: 0.0, t: 0.0, amount, detail });
    };
    let unreachable: BTreeSet<usize> = plan["unreachable"]
        .as_array()
        .map(|l| l.iter().filter_map(|v| v.as_u64().map(|u| u as usize)).collect())
        .unwrap_or_default();
    let targets = visit_targets(plan);
    let mut times = vec![0usize; holes.len()];
    for &t in &targets {
        match times.get_mut(t) {
            Some(n) => *n += 1,
            None => plan_level(Check::Visits, 1.0, format!("visit of target {t}, which does not exist")),
        }
    }
    for (t, &n) in times.iter().enumerate() {
        let want = usize::from(!unreachable.contains(&t));
        if n != want {
            plan_level(Check::Visits, 1.0, format!("target {t} visited {n} times, expected {want}"));
        }
    }
    if s.is_empty() {
        return out;
    }
    let mut order: Vec<usize> = s.iter().filter_map(|x| x.visit).collect();
    order.dedup();
    if order != (0..targets.len()).collect::<Vec<_>>() {
        plan_level(
            Check::Visits,
            1.0,
            format!("visit markers in trajectory order are not 0..{}", targets.len()),
        );
    }
    for (k, v) in plan["visits"].as_array().into_iter().flatten().enumerate() {
        let joints = numbers(&v["joints"]).expect("visit joints");
        let cluster = v["cluster"].as_u64().expect("visit cluster") as usize;
        let cb = &plan["clusters"][cluster]["base"];
        let base = [cb["x"].as_f64(), cb["y"].as_f64(), cb["yaw"].as_f64()];
        let holds = |x: &Sample| {
            x.visit == Some(k)
                && (!phases || x.cycle_visit() == Some(k))
                && x.joints.iter().zip(&joints).all(|(a, b)| (a - b).abs() <= 1e-9)
                && x.base.iter().zip(base).all(|(a, b)| b.is_some_and(|b| (a - b).abs() <= 1e-9))
        };
        // With phases, the cycle's first sample holds it where it is at the pre-pose; a blended
        // transfer enters the cycle moving, past the pre-pose (check 3 then has the cycle on its
        // axis from there).
        let pre_of = |k: usize| {
            let hole = targets.get(k).and_then(|&t| holes.get(t))?;
            Some(hole.position - standoff * hole.direction)
        };
        let first = s.iter().position(|x| x.visit == Some(k));
        let held = match (first, pre_of(k)) {
            (Some(i), Some(pre)) if phases => {
                let tip = robot.tip_and_axis(s[i].base, &s[i].joints).0;
                holds(&s[i])
                    || (tip.distance(pre) > CYCLE_TOL_M
                        && i > 0
                        && s[i - 1].phase.as_deref() == Some("transfer"))
            }
            (Some(i), None) if phases => holds(&s[i]),
            _ => s.iter().any(holds),
        };
        if !held {
            plan_level(
                Check::Visits,
                1.0,
                format!("no sample holds visit {k}'s configuration at its cluster {cluster}"),
            );
        }
        let Some(hole) = targets.get(k).and_then(|&t| holes.get(t)) else { continue };
        let Some(base) = base.iter().copied().collect::<Option<Vec<f64>>>() else { continue };
        let (tip, axis) = robot.tip_and_axis([base[0], base[1], base[2]], &joints);
        let pre = hole.position - standoff * hole.direction;
        let e = if phases { tip.distance(hole.position).min(tip.distance(pre)) } else { tip.distance(pre) };
        if e > VISIT_TOL_M {
            plan_level(Check::VisitPose, e, format!("visit {k}: tip {:.3} mm from its target", e * 1e3));
        }
        let a = axis.angle_between(hole.direction);
        if a > VISIT_TOL_RAD {
            plan_level(Check::VisitPose, a, format!("visit {k}: tool axis {a:.2e} rad off its direction"));
        }
    }
    let m = &plan["metrics"];
    for key in ["scene_m", "self_m", "base_m"] {
        if let (Some(c), Some(g)) = (m["min_clearance"][key].as_f64(), m["margins"][key].as_f64())
            && c < g - 1e-9
        {
            plan_level(Check::Clearance, g - c, format!("min_clearance.{key} {c} below margins.{key} {g}"));
        }
    }
    out
}

/// The move a sample belongs to: the visits of the nearest marked samples at or before it and at
/// or after it (`None` = home), e.g. `(Some(4), Some(5))` for the move from visit 4 to visit 5.
pub fn moves(plan: &Value) -> Vec<(Option<usize>, Option<usize>)> {
    let s = samples(plan);
    let mut before = Vec::with_capacity(s.len());
    let mut last = None;
    for x in &s {
        last = x.visit.or(last);
        before.push(last);
    }
    let mut after = vec![None; s.len()];
    let mut next = None;
    for (i, x) in s.iter().enumerate().rev() {
        next = x.visit.or(next);
        after[i] = next;
    }
    before.into_iter().zip(after).collect()
}

/// Counts of one check's violations: points (samples and sub-steps), distinct samples, the
/// largest amount, and the moves they fall in with each move's count and largest amount.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Violating points (samples and in-between sub-steps).
    pub points: usize,
    /// Distinct samples (a sub-step counts for the sample before it).
    pub samples: usize,
    /// The largest amount.
    pub max: f64,
    /// Per move: (violating points, largest amount).
    pub moves: BTreeMap<(Option<usize>, Option<usize>), (usize, f64)>,
}

/// Summarises the violations of `check` by the plan's moves ([`moves`]; a point between two
/// samples counts for the move of its interval, so the sub-steps just after visit `k`'s sample
/// go to the move from visit `k`).
pub fn summarize(plan: &Value, violations: &[Violation], check: Check) -> Summary {
    let m = moves(plan);
    let mut out = Summary::default();
    let mut seen = BTreeSet::new();
    for v in violations.iter().filter(|v| v.check == check) {
        out.points += 1;
        seen.insert(v.sample);
        out.max = out.max.max(v.amount);
        // A point between two samples belongs to the move of that interval.
        let end = if v.at > 0.0 { v.sample + 1 } else { v.sample };
        let key = (m.get(v.sample).and_then(|x| x.0), m.get(end).and_then(|x| x.1));
        let e = out.moves.entry(key).or_default();
        e.0 += 1;
        e.1 = e.1.max(v.amount);
    }
    out.samples = seen.len();
    out
}

/// Checks 1–4 on a plan: its JSON, the text of its URDF (`plan.robot.urdf`) and the workpiece
/// mesh as vertex and triangle arrays (`None`: no workpiece, no check 1).
pub fn verify(
    plan: &Value,
    urdf: &str,
    workpiece: Option<(&[DVec3], &[[u32; 3]])>,
    substeps: usize,
) -> Result<Vec<Violation>, String> {
    let robot = PlanRobot::from_plan(plan, urdf)?;
    let mut out = Vec::new();
    if let Some((v, t)) = workpiece {
        out.extend(check_tip_clearance(plan, &robot, &Surface::new(v, t), substeps));
    }
    out.extend(check_limits(plan));
    out.extend(check_drill_cycle(plan, &robot, substeps));
    out.extend(check_visits(plan, &robot));
    Ok(out)
}
