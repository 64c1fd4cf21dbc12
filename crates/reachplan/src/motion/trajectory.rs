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
//!   visit the tool moves straight along the axis to the hole ([`SamplePhase::Approach`], a
//!   [`ApproachPath`] timed by TOPP-RA under the joint limits and
//!   [`MotionParams::approach_speed_m_s`]), holds for `dwell_s` ([`SamplePhase::Dwell`], at
//!   least one sample at the hole) and comes back the same way ([`SamplePhase::Retract`]).
//!   Every sample of the cycle carries the visit's index. Off, a visit is the single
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

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::base_path;
use super::drill::ApproachPath;
use super::spline::{JointPath, JointSpline};
use super::topp;
use super::whole_body::{BodyPath, BodyState};
use crate::cluster::Cluster;
use crate::error::{Error, Result};
use crate::robot::{BaseLimits, BasePose, Joints, Robot, wrap_angle};
use crate::sequence::base_motion::{profile_limits, trapezoid_position, trapezoid_time};
use crate::sequence::plan::Visit;
use crate::task::Scene;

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
    /// The drilling cycle: pre-pose, straight approach to the hole, dwell, straight retract.
    /// Off: point-to-point visits (the paper's composition).
    pub drill_cycle: bool,
    /// Tool-tip speed limit along the approach and retract, m/s.
    pub approach_speed_m_s: f64,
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
            drill_cycle: true,
            approach_speed_m_s: 0.1,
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
    /// The tool moves straight along a hole's axis to the hole.
    Approach,
    /// At the hole (the visit's configuration), holding still.
    Dwell,
    /// The tool moves straight back along the axis to the pre-pose.
    Retract,
    /// The base moves (the arm at its travel pose, home).
    Base,
    /// The base and the arm move together between clusters.
    WholeBody,
}

impl SamplePhase {
    /// The name in plan files and CSV.
    pub fn name(self) -> &'static str {
        match self {
            SamplePhase::Transfer => "transfer",
            SamplePhase::Approach => "approach",
            SamplePhase::Dwell => "dwell",
            SamplePhase::Retract => "retract",
            SamplePhase::Base => "base",
            SamplePhase::WholeBody => "whole_body",
        }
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
    /// Approach and retract time of the drilling cycle, s.
    pub approach_time_s: f64,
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
pub fn limits_for(robot: &Robot, which: MotionLimits) -> (Joints, Joints, Option<BaseLimits>) {
    let base = robot.base.map(|b| b.limits);
    match which {
        MotionLimits::Full => (robot.arm.velocity_limits, robot.arm.acceleration_limits, base),
        MotionLimits::PaperCode => (
            robot.arm.paper_velocity_limits.unwrap_or(robot.arm.velocity_limits.map(|v| 0.1 * v)),
            Joints::from_fn(robot.arm.dof(), |_| 1.0),
            base.map(|b| b.with_axes([0.3; 3], [0.05; 3])),
        ),
    }
}

struct Builder {
    samples: Vec<Sample>,
    t: f64,
    dt: f64,
}

impl Builder {
    fn push(&mut self, t: f64, base: &BasePose, m: Motion, phase: SamplePhase, visit: Option<usize>) {
        if let Some(last) = self.samples.last()
            && (t - last.t).abs() < 1e-9
        {
            return;
        }
        let Motion { q, dq, ddq } = m;
        self.samples.push(Sample {
            t,
            base: [base.x, base.y, base.yaw],
            joints: q,
            velocities: dq,
            accelerations: ddq,
            phase,
            visit,
        });
    }

    /// Samples `f(τ)` for τ ∈ (0, duration] every ≤ dt, the end exactly.
    fn piece(
        &mut self,
        duration: f64,
        phase: SamplePhase,
        visit: Option<usize>,
        f: impl FnMut(f64) -> (BasePose, Motion),
    ) {
        self.sampled(duration, phase, visit, false, f);
    }

    /// [`Builder::piece`] backwards in time: sample `k` of `n` (at `τ = k·duration/n`) is
    /// `f(σ)` at the forward piece's own sample point `σ = (n − k)·duration/n`, so a retract
    /// passes through exactly the configurations its approach did.
    fn piece_back(
        &mut self,
        duration: f64,
        phase: SamplePhase,
        visit: Option<usize>,
        f: impl FnMut(f64) -> (BasePose, Motion),
    ) {
        self.sampled(duration, phase, visit, true, f);
    }

    /// The `n` samples of a piece, `f` asked at the forward sample points in order or reversed.
    fn sampled(
        &mut self,
        duration: f64,
        phase: SamplePhase,
        visit: Option<usize>,
        back: bool,
        mut f: impl FnMut(f64) -> (BasePose, Motion),
    ) {
        let n = (duration / self.dt).ceil().max(1.0) as usize;
        let at = |k: usize| duration * k as f64 / n as f64;
        for k in 1..=n {
            let (b, m) = f(at(if back { n - k } else { k }));
            self.push(self.t + at(k), &b, m, phase, visit);
        }
        self.t += duration;
    }

    /// The far side of a jump over an unplanned move, at the current time: the next piece
    /// starts there.
    fn jump(&mut self, base: &BasePose, q: Joints, phase: SamplePhase) {
        self.samples.push(Sample {
            t: self.t,
            base: [base.x, base.y, base.yaw],
            joints: q,
            velocities: Joints::zeros(q.len()),
            accelerations: Joints::zeros(q.len()),
            phase,
            visit: None,
        });
    }

    /// A sample at the current time holding `q` (turning the last sample into it when that is
    /// at the current time already).
    fn hold(&mut self, base: &BasePose, q: Joints, phase: SamplePhase, visit: Option<usize>) {
        match self.samples.last_mut() {
            Some(last) if (last.t - self.t).abs() < 1e-9 => {
                last.joints = q;
                last.phase = phase;
                last.visit = visit;
            }
            _ => self.samples.push(Sample {
                t: self.t,
                base: [base.x, base.y, base.yaw],
                joints: q,
                velocities: Joints::zeros(q.len()),
                accelerations: Joints::zeros(q.len()),
                phase,
                visit,
            }),
        }
    }
}

/// The arm's joints and their first two time derivatives at a sample.
#[derive(Debug, Clone, Copy)]
struct Motion {
    q: Joints,
    dq: Joints,
    ddq: Joints,
}

impl Motion {
    /// Held still at `q`.
    fn at_rest(q: Joints) -> Self {
        let zero = Joints::zeros(q.len());
        Self { q, dq: zero, ddq: zero }
    }

    /// Along a path `p(s)` with derivatives `p'`, `p''`, timed by `(ṡ, s̈)`: `q̇ = p'ṡ`,
    /// `q̈ = p''ṡ² + p's̈`.
    fn along(p: Joints, dp: Joints, ddp: Joints, (sd, sdd): (f64, f64)) -> Self {
        Self { q: p, dq: dp.map(|v| v * sd), ddq: ddp.zip_map(&dp, |dd, d| dd * sd * sd + d * sdd) }
    }
}

/// One visit's drilling cycle, timed: the approach path, its spline and parameterisation.
struct Cycle {
    path: ApproachPath,
    timed: Option<(JointSpline, topp::Parameterisation)>,
}

impl Cycle {
    fn plan(
        planner: ApproachPlanner,
        at: &BasePose,
        visit: &Visit,
        (vel, acc): (&[f64], &[f64]),
        params: &MotionParams,
    ) -> std::result::Result<Cycle, String> {
        let path = planner(at, visit)?;
        let timed = match path.spline() {
            None => None,
            Some(spline) => {
                let (grid, feed) = (params.topp_grid_points, Some(params.approach_speed_m_s));
                let tp = topp::parameterise_with_speed(&spline, vel, acc, grid, feed)
                    .map_err(|e| format!("the approach cannot be timed: {e}"))?;
                Some((spline, tp))
            }
        };
        Ok(Cycle { path, timed })
    }
}

/// How the robot goes from one stop (home, or a cluster's base pose with the arm at its last
/// visit there) to the next.
enum Leg {
    /// No mobile base: the base never moves (the arm goes home between clusters).
    Fixed,
    /// The base and the arm together along one path, timed as one piece.
    WholeBody(BodyPath, topp::Parameterisation),
    /// The arm at its travel pose (home), the base along one smooth path timed as one piece.
    Smooth(BodyPath, topp::Parameterisation),
    /// The arm at home, the base stopping at every waypoint of its straight pieces (where the
    /// smooth path through them collides).
    StopAndGo(Vec<BasePose>),
    /// No collision-free base path on the floor grid.
    NoPath,
}

impl Leg {
    /// Whether the arm goes to its travel pose for this leg.
    fn folds(&self) -> bool {
        !matches!(self, Leg::WholeBody(..))
    }

    /// How good a leg is, the lower the better: whole-body before folded, smooth before
    /// stop-and-go, then the quicker.
    fn rank(&self) -> (u8, f64) {
        match self {
            Leg::WholeBody(_, t) => (0, t.duration()),
            Leg::Smooth(_, t) => (1, t.duration()),
            Leg::StopAndGo(_) => (2, 0.0),
            Leg::Fixed | Leg::NoPath => (3, 0.0),
        }
    }
}

/// How often a smooth base or whole-body path is pulled towards its straight pieces before it
/// is given up (see [`BodyPath::through`]).
const MAX_REFINEMENT: u32 = 3;

/// The spacing of the states a whole-body path is checked at (the check interpolates between
/// them at the collision model's resolution): base translation, m; yaw, rad; joints, rad.
const BODY_STATE_STEPS: (f64, f64, f64) = (0.02, 0.0175, 0.02);

/// The leg from `from` to `to`: whole-body where that is collision-free (and asked for), else
/// folded with the smoothest free base path.
#[allow(clippy::too_many_arguments)]
fn plan_leg(
    robot: &Robot,
    scene: &Scene,
    base_limits: Option<&BaseLimits>,
    (from, q_from): (BasePose, Joints),
    (to, q_to): (BasePose, Joints),
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Leg {
    let (Some(mb), Some(lim)) = (robot.base.as_ref(), base_limits) else { return Leg::Fixed };
    let home = robot.home.arm;
    let transit_free = |p: &BasePose| (planners.robot_free)(p, &home);
    let arm = (&q_from, &q_to, &home);
    let along = |path: &[BasePose]| leg_along(path, lim, arm, (vel, acc), params, planners);
    if base_path::segment_free(scene, mb, &from, &to, &transit_free) {
        return along(&[from, to]);
    }
    // A path around obstacles is searched and shortcut from its start: the one searched from
    // the other end, reversed, may be quicker (the legs there and back of one base pose differ
    // by seconds). Both are searched (in parallel); the quicker leg of the two, the first where
    // they tie (or where the paths are the same).
    let (there, back) = rayon::join(
        || base_path::search(scene, mb, &from, &to, &transit_free),
        || {
            base_path::search(scene, mb, &to, &from, &transit_free).map(|mut p| {
                p.reverse();
                p
            })
        },
    );
    match (there, back) {
        (None, _) => Leg::NoPath,
        (Some(path), Some(other)) if other != path => {
            let (leg, other) = rayon::join(|| along(&path), || along(&other));
            if other.rank() < leg.rank() { other } else { leg }
        }
        (Some(path), _) => along(&path),
    }
}

/// The leg along the base path `path` (see [`plan_leg`]).
fn leg_along(
    path: &[BasePose],
    lim: &BaseLimits,
    (q_from, q_to, home): (&Joints, &Joints, &Joints),
    (vel, acc): (&[f64], &[f64]),
    params: &MotionParams,
    planners: &Planners,
) -> Leg {
    let (db, dy, dq) = BODY_STATE_STEPS;
    // Refinement changes nothing on a straight path.
    let refinements = if path.len() > 2 { MAX_REFINEMENT } else { 0 };
    let smooth = |q0: &Joints, q1: &Joints, checked: bool| {
        (0..=refinements).find_map(|r| {
            let body = BodyPath::through(path, q0, q1, lim, r).ok()?;
            if checked && !(planners.move_free)(&body.states(db, dy, dq)) {
                return None;
            }
            let grid = params.topp_grid_points.max(100 * body.knot_count()).min(4000);
            let timed = body.parameterise(vel, acc, lim, grid).ok()?;
            Some((body, timed))
        })
    };
    if params.whole_body
        && let Some((body, timed)) = smooth(q_from, q_to, true)
    {
        return Leg::WholeBody(body, timed);
    }
    // Straight (two waypoints), the base path's own check covers the smooth path.
    match smooth(home, home, path.len() > 2) {
        Some((body, timed)) => Leg::Smooth(body, timed),
        None => Leg::StopAndGo(path.to_vec()),
    }
}

/// An arm move at a fixed base, planned and time-parameterised: whether it detours (more than
/// one straight piece), and each straight piece with its timing.
struct ArmMove {
    detour: bool,
    pieces: Vec<(Joints, Joints, topp::Parameterisation)>,
}

/// An arm move, or why the arm planner found none.
type PlannedMove = std::result::Result<ArmMove, String>;

/// A cluster's arm moves planned before the legs: from the travel pose to its first visit,
/// between its visits, from its last visit to the travel pose.
struct ClusterMoves {
    fold_in: PlannedMove,
    between: Vec<PlannedMove>,
    fold_out: PlannedMove,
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
    let Planners { arm: arm_planner, approach, progress, .. } = planners;
    let (vel, acc, base_limits) = limits_for(robot, params.limits);
    let mut b = Builder { samples: Vec::new(), t: 0.0, dt: params.sample_dt_s.clamp(1e-3, 0.02) };
    let home = robot.home;
    let (mut arm_time, mut base_time, mut dwell_time, mut approach_time) = (0.0, 0.0, 0.0, 0.0);
    let mut whole_body_time = 0.0;
    let mut max_line_deviation: f64 = 0.0;
    let mut unplanned: Vec<UnplannedMove> = Vec::new();
    let mut detours = 0;
    let mut timeline = Vec::new();
    let mut phase_start = 0.0;
    b.push(0.0, &home.base, Motion::at_rest(home.arm), SamplePhase::Transfer, None);
    // Each cluster's visits in order, and the stops: every cluster's base pose, then home.
    let cluster_visits: Vec<Vec<(usize, Joints)>> = base_tour
        .iter()
        .map(|&c| {
            visits.iter().enumerate().filter(|(_, v)| v.cluster == c).map(|(k, v)| (k, v.joints)).collect()
        })
        .collect();
    let stops: Vec<BasePose> =
        base_tour.iter().map(|&c| clusters[c].base).chain(std::iter::once(home.base)).collect();
    // Every leg, planned in parallel (each is independent): from the previous stop with the
    // arm at its last visit there (home at the start) to the next with the arm at its first
    // visit (home at the end). The arm moves and the drilling cycles do not wait for the legs:
    // they are planned alongside (one long leg around an obstacle would leave a core idle),
    // each cluster's moves to and from the travel pose too, kept where its legs fold.
    let plan_legs = || -> Vec<Leg> {
        (0..stops.len())
            .into_par_iter()
            .map(|s| {
                let from = if s == 0 {
                    (home.base, home.arm)
                } else {
                    (stops[s - 1], cluster_visits[s - 1].last().map_or(home.arm, |v| v.1))
                };
                let to = (stops[s], cluster_visits.get(s).and_then(|v| v.first()).map_or(home.arm, |v| v.1));
                plan_leg(robot, scene, base_limits.as_ref(), from, to, (&vel, &acc), params, &planners)
            })
            .collect()
    };
    // Moves and stops; until the legs say which fold, every cluster is counted with both folds.
    let total: usize = cluster_visits.iter().map(|v| v.len() + 1).sum::<usize>() + stops.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let plan_move = |(at, a, b): (&BasePose, &Joints, &Joints)| -> Result<PlannedMove> {
        let planned = match arm_planner(at, a, b) {
            Ok(waypoints) => {
                let pieces = waypoints
                    .windows(2)
                    .filter(|w| w[0] != w[1])
                    .map(|w| {
                        let path = JointSpline::uniform(&[w[0], w[1]])?;
                        Ok((w[0], w[1], topp::parameterise(&path, &vel, &acc, params.topp_grid_points)?))
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(ArmMove { detour: waypoints.len() > 2, pieces })
            }
            Err(why) => Err(why),
        };
        progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
        Ok(planned)
    };
    // The moves of each cluster that do not wait for the legs: between its visits, and from
    // and to the travel pose (whether the legs fold decides which of those two are made).
    let (legs, (own, cycles)) = rayon::join(plan_legs, || {
        rayon::join(
            || -> Result<Vec<Option<ClusterMoves>>> {
                let moves: Vec<(usize, &Joints, &Joints)> = cluster_visits
                    .iter()
                    .enumerate()
                    .flat_map(|(s, vs)| {
                        let fold_in = vs.first().map(|v| (s, &home.arm, &v.1));
                        let fold_out = vs.last().map(|v| (s, &v.1, &home.arm));
                        fold_in
                            .into_iter()
                            .chain(vs.windows(2).map(move |w| (s, &w[0].1, &w[1].1)))
                            .chain(fold_out)
                    })
                    .collect();
                let planned: Vec<PlannedMove> =
                    moves.par_iter().map(|&(s, a, b)| plan_move((&stops[s], a, b))).collect::<Result<_>>()?;
                let mut planned = planned.into_iter();
                Ok(cluster_visits
                    .iter()
                    .map(|vs| {
                        let mut next = || planned.next().expect("one plan per move");
                        (!vs.is_empty()).then(|| ClusterMoves {
                            fold_in: next(),
                            between: (1..vs.len()).map(|_| next()).collect(),
                            fold_out: next(),
                        })
                    })
                    .collect())
            },
            || -> Vec<Option<std::result::Result<Cycle, String>>> {
                visits
                    .par_iter()
                    .map(|v| {
                        params.drill_cycle.then(|| {
                            Cycle::plan(approach, &clusters[v.cluster].base, v, (&vel, &acc), params)
                        })
                    })
                    .collect()
            },
        )
    });
    // Each cluster's arm stops: home where a leg folds, then the visits.
    let arm_stops: Vec<Vec<(Option<usize>, Joints)>> = cluster_visits
        .iter()
        .enumerate()
        .map(|(i, vs)| {
            let fold_in = legs[i].folds().then_some((None, home.arm));
            let fold_out = legs[i + 1].folds().then_some((None, home.arm));
            fold_in.into_iter().chain(vs.iter().map(|&(k, q)| (Some(k), q))).chain(fold_out).collect()
        })
        .collect();
    // Every arm move in execution order (a cluster without visits folding in and out: home to
    // home, planned now).
    let planned: Vec<Vec<PlannedMove>> = own?
        .into_iter()
        .zip(&arm_stops)
        .enumerate()
        .map(|(s, (m, seq))| -> Result<Vec<PlannedMove>> {
            let Some(ClusterMoves { fold_in, between, fold_out }) = m else {
                return (1..seq.len()).map(|e| plan_move((&stops[s], &seq[e - 1].1, &seq[e].1))).collect();
            };
            let fold_in = seq[0].0.is_none().then_some(fold_in);
            let fold_out = seq.last().is_some_and(|l| l.0.is_none()).then_some(fold_out);
            Ok(fold_in.into_iter().chain(between).chain(fold_out).collect())
        })
        .collect::<Result<_>>()?;
    let moves: usize = planned.iter().map(Vec::len).sum();
    let total = moves + stops.len();
    let mut planned = planned.into_iter().flatten();
    for (s, next) in stops.iter().enumerate() {
        let leg_phase = if legs[s].folds() { SamplePhase::Base } else { SamplePhase::WholeBody };
        let leg_name =
            || format!("base move {} → {}", stop_name(s, base_tour, true), stop_name(s, base_tour, false));
        match &legs[s] {
            Leg::Fixed => {}
            Leg::NoPath => {
                unplanned.push(UnplannedMove {
                    name: leg_name(),
                    reason: "no collision-free base path on the floor grid".into(),
                    at_s: b.t,
                    sample: b.samples.len(),
                });
                let q = arm_stops.get(s).and_then(|a| a.first()).map_or(home.arm, |a| a.1);
                b.jump(next, q, SamplePhase::Base);
            }
            Leg::WholeBody(body, tp) | Leg::Smooth(body, tp) => {
                let d = tp.duration();
                b.piece(d, leg_phase, None, |tau| {
                    let (s, sd, sdd) = tp.motion_at(tau);
                    let (base, q) = body.state(s);
                    let (_, dp, ddp) = body.joint_derivatives(s);
                    (base, Motion::along(q, dp, ddp, (sd, sdd)))
                });
                // The piece ends exactly on its stop.
                if let Some(last) = b.samples.last_mut() {
                    let (end, q) = body.state(body.length());
                    last.base = [end.x, end.y, end.yaw];
                    last.joints = q;
                }
                if leg_phase == SamplePhase::WholeBody {
                    whole_body_time += d;
                } else {
                    base_time += d;
                }
            }
            Leg::StopAndGo(path) => {
                let lim = base_limits.as_ref().expect("a leg with a path has base limits");
                for w in path.windows(2) {
                    let (p0, p1) = (w[0], w[1]);
                    let (v, a) = profile_limits(&p0, &p1, lim);
                    if v.is_infinite() {
                        continue;
                    }
                    let turn = wrap_angle(p1.yaw - p0.yaw);
                    let d = trapezoid_time(1.0, v, a);
                    b.piece(d, SamplePhase::Base, None, |tau| {
                        let u = trapezoid_position(tau, v, a);
                        (
                            BasePose::new(
                                p0.x + u * (p1.x - p0.x),
                                p0.y + u * (p1.y - p0.y),
                                p0.yaw + u * turn,
                            ),
                            Motion::at_rest(home.arm),
                        )
                    });
                    base_time += d;
                }
            }
        }
        if b.t > phase_start {
            timeline.push(Phase {
                kind: leg_phase.name().into(),
                cluster: None,
                start_s: phase_start,
                end_s: b.t,
            });
        }
        phase_start = b.t;
        let at = *next;
        progress(moves + s + 1, total);
        let Some(&c) = base_tour.get(s) else { break };
        // Arm: (home →) visits (→ home), each visit's cycle after the move to it.
        let seq = &arm_stops[s];
        for (e, &(visit, goal)) in seq.iter().enumerate() {
            if e > 0 {
                let previous = seq[e - 1].0;
                let arm_move = match planned.next().expect("one plan per move") {
                    Ok(m) => m,
                    Err(why) => {
                        let name = format!(
                            "arm move {} → {} at cluster {}",
                            arm_stop_name(previous),
                            arm_stop_name(visit),
                            c + 1
                        );
                        unplanned.push(UnplannedMove {
                            name,
                            reason: why,
                            at_s: b.t,
                            sample: b.samples.len(),
                        });
                        b.jump(&at, goal, SamplePhase::Transfer);
                        ArmMove { detour: false, pieces: Vec::new() }
                    }
                };
                detours += usize::from(arm_move.detour);
                for (q0, q1, tp) in arm_move.pieces {
                    let d = tp.duration();
                    b.piece(d, SamplePhase::Transfer, None, |tau| {
                        let (s, sd, sdd) = tp.motion_at(tau);
                        let dp = q1.zip_map(&q0, |a, b| a - b);
                        let p = q0.zip_map(&dp, |a, d| a + s * d);
                        (at, Motion::along(p, dp, Joints::zeros(dp.len()), (sd, sdd)))
                    });
                    // The piece ends exactly on its waypoint.
                    if let Some(last) = b.samples.last_mut() {
                        last.joints = q1;
                    }
                    arm_time += d;
                }
            }
            let Some(k) = visit else { continue };
            let cycle = match cycles[k].as_ref() {
                None => None,
                Some(Ok(cycle)) => Some(cycle),
                Some(Err(why)) => {
                    let target = visits[k].target;
                    unplanned.push(UnplannedMove {
                        name: format!("approach of visit {k} (target {target}) at cluster {}", c + 1),
                        reason: why.clone(),
                        at_s: b.t,
                        sample: b.samples.len(),
                    });
                    continue;
                }
            };
            let hole = cycle.map_or(goal, |cy| cy.path.hole());
            if let Some((spline, tp)) = cycle.and_then(|cy| cy.timed.as_ref()) {
                // Straight to the hole from the pre-pose (the cycle's first sample), the spline's
                // end exactly at the end.
                b.hold(&at, goal, SamplePhase::Approach, Some(k));
                let d = tp.duration();
                b.piece(d, SamplePhase::Approach, Some(k), |tau| {
                    let (s, sd, sdd) = tp.motion_at(tau);
                    let (p, dp, ddp) = spline.eval(s);
                    (at, Motion::along(p, dp, ddp, (sd, sdd)))
                });
                approach_time += d;
            }
            if let Some(cy) = cycle {
                max_line_deviation = max_line_deviation.max(cy.path.max_deviation_m);
            }
            // At the hole: its own sample, then the dwell.
            b.hold(&at, hole, SamplePhase::Dwell, Some(k));
            if params.dwell_s > 0.0 {
                b.piece(params.dwell_s, SamplePhase::Dwell, Some(k), |_| (at, Motion::at_rest(hole)));
                dwell_time += params.dwell_s;
            }
            if let Some((spline, tp)) = cycle.and_then(|cy| cy.timed.as_ref()) {
                // Back the same way: the approach reversed in time.
                let d = tp.duration();
                // Reversed in time: d/dτ s(d − τ) = −ṡ, d²/dτ² s(d − τ) = s̈.
                b.piece_back(d, SamplePhase::Retract, Some(k), |sigma| {
                    let (s, sd, sdd) = tp.motion_at(sigma);
                    let (p, dp, ddp) = spline.eval(s);
                    (at, Motion::along(p, dp, ddp, (-sd, sdd)))
                });
                if let Some(last) = b.samples.last_mut() {
                    last.joints = goal;
                }
                approach_time += d;
            }
        }
        timeline.push(Phase { kind: "arm".into(), cluster: Some(c), start_s: phase_start, end_s: b.t });
        phase_start = b.t;
    }
    if !unplanned.is_empty() && !params.allow_partial {
        return Err(Error::UnplannedMoves { moves: unplanned.iter().map(UnplannedMove::describe).collect() });
    }
    Ok(Trajectory {
        samples: b.samples,
        arm_time_s: arm_time,
        approach_time_s: approach_time,
        max_line_deviation_m: max_line_deviation,
        base_time_s: base_time,
        whole_body_time_s: whole_body_time,
        dwell_time_s: dwell_time,
        unplanned,
        detours,
        timeline,
    })
}

fn arm_stop_name(visit: Option<usize>) -> String {
    visit.map_or("home".to_string(), |k| format!("visit {k}"))
}

fn stop_name(s: usize, tour: &[usize], from: bool) -> String {
    let idx = if from { s.checked_sub(1) } else { Some(s) };
    match idx.and_then(|i| tour.get(i)) {
        Some(c) => format!("cluster {}", c + 1),
        None => "home".into(),
    }
}
