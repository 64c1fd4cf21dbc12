//! [`PlanConfig`]: every parameter of the pipeline, one table per stage, checked before anything
//! is computed.
//!
//! In a run configuration file (see [`crate::config`]) it is the `[plan]` table and its
//! sub-tables `[plan.reach]`, `[plan.region]`, `[plan.bigraph]`, `[plan.cluster]`,
//! `[plan.sequence]`, `[plan.motion]`, `[plan.collision]` and `[plan.rrt]`. Errors name a
//! parameter by that path (`cluster.cover_time_limit_s`).

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

use crate::bigraph::BigraphMode;
use crate::cluster::ClusterMethod;
use crate::cover::SolverKind;
use crate::error::{Error, Result};
use crate::motion::collision::{CollisionModel, CollisionParams, FOLD_SAMPLES};
use crate::motion::rrt::RrtParams;
use crate::motion::trajectory::{DrillCycle, MotionParams};
use crate::reach::ReachParams;
use crate::robot::{BasePose, BaseTolerance, HomeOverride, HomeSource, Joints, Robot, RollStep};
use crate::sequence::plan::TargetTour;
use crate::task::Scene;

/// The last stage a run goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum Stage {
    /// Bigraph, cover, azimuth split, base poses.
    Cluster,
    /// Base tour, target tour, configuration path.
    Sequence,
    /// Base moves, arm moves, time parameterisation: the trajectory.
    #[default]
    Motion,
}

crate::choice!(Stage, "stage", {
    Cluster => "cluster" []: "Bigraph, cover, azimuth split and base poses",
    Sequence => "sequence" []: "Base tour, target tour and configuration path",
    Motion => "motion" []: "Base and arm moves, time parameterisation: the trajectory",
});

/// The fitted regions (`[plan.region]`): one per polar band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RegionConfig {
    /// Polar ranges wider than this are split into bands, one database and region each, degrees.
    pub band_width_deg: f64,
    /// Lowest target height of the region, m (default: the lowest target of the band).
    pub z_min_m: Option<f64>,
    /// Highest target height of the region, m (default: the highest target of the band).
    pub z_max_m: Option<f64>,
    /// Safety distance in front of joint 1, m.
    pub x_min_m: f64,
}

impl Default for RegionConfig {
    fn default() -> Self {
        Self { band_width_deg: 40.0, z_min_m: None, z_max_m: None, x_min_m: 0.40 }
    }
}

/// The bigraph (`[plan.bigraph]`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BigraphConfig {
    /// How the bigraph decides reach.
    pub mode: BigraphMode,
    /// Floor grid spacing, m (default: the scene's).
    pub grid_m: Option<f64>,
}

/// The cluster stage of reachplan's own placement (`[plan.cluster]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClusterConfig {
    /// How cover and azimuth split combine.
    pub method: ClusterMethod,
    /// The set-cover solver.
    pub solver: SolverKind,
    /// Set-cover time limit, s: a safety net. The work budget decides the cover.
    pub cover_time_limit_s: f64,
    /// The cover's work budget, in nonzeros visited ([`crate::cover::Limits::work_limit`]): the
    /// plan is the same on any machine. 10⁸ took 0.6–0.7 s on the 10⁴-hole panel's first cover
    /// (10⁴ rows, 3262 columns, 990 143 nonzeros) on 2 cores.
    pub cover_work: u64,
    /// After the cover, empty the smallest clusters into neighbours moved off the grid
    /// ([`crate::cluster::ClusterParams::refine`]).
    pub refine: bool,
    /// Then move each base pose, off the grid, to where it survives the largest multiple of the
    /// localisation tolerance ([`crate::cluster::ClusterParams::maximise_margin`]). Off by
    /// default: it moves poses the cover chose, and costs planning time.
    pub maximise_margin: bool,
}

impl Default for ClusterConfig {
    fn default() -> Self {
        Self {
            method: ClusterMethod::AzimuthColumns,
            solver: SolverKind::Lrg,
            cover_time_limit_s: 10.0,
            cover_work: DEFAULT_COVER_WORK,
            refine: true,
            maximise_margin: false,
        }
    }
}

/// The default of [`ClusterConfig::cover_work`].
pub const DEFAULT_COVER_WORK: u64 = 100_000_000;

/// Sequencing (`[plan.sequence]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SequenceConfig {
    /// Target tour: per cluster through the home point, or the paper's global one.
    pub target_tour: TargetTour,
    /// `h_scale ≥ 1` of the global target tour's virtual distance.
    pub h_scale: f64,
    /// Iterated-local-search kicks per target of the target tours.
    pub tour_kicks_per_node: u64,
    /// Subdivisions of the IK roll step around each chosen configuration's roll, for a second
    /// configuration path (1: none; see [`crate::sequence::plan::SequenceParams::roll_refine`]).
    pub roll_refine: u32,
    /// Iterations per target of the configuration-space search that improves each cluster's
    /// order and configurations together (0: off, the task-space tour and its configuration
    /// path as they are; see [`crate::sequence::config_tour`]).
    pub config_search_per_target: u64,
}

/// The default of [`SequenceConfig::config_search_per_target`].
pub const DEFAULT_CONFIG_SEARCH_PER_TARGET: u64 = 1;

/// The most subdivisions [`SequenceConfig::roll_refine`] takes.
pub const MAX_ROLL_REFINE: u32 = 12;

impl Default for SequenceConfig {
    fn default() -> Self {
        Self {
            target_tour: TargetTour::PerCluster,
            h_scale: 1.0,
            tour_kicks_per_node: 10,
            roll_refine: 6,
            config_search_per_target: DEFAULT_CONFIG_SEARCH_PER_TARGET,
        }
    }
}

/// Every parameter of the pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanConfig {
    /// The last stage to run.
    pub stage: Stage,
    /// Seed of every random choice.
    pub seed: u64,
    /// Roll step of the IK checks and configurations, degrees.
    pub ik_roll_step_deg: f64,
    /// The pre-pose: the tool tip at `target − standoff·direction`, m. With the drilling cycle
    /// (`motion.drill_cycle`) the tool then moves straight to the target and back; without it
    /// the pre-pose is the visit.
    pub standoff_m: f64,
    /// Plan the reachable targets when some are unreachable (otherwise an error lists them).
    pub allow_unreachable: bool,
    /// The base's localisation error: each target's reach is checked from the box's corners
    /// around its base pose too, and the plan reports what each base pose survives.
    pub base_tolerance: BaseTolerance,
    /// Reachability database parameters (its polar band may be wider than
    /// `region.band_width_deg`).
    pub reach: ReachParams,
    /// The fitted regions.
    pub region: RegionConfig,
    /// The bigraph.
    pub bigraph: BigraphConfig,
    /// The cover and the clusters.
    pub cluster: ClusterConfig,
    /// Base and target tours.
    pub sequence: SequenceConfig,
    /// Motion stage parameters (limits, dwell, sampling).
    pub motion: MotionParams,
    /// Collision model parameters (margin, segment resolution).
    pub collision: CollisionParams,
    /// RRT-Connect parameters for moves whose straight segment collides.
    pub rrt: RrtParams,
    /// The database cache folder (default: [`crate::reach::file::cache_dir`]).
    #[serde(skip)]
    pub cache_dir: Option<PathBuf>,
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self {
            stage: Stage::Motion,
            seed: 0,
            ik_roll_step_deg: 30.0,
            standoff_m: 0.04,
            allow_unreachable: false,
            base_tolerance: BaseTolerance::default(),
            reach: ReachParams::default(),
            region: RegionConfig::default(),
            bigraph: BigraphConfig::default(),
            cluster: ClusterConfig::default(),
            sequence: SequenceConfig::default(),
            motion: MotionParams::default(),
            // The margins a cell engineer would accept (10 mm to the scene, 5 mm within the robot,
            // 20 mm around the base), and a 5 mm segment check.
            collision: CollisionParams { resolution_m: 0.005, ..CollisionParams::default() },
            rrt: RrtParams::default(),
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

/// Keys of the flat `[plan]` table of reachplan 0.1 and where each went.
pub const MOVED_KEYS: [(&str, &str); 13] = [
    ("band_width_deg", "`plan.region.band_width_deg`"),
    ("z_min_m", "`plan.region.z_min_m`"),
    ("z_max_m", "`plan.region.z_max_m`"),
    ("x_min_m", "`plan.region.x_min_m`"),
    ("grid_m", "`plan.bigraph.grid_m`"),
    ("bigraph", "`plan.bigraph.mode`"),
    ("solver", "`plan.cluster.solver`"),
    ("cluster_method", "`plan.cluster.method`"),
    ("cover_time_limit_s", "`plan.cluster.cover_time_limit_s`"),
    ("target_tour", "`plan.sequence.target_tour`"),
    ("h_scale", "`plan.sequence.h_scale`"),
    ("tour_kicks_per_node", "`plan.sequence.tour_kicks_per_node`"),
    ("method", "the top-level `method` key, above `[task]`"),
];

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(Error::param(name, format!("must be > 0, got {v}"))) }
}

fn non_negative(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::param(name, format!("must be ≥ 0, got {v}")))
    }
}

/// Prefixes a nested parameter error with its table (`reach.voxel_m`).
fn nested(prefix: &str) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::InvalidParameter { name, message } => {
            Error::InvalidParameter { name: format!("{prefix}.{name}"), message }
        }
        other => other,
    }
}

impl RegionConfig {
    fn validate(&self, polar_deg: [f64; 2]) -> Result<()> {
        // At least 1°: a band is one database build, and a tiny (or NaN) width would ask for
        // billions of them.
        if !(self.band_width_deg.is_finite() && self.band_width_deg >= 1.0) {
            return Err(Error::param("band_width_deg", format!("must be ≥ 1, got {}", self.band_width_deg)));
        }
        let [lo, hi] = polar_deg;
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
        non_negative("x_min_m", self.x_min_m)
    }
}

impl SequenceConfig {
    fn validate(&self) -> Result<()> {
        if !(self.h_scale.is_finite() && self.h_scale >= 1.0) {
            return Err(Error::param("h_scale", format!("must be ≥ 1, got {}", self.h_scale)));
        }
        if !(1..=MAX_ROLL_REFINE).contains(&self.roll_refine) {
            return Err(Error::param(
                "roll_refine",
                format!("must be 1 (off) to {MAX_ROLL_REFINE}, got {}", self.roll_refine),
            ));
        }
        if self.tour_kicks_per_node > MAX_TOUR_KICKS_PER_NODE {
            return Err(Error::param(
                "tour_kicks_per_node",
                format!("must be ≤ {MAX_TOUR_KICKS_PER_NODE}, got {}", self.tour_kicks_per_node),
            ));
        }
        Ok(())
    }
}

impl PlanConfig {
    /// Checks every parameter before anything is computed. The error names the parameter by its
    /// path in the configuration file (`reach.voxel_m`, `motion.sample_dt_s`, …) and the value.
    pub fn validate(&self) -> Result<()> {
        self.reach.validate().map_err(nested("reach"))?;
        self.region.validate(self.reach.polar_deg).map_err(nested("region"))?;
        if let Some(g) = self.bigraph.grid_m {
            positive("bigraph.grid_m", g)?;
        }
        positive("cluster.cover_time_limit_s", self.cluster.cover_time_limit_s)?;
        self.roll_step()?;
        non_negative("standoff_m", self.standoff_m)?;
        self.base_tolerance.validate()?;
        self.sequence.validate().map_err(nested("sequence"))?;
        non_negative("motion.dwell_s", self.motion.dwell_s)?;
        positive("motion.approach_speed_m_s", self.motion.approach_speed_m_s)?;
        if self.motion.drill_cycle.is_on() && self.standoff_m == 0.0 {
            return Err(Error::param(
                "motion.drill_cycle",
                "the drilling cycle approaches each hole from its pre-pose `standoff_m` before it, and \
                 standoff_m = 0 leaves no approach: give a standoff (0.04 m by default) or turn the \
                 cycle off (`drill_cycle = false`, `--drill-cycle off`)",
            ));
        }
        self.validate_cycle()?;
        positive("motion.line_tolerance_m", self.motion.line_tolerance_m)?;
        positive("motion.sample_dt_s", self.motion.sample_dt_s)?;
        if !(2..=MAX_TOPP_GRID_POINTS).contains(&self.motion.topp_grid_points) {
            return Err(Error::param(
                "motion.topp_grid_points",
                format!("must be in 2..={MAX_TOPP_GRID_POINTS}, got {}", self.motion.topp_grid_points),
            ));
        }
        self.collision.validate().map_err(nested("collision"))?;
        self.rrt.validate().map_err(nested("rrt"))?;
        if !(1..=MAX_RRT_ITERATIONS).contains(&self.rrt.max_iterations) {
            return Err(Error::param(
                "rrt.max_iterations",
                format!("must be in 1..={MAX_RRT_ITERATIONS}, got {}", self.rrt.max_iterations),
            ));
        }
        Ok(())
    }

    /// The drilling cycle's own parameters (`motion.r_plane_m`, `depth_m`, `peck_m`, and the
    /// dwell a `dwell` cycle needs).
    fn validate_cycle(&self) -> Result<()> {
        let m = &self.motion;
        non_negative("motion.r_plane_m", m.r_plane_m)?;
        non_negative("motion.depth_m", m.depth_m)?;
        positive("motion.peck_m", m.peck_m)?;
        if m.drill_cycle.is_on() && m.r_plane_m > self.standoff_m {
            return Err(Error::param(
                "motion.r_plane_m",
                format!(
                    "the R-plane ({} m above the surface) lies beyond the pre-pose (standoff_m = {} m): \
                     the feed starts between them",
                    m.r_plane_m, self.standoff_m
                ),
            ));
        }
        if m.drill_cycle == DrillCycle::Dwell && m.dwell_s <= 0.0 {
            return Err(Error::param(
                "motion.drill_cycle",
                "a `dwell` cycle (G82) dwells at the bottom: give the dwell (`dwell_s`, `--dwell-s S`) or \
                 use `drill`",
            ));
        }
        Ok(())
    }

    /// The paper's placement problem: the defaults with the paper's geometric region, the tool
    /// tips on the holes (standoff 0), point-to-point visits (no drilling cycle), no
    /// localisation tolerance and no refinement off the grid, as its Table I and Fig. 6 count
    /// base poses.
    pub fn paper_placement() -> Self {
        let d = Self::default();
        Self {
            standoff_m: 0.0,
            base_tolerance: BaseTolerance::ZERO,
            bigraph: BigraphConfig { mode: BigraphMode::Geometric, ..d.bigraph },
            cluster: ClusterConfig { refine: false, ..d.cluster },
            motion: MotionParams { drill_cycle: DrillCycle::Off, ..d.motion },
            ..d
        }
    }

    /// The roll step of the IK checks ([`PlanConfig::ik_roll_step_deg`]).
    pub fn roll_step(&self) -> Result<RollStep> {
        RollStep::from_degrees(self.ik_roll_step_deg).map_err(|_| {
            Error::param("ik_roll_step_deg", format!("must be in (0, 360], got {}", self.ik_roll_step_deg))
        })
    }
}

/// The robot at its home for a run, base and arm each on its own ([`crate::robot::home`]):
/// `given` (flags, the run configuration's `[home]`) first; then the scene's `base_home`
/// (`scene_file` names the scene) over the robot's; the robot's own arm home over the scene's
/// `arm_home_deg`, which a robot with none takes where it fits; a derived arm home (neither)
/// folded by [`CollisionModel::folded_home`]. Call it once before [`crate::plan::run`]: the run
/// takes the robot's home as it is.
///
/// # Example
/// ```
/// use reachplan::plan::config::resolve_home;
/// use reachplan::robot::{HomeOverride, HomeSource, presets};
/// use reachplan::task::scenarios;
///
/// let task = scenarios::panel(20)?; // its scene sets `base_home` only
/// let robot = presets::preset("vs087-ridgeback-drill")?;
/// let robot = resolve_home(robot, &task.scene, "panel", &HomeOverride::default())?;
/// assert_eq!(robot.home.base, task.scene.base_home.unwrap());
/// assert_eq!(robot.home_source.base, HomeSource::scene("panel", "base_home"));
/// assert_eq!(robot.home_source.arm, HomeSource::Robot);
/// # Ok::<(), reachplan::Error>(())
/// ```
pub fn resolve_home(robot: Robot, scene: &Scene, scene_file: &str, given: &HomeOverride) -> Result<Robot> {
    let mut layer = given.clone().over(scene.home_override(scene_file));
    if given.arm.is_none() {
        // The robot's own arm home over the scene's.
        layer.arm = match &robot.home_source.arm {
            HomeSource::Derived { note } => {
                let base = layer.base.as_ref().map_or(robot.home.base, |(b, _)| *b);
                Some(derived_arm_home(&robot, scene, layer.arm.take(), note, &base))
            }
            _ => None,
        };
    }
    robot.with_home(&layer)
}

/// The arm home of a robot with none of its own (its derived one, `note` saying how): the
/// scene's (`scene_arm`) where it fits the arm (its joint count, its limits, no contact with
/// itself or its base, within the footprint's reach), else the most compact collision-free fold
/// at `base` ([`CollisionModel::folded_home`], at the default margins), the note saying why the
/// scene's was skipped.
fn derived_arm_home(
    robot: &Robot,
    scene: &Scene,
    scene_arm: Option<(Joints, HomeSource)>,
    note: &str,
    base: &BasePose,
) -> (Joints, HomeSource) {
    let model = CollisionModel::new(robot, scene, CollisionParams::default()).ok();
    let mut skipped = String::new();
    if let Some((q, source)) = scene_arm {
        match scene_home_misfit(robot, model.as_ref(), &q) {
            None => return (q, source),
            Some(why) => skipped = format!("; {source} skipped: {why}"),
        }
    }
    let own = robot.home.arm;
    match model.and_then(|m| m.folded_home(robot, base, &own)).filter(|(q, _)| *q != own) {
        Some((folded, reach)) => {
            let note = format!(
                "no home given: the most compact collision-free of {FOLD_SAMPLES} seeded configurations (its \
                 shapes within {reach:.3} m of the base centre){skipped}"
            );
            (folded, HomeSource::Derived { note })
        }
        None => (own, HomeSource::Derived { note: format!("{note}{skipped}") }),
    }
}

/// Why a scene's arm home `q` does not fit `robot`'s arm, if it does not: its joint count, its
/// limits, or (with the robot's collision `model`) a contact with itself or its base at the
/// default margins (the run's own check follows with its margins), or a shape of the arm
/// farther from the base centre than the footprint's farthest corner.
fn scene_home_misfit(robot: &Robot, model: Option<&CollisionModel>, q: &Joints) -> Option<String> {
    if q.len() != robot.arm.dof() {
        return Some(format!("gives {} joint values, the arm has {}", q.len(), robot.arm.dof()));
    }
    if let Some(i) = robot.arm.first_outside_limits(q) {
        let name = &robot.arm.chain.joints[i].name;
        return Some(format!("puts joint `{name}` at {:.3}°, outside its limits", q[i].to_degrees()));
    }
    let model = model?;
    let mut at = robot.clone();
    at.home.arm = *q;
    if model.check_home(&at, false).is_err() {
        let contact = model.collides(&at.home.base, q).map(|c| model.describe(&c)).unwrap_or_default();
        return Some(format!("the arm touches itself or its base there ({contact})"));
    }
    // A scene's arm home is a travel pose for the arm it was written for; another arm at those
    // joints may stand out of its base and meet the scene at the base poses (a KUKA KR 16 at the
    // wing scene's: link 4 into the table at a cluster).
    let footprint = robot.base.as_ref()?.footprint;
    let within =
        footprint.x_m.iter().flat_map(|x| footprint.y_m.iter().map(|y| x.hypot(*y))).fold(0.0, f64::max);
    let reach = model.horizontal_reach_m(q);
    (reach > within).then(|| {
        format!("the arm stands out of its base there ({reach:.3} m from the base centre, the footprint {within:.3} m)")
    })
}
