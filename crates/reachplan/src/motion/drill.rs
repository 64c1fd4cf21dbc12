//! The drilling cycle's straight moves: from a visit's *pre-pose* (the tool tip on the hole's
//! axis, `standoff_m` before the surface) along the axis to the hole, the tool's orientation
//! held.
//!
//! - **Input**: the robot, the base pose, the pre-pose configuration, the hole point, a
//!   tolerance on the line.
//! - **Output**: an [`ApproachPath`]: joint waypoints at equal steps along the line (each the
//!   IK solution nearest the previous one), their arc-length knots (the path parameter is the
//!   tip's distance from the pre-pose, so a bound on `ṡ` is a feed speed), and the largest
//!   deviation of the cubic spline through them from the line, measured.
//! - **Tolerance**: the spline through the waypoints is evaluated at [`CHECKS_PER_STEP`] points
//!   per step; where the tool tip leaves the line by more than the tolerance, or the tool axis
//!   turns by more than [`ANGLE_TOLERANCE_RAD`], the steps are halved (from 5 mm down to at most
//!   [`MAX_STEPS`] steps). The retract is the same path backwards.
//! - **Failure** (a message naming where): no IK solution within the limits at a point of the
//!   line, a branch jump (the nearest solution farther than [`MAX_JOINT_STEP_RAD`] from the
//!   previous one: a singularity on the way), or a line that cannot be followed within the
//!   tolerance.

use glam::DVec3;

use super::collision::{CollisionModel, Hole};
use super::spline::{JointPath, JointSpline};
use crate::robot::{
    BasePose, IkBackend, Iso3, Joints, NumericIk, Robot, joint_distance, nearest_of, wrap_angle,
};

/// Spline evaluations per step when the deviation is measured.
pub const CHECKS_PER_STEP: usize = 8;
/// The most steps along one line.
pub const MAX_STEPS: usize = 1024;
/// The largest joint change between neighbouring waypoints, rad.
pub const MAX_JOINT_STEP_RAD: f64 = 0.2;
/// The largest turn of the tool axis along the line, rad.
pub const ANGLE_TOLERANCE_RAD: f64 = 1e-3;
/// The first step length, m.
const FIRST_STEP_M: f64 = 0.005;

/// The joint path of a straight tool move.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachPath {
    /// Waypoints from the pre-pose configuration (first) to the hole's (last).
    pub joints: Vec<Joints>,
    /// The tip's distance from the pre-pose at each waypoint, m.
    pub knots: Vec<f64>,
    /// The largest distance of the tool tip from the line along the spline, m (measured).
    pub max_deviation_m: f64,
}

impl ApproachPath {
    /// The configuration at the hole.
    pub fn hole(&self) -> Joints {
        *self.joints.last().expect("a path has a waypoint")
    }

    /// The cubic spline through the waypoints, parameterised by the tip's distance, or `None`
    /// for a path of one point.
    pub fn spline(&self) -> Option<JointSpline> {
        (self.joints.len() > 1).then(|| JointSpline::new(&self.knots, &self.joints).ok()).flatten()
    }
}

/// The IK solution at `tool` (world) nearest `near` (largest joint difference), within the
/// limits, with that difference.
pub fn nearest_ik(robot: &Robot, base: &BasePose, tool: &Iso3, near: &Joints) -> Option<(Joints, f64)> {
    let q = match &robot.arm.ik {
        // A 7-joint arm keeps its redundant joint where `near` has it: the path stays on one
        // value of the self motion (a straight line of the tool has a solution there wherever
        // it has one near `near`).
        IkBackend::Redundant(r) if near.len() == 7 => {
            let mut at = r.solve_at(&robot.arm.chain, &robot.flange_for(base, tool), near[r.joint()]);
            at.retain(|q| robot.arm.within_limits(q));
            nearest_of(at, near)
        }
        _ => robot.ik_tool_nearest(base, tool, near).filter(|q| robot.arm.within_limits(q)),
    }?;
    Some((q, joint_distance(&q, near)))
}

/// The configuration at `tool` that continues from `prev`: the nearest analytic solution, or,
/// where that one jumps (near a wrist singularity an analytic solver splits joints 4 and 6 its
/// own way), a Levenberg–Marquardt descent from `prev` when it lands nearer.
fn continue_ik(robot: &Robot, base: &BasePose, tool: &Iso3, prev: &Joints) -> Option<(Joints, f64)> {
    let analytic = nearest_ik(robot, base, tool, prev);
    if analytic.is_some_and(|(_, d)| d <= 0.25 * MAX_JOINT_STEP_RAD) {
        return analytic;
    }
    let flange = robot.flange_for(base, tool);
    let numeric = match &robot.arm.ik {
        IkBackend::Redundant(r) => r.descend(&robot.arm.chain, &flange, prev),
        _ => NumericIk::default().descend(&robot.arm.chain, &flange, *prev),
    };
    let numeric = numeric.filter(|q| robot.arm.within_limits(q)).map(|q| (q, joint_distance(&q, prev)));
    match (analytic, numeric) {
        (Some(a), Some(n)) => Some(if n.1 < a.1 { n } else { a }),
        (a, n) => a.or(n),
    }
}

/// Points along the line [`hole_configuration`] follows.
pub const QUICK_STEPS: usize = 2;

/// The configuration reaching `hole` along the tool axis from `pre`, followed by the nearest IK
/// solution at [`QUICK_STEPS`] equal steps, each within [`MAX_JOINT_STEP_RAD`] / 2 of the last: a
/// quick test of a pre-pose configuration before the whole line is planned (it refuses pre-poses
/// near a singularity, where the line needs a large joint motion).
pub fn hole_configuration(robot: &Robot, base: &BasePose, pre: &Joints, hole: DVec3) -> Option<Joints> {
    hole_steps(robot, base, pre, hole).map(|steps| steps[QUICK_STEPS - 1])
}

/// The configurations of [`hole_configuration`] at each of its steps, the hole's last.
pub fn hole_steps(
    robot: &Robot,
    base: &BasePose,
    pre: &Joints,
    hole: DVec3,
) -> Option<[Joints; QUICK_STEPS]> {
    let t0 = robot.tool_pose(base, pre);
    let mut steps = [*pre; QUICK_STEPS];
    let mut q = *pre;
    for (k, step) in steps.iter_mut().enumerate() {
        let p = t0.translation.lerp(hole, (k + 1) as f64 / QUICK_STEPS as f64);
        let (next, d) = nearest_ik(robot, base, &Iso3 { rotation: t0.rotation, translation: p }, &q)?;
        if d > 0.5 * MAX_JOINT_STEP_RAD {
            return None;
        }
        q = next;
        *step = q;
    }
    Some(steps)
}

/// The model, the base pose, the hole's point and axis, and the pre-pose's joints wrapped to
/// (−π, π].
type DrillKey = (u64, [u64; 3], [u64; 6], Joints);

/// The line [`drills`] planned from the canonical turn of a pre-pose: its key, the line's
/// configurations (none where it has none) and the answer.
type DrillAnswer = (DrillKey, Option<[Joints; QUICK_STEPS]>, bool);

thread_local! {
    /// The last [`DrillAnswer`] on this thread.
    static LAST_DRILL: std::cell::Cell<Option<DrillAnswer>> = const { std::cell::Cell::new(None) };
}

/// Whether the pre-pose configuration `q` drills `hole`: the line to the hole has its
/// configurations ([`hole_steps`]) and the last is free ([`CollisionModel::is_free`]).
///
/// IK lists the whole turns of a branch in a row, and the line of each was planned alike. Here
/// the line is planned from one turn of `q`, its canonical one (each joint at its turn within
/// the limits nearest (−π, π]), and turned to `q`: the nearest solutions to a turned
/// configuration are the nearest ones turned, wherever those stay within the limits; where a
/// turned configuration leaves them, the line is planned from `q` itself. The answer is a
/// function of `q` alone (the canonical line is remembered per thread for the turns that
/// follow): the same whichever turn, stage or thread asked before.
pub fn drills(robot: &Robot, model: &CollisionModel, base: &BasePose, q: &Joints, hole: &Hole) -> bool {
    let wrapped = q.map(wrap_angle);
    let key: DrillKey = (
        model.id(),
        [base.x, base.y, base.yaw].map(f64::to_bits),
        {
            let ([a, b, c], [d, e, f]) = (hole.point.to_array(), hole.direction.to_array());
            [a, b, c, d, e, f].map(f64::to_bits)
        },
        wrapped,
    );
    let line = |from: &Joints| {
        let steps = hole_steps(robot, base, from, hole.point);
        let answer = steps.is_some_and(|s| model.is_free(base, &s[QUICK_STEPS - 1], Some(hole)));
        (steps, answer)
    };
    let mut canonical = wrapped;
    for (i, joint) in robot.arm.chain.joints.iter().enumerate().take(q.len()) {
        match canonical_turn(wrapped[i], joint.limits) {
            Some(v) => canonical[i] = v,
            None => return line(q).1,
        }
    }
    let (steps, answer) = match LAST_DRILL.get() {
        Some((k, steps, answer)) if k == key => (steps, answer),
        _ => {
            let (steps, answer) = line(&canonical);
            LAST_DRILL.set(Some((key, steps, answer)));
            (steps, answer)
        }
    };
    if *q == canonical {
        return answer;
    }
    let turned = |s: &Joints| Joints::from_fn(s.len(), |i| s[i] + (q[i] - canonical[i]));
    match steps {
        Some(steps) if steps.iter().all(|s| robot.arm.within_limits(&turned(s))) => answer,
        _ => line(q).1,
    }
}

/// The turn `w + 2πk` of joint value `w` within `[lo, hi]` (1e-12 rad of slack, as
/// [`crate::robot::Arm::within_limits`]) with the smallest `|k|`, if one is.
fn canonical_turn(w: f64, [lo, hi]: [f64; 2]) -> Option<f64> {
    let tau = std::f64::consts::TAU;
    let (first, last) = (((lo - 1e-12 - w) / tau).ceil(), ((hi + 1e-12 - w) / tau).floor());
    (first <= last).then(|| w + 0f64.clamp(first, last) * tau)
}

/// The straight move of the tool tip from where `pre` puts it to `hole`, the orientation held
/// (see the module doc).
pub fn approach_path(
    robot: &Robot,
    base: &BasePose,
    pre: &Joints,
    hole: DVec3,
    tolerance_m: f64,
) -> Result<ApproachPath, String> {
    let t0 = robot.tool_pose(base, pre);
    let p0 = t0.translation;
    let length = (hole - p0).length();
    if length < 1e-9 {
        return Ok(ApproachPath { joints: vec![*pre], knots: vec![0.0], max_deviation_m: 0.0 });
    }
    let dir = (hole - p0) / length;
    let axis0 = t0.rotation * DVec3::Z;
    let mut steps = ((length / FIRST_STEP_M).ceil() as usize).max(2);
    loop {
        let mut joints = vec![*pre];
        let knots: Vec<f64> = (0..=steps).map(|k| length * k as f64 / steps as f64).collect();
        for &s in &knots[1..] {
            let tool = Iso3 { rotation: t0.rotation, translation: p0 + dir * s };
            let prev = *joints.last().expect("starts with the pre-pose");
            let Some((q, d)) = continue_ik(robot, base, &tool, &prev) else {
                return Err(format!("no IK solution within the limits {:.1} mm along the line", 1e3 * s));
            };
            if d > MAX_JOINT_STEP_RAD {
                return Err(format!(
                    "the arm would jump {d:.2} rad between neighbouring points {:.1} mm along the line \
                     (a singularity on the way)",
                    1e3 * s
                ));
            }
            joints.push(q);
        }
        let spline = JointSpline::new(&knots, &joints).map_err(|e| e.to_string())?;
        let (mut dev, mut turn) = (0.0f64, 0.0f64);
        let checks = steps * CHECKS_PER_STEP;
        for k in 0..=checks {
            let s = length * k as f64 / checks as f64;
            let (q, _, _) = spline.eval(s);
            let t = robot.tool_pose(base, &q);
            let d = t.translation - p0;
            let along = d.dot(dir).clamp(0.0, length);
            dev = dev.max((d - dir * along).length());
            turn = turn.max((t.rotation * DVec3::Z).angle_between(axis0));
        }
        if dev <= tolerance_m && turn <= ANGLE_TOLERANCE_RAD {
            return Ok(ApproachPath { joints, knots, max_deviation_m: dev });
        }
        if steps * 2 > MAX_STEPS {
            return Err(format!(
                "the tool leaves the line by {:.3} mm (tolerance {:.3} mm) with {steps} steps",
                1e3 * dev,
                1e3 * tolerance_m
            ));
        }
        steps *= 2;
    }
}
