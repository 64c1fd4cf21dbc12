//! The time-stamped trajectory of a sequenced plan: a leg from each stop (home, the clusters'
//! base poses in tour order, home) to the next, and per cluster visit₁ → … → visitₘ, every piece
//! time-parameterised under the limits.
//!
//! - **Input**: the robot, the scene, the clusters, the base tour and the visits, the
//!   [`Planners`] (arm moves, the drilling approach, the robot's collision test), [`MotionParams`].
//! - **Output**: a [`Trajectory`]: samples `(t, base, joints, phase, visit)` at most
//!   `sample_dt_s` apart, and the times per kind.
//! - **The drilling cycle** ([`MotionParams::drill_cycle`], on by default): a visit's
//!   configuration is its *pre-pose* (the tool tip on the hole's axis, the plan's `standoff_m`
//!   before the target); transfers run pre-pose to pre-pose ([`SamplePhase::Transfer`]); at each
//!   visit the tool runs a canned cycle ([`DrillCycle`]) along the hole's axis (its
//!   [`ApproachPath`] from the pre-pose to the hole's bottom): rapid to the R-plane
//!   ([`SamplePhase::RapidApproach`]), at no more than [`MotionParams::approach_speed_m_s`] to
//!   the bottom ([`SamplePhase::Feed`]), holds for `dwell_s` ([`SamplePhase::Dwell`], at least
//!   one sample at the bottom) and comes back ([`SamplePhase::Retract`]; reaming
//!   [`SamplePhase::FeedRetract`] to the R-plane first; pecking back to the R-plane between
//!   pecks), each stroke timed by TOPP-RA from rest to rest under the joint limits, the feed held
//!   where the tip is past the R-plane. Every sample of the cycle carries the visit's index. Off, a visit is the single
//!   configuration the sequence chose (the paper's composition), its sample and dwell in
//!   [`SamplePhase::Dwell`].
//! - **Legs** ([`MotionParams::whole_body`], on by default): the base path (straight, else the
//!   lattice's, with the arm at home) carries a [`BodyPath`]: base and arm together from the last
//!   visit's configuration to the next cluster's first ([`SamplePhase::WholeBody`]) where that is
//!   collision-free ([`Planners::move_free`]); else the arm goes to its travel pose (home) and
//!   back around the base move ([`SamplePhase::Base`]), the base path smoothed the same way, and
//!   stopping at each of its waypoints only where the smooth path collides too. Off: the arm goes
//!   home for every base move (the paper's composition).
//! - **Timing**: each straight joint-space piece is time-parameterised by TOPP-RA from rest to
//!   rest (a stop at every waypoint and every hole); each leg's path by TOPP-RA under the joint
//!   and base limits at once ([`BodyPath::parameterise`]); a base path that stops at its
//!   waypoints follows one trapezoidal profile per straight piece, translation and rotation
//!   together; a dwell holds still at each visit.
//! - **Failure**: an arm move the planner cannot find or a base move with no free path is never
//!   replaced by a straight line. The build fails with [`Error::UnplannedMoves`] naming every
//!   such move, unless [`MotionParams::allow_partial`]: then the move gets no samples at all (the
//!   trajectory jumps over it, which no controller may execute) and is listed in
//!   [`Trajectory::unplanned`] with the time and the sample index where the jump is, so the
//!   trajectory splits into [`Trajectory::pieces`], each of them executable.
//!
//! The parts: this file holds the parameters, the output types and [`build`], which reads as
//! the list of pieces (it may use the whole crate); `plan` plans every leg, arm move and
//! drilling cycle before any sample is taken; `pieces` takes the samples one piece kind at a
//! time; `sampling` holds the sampler (the samples and the clock) the pieces write to.
//!
//! [`BodyPath`]: super::whole_body::BodyPath
//! [`BodyPath::parameterise`]: super::whole_body::BodyPath::parameterise
//! [`Error::UnplannedMoves`]: crate::error::Error::UnplannedMoves

use serde::{Deserialize, Serialize};

use self::pieces::Builder;
use self::plan::Stops;
use super::drill::ApproachPath;
use super::whole_body::BodyState;
use crate::cluster::Cluster;
use crate::error::Result;
use crate::robot::{BaseLimits, BasePose, Joints, RATES_NEEDED_BY, Robot};
use crate::sequence::plan::Visit;
use crate::task::Scene;

pub use crate::task::cycle::{DrillCycle, VisitCycle};

mod blend;
mod bound;
mod pieces;
mod plan;
mod sampling;

/// Which limits the motion obeys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MotionLimits {
    /// The robot's own limits.
    #[default]
    Full,
    /// The paper's code: arm velocity 10 % of its model's maximum, arm acceleration 1 rad/s²,
    /// the base 0.3 and 0.05 per axis x, y, yaw (see [`limits_for`]).
    PaperCode,
}

crate::choice!(MotionLimits, "motion limits", {
    Full => "full" []: "The robot's own limits",
    PaperCode => "paper_code" ["paper", "paper-code"]: "The paper's code: arm 10 % velocity, 1 rad/s²; base 0.3, 0.05 per axis x, y, yaw",
});

impl MotionParams {
    /// The cycle every visit runs (`None` with the cycle off).
    pub fn visit_cycle(&self) -> Option<VisitCycle> {
        self.drill_cycle.is_on().then_some(VisitCycle {
            kind: self.drill_cycle,
            r_plane_m: self.r_plane_m,
            depth_m: self.depth_m,
            feed_m_s: self.approach_speed_m_s,
            peck_m: (self.drill_cycle == DrillCycle::Peck).then_some(self.peck_m),
            dwell_s: self.dwell_s,
        })
    }
}

/// Parameters of the motion stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionParams {
    /// Limits.
    pub limits: MotionLimits,
    /// Dwell at each visit (drilling), s.
    pub dwell_s: f64,
    /// Largest time between samples, s.
    pub sample_dt_s: f64,
    /// TOPP-RA grid points per piece.
    pub topp_grid_points: usize,
    /// Write a plan whose unplannable moves are marked (and left without motion) instead of
    /// failing the run.
    pub allow_partial: bool,
    /// The drilling cycle ([`DrillCycle`]; `true` and `false` are read as `drill` and `off`).
    #[serde(deserialize_with = "crate::task::cycle::drill_cycle_or_bool")]
    pub drill_cycle: DrillCycle,
    /// The feed: the tool tip's speed limit from the R-plane to the hole's depth (and back, for
    /// reaming), m/s.
    pub approach_speed_m_s: f64,
    /// The R-plane's clearance above the surface, m: the feed starts there (at most the
    /// standoff; a rapid covers the rest).
    pub r_plane_m: f64,
    /// The hole's depth below the surface, m (0: the target on the surface, as the paper's).
    pub depth_m: f64,
    /// Each peck's depth of a [`DrillCycle::Peck`], m.
    pub peck_m: f64,
    /// Between two visits of a cluster, the retract, the transfer and the next approach are
    /// timed as one path through a rounded corner above both R-planes, where that is free
    /// (the arm then stops only at the holes). Off (the default until its planning time is
    /// cut: it takes the wing's planning from 0.87 to 1.11 s): it stops at every pre-pose.
    pub blend_transfers: bool,
    /// How far the tool tip may leave the hole's axis on approach and retract, m.
    pub line_tolerance_m: f64,
    /// Between clusters, the base and the arm move together where that is collision-free
    /// (else the arm goes to its travel pose, home, for the base move). Off: the arm goes home
    /// for every base move (the paper's composition).
    pub whole_body: bool,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            limits: MotionLimits::Full,
            dwell_s: 0.0,
            sample_dt_s: 0.02,
            topp_grid_points: 100,
            allow_partial: false,
            drill_cycle: DrillCycle::Drill,
            approach_speed_m_s: 0.1,
            r_plane_m: 0.005,
            depth_m: 0.0,
            peck_m: 0.002,
            blend_transfers: false,
            line_tolerance_m: 1e-4,
            whole_body: true,
        }
    }
}

/// What a trajectory sample is part of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplePhase {
    /// The arm moves between pre-poses (or home) with the base still.
    Transfer,
    /// The tool moves along a hole's axis towards it at the joints' pace: from the pre-pose to
    /// the R-plane, or (pecking) from the R-plane down to the last peck's depth.
    RapidApproach,
    /// The tool moves along the axis into the hole at no more than the feed.
    Feed,
    /// At the hole's bottom (the visit's configuration with no cycle), holding still.
    Dwell,
    /// The tool moves back along the axis at the joints' pace (to the pre-pose, or pecking to
    /// the R-plane).
    Retract,
    /// The tool moves back along the axis out of the hole at no more than the feed (reaming).
    FeedRetract,
    /// The base moves (the arm at its travel pose, home).
    Base,
    /// The base and the arm move together between clusters.
    WholeBody,
    /// Holding still for another robot of a fleet ([`crate::fleet`]).
    Wait,
}

impl SamplePhase {
    /// The name in plan files and CSV.
    pub fn name(self) -> &'static str {
        match self {
            SamplePhase::Transfer => "transfer",
            SamplePhase::RapidApproach => "rapid_approach",
            SamplePhase::Feed => "feed",
            SamplePhase::Dwell => "dwell",
            SamplePhase::Retract => "retract",
            SamplePhase::FeedRetract => "feed_retract",
            SamplePhase::Base => "base",
            SamplePhase::WholeBody => "whole_body",
            SamplePhase::Wait => "wait",
        }
    }

    /// Whether the tool moves at no more than the feed in this phase.
    pub fn is_feed(self) -> bool {
        matches!(self, SamplePhase::Feed | SamplePhase::FeedRetract)
    }

    /// Whether the phase is part of a visit's drilling cycle (the bit may enter its hole).
    pub fn in_cycle(self) -> bool {
        matches!(
            self,
            SamplePhase::RapidApproach
                | SamplePhase::Feed
                | SamplePhase::Dwell
                | SamplePhase::Retract
                | SamplePhase::FeedRetract
        )
    }
}

/// One trajectory sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Base `[x, y, yaw]`.
    pub base: [f64; 3],
    /// Arm joints, rad.
    pub joints: Joints,
    /// Arm joint velocities, rad/s: the derivative of the timed path at `t` (not in the plan
    /// file, which keeps positions only; the ROS export writes them).
    #[serde(skip)]
    pub velocities: Joints,
    /// Arm joint accelerations, rad/s² (as [`Sample::velocities`]).
    #[serde(skip)]
    pub accelerations: Joints,
    /// What the sample is part of.
    pub phase: SamplePhase,
    /// The visit (index into the plan's `visits`) whose approach, dwell or retract this sample
    /// is part of.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visit: Option<usize>,
}

/// The trajectory and its times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Samples in time order.
    pub samples: Vec<Sample>,
    /// Arm motion time between visits (transfers), s.
    pub arm_time_s: f64,
    /// The drilling cycles' strokes (approach, pecks, retract), s.
    pub approach_time_s: f64,
    /// Of `approach_time_s`, the time in the feed phases, s.
    pub feed_time_s: f64,
    /// A lower bound on the duration for these moves (per move its joints' and base's least
    /// rest-to-rest time, per stroke that or its feed distance at the feed, the dwells), s.
    pub lower_bound_s: f64,
    /// The largest distance of the tool tip from a hole's axis along the approach paths, m
    /// (measured on their splines).
    pub max_line_deviation_m: f64,
    /// Base motion time with the arm still at its travel pose, s.
    pub base_time_s: f64,
    /// Time the base and the arm move together (whole-body moves between clusters), s.
    pub whole_body_time_s: f64,
    /// Dwell time, s.
    pub dwell_time_s: f64,
    /// Moves that could not be planned (only with [`MotionParams::allow_partial`]; they have no
    /// samples), in time order.
    pub unplanned: Vec<UnplannedMove>,
    /// Arm moves that needed more than one straight segment (a planner's detour).
    pub detours: usize,
    /// What happens when: base moves, each cluster's arm work (dwell included), in time order.
    pub timeline: Vec<Phase>,
}

/// A move the motion stage could not plan collision-free: the trajectory jumps over it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnplannedMove {
    /// Which move: `arm move visit 11 → visit 12 at cluster 3` (visits are indices into the
    /// plan's `visits`; `home` is the arm's home), `base move cluster 1 → cluster 2`.
    #[serde(rename = "move")]
    pub name: String,
    /// Why the planner failed.
    pub reason: String,
    /// Time of the jump, s.
    pub at_s: f64,
    /// Index of the first sample after the jump (the previous sample is the move's start).
    pub sample: usize,
}

impl UnplannedMove {
    /// `move: reason`.
    pub fn describe(&self) -> String {
        format!("{}: {}", self.name, self.reason)
    }
}

/// One phase of the timeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// `base` or `arm`.
    pub kind: String,
    /// The cluster the arm works at (arm phases).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster: Option<usize>,
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
}

impl Trajectory {
    /// The span, s.
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }

    /// The executable pieces: the samples split at every unplanned move (one piece when every
    /// move was planned).
    pub fn pieces(&self) -> Vec<&[Sample]> {
        split_at_jumps(&self.samples, &self.unplanned)
    }
}

/// `samples` split at the jumps of `unplanned` (each piece non-empty).
pub fn split_at_jumps<'a>(samples: &'a [Sample], unplanned: &[UnplannedMove]) -> Vec<&'a [Sample]> {
    let mut out = Vec::new();
    let mut start = 0;
    for u in unplanned {
        let end = u.sample.clamp(start, samples.len());
        if end > start {
            out.push(&samples[start..end]);
        }
        start = end;
    }
    if start < samples.len() {
        out.push(&samples[start..]);
    }
    out
}

/// Samples as CSV: `t,x,y,yaw,q1..qn,phase,visit` (`n` the arm's joints, six when there are no
/// samples; `visit` empty outside a drilling cycle).
pub fn samples_csv(samples: &[Sample]) -> String {
    let dof = samples.first().map_or(6, |p| p.joints.len());
    let mut s = String::from("t,x,y,yaw,");
    for j in 1..=dof {
        s += &format!("q{j},");
    }
    s += "phase,visit\n";
    for p in samples {
        s += &format!("{:.4},{:.6},{:.6},{:.6}", p.t, p.base[0], p.base[1], p.base[2]);
        for q in &p.joints {
            s += &format!(",{q:.6}");
        }
        s += &format!(",{},{}\n", p.phase.name(), p.visit.map(|k| k.to_string()).unwrap_or_default());
    }
    s
}

/// An arm planner: waypoints from `from` to `to` (both included) at a base pose, or why not.
pub type ArmPlanner<'a> =
    &'a (dyn Fn(&BasePose, &Joints, &Joints) -> std::result::Result<Vec<Joints>, String> + Sync);

/// A drilling approach planner: the checked straight path from a visit's pre-pose
/// configuration to its hole at a base pose, or why not.
pub type ApproachPlanner<'a> =
    &'a (dyn Fn(&BasePose, &Visit) -> std::result::Result<ApproachPath, String> + Sync);

/// What the trajectory asks of the planners and the collision model.
#[derive(Clone, Copy)]
pub struct Planners<'a> {
    /// Arm moves at a fixed base.
    pub arm: ArmPlanner<'a>,
    /// The drilling approach of a visit (used when [`MotionParams::drill_cycle`]).
    pub approach: ApproachPlanner<'a>,
    /// Whether the whole robot is free at a base pose with these joints (base moves keep it
    /// true, the arm at home).
    pub robot_free: &'a (dyn Fn(&BasePose, &Joints) -> bool + Sync),
    /// Whether the whole robot, its footprint included, stays free along states, each to the
    /// next in a straight line (base and joints interpolated together), checked at the
    /// collision model's resolution (whole-body moves).
    pub move_free: &'a (dyn Fn(&[BodyState]) -> bool + Sync),
    /// Progress: `(done, total)` moves.
    pub progress: &'a (dyn Fn(usize, usize) + Sync),
}

impl std::fmt::Debug for Planners<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planners").finish_non_exhaustive()
    }
}

/// The limits in force: arm velocity and acceleration per joint, and the base's.
///
/// [`MotionLimits::PaperCode`] is the paper's code (MoboTSP on OpenRAVE): arm velocities
/// [`Arm::paper_velocity_limits`](crate::robot::Arm::paper_velocity_limits) where the robot
/// carries them (the paper's robot: 10 % of its OpenRAVE model's), else 10 % of the robot's
/// own; 1 rad/s² per joint; the base 0.3 (m/s, m/s, rad/s) and 0.05 (m/s², m/s², rad/s²) per
/// axis x, y, yaw, the base's path limits its own.
///
/// [`Error::MissingRates`](crate::error::Error::MissingRates) when the robot lacks the velocity or
/// acceleration limits these need (the paper's code takes no acceleration of the robot's).
pub fn limits_for(robot: &Robot, which: MotionLimits) -> Result<(Joints, Joints, Option<BaseLimits>)> {
    let base = robot.base.map(|b| b.limits);
    Ok(match which {
        MotionLimits::Full => {
            let (vel, acc) = robot.arm.rates(RATES_NEEDED_BY)?;
            (vel, acc, base)
        }
        MotionLimits::PaperCode => (
            match robot.arm.paper_velocity_limits {
                Some(v) => v,
                None => robot.arm.rates(RATES_NEEDED_BY)?.0.map(|v| 0.1 * v),
            },
            Joints::from_fn(robot.arm.dof(), |_| 1.0),
            base.map(|b| b.with_axes([0.3; 3], [0.05; 3])),
        ),
    })
}

/// Builds the trajectory.
pub fn build(
    robot: &Robot,
    scene: &Scene,
    clusters: &[Cluster],
    base_tour: &[usize],
    visits: &[Visit],
    params: &MotionParams,
    planners: Planners,
) -> Result<Trajectory> {
    let (vel, acc, base_limits) = limits_for(robot, params.limits)?;
    let mut b = Builder::new(params.sample_dt_s.clamp(1e-3, 0.02));
    let home = robot.home;
    b.start(&home);
    let stops = Stops::new(clusters, base_tour, visits, &home);
    let limits = (&vel, &acc, base_limits.as_ref());
    let plan = plan::plan_all(robot, scene, clusters, visits, &stops, limits, params, &planners)?;
    let feed = (params.approach_speed_m_s, params.dwell_s);
    let work = (&plan.arm_stops[..], &plan.arm_moves[..], &plan.cycles[..]);
    let blends = blend::plan_blends(robot, work, &stops.poses, (&vel, &acc), params, &planners);
    let rates = (&vel[..], &acc[..], base_limits.as_ref());
    let lower_bound = bound::lower_bound((&plan, &blends), &stops, &home, rates, feed, visits.len());
    let moves: usize = plan.arm_moves.iter().map(Vec::len).sum();
    let total = moves + stops.poses.len();
    let mut arm_moves = plan.arm_moves.into_iter().flatten();
    for (s, next) in stops.poses.iter().enumerate() {
        // Where the leg has no path, the trajectory jumps to the arm's first stop after it.
        let arm_after = plan.arm_stops.get(s).and_then(|a| a.first()).map_or(home.arm, |a| a.1);
        let name = || pieces::leg_name(s, base_tour);
        b.leg(&plan.legs[s], next, name, arm_after, base_limits.as_ref(), home.arm);
        (planners.progress)(moves + s + 1, total);
        let Some(&c) = base_tour.get(s) else { break };
        let work = (&plan.cycles[..], visits, &blends[s][..]);
        b.cluster(c, next, &plan.arm_stops[s], &mut arm_moves, work, params.dwell_s);
    }
    b.finish(params.allow_partial, lower_bound)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycle_reads_from_its_name_or_from_the_boolean_of_older_files() {
        let read = |text: &str| toml::from_str::<MotionParams>(text).map(|m| m.drill_cycle);
        assert_eq!(read("drill_cycle = true").unwrap(), DrillCycle::Drill);
        assert_eq!(read("drill_cycle = false").unwrap(), DrillCycle::Off);
        assert_eq!(read("drill_cycle = \"peck\"").unwrap(), DrillCycle::Peck);
        assert_eq!(read("drill_cycle = \"on\"").unwrap(), DrillCycle::Drill);
        assert_eq!(read("").unwrap(), DrillCycle::Drill);
        let e = read("drill_cycle = \"bore\"").unwrap_err().to_string();
        assert!(e.contains("unknown drilling cycle `bore`"), "{e}");
        // Written back by name.
        let m = MotionParams { drill_cycle: DrillCycle::Ream, ..MotionParams::default() };
        assert!(toml::to_string(&m).unwrap().contains("drill_cycle = \"ream\""));
    }
}
