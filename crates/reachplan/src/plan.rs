//! The pipeline: the one place that knows the order of the stages, and the [`Plan`] it returns.
//!
//! `robot + task → reachability databases (cached) → regions → bigraph → clusters → Plan`.
//! Later stages (sequencing, motion) extend the plan; the plan file never renames a field.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Instant;

use crate::baselines::{self, Method};
use crate::bigraph::{Bigraph, BigraphMode, FloorGrid, Reach, Unreachable};
use crate::cluster::{self, ClusterParams, Clusters};
use crate::cover::Limits;
use crate::error::{Error, Result};
use crate::motion::collision::{CollisionModel, CollisionParams};
use crate::motion::rrt::{RrtParams, RrtStatus, rrt_connect};
use crate::reach::{
    self, ReachDatabase, ReachParams, ReachRegion, RegionParams, RobotFrame, file::CacheOutcome,
};
use crate::robot::{BaseLimits, Footprint, Robot, XyzRpy};
use crate::sequence::config_path::JointMetric;
use crate::sequence::plan::{self as seq, SequenceMetrics, SequenceParams, TargetTour, Visit};
use crate::task::{Target, Task};

/// Length of the paper's drill bit, m (the part that may touch the workpiece at a target).
pub const BIT_LENGTH_M: f64 = 0.05;

/// The last stage a run goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Bigraph, cover, azimuth split, base poses.
    Cluster,
    /// Base tour, target tour, configuration path.
    Sequence,
    /// Base moves, arm moves, time parameterisation: the trajectory.
    #[default]
    Motion,
}

/// Every parameter of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanConfig {
    /// Reachability database parameters (its polar band may be wider than `band_width_deg`).
    pub reach: ReachParams,
    /// Polar ranges wider than this are split into bands, one database each, degrees.
    pub band_width_deg: f64,
    /// Lowest target height of the region, m (default: the lowest target of the band).
    pub z_min_m: Option<f64>,
    /// Highest target height of the region, m (default: the highest target of the band).
    pub z_max_m: Option<f64>,
    /// Safety distance in front of joint 1, m.
    pub x_min_m: f64,
    /// Floor grid spacing, m (default: the scene's).
    pub grid_m: Option<f64>,
    /// How the bigraph decides reach.
    pub bigraph: BigraphMode,
    /// Set-cover solver: `greedy`, `lpr`, `lrg` or `exact`.
    pub solver: String,
    /// How cover and azimuth split combine.
    pub cluster_method: cluster::ClusterMethod,
    /// Set-cover time limit, s.
    pub cover_time_limit_s: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Roll step of the IK checks, degrees.
    pub ik_roll_step_deg: f64,
    /// The tool tip goes to `target − standoff·direction`, m.
    pub standoff_m: f64,
    /// Plan the reachable targets when some are unreachable (otherwise an error lists them).
    pub allow_unreachable: bool,
    /// The last stage to run.
    pub stage: Stage,
    /// Target tour: per cluster through the home point, or the paper's global one.
    pub target_tour: TargetTour,
    /// `h_scale ≥ 1` of the global target tour's virtual distance.
    pub h_scale: f64,
    /// Iterated-local-search kicks per target of the target tours.
    pub tour_kicks_per_node: u64,
    /// Motion stage parameters (limits, dwell, sampling).
    pub motion: crate::motion::trajectory::MotionParams,
    /// Collision model parameters (margin, segment resolution).
    pub collision: CollisionParams,
    /// RRT-Connect parameters for moves whose straight segment collides.
    pub rrt: RrtParams,
    /// Which method plans base poses and sequence: reachplan's, or a baseline of Table II.
    pub method: Method,
    /// The database cache folder (default: [`reach::file::cache_dir`]).
    #[serde(skip)]
    pub cache_dir: Option<PathBuf>,
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self {
            reach: ReachParams::default(),
            band_width_deg: 40.0,
            z_min_m: None,
            z_max_m: None,
            x_min_m: 0.40,
            grid_m: None,
            bigraph: BigraphMode::Geometric,
            solver: "lrg".into(),
            cluster_method: cluster::ClusterMethod::AzimuthColumns,
            cover_time_limit_s: 10.0,
            seed: 0,
            ik_roll_step_deg: 30.0,
            standoff_m: 0.0,
            allow_unreachable: false,
            stage: Stage::Motion,
            target_tour: TargetTour::PerCluster,
            h_scale: 1.0,
            tour_kicks_per_node: 10,
            motion: crate::motion::trajectory::MotionParams::default(),
            // No inflation: the drill housing's nose sits 5 cm above a hole with a 4 cm radius, so any
            // margin makes the tilted wing holes collide (see DESIGN.md); a finer segment check instead.
            collision: CollisionParams { margin_m: 0.0, resolution_m: 0.005, ..CollisionParams::default() },
            rrt: RrtParams::default(),
            method: Method::Reachplan,
            cache_dir: None,
        }
    }
}

/// The most polar bands (databases) a run may split its polar range into.
pub const MAX_BANDS: usize = 180;
/// The most target-tour kicks per target.
pub const MAX_TOUR_KICKS_PER_NODE: u64 = 1_000_000;
/// The most RRT-Connect samples per arm move.
pub const MAX_RRT_ITERATIONS: usize = 10_000_000;
/// The most TOPP-RA grid points per piece.
pub const MAX_TOPP_GRID_POINTS: usize = 100_000;

impl PlanConfig {
    /// Checks every parameter before anything is computed. The error names the parameter by its
    /// path in the configuration file (`reach.voxel_m`, `motion.sample_dt_s`, …) and the value.
    pub fn validate(&self) -> Result<()> {
        let nested = |prefix: &str, e: Error| match e {
            Error::InvalidParameter { name, message } => {
                Error::InvalidParameter { name: format!("{prefix}.{name}"), message }
            }
            other => other,
        };
        self.reach.validate().map_err(|e| nested("reach", e))?;
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::param(name, format!("must be > 0, got {v}")))
            }
        };
        let non_negative = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::param(name, format!("must be ≥ 0, got {v}")))
            }
        };
        // At least 1°: a band is one database build, and a tiny (or NaN) width would ask for
        // billions of them.
        if !(self.band_width_deg.is_finite() && self.band_width_deg >= 1.0) {
            return Err(Error::param("band_width_deg", format!("must be ≥ 1, got {}", self.band_width_deg)));
        }
        let [lo, hi] = self.reach.polar_deg;
        let bands = ((hi - lo) / self.band_width_deg).ceil();
        if bands > MAX_BANDS as f64 {
            return Err(Error::param(
                "band_width_deg",
                format!(
                    "{} splits the polar range [{lo}, {hi}]° into {bands} bands (one database each); \
                     the limit is {MAX_BANDS}",
                    self.band_width_deg
                ),
            ));
        }
        for (name, v) in [("z_min_m", self.z_min_m), ("z_max_m", self.z_max_m)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(Error::param(name, format!("must be finite, got {v}")));
            }
        }
        if let (Some(lo), Some(hi)) = (self.z_min_m, self.z_max_m)
            && lo > hi
        {
            return Err(Error::param("z_min_m", format!("{lo} exceeds z_max_m = {hi}")));
        }
        non_negative("x_min_m", self.x_min_m)?;
        if let Some(g) = self.grid_m {
            positive("grid_m", g)?;
        }
        if !crate::cover::SOLVER_NAMES.contains(&self.solver.as_str()) {
            return Err(Error::param(
                "solver",
                format!(
                    "unknown solver `{}` (known: {})",
                    self.solver,
                    crate::cover::SOLVER_NAMES.join(", ")
                ),
            ));
        }
        positive("cover_time_limit_s", self.cover_time_limit_s)?;
        crate::robot::roll_steps(self.ik_roll_step_deg.to_radians()).map_err(|_| {
            Error::param("ik_roll_step_deg", format!("must be in (0, 360], got {}", self.ik_roll_step_deg))
        })?;
        non_negative("standoff_m", self.standoff_m)?;
        if !(self.h_scale.is_finite() && self.h_scale >= 1.0) {
            return Err(Error::param("h_scale", format!("must be ≥ 1, got {}", self.h_scale)));
        }
        if self.tour_kicks_per_node > MAX_TOUR_KICKS_PER_NODE {
            return Err(Error::param(
                "tour_kicks_per_node",
                format!("must be ≤ {MAX_TOUR_KICKS_PER_NODE}, got {}", self.tour_kicks_per_node),
            ));
        }
        non_negative("motion.dwell_s", self.motion.dwell_s)?;
        positive("motion.sample_dt_s", self.motion.sample_dt_s)?;
        if !(2..=MAX_TOPP_GRID_POINTS).contains(&self.motion.topp_grid_points) {
            return Err(Error::param(
                "motion.topp_grid_points",
                format!("must be in 2..={MAX_TOPP_GRID_POINTS}, got {}", self.motion.topp_grid_points),
            ));
        }
        self.collision.validate().map_err(|e| nested("collision", e))?;
        self.rrt.validate().map_err(|e| nested("rrt", e))?;
        if !(1..=MAX_RRT_ITERATIONS).contains(&self.rrt.max_iterations) {
            return Err(Error::param(
                "rrt.max_iterations",
                format!("must be in 1..={MAX_RRT_ITERATIONS}, got {}", self.rrt.max_iterations),
            ));
        }
        Ok(())
    }
}

/// The robot as the plan file describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRobot {
    /// Name.
    pub name: String,
    /// A URDF of the arm (root = arm base link, tip = flange/tool0), next to the plan file.
    pub urdf: String,
    /// Arm root in the base frame.
    pub mount: XyzRpy,
    /// Tool tip in the arm's tip frame.
    pub tool: XyzRpy,
    /// Joint position limits, rad.
    pub joint_limits: Vec<[f64; 2]>,
    /// Joint velocity limits, rad/s.
    pub velocity_limits: Vec<f64>,
    /// Joint acceleration limits, rad/s².
    pub acceleration_limits: Vec<f64>,
    /// Base footprint.
    pub footprint: Option<Footprint>,
    /// Base limits.
    pub base_limits: Option<BaseLimits>,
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

/// One unreachable target and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnreachableTarget {
    /// Target index.
    pub target: usize,
    /// Target name.
    pub name: String,
    /// Why.
    #[serde(flatten)]
    pub why: Unreachable,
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
    /// Clusters turned to another yaw to clear the footprint.
    pub yaw_repairs: usize,
    /// Floor points banned (footprint) and the cover solved again.
    pub banned_floor_points: usize,
    /// Sequencing's numbers (absent before that stage).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<SequenceMetrics>,
    /// Motion's numbers (absent before that stage).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionMetrics>,
    /// A baseline's numbers (absent for reachplan's own method).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<BaselineMetrics>,
}

/// What a baseline of Table II did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineMetrics {
    /// The method.
    pub method: Method,
    /// Baseline 1: the radius of the largest ball in the valid voxels, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ball_radius_m: Option<f64>,
    /// Baseline 2: Cluster-RTSP's statistics (configurations, selection rounds, clusters before
    /// the base split).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster_rtsp: Option<baselines::cluster_rtsp::RtspStats>,
}

/// Numbers about the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionMetrics {
    /// The trajectory's span, s.
    pub motion_time_s: f64,
    /// Arm motion, s.
    pub arm_time_s: f64,
    /// Base motion, s.
    pub base_time_s: f64,
    /// Dwell at the visits, s.
    pub dwell_time_s: f64,
    /// Which limits the motion obeys.
    pub motion_limits: crate::motion::trajectory::MotionLimits,
    /// Pieces that could not be planned (moved straight and flagged), by name.
    pub planning_failures: Vec<String>,
    /// Arm moves planned around an obstacle by RRT-Connect (their straight segment collides).
    pub rrt_moves: usize,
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
    pub trajectory: Option<Vec<crate::motion::trajectory::Sample>>,
    /// Numbers.
    pub metrics: Metrics,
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
    /// Set cover.
    pub cover_s: f64,
    /// Azimuth split and base poses.
    pub azimuth_split_s: f64,
    /// A baseline's clustering (Cluster-RTSP: with its IK, selection and tours).
    pub baseline_s: f64,
    /// IK post-check.
    pub ik_check_s: f64,
    /// Base and target tours.
    pub tours_s: f64,
    /// IK configurations of the sequence.
    pub ik_s: f64,
    /// Layered-graph configuration paths.
    pub config_path_s: f64,
    /// Building the collision model.
    pub collision_setup_s: f64,
    /// Motion planning and time parameterisation (the trajectory).
    pub motion_s: f64,
    /// Everything after the database.
    pub planning_s: f64,
    /// Everything.
    pub total_s: f64,
}

/// Everything the pipeline produced (the plan plus what plots need).
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The plan file's content.
    pub plan: Plan,
    /// Stage times.
    pub timing: Timing,
    /// The databases, one per band.
    pub databases: Vec<ReachDatabase>,
    /// The bigraph.
    pub bigraph: Bigraph,
    /// The clusters (with repair counts).
    pub clusters: Clusters,
    /// The trajectory (motion stage).
    pub trajectory: Option<crate::motion::trajectory::Trajectory>,
}

/// Progress reports: `(stage, done, total)`.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// The tool-tip points of the targets for a standoff.
pub fn tool_tips(targets: &[Target], standoff_m: f64) -> Vec<DVec3> {
    targets.iter().map(|t| t.position - standoff_m * t.direction).collect()
}

/// Runs every stage that exists on a task.
pub fn run(robot: &Robot, task: &Task, config: &PlanConfig, progress: Progress) -> Result<Outcome> {
    let t_all = Instant::now();
    let mut timing = Timing::default();
    // Everything that can be checked without the databases is checked before they are built.
    config.validate()?;
    let frame = RobotFrame::of(robot)?;
    let mut scene = task.scene.clone();
    if let Some(g) = config.grid_m {
        scene.floor.grid_m = g;
    }
    scene.floor.validate("scene").map_err(|e| match (e, config.grid_m) {
        // The grid spacing came from the configuration: name it there.
        (Error::Parse { message, .. }, Some(_)) => Error::param("grid_m", message),
        (e, _) => e,
    })?;
    // ③ The floor grid needs no database: a floor that the footprint blocks everywhere is
    // reported before they are built.
    let t = Instant::now();
    let floor = FloorGrid::new(&scene, &frame, robot.base.as_ref())?;
    timing.floor_s = t.elapsed().as_secs_f64();
    // ② databases, one per band, from the cache.
    let t = Instant::now();
    let cache = config.cache_dir.clone().unwrap_or_else(reach::file::cache_dir);
    let mut databases = Vec::new();
    let mut cached = true;
    for band in config.reach.bands(config.band_width_deg) {
        let (db, outcome) =
            reach::file::load_or_build(robot, &band, &cache, &|d, n| progress("reachability", d, n))?;
        cached &= outcome == CacheOutcome::Hit;
        databases.push(db);
    }
    timing.database_s = t.elapsed().as_secs_f64();
    timing.database_cached = cached;
    let t_plan = Instant::now();
    let tips = tool_tips(&task.targets, config.standoff_m);
    // Regions: Z range from the targets of each band unless given.
    let t = Instant::now();
    let mut regions = Vec::new();
    for db in &databases {
        let band = db.params.polar_deg.map(f64::to_radians);
        let zs: Vec<f64> = task
            .targets
            .iter()
            .zip(&tips)
            .filter(|(t, _)| t.polar() >= band[0] - 1e-9 && t.polar() <= band[1] + 1e-9)
            .map(|(_, p)| p.z)
            .collect();
        let lo = config.z_min_m.unwrap_or_else(|| zs.iter().copied().fold(f64::INFINITY, f64::min));
        let hi = config.z_max_m.unwrap_or_else(|| zs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.4, 1.2) };
        regions.push(reach::region::fit(
            db,
            &RegionParams { z_min_m: lo, z_max_m: hi, x_min_m: config.x_min_m },
        )?);
    }
    timing.region_s = t.elapsed().as_secs_f64();
    // ③ bigraph (on the floor grid made above).
    let t = Instant::now();
    let db_refs: Vec<&ReachDatabase> = databases.iter().collect();
    let reach = Reach {
        regions: &regions,
        databases: &db_refs,
        frame: &frame,
        robot,
        roll_step: config.ik_roll_step_deg.to_radians(),
    };
    let bigraph = Bigraph::build(&task.targets, &tips, floor, reach, config.bigraph)?;
    timing.bigraph_s = t.elapsed().as_secs_f64();
    if !bigraph.unreachable.is_empty() && !config.allow_unreachable {
        return Err(unreachable_error(task, &bigraph.unreachable));
    }
    // ⑦ The collision model filters the IK configurations of the sequence (and of a baseline's
    // clusters) and checks every move.
    let t = Instant::now();
    let collision_model = if config.stage >= Stage::Sequence || config.method != Method::Reachplan {
        let params = CollisionParams {
            // The bit may touch the workpiece where it drills: with a standoff shorter than the
            // bit, that much of its end is exempt from the workpiece test.
            tip_exempt_m: (BIT_LENGTH_M - config.standoff_m).max(0.0),
            ..config.collision
        };
        Some(CollisionModel::new(robot, &scene, params)?)
    } else {
        None
    };
    timing.collision_setup_s = t.elapsed().as_secs_f64();
    let free = |base: &crate::robot::BasePose, q: &crate::robot::Joints| {
        collision_model.as_ref().is_none_or(|m| m.collides(base, q).is_none())
    };
    let azimuth_width = regions.iter().map(|r| r.azimuth_width).fold(f64::INFINITY, f64::min);
    let metric = JointMetric::MaxTime { velocity: robot.arm.velocity_limits };
    let inputs = baselines::Inputs {
        robot,
        targets: &task.targets,
        tips: &tips,
        bigraph: &bigraph,
        scene: &scene,
        frame: &frame,
        azimuth_width,
        roll_step: config.ik_roll_step_deg.to_radians(),
        accept: &free,
        seed: config.seed,
    };
    // ④ ⑤ cover, azimuth split, base poses, IK post-check (or a baseline's clusters).
    let mut baseline = None;
    let mut rtsp_sequence = None;
    let clusters = match config.method {
        Method::Reachplan => {
            let limits =
                Limits::default().with_time_limit_s(config.cover_time_limit_s)?.with_seed(config.seed);
            let params = ClusterParams {
                method: config.cluster_method,
                solver: config.solver.clone(),
                limits,
                roll_step: config.ik_roll_step_deg.to_radians(),
                azimuth_width,
            };
            let (clusters, ct) =
                cluster::assign(&bigraph, &task.targets, &tips, robot, &scene, &frame, &params)?;
            timing.cover_s = ct.cover_s;
            timing.azimuth_split_s = ct.split_s;
            timing.ik_check_s = ct.ik_check_s;
            clusters
        }
        Method::SphereClustering => {
            let t = Instant::now();
            let clusters = baselines::sphere::cluster(&inputs, &db_refs)?;
            timing.baseline_s = t.elapsed().as_secs_f64();
            let ball = db_refs.iter().filter_map(|db| baselines::sphere::largest_ball(db)).next();
            baseline = Some(BaselineMetrics {
                method: config.method,
                ball_radius_m: ball.map(|b| b.radius_m),
                cluster_rtsp: None,
            });
            clusters
        }
        Method::ClusterRtsp => {
            let t = Instant::now();
            let (clusters, sequence, stats) =
                baselines::cluster_rtsp::plan(&inputs, &Default::default(), &metric)?;
            timing.baseline_s = t.elapsed().as_secs_f64();
            baseline = Some(BaselineMetrics {
                method: config.method,
                ball_radius_m: None,
                cluster_rtsp: Some(stats),
            });
            rtsp_sequence = Some(sequence);
            clusters
        }
    };
    let mut unreachable: Vec<(usize, Unreachable)> = bigraph.unreachable.clone();
    unreachable.extend(clusters.unreachable.iter().cloned());
    unreachable.sort_by_key(|(t, _)| *t);
    unreachable.dedup_by_key(|(t, _)| *t);
    if !clusters.unreachable.is_empty() && !config.allow_unreachable {
        let new: Vec<(usize, Unreachable)> = clusters
            .unreachable
            .iter()
            .filter(|(t, _)| bigraph.unreachable.binary_search_by_key(t, |(u, _)| *u).is_err())
            .cloned()
            .collect();
        if !new.is_empty() {
            return Err(unreachable_error(task, &new));
        }
    }
    let sequence = if config.stage >= Stage::Sequence {
        match rtsp_sequence {
            Some(s) => Some(s),
            None => {
                let params = SequenceParams {
                    target_tour: config.target_tour,
                    h_scale: config.h_scale,
                    roll_step: config.ik_roll_step_deg.to_radians(),
                    metric,
                    seed: config.seed,
                    tour_kicks_per_node: config.tour_kicks_per_node,
                };
                let (s, st) = seq::sequence(robot, &task.targets, &tips, &clusters.clusters, &params, &free)?;
                timing.tours_s = st.tours_s;
                timing.ik_s = st.ik_s;
                timing.config_path_s = st.config_path_s;
                Some(s)
            }
        }
    } else {
        None
    };
    let trajectory = match (&sequence, config.stage >= Stage::Motion) {
        (Some(s), true) => {
            let t = Instant::now();
            let model = collision_model.as_ref().expect("built for the motion stage");
            let rrt = config.rrt;
            let planner: crate::motion::trajectory::ArmPlanner = &|base, a, b| {
                if model.segment_is_free(base, a, b) {
                    return Ok(vec![*a, *b]);
                }
                let r = rrt_connect(model, base, a, b, &rrt).map_err(|e| e.to_string())?;
                match r.status {
                    RrtStatus::Found => Ok(r.path),
                    other => Err(format!("{other:?}")),
                }
            };
            let tr = crate::motion::trajectory::build(
                robot,
                &scene,
                &clusters.clusters,
                &s.base_tour,
                &s.visits,
                &config.motion,
                planner,
                &|base, q| model.collides(base, q).is_none(),
                &|d, n| progress("motion", d, n),
            )?;
            timing.motion_s = t.elapsed().as_secs_f64();
            Some(tr)
        }
        _ => None,
    };
    let plan = Plan {
        format: "reachplan.plan/1".into(),
        task: task.name.clone(),
        robot: plan_robot(robot),
        standoff_m: config.standoff_m,
        targets: task
            .targets
            .iter()
            .map(|t| PlanTarget {
                name: t.name.clone(),
                position: t.position.to_array(),
                direction: t.direction.to_array(),
            })
            .collect(),
        unreachable: unreachable.iter().map(|(t, _)| *t).collect(),
        unreachable_reasons: unreachable
            .iter()
            .map(|(t, why)| UnreachableTarget {
                target: *t,
                name: task.targets[*t].name.clone(),
                why: why.clone(),
            })
            .collect(),
        regions,
        clusters: clusters.clusters.clone(),
        cover: clusters.cover.clone(),
        base_tour: sequence.as_ref().map(|s| s.base_tour.clone()),
        visits: sequence.as_ref().map(|s| s.visits.clone()),
        trajectory: trajectory.as_ref().map(|t| t.samples.clone()),
        metrics: Metrics {
            clusters: clusters.clusters.len(),
            floor_points: bigraph.floor.points.len() + bigraph.floor.dropped,
            floor_points_blocked: bigraph.floor.dropped,
            bigraph_edges: bigraph.edges(),
            ik_repairs: clusters.ik_repairs,
            yaw_repairs: clusters.yaw_repairs,
            banned_floor_points: clusters.banned_floor_points,
            sequence: sequence.map(|s| s.metrics),
            motion: trajectory.as_ref().map(|t| MotionMetrics {
                motion_time_s: t.duration(),
                arm_time_s: t.arm_time_s,
                base_time_s: t.base_time_s,
                dwell_time_s: t.dwell_time_s,
                motion_limits: config.motion.limits,
                planning_failures: t.failures.clone(),
                rrt_moves: t.detours,
            }),
            baseline,
        },
    };
    // Planning counts the floor grid too, though it was made before the databases.
    timing.planning_s = t_plan.elapsed().as_secs_f64() + timing.floor_s;
    timing.total_s = t_all.elapsed().as_secs_f64();
    Ok(Outcome { plan, timing, databases, bigraph, clusters, trajectory })
}

fn unreachable_error(task: &Task, list: &[(usize, Unreachable)]) -> Error {
    let shown: Vec<String> =
        list.iter().take(20).map(|(t, why)| format!("{} ({why})", task.targets[*t].name)).collect();
    let more = if list.len() > 20 { format!(" and {} more", list.len() - 20) } else { String::new() };
    Error::param(
        "targets",
        format!(
            "{} of {} targets cannot be reached: {}{more}; pass --allow-unreachable to plan the rest",
            list.len(),
            task.targets.len(),
            shown.join(", ")
        ),
    )
}

/// The plan file's robot section.
pub fn plan_robot(robot: &Robot) -> PlanRobot {
    PlanRobot {
        name: robot.name.clone(),
        urdf: "robot.urdf".into(),
        mount: robot.mount.into(),
        tool: robot.tool.into(),
        joint_limits: robot.arm.limits().to_vec(),
        velocity_limits: robot.arm.velocity_limits.to_vec(),
        acceleration_limits: robot.arm.acceleration_limits.to_vec(),
        footprint: robot.base.map(|b| b.footprint),
        base_limits: robot.base.map(|b| b.limits),
    }
}

impl Plan {
    /// The plan as JSON, one line (deterministic: equal inputs give equal bytes; `jq .` makes it
    /// readable — with its dense trajectory a pretty file would be three times larger).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).expect("the plan serialises");
        s.push('\n');
        s
    }
}
