//! Transfers that blend through the pre-pose: a visit's retract, the transfer and the next
//! visit's approach timed as one path, so that the arm stops only at the holes.
//!
//! - **The path** ([`BlendPath`]): the first visit's line back from its hole to the *cut*, half
//!   way from its pre-pose to its R-plane; a cubic Hermite in joint space from there to the next
//!   visit's line at its own cut, its end tangents those of the two lines (the path is C¹, so
//!   TOPP-RA passes it without stopping); the next line from its cut to the end of its first
//!   stroke. The tool leaves the axes only on the cubic, above both R-planes.
//! - **Checked** before it is used: the joint limits at [`CHECKS`] points of the cubic, and the
//!   robot free of the scene, the workpiece and itself with the margins between them
//!   ([`Planners::move_free`], which interpolates at the collision model's resolution). Where
//!   either fails, or the blend is not quicker, the visits keep their rest-to-rest pieces.
//! - **Timed** by one TOPP-RA from rest at the first hole to rest at the end of the next stroke,
//!   both visits' feed zones held.
//!
//! May use what [`super::plan`] planned; it samples nothing.

use rayon::prelude::*;

use super::plan::{ArmMove, ArmStop, Cycle, CycleStep, PlannedCycle, PlannedMove};
use super::{MotionParams, Planners, SamplePhase};
use crate::motion::spline::{JointPath, JointSpline, Stretch};
use crate::motion::topp;
use crate::robot::{BasePose, Joints, Robot};

/// Points of the cubic where the joint limits are checked, and states handed to the collision
/// test.
pub const CHECKS: usize = 64;

/// Where a line is cut: this share of the way from the pre-pose to the R-plane.
const CUT_SHARE: f64 = 0.5;

/// A blended transfer: its path, its timing, and each visit's part of it.
pub(super) struct Blend {
    pub(super) path: BlendPath,
    pub(super) tp: topp::Parameterisation,
    /// The first visit's part: its stroke's two phases and the distance where they switch.
    pub(super) first: (SamplePhase, SamplePhase, f64),
    /// The next visit's part: the same, in the path's distance.
    pub(super) next: (SamplePhase, SamplePhase, f64),
}

impl Blend {
    /// The lengths of the three parts: the first line, the cubic, the next line.
    pub(super) fn parts(&self) -> (f64, f64, f64) {
        self.path.parts()
    }
}

/// The path of a [`Blend`].
pub(super) struct BlendPath {
    a: JointSpline,
    b: JointSpline,
    /// The first line from `a_from` back to `a_cut`; the next from `b_cut` to `b_to`.
    a_from: f64,
    a_cut: f64,
    b_cut: f64,
    b_to: f64,
    /// The cubic: from `q0` with tangent `m0` to `q1` with `m1`, over a parameter length `h`.
    q0: Joints,
    m0: Joints,
    q1: Joints,
    m1: Joints,
    h: f64,
}

impl BlendPath {
    fn parts(&self) -> (f64, f64, f64) {
        (self.a_from - self.a_cut, self.h, self.b_to - self.b_cut)
    }

    /// `(q, q′, q″)` of the cubic at `u ∈ [0, h]`.
    fn cubic(&self, u: f64) -> (Joints, Joints, Joints) {
        let (h, t) = (self.h, (u / self.h).clamp(0.0, 1.0));
        let (t2, t3) = (t * t, t * t * t);
        let w = [2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + t, -2.0 * t3 + 3.0 * t2, t3 - t2];
        let d = [
            (6.0 * t2 - 6.0 * t) / h,
            3.0 * t2 - 4.0 * t + 1.0,
            (-6.0 * t2 + 6.0 * t) / h,
            3.0 * t2 - 2.0 * t,
        ];
        let dd = [
            (12.0 * t - 6.0) / (h * h),
            (6.0 * t - 4.0) / h,
            (-12.0 * t + 6.0) / (h * h),
            (6.0 * t - 2.0) / h,
        ];
        let mix = |c: [f64; 4], s: f64| {
            Joints::from_fn(self.q0.len(), |j| {
                c[0] * self.q0[j] + s * c[1] * self.m0[j] + c[2] * self.q1[j] + s * c[3] * self.m1[j]
            })
        };
        (mix(w, h), mix(d, 1.0), mix(dd, 1.0))
    }
}

impl JointPath for BlendPath {
    fn length(&self) -> f64 {
        let (l1, h, l3) = self.parts();
        l1 + h + l3
    }

    fn eval(&self, s: f64) -> (Joints, Joints, Joints) {
        let (l1, h, _) = self.parts();
        if s < l1 {
            Stretch::new(&self.a, self.a_from, self.a_cut).eval(s)
        } else if s < l1 + h {
            self.cubic(s - l1)
        } else {
            Stretch::new(&self.b, self.b_cut, self.b_to).eval(s - l1 - h)
        }
    }
}

/// The blend of visit A's cycle, the move to B and B's cycle at the base pose `at`, or `None`
/// where it does not apply (a detour, a cycle that does not end or start at its pre-pose), is
/// not free, or is not quicker than the three pieces apart.
pub(super) fn plan_blend(
    robot: &Robot,
    at: &BasePose,
    (a, arm, b): (&Cycle, &ArmMove, &Cycle),
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Option<Blend> {
    let (Some(sa), Some(sb)) = (a.spline.as_ref(), b.spline.as_ref()) else { return None };
    let (Some(CycleStep::Stroke(last)), Some(CycleStep::Stroke(first))) = (a.steps.last(), b.steps.first())
    else {
        return None;
    };
    if arm.detour || arm.pieces.len() != 1 || last.to != 0.0 || first.from != 0.0 {
        return None;
    }
    let (a_cut, b_cut) = (CUT_SHARE * a.r_plane_at, CUT_SHARE * b.r_plane_at);
    if !(a_cut > 0.0 && a_cut < last.from && b_cut > 0.0 && b_cut < first.to) {
        return None;
    }
    let (q0, d0, _) = sa.eval(a_cut);
    let (q1, m1, _) = sb.eval(b_cut);
    let m0 = d0.map(|v| -v);
    let norm = |q: &Joints| q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let chord = norm(&q1.zip_map(&q0, |x, y| x - y));
    let h = (chord / (0.5 * (norm(&m0) + norm(&m1))).max(1e-9)).max(1e-4);
    let path = BlendPath {
        a: sa.clone(),
        b: sb.clone(),
        a_from: last.from,
        a_cut,
        b_cut,
        b_to: first.to,
        q0,
        m0,
        q1,
        m1,
        h,
    };
    let states: Vec<(BasePose, Joints)> =
        (0..=CHECKS).map(|i| (*at, path.cubic(h * i as f64 / CHECKS as f64).0)).collect();
    if !states.iter().all(|(_, q)| robot.arm.within_limits(q)) || !(planners.move_free)(&states) {
        return None;
    }
    let (l1, _, _) = path.parts();
    let offset = l1 + h - b_cut;
    let mut zones: Vec<(f64, f64)> = last.zone.into_iter().collect();
    zones.extend(first.zone.map(|(lo, hi)| (lo + offset, hi + offset)));
    let grid = params.topp_grid_points;
    let tp =
        topp::parameterise_with_speed_in(&path, vel, acc, grid, Some((params.approach_speed_m_s, &zones)))
            .ok()?;
    let apart = last.tp.duration() + arm.pieces[0].2.duration() + first.tp.duration();
    if tp.duration() >= apart {
        return None;
    }
    Some(Blend {
        path,
        tp,
        first: (last.phases.0, last.phases.1, last.switch),
        next: (first.phases.0, first.phases.1, first.switch + offset),
    })
}

/// Each arm move's blend between two visits' cycles (in parallel), where
/// [`MotionParams::blend_transfers`] and [`plan_blend`] finds one.
pub(super) fn plan_blends(
    robot: &Robot,
    (arm_stops, arm_moves, cycles): (&[Vec<ArmStop>], &[Vec<PlannedMove>], &[PlannedCycle]),
    poses: &[BasePose],
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Vec<Vec<Option<Blend>>> {
    if !params.blend_transfers {
        return arm_moves.iter().map(|m| m.iter().map(|_| None).collect()).collect();
    }
    let cycle = |k: Option<usize>| k.and_then(|k| cycles[k].as_ref()?.as_ref().ok());
    arm_stops
        .iter()
        .zip(arm_moves)
        .enumerate()
        .map(|(s, (seq, moves))| {
            (0..moves.len())
                .into_par_iter()
                .map(|e| {
                    let (a, b) = (cycle(seq[e].0)?, cycle(seq[e + 1].0)?);
                    let arm = moves[e].as_ref().ok()?;
                    plan_blend(robot, &poses[s], (a, arm, b), (vel, acc), params, planners)
                })
                .collect()
        })
        .collect()
}
