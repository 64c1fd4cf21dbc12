//! `trajectory.yaml`: the trajectory shaped as ROS 2 messages.
//!
//! The trajectory is cut into segments: the arm's work at one base pose (`kind: arm`, the base
//! still), a base move with the arm at its travel pose (`base`), and the base and the arm moving
//! together (`whole_body`). Neighbouring segments share their boundary sample, so each starts
//! where the robot is; a partial plan's segments also end at every unplanned move (listed under
//! `unplanned`, with `complete: false`), and never share a sample across it.
//!
//! Each segment holds
//! - `joint_trajectory`, a `trajectory_msgs/msg/JointTrajectory`: the arm's joint names (from
//!   the robot description), and per sample `positions`, `velocities`, `accelerations` (rad,
//!   rad/s, rad/s², the timed path's own derivatives) and `time_from_start`, counted from
//!   `header.stamp`, which is the segment's start since the plan's start;
//! - `base_path`, a `nav_msgs/msg/Path` in `map`: the base's pose at every sample of the segment
//!   (one pose for an arm segment), each stamped with its time since the plan's start.
//!
//! Times are whole nanoseconds (`{sec, nanosec}`), rounded once from the sample's time, so
//! `stamp + time_from_start` is within 0.5 ns of it. Numbers are written in full (shortest
//! round-trip form): a value read back is the sample's own.
//!
//! A ROS 2 user publishes a segment's `joint_trajectory` to a `joint_trajectory_controller`
//! (e.g. with `rclpy`: `yaml.safe_load`, then fill a `JointTrajectory`; the shapes are the
//! message's own) and sends `base_path` to the base's path follower.

use std::fmt::Write;

use super::{Frames, nanoseconds, sec_nanosec};
use crate::motion::trajectory::{Sample, SamplePhase};
use crate::plan::Plan;
use crate::robot::Robot;

/// The file's name.
pub const FILE: &str = "trajectory.yaml";

/// The file's format tag.
pub const FORMAT: &str = "reachplan.ros/1";

/// What a segment of the trajectory is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// The arm works at one base pose (or waits at home), the base still.
    Arm,
    /// The base moves, the arm at its travel pose.
    Base,
    /// The base and the arm move together.
    WholeBody,
}

impl SegmentKind {
    /// `arm`, `base` or `whole_body`.
    pub fn name(self) -> &'static str {
        match self {
            SegmentKind::Arm => "arm",
            SegmentKind::Base => "base",
            SegmentKind::WholeBody => "whole_body",
        }
    }

    fn of(phase: SamplePhase) -> Self {
        match phase {
            SamplePhase::Base => SegmentKind::Base,
            SamplePhase::WholeBody => SegmentKind::WholeBody,
            _ => SegmentKind::Arm,
        }
    }
}

/// A segment: samples `first..=last` of the trajectory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    /// What moves.
    pub kind: SegmentKind,
    /// The cluster whose base pose an arm segment works at (`None` at home and for moves).
    pub cluster: Option<usize>,
    /// First sample.
    pub first: usize,
    /// Last sample (included).
    pub last: usize,
}

/// The plan's trajectory cut into segments (see the module's documentation).
pub fn segments(plan: &Plan) -> Vec<Segment> {
    let Some(samples) = plan.trajectory.as_deref() else { return Vec::new() };
    let jumps: Vec<usize> = plan
        .metrics
        .motion
        .as_ref()
        .map_or_else(Vec::new, |m| m.unplanned_moves.iter().map(|u| u.sample).collect());
    let cluster_at =
        |s: &Sample| plan.clusters.iter().position(|c| [c.base.x, c.base.y, c.base.yaw] == s.base);
    let mut out: Vec<Segment> = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let kind = SegmentKind::of(s.phase);
        let jump = jumps.contains(&i);
        match out.last_mut() {
            Some(seg) if seg.kind == kind && !jump => seg.last = i,
            _ => {
                // A new segment starts at the previous sample (where the robot is), unless the
                // trajectory jumps there.
                let first = if i > 0 && !jump { i - 1 } else { i };
                out.push(Segment { kind, cluster: None, first, last: i });
            }
        }
    }
    // A one-sample segment whose sample starts the next one adds nothing.
    let mut kept: Vec<Segment> = Vec::with_capacity(out.len());
    for (k, seg) in out.iter().enumerate() {
        let redundant = seg.first == seg.last && out.get(k + 1).is_some_and(|n| n.first == seg.last);
        if !redundant {
            kept.push(seg.clone());
        }
    }
    for seg in &mut kept {
        if seg.kind == SegmentKind::Arm {
            seg.cluster = cluster_at(&samples[seg.last]);
        }
    }
    kept
}

/// A number in full (shortest round-trip form) as a float of YAML 1.1 and 1.2 alike: always a
/// decimal point, an exponent always signed (`1.0e-7`, not `1e-7`, which YAML 1.1 reads as a
/// string).
pub(crate) fn num(v: f64) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            ".nan".into()
        } else if v > 0.0 {
            ".inf".into()
        } else {
            "-.inf".into()
        };
    }
    let s = format!("{v:?}");
    let (mantissa, exponent) = match s.split_once('e') {
        Some((m, e)) => (m.to_string(), Some(e.to_string())),
        None => (s, None),
    };
    let mantissa = if mantissa.contains('.') { mantissa } else { format!("{mantissa}.0") };
    match exponent {
        Some(e) if e.starts_with('-') => format!("{mantissa}e{e}"),
        Some(e) => format!("{mantissa}e+{e}"),
        None => mantissa,
    }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", items.join(", "))
}

fn stamp(ns: u64) -> String {
    let (sec, nanosec) = sec_nanosec(ns);
    format!("{{sec: {sec}, nanosec: {nanosec}}}")
}

/// A YAML string: quoted, with `"` and `\` escaped.
pub(crate) fn quoted(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if c.is_control() => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// A `geometry_msgs/Pose` of a base pose: `{position: {...}, orientation: {...}}`.
fn pose(b: &[f64; 3]) -> String {
    let (s, c) = (0.5 * b[2]).sin_cos();
    format!(
        "{{position: {{x: {}, y: {}, z: 0.0}}, orientation: {{x: 0.0, y: 0.0, z: {}, w: {}}}}}",
        num(b[0]),
        num(b[1]),
        num(s),
        num(c)
    )
}

/// `trajectory.yaml` for a plan with a trajectory (see the module's documentation).
pub fn trajectory_yaml(plan: &Plan, robot: &Robot) -> Option<String> {
    let samples = plan.trajectory.as_deref()?;
    let frames = Frames::of(robot);
    let names: Vec<String> = frames.joints.iter().map(|n| quoted(n)).collect();
    let names = format!("[{}]", names.join(", "));
    let unplanned = plan.metrics.motion.as_ref().map_or(&[][..], |m| &m.unplanned_moves[..]);
    let mut y = String::new();
    y += "# reachplan trajectory, shaped as ROS 2 messages: per segment a trajectory_msgs/msg/JointTrajectory\n";
    y +=
        "# (time_from_start counted from header.stamp, the segment's start since the plan's start) and the\n";
    y += "# base's nav_msgs/msg/Path in `map`. Neighbouring segments share their boundary sample.\n";
    let _ = writeln!(y, "format: {FORMAT}");
    let _ = writeln!(y, "robot: {}", quoted(&plan.robot.name));
    let _ = writeln!(y, "frame_id: {}", quoted(&frames.world));
    let _ = writeln!(y, "base_frame_id: {}", quoted(&frames.base));
    let _ = writeln!(y, "joint_names: {names}");
    let _ = writeln!(y, "duration_s: {}", num(samples.last().map_or(0.0, |s| s.t)));
    let _ = writeln!(y, "complete: {}", unplanned.is_empty());
    if unplanned.is_empty() {
        y += "unplanned: []\n";
    } else {
        y += "unplanned:\n";
        for u in unplanned {
            let _ = writeln!(
                y,
                "  - {{move: {}, reason: {}, at_s: {}}}",
                quoted(&u.name),
                quoted(&u.reason),
                num(u.at_s)
            );
        }
    }
    y += "segments:\n";
    for seg in segments(plan) {
        let part = &samples[seg.first..=seg.last];
        let t0 = nanoseconds(part[0].t);
        let _ = writeln!(y, "  - kind: {}", seg.kind.name());
        match seg.cluster {
            Some(c) => {
                let _ = writeln!(y, "    cluster: {c}");
            }
            None => y += "    cluster: null\n",
        }
        let _ = writeln!(y, "    start_s: {}", num(part[0].t));
        let _ = writeln!(y, "    end_s: {}", num(part[part.len() - 1].t));
        y += "    joint_trajectory:\n";
        let _ = writeln!(y, "      header: {{stamp: {}, frame_id: {}}}", stamp(t0), quoted(&frames.links[0]));
        let _ = writeln!(y, "      joint_names: {names}");
        y += "      points:\n";
        for s in part {
            let _ = writeln!(
                y,
                "        - {{positions: {}, velocities: {}, accelerations: {}, effort: [], time_from_start: {}}}",
                list(&s.joints),
                list(&s.velocities),
                list(&s.accelerations),
                stamp(nanoseconds(s.t) - t0)
            );
        }
        y += "    base_path:\n";
        let _ = writeln!(y, "      header: {{stamp: {}, frame_id: {}}}", stamp(t0), quoted(&frames.world));
        y += "      poses:\n";
        let poses: &[Sample] = if seg.kind == SegmentKind::Arm { &part[..1] } else { part };
        for s in poses {
            let _ = writeln!(
                y,
                "        - {{header: {{stamp: {}, frame_id: {}}}, pose: {}}}",
                stamp(nanoseconds(s.t)),
                quoted(&frames.world),
                pose(&s.base)
            );
        }
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_floats_of_yaml_1_1_and_read_back_exactly() {
        for (v, text) in [(1.0, "1.0"), (0.0, "0.0"), (-2.5, "-2.5"), (1e-7, "1.0e-7"), (1.5e20, "1.5e+20")] {
            assert_eq!(num(v), text);
        }
        for v in [0.1, -0.3490658503988659, 1e-300, 123456.789e10, f64::MIN_POSITIVE] {
            assert_eq!(num(v).parse::<f64>().unwrap(), v);
        }
    }
}
