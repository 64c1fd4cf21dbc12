//! A lower bound on a trajectory's duration for its own order and configurations: what the
//! limits allow each move at the least.
//!
//! - **A move from rest to rest** between two configurations takes at least the longest of its
//!   joints' rest-to-rest times under their velocity and acceleration limits (a joint cannot
//!   cover its distance faster whatever the path); a straight joint move at the joints' own
//!   limits takes exactly that, a detour more.
//! - **A leg** takes at least its base's least time from rest to rest over the straight
//!   distance, the turn and each axis's displacement under the base's limits, and (moving
//!   together) the arm's.
//! - **A stroke of a drilling cycle** takes at least its joints' rest-to-rest time and its feed
//!   distance over the feed; the dwells take their time.
//! - **A blend** (a retract, a transfer and an approach as one path) takes at least its joints'
//!   rest-to-rest time from its start to its end, and its feed distances over the feed.
//!
//! May use what [`super::plan`] planned; it plans and samples nothing.

use super::blend::Blend;
use super::plan::{Cycle, CycleStep, Leg, Plan, Stops, Stroke};
use crate::motion::spline::{JointPath, JointSpline, Stretch};
use crate::robot::{BaseLimits, BasePose, Home, Joints, wrap_angle};
use crate::sequence::base_motion::trapezoid_time;

/// The bound, s: the legs, the arm moves between the stops, the cycles' strokes and the dwells
/// (`dwell_s` per visit).
pub(super) fn lower_bound(
    (plan, blends): (&Plan, &[Vec<Option<Blend>>]),
    stops: &Stops,
    home: &Home,
    (vel, acc, base): (&[f64], &[f64], Option<&BaseLimits>),
    (feed, dwell_s): (f64, f64),
    visits: usize,
) -> f64 {
    let arm = |a: &Joints, b: &Joints| rest_to_rest(a, b, vel, acc);
    let legs: f64 = plan
        .legs
        .iter()
        .enumerate()
        .map(|(s, leg)| {
            let from = if s == 0 { home.base } else { stops.poses[s - 1] };
            let q_from = s.checked_sub(1).and_then(|i| plan.arm_stops[i].last()).map_or(home.arm, |a| a.1);
            let q_to = plan.arm_stops.get(s).and_then(|a| a.first()).map_or(home.arm, |a| a.1);
            match (leg, base) {
                (Leg::Fixed | Leg::NoPath, _) | (_, None) => 0.0,
                (Leg::WholeBody(..), Some(l)) => {
                    base_time(&from, &stops.poses[s], l).max(arm(&q_from, &q_to))
                }
                (_, Some(l)) => base_time(&from, &stops.poses[s], l),
            }
        })
        .sum();
    let moves: f64 =
        plan.arm_stops.iter().flat_map(|seq| seq.windows(2).map(|w| arm(&w[0].1, &w[1].1))).sum();
    let strokes: f64 = plan
        .cycles
        .iter()
        .flatten()
        .flatten()
        .filter_map(|c| Some((c.spline.as_ref()?, &c.steps)))
        .flat_map(|(spline, steps)| steps.iter().map(move |s| (spline, s)))
        .map(|(spline, step)| match step {
            CycleStep::Stroke(s) => stroke_time(spline, s, vel, acc, feed),
            CycleStep::Dwell => 0.0,
        })
        .sum();
    legs + moves + strokes + dwell_s * visits as f64 + blended((plan, blends), (vel, acc), feed)
}

/// What the blends change in the bound: each replaces its first visit's last stroke, the move
/// and the next visit's first stroke (all from rest to rest) by one path from rest at the first
/// hole to rest at the end of the next stroke, which takes at least its joints' rest-to-rest
/// time and its feed distances at the feed.
fn blended((plan, blends): (&Plan, &[Vec<Option<Blend>>]), (vel, acc): (&[f64], &[f64]), feed: f64) -> f64 {
    let cycle = |k: Option<usize>| k.and_then(|k| plan.cycles[k].as_ref()?.as_ref().ok());
    fn stroke(c: &Cycle, last: bool) -> Option<(&JointSpline, &Stroke)> {
        let step = if last { c.steps.last() } else { c.steps.first() };
        match (step, &c.spline) {
            (Some(CycleStep::Stroke(s)), Some(spline)) => Some((spline, s)),
            _ => None,
        }
    }
    let mut change = 0.0;
    for (seq, blends) in plan.arm_stops.iter().zip(blends) {
        for (e, blend) in blends.iter().enumerate() {
            let Some(blend) = blend else { continue };
            let (Some(a), Some(b)) = (cycle(seq[e].0), cycle(seq[e + 1].0)) else { continue };
            let (Some((sa, last)), Some((sb, first))) = (stroke(a, true), stroke(b, false)) else { continue };
            let apart = stroke_time(sa, last, vel, acc, feed)
                + rest_to_rest(&seq[e].1, &seq[e + 1].1, vel, acc)
                + stroke_time(sb, first, vel, acc, feed);
            let (q0, q1) = (blend.path.eval(0.0).0, blend.path.eval(blend.path.length()).0);
            let fed = (last.feed_length() + first.feed_length()) / feed;
            change += rest_to_rest(&q0, &q1, vel, acc).max(fed) - apart;
        }
    }
    change
}

/// The least time of `stroke` along `spline`: its joints' rest-to-rest time, or its feed
/// distance at the feed, the longer.
fn stroke_time(spline: &JointSpline, stroke: &Stroke, vel: &[f64], acc: &[f64], feed: f64) -> f64 {
    let stretch = Stretch::new(spline, stroke.from, stroke.to);
    let (a, b) = (stretch.eval(0.0).0, stretch.eval(stretch.length()).0);
    rest_to_rest(&a, &b, vel, acc).max(stroke.feed_length() / feed)
}

/// The longest of the joints' least times from `a` at rest to `b` at rest.
pub(super) fn rest_to_rest(a: &Joints, b: &Joints, vel: &[f64], acc: &[f64]) -> f64 {
    (0..a.len()).map(|j| trapezoid_time((b[j] - a[j]).abs(), vel[j], acc[j])).fold(0.0, f64::max)
}

/// The base's least time from `a` at rest to `b` at rest: over the straight distance and the
/// turn (the short way), and per axis.
fn base_time(a: &BasePose, b: &BasePose, l: &BaseLimits) -> f64 {
    let turn = wrap_angle(b.yaw - a.yaw).abs();
    let axes = [(b.x - a.x).abs(), (b.y - a.y).abs(), turn];
    let (v, ac) = (l.axis_velocity(), l.axis_acceleration());
    let per_axis = (0..3).map(|i| trapezoid_time(axes[i], v[i], ac[i])).fold(0.0, f64::max);
    trapezoid_time((b.x - a.x).hypot(b.y - a.y), l.linear_velocity_m_s, l.linear_acceleration_m_s2)
        .max(trapezoid_time(turn, l.angular_velocity_rad_s, l.angular_acceleration_rad_s2))
        .max(per_axis)
}
