//! The plan file (`plan.json`, format `reachplan.plan/1`) and the wall times (`timing.json`).
//!
//! The plan never renames a field: later stages add fields, absent before their stage.

use serde::{Deserialize, Serialize};

use crate::cluster;
pub use crate::error::UnreachableTarget;
use crate::motion::collision::Clearance;
use crate::motion::trajectory::{MotionLimits, Sample, UnplannedMove};
use crate::reach::ReachRegion;
use crate::robot::{BaseLimits, Footprint, HomeSources, Robot, XyzRpy};
use crate::sequence::plan::{SequenceMetrics, Visit};

/// The robot as the plan file describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRobot {
    /// Name.
    pub name: String,
    /// A URDF of the robot with its collision shapes, next to the plan file: the base link, the
    /// arm from its root link to its tip link, the tool frame (see [`PlanFrames`]).
    pub urdf: String,
    /// The frames `robot.urdf`, `plan.mcap` and `trajectory.yaml` name (absent in plans of
    /// earlier versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<PlanFrames>,
    /// The arm's joint names, from its description (absent in plans of earlier versions).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint_names: Vec<String>,
    /// Arm root in the base frame.
    pub mount: XyzRpy,
    /// Tool tip in the arm's tip frame.
    pub tool: XyzRpy,
    /// Joint position limits, rad.
    pub joint_limits: Vec<[f64; 2]>,
    /// Joint velocity limits, rad/s (`null` when the robot gives none: a plan that stops
    /// before sequencing).
    pub velocity_limits: Option<Vec<f64>>,
    /// Joint acceleration limits, rad/s² (`null` as above).
    pub acceleration_limits: Option<Vec<f64>>,
    /// Base footprint.
    pub footprint: Option<Footprint>,
    /// Base limits.
    pub base_limits: Option<BaseLimits>,
    /// The home every trajectory starts and ends at, and where it came from (absent in plans
    /// of earlier versions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<PlanHome>,
}

/// The frames of a plan's exports: the scene, the base, the arm's root and tip links, the tool
/// tip. In `robot.urdf` the base link holds the arm's root by the fixed joint `mount`
/// ([`PlanRobot::mount`]), the tip link the tool frame by the fixed joint `tool`
/// ([`PlanRobot::tool`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFrames {
    /// The scene (`map`).
    pub world: String,
    /// The mobile base.
    pub base: String,
    /// The arm's root link.
    pub root: String,
    /// The arm's tip link (flange or `tool0`).
    pub tip: String,
    /// The tool tip.
    pub tool: String,
}

impl PlanFrames {
    /// The frames of `robot`.
    pub fn of(robot: &Robot) -> Self {
        let f = crate::robot::frames::Frames::of(robot);
        let (root, tip) = (f.links[0].clone(), f.links[f.links.len() - 1].clone());
        Self { world: f.world, base: f.base, root, tip, tool: f.tool }
    }
}

/// The robot's home as the plan file gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanHome {
    /// Base pose `[x m, y m, yaw rad]`.
    pub base: [f64; 3],
    /// Arm joints, rad.
    pub arm: Vec<f64>,
    /// Where the base pose and the arm configuration came from (the robot, the scene, the run
    /// configuration or a flag; see [`crate::robot::home`]).
    pub source: HomeSources,
}

impl PlanHome {
    /// The robot's home and its sources.
    pub fn of(robot: &Robot) -> Self {
        let b = robot.home.base;
        Self { base: [b.x, b.y, b.yaw], arm: robot.home.arm.to_vec(), source: robot.home_source.clone() }
    }
}

impl PlanRobot {
    /// The plan file's robot section.
    pub fn of(robot: &Robot) -> Self {
        Self {
            name: robot.name.clone(),
            urdf: "robot.urdf".into(),
            frames: Some(PlanFrames::of(robot)),
            joint_names: robot.arm.chain.joints.iter().map(|j| j.name.clone()).collect(),
            mount: robot.mount.into(),
            tool: robot.tool.into(),
            joint_limits: robot.arm.limits().to_vec(),
            velocity_limits: robot.arm.velocity_limits.map(|v| v.to_vec()),
            acceleration_limits: robot.arm.acceleration_limits.map(|a| a.to_vec()),
            footprint: robot.base.map(|b| b.footprint),
            base_limits: robot.base.map(|b| b.limits),
            home: Some(PlanHome::of(robot)),
        }
    }
}

/// A target as the plan file lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanTarget {
    /// Name.
    pub name: String,
    /// Position, m.
    pub position: [f64; 3],
    /// Unit approach direction.
    pub direction: [f64; 3],
}

impl From<&crate::task::Target> for PlanTarget {
    fn from(t: &crate::task::Target) -> Self {
        PlanTarget {
            name: t.name.clone(),
            position: t.position.to_array(),
            direction: t.direction.to_array(),
        }
    }
}

/// Numbers about the plan (no wall-clock times: those go to [`Timing`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Number of clusters (base poses).
    pub clusters: usize,
    /// Floor points of the grid, and those left after the footprint filter.
    pub floor_points: usize,
    /// Floor points dropped because the footprint collides at every yaw.
    pub floor_points_blocked: usize,
    /// Edges of the bigraph.
    pub bigraph_edges: usize,
    /// Targets moved or given a new cluster by the IK post-check.
    pub ik_repairs: usize,
    /// Clusters emptied into a neighbour moved off the grid by the refinement.
    #[serde(default)]
    pub refined_away: usize,
    /// Base poses moved off the grid to a larger margin (`cluster.maximise_margin`).
    #[serde(default)]
    pub moved_for_margin: usize,
    /// Clusters turned to another yaw to clear the footprint.
    pub yaw_repairs: usize,
    /// Floor points banned (footprint) and the cover solved again.
    pub banned_floor_points: usize,
    /// What the base poses survive of the base's localisation error.
    pub robustness: Robustness,
    /// Sequencing's numbers (absent before that stage).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<SequenceMetrics>,
    /// Motion's numbers (absent before that stage).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionMetrics>,
    /// The figures of a placement method other than reachplan's own (a baseline of Table II).
    #[serde(rename = "baseline", skip_serializing_if = "Option::is_none")]
    pub method: Option<MethodFigures>,
}

/// The robustness figure of a plan: the tolerance it was made with and what each base pose
/// survives of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// The tolerance the plan was made with (zero: made without one; the figure then measures
    /// against the default ±2 cm, ±1°).
    pub tolerance: crate::robot::BaseTolerance,
    /// Targets reached from every check pose of the tolerance around their base pose.
    pub robust_targets: usize,
    /// Targets in clusters.
    pub targets: usize,
    /// Per base pose.
    pub per_base: Vec<cluster::PoseRobustness>,
}

impl Robustness {
    /// `tolerance ±20 mm, ±1.0° (…): 336 of 336 targets reached from every check pose`.
    pub fn summary(&self) -> String {
        let t = &self.tolerance;
        let made = if t.is_zero() {
            "planned without a tolerance; measured at ±20 mm, ±1.0°".to_string()
        } else {
            format!("tolerance ±{:.0} mm, ±{:.1}°", 1e3 * t.xy_m, t.yaw_deg)
        };
        format!(
            "{made}: {} of {} targets reached from the box's 8 corners and centre",
            self.robust_targets, self.targets
        )
    }

    /// What base pose `c` survives: `±40 mm, ±2.0°` (`≥` at the search's cap).
    pub fn survives(&self, c: usize) -> Option<String> {
        let r = self.per_base.iter().find(|r| r.cluster == c)?;
        let unit =
            if self.tolerance.is_zero() { crate::robot::BaseTolerance::default() } else { self.tolerance };
        let at_cap = r.survives.xy_m >= cluster::MAX_SURVIVED_SCALE * unit.xy_m - 1e-12;
        Some(format!(
            "survives {}±{:.0} mm, ±{:.1}°",
            if at_cap { "≥ " } else { "" },
            1e3 * r.survives.xy_m,
            r.survives.yaw_deg
        ))
    }
}

/// What a placement method reports of itself beyond the clusters: its name and figures of its
/// own (Baseline 1: the ball radius; Cluster-RTSP: its configuration counts), in the order it
/// gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodFigures {
    /// The method's name.
    pub method: String,
    /// Its figures.
    #[serde(flatten)]
    pub figures: serde_json::Map<String, serde_json::Value>,
}

/// Numbers about the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionMetrics {
    /// The trajectory's span, s.
    pub motion_time_s: f64,
    /// Arm motion between visits (transfers), s.
    pub arm_time_s: f64,
    /// Approach and retract of the drilling cycle, s.
    pub approach_time_s: f64,
    /// Base motion with the arm still at its travel pose, s.
    pub base_time_s: f64,
    /// The base and the arm moving together between clusters, s.
    #[serde(default)]
    pub whole_body_time_s: f64,
    /// Whether the base and the arm move together between clusters where that is free.
    #[serde(default)]
    pub whole_body: bool,
    /// Dwell at the visits, s.
    pub dwell_time_s: f64,
    /// Which limits the motion obeys.
    pub motion_limits: MotionLimits,
    /// Moves that could not be planned collision-free (only in a plan made with
    /// `motion.allow_partial`): the trajectory has no samples for them and jumps over each.
    pub unplanned_moves: Vec<UnplannedMove>,
    /// Arm moves planned around an obstacle by RRT-Connect (their straight segment collides).
    pub rrt_moves: usize,
    /// Whether visits run a drilling cycle (each visit's `cycle` names it).
    pub drill_cycle: bool,
    /// Of `approach_time_s`, the time at the feed (into the holes, and out of them reaming), s.
    #[serde(default)]
    pub feed_time_s: f64,
    /// A lower bound on `motion_time_s` for this plan's order and configurations: per move the
    /// least time its joints (and its base) need from rest to rest under the limits, per stroke
    /// of a cycle the more of that and its feed distance over the feed, and the dwells.
    #[serde(default)]
    pub motion_lower_bound_s: f64,
    /// The largest distance of the tool tip from a hole's axis on approach and retract, m
    /// (measured along the approach splines).
    pub max_line_deviation_m: f64,
    /// Radius of the cylinder around a hole's axis inside which the bit may touch the workpiece
    /// during that hole's cycle, m.
    pub hole_radius_m: f64,
    /// The margins the plan was made with, per pair class.
    pub margins: Clearance,
    /// The smallest clearance measured at the trajectory's samples, per pair class (distances
    /// beyond 0.25 m are not measured).
    pub min_clearance: Clearance,
    /// A lower bound on the clearance between samples: each pair of neighbouring samples' smaller
    /// clearance less half the farthest any robot point moves between them.
    pub min_clearance_between_samples: Clearance,
}

/// The plan file (`plan.json`, format `reachplan.plan/1`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// `reachplan.plan/1`.
    pub format: String,
    /// Task name.
    pub task: String,
    /// The robot.
    pub robot: PlanRobot,
    /// Standoff, m.
    pub standoff_m: f64,
    /// The targets in input order.
    pub targets: Vec<PlanTarget>,
    /// Unreachable target indices.
    pub unreachable: Vec<usize>,
    /// Why each is unreachable.
    pub unreachable_reasons: Vec<UnreachableTarget>,
    /// The fitted regions, one per band (robot frame).
    pub regions: Vec<ReachRegion>,
    /// The clusters.
    pub clusters: Vec<cluster::Cluster>,
    /// The cover.
    pub cover: cluster::CoverSummary,
    /// Cluster indices in base-tour order (sequence stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_tour: Option<Vec<usize>>,
    /// Visits in execution order, grouped by cluster in base-tour order (sequence stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visits: Option<Vec<Visit>>,
    /// The time-stamped trajectory (motion stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<Vec<Sample>>,
    /// Numbers.
    pub metrics: Metrics,
}

/// The plan file's format tag.
pub const PLAN_FORMAT: &str = "reachplan.plan/1";

impl Plan {
    /// The plan as JSON, one line (deterministic: equal inputs give equal bytes; `jq .` makes it
    /// readable — with its dense trajectory a pretty file would be three times larger).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).expect("the plan serialises");
        s.push('\n');
        s
    }

    /// The trajectory as CSV files, if the plan went through motion: `trajectory.csv` when every
    /// move was planned; otherwise (a partial plan) one file per executable piece,
    /// `trajectory.part1.csv`, `trajectory.part2.csv`, …, split at the unplanned moves, and no
    /// `trajectory.csv` (which would pass for a plan a cell could run).
    pub fn trajectory_files(&self) -> Vec<(String, String)> {
        use crate::motion::trajectory::{samples_csv, split_at_jumps};
        let Some(samples) = self.trajectory.as_deref() else { return Vec::new() };
        let unplanned = self.metrics.motion.as_ref().map_or(&[][..], |m| &m.unplanned_moves[..]);
        if unplanned.is_empty() {
            return vec![("trajectory.csv".into(), samples_csv(samples))];
        }
        split_at_jumps(samples, unplanned)
            .into_iter()
            .enumerate()
            .map(|(i, piece)| (format!("trajectory.part{}.csv", i + 1), samples_csv(piece)))
            .collect()
    }
}

/// Wall time per stage, seconds (`timing.json`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Database load or build.
    pub database_s: f64,
    /// Whether every database came from the cache.
    pub database_cached: bool,
    /// Region fits.
    pub region_s: f64,
    /// Floor grid and footprint filter.
    pub floor_s: f64,
    /// Bigraph.
    pub bigraph_s: f64,
    /// Building the collision model.
    pub collision_setup_s: f64,
    /// The placement method, whole (the next three are its parts, where it reports them).
    pub placement_s: f64,
    /// Set cover.
    pub cover_s: f64,
    /// The cover columns' robust reach, checked lazily ([`crate::robot::BaseTolerance`]).
    #[serde(default)]
    pub robust_reach_s: f64,
    /// Azimuth split and base poses.
    pub azimuth_split_s: f64,
    /// IK post-check.
    pub ik_check_s: f64,
    /// Refinement off the grid.
    #[serde(default)]
    pub refine_s: f64,
    /// Moving the base poses to their largest margin.
    #[serde(default)]
    pub margin_s: f64,
    /// What each base pose survives of the localisation error (the robustness figure; measured
    /// alongside the tours, the IK, the configuration path and the motion, whose times include
    /// its share of the cores).
    #[serde(default)]
    pub robustness_s: f64,
    /// Base and target tours.
    pub tours_s: f64,
    /// IK configurations of the sequence.
    pub ik_s: f64,
    /// Layered-graph configuration paths.
    pub config_path_s: f64,
    /// The configuration-space search of each cluster's order and configurations, and the
    /// lower bound beside it.
    #[serde(default)]
    pub config_search_s: f64,
    /// Motion planning and time parameterisation (the trajectory).
    pub motion_s: f64,
    /// Everything after the database.
    pub planning_s: f64,
    /// Everything.
    pub total_s: f64,
}
