//! The pipeline: the one place that knows the order of the stages, and the [`Plan`] it returns.
//!
//! ```text
//! robot + task ─► floor grid ─► databases (cached) ─► regions ─► bigraph ─► collision model
//!   ─► placement (a PlacementMethod: clusters, base poses) ─► sequence ─► motion ─► Plan
//! ```
//!
//! [`run`] is that sequence of stage functions, each with a typed output; [`PlanConfig`] holds
//! every parameter, one table per stage; the placement method is a value implementing
//! [`PlacementMethod`] ([`CoverPlacement`] is reachplan's own; the baselines and the method
//! factory sit above this module, in [`crate::baselines`] and [`crate::compare`]).
//!
//! - **Fails** with [`Error::UnreachableTargets`] listing the targets that no floor point (or no
//!   IK solution) reaches, unless `allow_unreachable`; [`Error::BlockedFloor`],
//!   [`Error::InfeasibleCover`] and [`Error::NoConfiguration`] for the other domain failures;
//!   [`Error::InvalidParameter`] naming a parameter's path before anything is computed.

use glam::DVec3;
use std::time::Instant;

use crate::bigraph::{Bigraph, FloorGrid, Reach};
use crate::cluster::{PlacementInputs, ReachMemo};
use crate::error::{Error, Result, Unreachable, UnreachableTarget};
use crate::motion::collision::{
    CLEARANCE_CAP_M, Clearance, CollisionModel, CollisionParams, Hole, interior_coarse_to_fine, lerp,
};
use crate::motion::drill;
use crate::motion::rrt::{RrtStatus, rrt_connect};
use crate::motion::trajectory::{self, ApproachPlanner, ArmPlanner, Phase, Planners, Trajectory};
use crate::motion::whole_body::BodyState;
use crate::reach::{self, ReachDatabase, ReachRegion, RegionParams, RobotFrame, file::CacheOutcome};
use crate::robot::{BasePose, Joints, Robot};
use crate::sequence::config_path::JointMetric;
use crate::sequence::plan::{self as seq, Sequence, SequenceParams};
use crate::task::{Scene, Target, Task};
use clearances::{Clearances, NEAR_CAP_ABOVE_MARGIN_M, clearances};

mod approach;
mod clearances;
pub mod config;
pub mod file;
pub mod method;
pub mod snapshot;

pub use config::{PlanConfig, Stage};
pub use file::{
    MethodFigures, Metrics, MotionMetrics, Plan, PlanFrames, PlanRobot, PlanTarget, Robustness, Timing,
};
pub use method::{CoverPlacement, Placement, PlacementMethod};

/// Length of the paper's drill bit, m (the part that may touch the workpiece at a target).
pub const BIT_LENGTH_M: f64 = 0.05;

/// Everything the pipeline produced: the plan, and what plots need beyond it.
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
    /// What happens when along the trajectory (empty before the motion stage).
    pub timeline: Vec<Phase>,
}

/// Progress reports: `(stage, done, total)`.
pub type Progress<'a> = &'a (dyn Fn(&str, usize, usize) + Sync);

/// The one-line message of a pipeline error as the CLI prints it: the targets file named for
/// unreachable targets, the scene file for a blocked floor (where the task came from files), and
/// where the home came from for a home in collision.
pub fn describe_error(
    e: &Error,
    targets: Option<&std::path::Path>,
    scene: Option<&std::path::Path>,
    robot: &Robot,
) -> String {
    match (e, targets, scene) {
        (Error::UnreachableTargets { .. }, Some(t), _) => format!("{}: {e}", t.display()),
        (Error::BlockedFloor { .. }, _, Some(s)) => format!("{}: field `floor_region`: {e}", s.display()),
        (Error::BadHome { .. }, _, _) => format!(
            "{e} [this home: base from {}, arm from {}; a flag or `[home]` comes first, then the scene's base home, and the robot's own arm home before the scene's]",
            robot.home_source.base, robot.home_source.arm
        ),
        _ => e.to_string(),
    }
}

/// The tool-tip points of the targets for a standoff.
pub fn tool_tips(targets: &[Target], standoff_m: f64) -> Vec<DVec3> {
    targets.iter().map(|t| t.position - standoff_m * t.direction).collect()
}

/// Runs `f` and stores its wall time in `slot`, seconds.
fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *slot = t.elapsed().as_secs_f64();
    out
}

/// Runs every stage up to `config.stage` on a task, placing the base poses with `method`.
///
/// # Example
/// ```
/// use reachplan::plan::{self, CoverPlacement, PlanConfig, Stage};
///
/// let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
/// let task = reachplan::task::scenarios::scenario("wing-one-side")?;
/// let config = PlanConfig { stage: Stage::Cluster, ..PlanConfig::default() };
/// let outcome = plan::run(&robot, &task, &config, &CoverPlacement, &|_, _, _| {})?;
/// assert_eq!(outcome.plan.clusters.len(), 1); // one base pose robust to ±2 cm, ±1° (the paper: 2)
/// # Ok::<(), reachplan::Error>(())
/// ```
pub fn run(
    robot: &Robot,
    task: &Task,
    config: &PlanConfig,
    method: &dyn PlacementMethod,
    progress: Progress,
) -> Result<Outcome> {
    let t_all = Instant::now();
    let mut timing = Timing::default();
    // Everything that can be checked without the databases is checked before they are built.
    config.validate()?;
    // Sequencing and motion time the arm's moves: an arm without its rates is refused before
    // anything is computed (the placement needs none).
    if config.stage >= Stage::Sequence {
        trajectory::limits_for(robot, config.motion.limits)?;
    }
    // A stand-in tool that no hole holds is refused before the placement asks every floor point
    // in vain.
    if config.stage >= Stage::Motion && config.motion.drill_cycle.is_on() && stand_in_misses_holes(robot) {
        return Err(Error::InvalidRobot {
            robot: robot.name.clone(),
            message: format!("the drilling cycle needs the tool's shapes: it has {STAND_IN_TOOL}"),
        });
    }
    let roll_step = config.roll_step()?;
    let frame = RobotFrame::of(robot)?;
    let scene = scene_of(task, config)?;
    // The floor stage, the placement and the base paths keep the footprint `base_margin_m` from
    // the scene: they see it grown by that much (the collision model adds the margin itself).
    let full_robot = robot;
    let grown = footprint_grown(robot, config.collision.base_margin_m);
    let robot = &grown;
    // A floor that the footprint blocks everywhere is reported before the databases are built.
    let floor = timed(&mut timing.floor_s, || FloorGrid::new(&scene, &frame, robot.base.as_ref()))?;
    // The home pose is checked before anything is computed: every trajectory starts and ends
    // there (against the scene too when the plan goes through motion).
    robot.check_home_limits()?;
    let model = timed(&mut timing.collision_setup_s, || collision_model(full_robot, &scene, config))?;
    model.check_home(full_robot, config.stage >= Stage::Motion)?;
    let (databases, cached) = timed(&mut timing.database_s, || databases(full_robot, config, progress))?;
    timing.database_cached = cached;
    let t_plan = Instant::now();
    let tips = tool_tips(&task.targets, config.standoff_m);
    let regions = timed(&mut timing.region_s, || regions(&databases, &task.targets, &tips, config))?;
    let reach = Reach { regions: &regions, databases: &databases, frame: &frame, robot, roll_step };
    let bigraph = timed(&mut timing.bigraph_s, || {
        Bigraph::build(&task.targets, &tips, floor, reach, config.bigraph.mode)
    })?;
    if !config.allow_unreachable {
        refuse_unreachable(robot, task, &bigraph.unreachable, config)?;
    }
    // The collision model filters the configurations of the placement and the sequence, and
    // checks every move.
    // With the drilling cycle, a configuration at the pre-pose counts only when the hole is
    // reached from it too (the whole line is planned in the motion stage).
    // (The configuration refuses the cycle without a standoff.)
    let drill = config.stage >= Stage::Motion && config.motion.drill_cycle.is_on();
    // (`is_free` answers the turns of one IK branch once.)
    let accept = |base: &BasePose, t: usize, q: &Joints| {
        model.is_free(base, q, None)
            && (!drill || {
                let hole = hole_of(&task.targets[t], &model);
                drill::drills(robot, &model, base, q, &hole)
            })
    };
    // Base poses keep out of the keep-out areas too; base paths may cross them.
    let floor_obstacles = scene.parking_obstacles(robot.base.as_ref().map_or(0.0, |b| b.height_m));
    let inputs = PlacementInputs {
        robot,
        targets: &task.targets,
        tips: &tips,
        bigraph: &bigraph,
        databases: &databases,
        scene: &scene,
        floor: &floor_obstacles,
        frame: &frame,
        azimuth_width: regions.iter().map(|r| r.azimuth_width).fold(f64::INFINITY, f64::min),
        roll_step,
        accept: &accept,
        tolerance: config.base_tolerance,
        seed: config.seed,
        allow_unreachable: config.allow_unreachable,
        reach_memo: &ReachMemo::default(),
    };
    let mut placement = timed(&mut timing.placement_s, || method.place(&inputs, config))?;
    timing.cover_s = placement.timing.cover_s;
    timing.azimuth_split_s = placement.timing.split_s;
    timing.robust_reach_s = placement.timing.robust_reach_s;
    timing.refine_s = placement.timing.refine_s;
    timing.margin_s = placement.timing.margin_s;
    timing.ik_check_s = placement.timing.ik_check_s;
    let unreachable = unreachable_after_placement(robot, task, &bigraph, &placement, config)?;
    // The robustness figure depends on the clusters only: it is measured alongside the
    // sequence and the motion, sharing the cores with them.
    let clusters = &placement.clusters.clusters;
    let own_sequence = placement.sequence.take();
    // Each visit's drilling line, checked in the sequence and taken by the motion stage.
    let motion_params = (config.motion.depth_m, config.motion.line_tolerance_m);
    let approaches = approach::Approaches::new(robot, &model, &task.targets, motion_params);
    let ((robustness, robustness_s), planned) = rayon::join(
        || {
            let mut s = 0.0;
            let r = timed(&mut s, || robustness(&inputs, clusters, config));
            (r, s)
        },
        || -> Result<_> {
            let sequence = match (config.stage >= Stage::Sequence, own_sequence) {
                (false, _) => None,
                (true, Some(own)) => Some(own),
                (true, None) => {
                    let verify = drill.then_some(&approaches);
                    Some(sequence(&inputs, clusters, config, verify, &mut timing)?)
                }
            };
            let trajectory = match (&sequence, config.stage >= Stage::Motion) {
                (Some(s), true) => Some(timed(&mut timing.motion_s, || {
                    let t = motion(&inputs, (&model, &approaches), clusters, s, config, progress)?;
                    let near = (config.collision.margin_m + NEAR_CAP_ABOVE_MARGIN_M).min(CLEARANCE_CAP_M);
                    let c = clearances(&model, &t.samples, &s.visits, &task.targets, near);
                    Ok::<_, Error>((t, c))
                })?),
                _ => None,
            };
            Ok((sequence, trajectory))
        },
    );
    timing.robustness_s = robustness_s;
    let (sequence, trajectory) = planned?;
    let (plan, timeline) = assemble(
        full_robot,
        task,
        config,
        regions,
        &bigraph,
        (placement, robustness),
        unreachable,
        sequence,
        trajectory,
    );
    // Planning counts the floor grid too, though it was made before the databases.
    timing.planning_s = t_plan.elapsed().as_secs_f64() + timing.floor_s;
    timing.total_s = t_all.elapsed().as_secs_f64();
    Ok(Outcome { plan, timing, databases, bigraph, timeline })
}

/// The robot with its base footprint grown by `m` (the base's clearance from the scene).
fn footprint_grown(robot: &Robot, m: f64) -> Robot {
    let mut r = robot.clone();
    if let Some(b) = r.base.as_mut() {
        b.footprint = b.footprint.grown(m);
    }
    r
}

/// The task's scene with the configuration's floor grid.
fn scene_of(task: &Task, config: &PlanConfig) -> Result<Scene> {
    let mut scene = task.scene.clone();
    if let Some(g) = config.bigraph.grid_m {
        scene.floor.grid_m = g;
    }
    scene.floor.validate("scene").map_err(|e| match (e, config.bigraph.grid_m) {
        // The grid spacing came from the configuration: name it there.
        (Error::Parse { message, .. }, Some(_)) => Error::param("bigraph.grid_m", message),
        (e, _) => e,
    })?;
    Ok(scene)
}

/// ② The databases, one per polar band, from the cache (built when missing); and whether every
/// one was a cache hit.
fn databases(robot: &Robot, config: &PlanConfig, progress: Progress) -> Result<(Vec<ReachDatabase>, bool)> {
    let cache = config.cache_dir.clone().unwrap_or_else(reach::file::cache_dir);
    let mut databases = Vec::new();
    let mut cached = true;
    for band in config.reach.bands(config.region.band_width_deg) {
        let (db, outcome) =
            reach::file::load_or_build(robot, &band, &cache, &|d, n| progress("reachability", d, n))?;
        cached &= outcome == CacheOutcome::Hit;
        databases.push(db);
    }
    Ok((databases, cached))
}

/// The fitted region of each band; its Z range from the band's targets unless given.
fn regions(
    databases: &[ReachDatabase],
    targets: &[Target],
    tips: &[DVec3],
    config: &PlanConfig,
) -> Result<Vec<ReachRegion>> {
    let r = &config.region;
    databases
        .iter()
        .map(|db| {
            let band = db.params.polar_deg.map(f64::to_radians);
            let zs: Vec<f64> = targets
                .iter()
                .zip(tips)
                .filter(|(t, _)| t.polar() >= band[0] - 1e-9 && t.polar() <= band[1] + 1e-9)
                .map(|(_, p)| p.z)
                .collect();
            let lo = r.z_min_m.unwrap_or_else(|| zs.iter().copied().fold(f64::INFINITY, f64::min));
            let hi = r.z_max_m.unwrap_or_else(|| zs.iter().copied().fold(f64::NEG_INFINITY, f64::max));
            let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (0.4, 1.2) };
            reach::region::fit(db, &RegionParams { z_min_m: lo, z_max_m: hi, x_min_m: r.x_min_m })
        })
        .collect()
}

/// ⑦ The collision model. With the drilling cycle the bit touches the workpiece only at its own
/// hole ([`Hole`]); without it (the paper's composition) the bit's end is exempt from the
/// workpiece test everywhere where the standoff leaves it inside the hole.
fn collision_model(robot: &Robot, scene: &Scene, config: &PlanConfig) -> Result<CollisionModel> {
    let params = if config.motion.drill_cycle.is_on() {
        config.collision
    } else {
        CollisionParams { tip_exempt_m: (BIT_LENGTH_M - config.standoff_m).max(0.0), ..config.collision }
    };
    CollisionModel::new(robot, scene, params)
}

/// The hole of a target: its point and direction, the model's cylinder radius.
fn hole_of(target: &Target, model: &CollisionModel) -> Hole {
    Hole { point: target.position, direction: target.direction, radius_m: model.params().hole_radius_m }
}

fn listed(task: &Task, list: &[(usize, Unreachable)]) -> Vec<UnreachableTarget> {
    list.iter()
        .map(|(t, why)| UnreachableTarget {
            target: *t,
            name: task.targets[*t].name.clone(),
            why: why.clone(),
        })
        .collect()
}

/// The parts a robot lacks that a plan usually needs, as a hint for an unreachable-targets error:
/// an arm read from a URDF alone has no mount (its root at floor level), no tool and no base;
/// and, where targets have no collision-free configuration with the drilling cycle on, a tool
/// that is the derived stand-in (one capsule from the flange centre to the tip, which no hole's
/// cylinder holds).
fn robot_hint(robot: &Robot, list: &[(usize, Unreachable)], config: &PlanConfig) -> Option<String> {
    let mut missing = Vec::new();
    let drilling = config.stage >= Stage::Motion && config.motion.drill_cycle.is_on();
    if drilling && list.iter().any(|(_, why)| *why == Unreachable::NoFreeConfiguration) && is_stand_in(robot)
    {
        missing.push(STAND_IN_TOOL);
    }
    if robot.mount == crate::robot::Iso3::IDENTITY {
        missing.push("no mount: its arm's root link stands at floor level (--mount or `[mount]`)");
    }
    if robot.tool == crate::robot::Iso3::IDENTITY {
        missing.push("no tool: the tip link is the tool tip (--tool or `[tool]`)");
    }
    if robot.base.is_none() {
        missing.push("no mobile base (--mobile-base ridgeback or `[base]`)");
    }
    (!missing.is_empty()).then(|| format!("robot `{}` has {}", robot.name, missing.join("; ")))
}

/// What a robot whose tool is the derived stand-in lacks for the drilling cycle.
const STAND_IN_TOOL: &str = "a stand-in tool (one 20 mm capsule from the flange centre to the tip) that the \
     drilling cycle cannot put into a hole: give the tool's shapes (`[[geometry.tool]]`, the last a thin bit \
     ending at the tip; `--drill BIT_LENGTH_M,BIT_RADIUS_M` makes a spindle and bit) or plan with --drill-cycle off";

/// Whether the robot's tool shapes are the stand-in derived from its tool offset alone.
fn is_stand_in(robot: &Robot) -> bool {
    robot.tool != crate::robot::Iso3::IDENTITY
        && robot.geometry.tool == crate::robot::RobotGeometry::derived_tool(&robot.tool)
}

/// Whether the tool is the stand-in and its capsule, from the flange centre to the tip, leaves
/// the tool's axis: then no hole's cylinder holds it and no target can be drilled (a tool offset
/// along its own axis keeps the capsule on the hole's axis and is left to the cycle to try).
fn stand_in_misses_holes(robot: &Robot) -> bool {
    let offset = robot.tool.translation;
    let along = offset.normalize_or_zero().dot(robot.tool.transform_vector(DVec3::Z));
    is_stand_in(robot) && offset.length() > 1e-6 && along < 1.0 - 1e-9
}

/// [`Error::UnreachableTargets`] when `list` is not empty.
fn refuse_unreachable(
    robot: &Robot,
    task: &Task,
    list: &[(usize, Unreachable)],
    config: &PlanConfig,
) -> Result<()> {
    if list.is_empty() {
        return Ok(());
    }
    Err(Error::UnreachableTargets {
        total: task.targets.len(),
        targets: listed(task, list),
        robot_hint: robot_hint(robot, list, config),
    })
}

/// The bigraph's unreachable targets and the placement's, ascending; an error for those the
/// placement lost, unless `allow_unreachable`.
fn unreachable_after_placement(
    robot: &Robot,
    task: &Task,
    bigraph: &Bigraph,
    placement: &Placement,
    config: &PlanConfig,
) -> Result<Vec<(usize, Unreachable)>> {
    let lost = &placement.clusters.unreachable;
    if !config.allow_unreachable {
        let new: Vec<(usize, Unreachable)> = lost
            .iter()
            .filter(|(t, _)| bigraph.unreachable.binary_search_by_key(t, |(u, _)| *u).is_err())
            .cloned()
            .collect();
        refuse_unreachable(robot, task, &new, config)?;
    }
    let mut all: Vec<(usize, Unreachable)> = bigraph.unreachable.iter().chain(lost).cloned().collect();
    all.sort_by_key(|(t, _)| *t);
    all.dedup_by_key(|(t, _)| *t);
    Ok(all)
}

/// How many of the clusters' targets are reached from every check pose of the tolerance.
fn robustness(
    inputs: &PlacementInputs,
    clusters: &[crate::cluster::Cluster],
    config: &PlanConfig,
) -> Robustness {
    let per_base = crate::cluster::robustness(inputs, clusters, config.base_tolerance);
    let targets = clusters.iter().map(|c| c.targets.len()).sum();
    let fragile: usize = per_base.iter().map(|r| r.fragile_targets.len()).sum();
    Robustness { tolerance: config.base_tolerance, robust_targets: targets - fragile, targets, per_base }
}

/// ⑥ Base tour, target tours and configuration paths of the clusters.
fn sequence(
    inputs: &PlacementInputs,
    clusters: &[crate::cluster::Cluster],
    config: &PlanConfig,
    approaches: Option<&approach::Approaches>,
    timing: &mut Timing,
) -> Result<Sequence> {
    let s = &config.sequence;
    let params = SequenceParams {
        target_tour: s.target_tour,
        h_scale: s.h_scale,
        roll_step: inputs.roll_step,
        metric: {
            // The time each move will take under the limits the motion obeys.
            let (velocity, acceleration, _) = trajectory::limits_for(inputs.robot, config.motion.limits)?;
            JointMetric::RestToRest { velocity, acceleration }
        },
        seed: config.seed,
        tour_kicks_per_node: s.tour_kicks_per_node,
        roll_refine: s.roll_refine as usize,
        config_search_per_target: s.config_search_per_target,
    };
    let check = |base: &BasePose, t: usize, q: &Joints| approaches.map_or(Ok(()), |a| a.check(base, t, q));
    let (sequence, st) =
        seq::sequence(inputs.robot, inputs.targets, inputs.tips, clusters, &params, (inputs.accept, &check))?;
    timing.tours_s = st.tours_s;
    timing.ik_s = st.ik_s;
    timing.config_path_s = st.config_path_s;
    timing.config_search_s = st.config_search_s;
    Ok(sequence)
}

/// ⑦ Base and arm moves (straight where free, RRT-Connect around obstacles) and their time
/// parameterisation.
fn motion(
    inputs: &PlacementInputs,
    (model, approaches): (&CollisionModel, &approach::Approaches),
    clusters: &[crate::cluster::Cluster],
    sequence: &Sequence,
    config: &PlanConfig,
    progress: Progress,
) -> Result<Trajectory> {
    let (robot, scene) = (inputs.robot, inputs.scene);
    let rrt = config.rrt;
    let planner: ArmPlanner = &|base, a, b| {
        let Some(hit) = model.first_collision_on_segment(base, a, b) else {
            return Ok(vec![*a, *b]);
        };
        let r = rrt_connect(model, base, a, b, &rrt).map_err(|e| e.to_string())?;
        let straight = format!(
            "the straight move collides at {:.0} % ({})",
            100.0 * hit.s,
            model.describe(&hit.contact)
        );
        match r.status {
            RrtStatus::Found => Ok(r.path),
            RrtStatus::BudgetExhausted => {
                Err(format!("{straight}; RRT-Connect found no way round in {} samples", rrt.max_iterations))
            }
            RrtStatus::StartInCollision(c) => Err(format!("its start collides ({})", model.describe(&c))),
            RrtStatus::GoalInCollision(c) => Err(format!("its goal collides ({})", model.describe(&c))),
            RrtStatus::StartOutOfLimits => Err("its start is outside the joint limits".into()),
            RrtStatus::GoalOutOfLimits => Err("its goal is outside the joint limits".into()),
        }
    };
    let approach: ApproachPlanner = &|base, visit| approaches.take(base, visit.target, &visit.joints);
    trajectory::build(
        robot,
        scene,
        clusters,
        &sequence.base_tour,
        &sequence.visits,
        &config.motion,
        Planners {
            arm: planner,
            approach,
            robot_free: &|base, q| model.collides(base, q).is_none(),
            move_free: &|states| states_free(model, inputs, states),
            progress: &|d, n| progress("motion", d, n),
        },
    )
}

/// Whether the robot stays free from each state to the next, base and joints interpolated
/// together in equal steps no robot point moves more than the model's resolution in (the arm's
/// swept bound plus the base's), the footprint clear of the floor obstacles and the whole bit
/// kept from the workpiece (no tip exemption: these moves never drill): the ends first,
/// then the interior coarse to fine, so that a colliding move is usually refused after a few
/// tests.
fn states_free(model: &CollisionModel, inputs: &PlacementInputs, states: &[BodyState]) -> bool {
    let footprint = inputs.robot.base.as_ref().map(|b| &b.footprint);
    let free = |(b, q): &BodyState| {
        footprint.is_none_or(|f| inputs.floor.collision(&f.corners(b)).is_none())
            && model.collides_strict(b, q).is_none()
    };
    let resolution = model.params().resolution_m;
    let mut all = Vec::new();
    for w in states.windows(2) {
        let ((b0, q0), (b1, q1)) = (w[0], w[1]);
        let d = model.swept_bound_m(&q0, &q1) + model.base_swept_bound_m(&b0, &b1);
        let n = ((d / resolution).ceil() as usize).clamp(1, 10_000);
        let turn = crate::robot::wrap_angle(b1.yaw - b0.yaw);
        all.extend((0..n).map(|i| {
            let f = i as f64 / n as f64;
            (
                BasePose::new(b0.x + f * (b1.x - b0.x), b0.y + f * (b1.y - b0.y), b0.yaw + f * turn),
                lerp(&q0, &q1, f),
            )
        }));
    }
    all.extend(states.last().copied());
    let n = all.len();
    if n == 0 {
        return true;
    }
    free(&all[0]) && free(&all[n - 1]) && interior_coarse_to_fine(n - 1, |i| free(&all[i]))
}

/// The plan file from the stages' outputs, and the trajectory's timeline.
#[allow(clippy::too_many_arguments)]
fn assemble(
    robot: &Robot,
    task: &Task,
    config: &PlanConfig,
    regions: Vec<ReachRegion>,
    bigraph: &Bigraph,
    (placement, robustness): (Placement, Robustness),
    unreachable: Vec<(usize, Unreachable)>,
    sequence: Option<Sequence>,
    trajectory: Option<(Trajectory, Clearances)>,
) -> (Plan, Vec<Phase>) {
    let clusters = placement.clusters;
    let (base_tour, mut visits, sequence_metrics) = match sequence {
        Some(s) => (Some(s.base_tour), Some(s.visits), Some(s.metrics)),
        None => (None, None, None),
    };
    // Each visit of a trajectory names its cycle.
    if let (Some(vs), Some(_)) = (visits.as_mut(), &trajectory) {
        vs.iter_mut().for_each(|v| v.cycle = config.motion.visit_cycle());
    }
    let (samples, motion_metrics, timeline) = match trajectory {
        Some((t, c)) => {
            let m = MotionMetrics {
                motion_time_s: t.duration(),
                arm_time_s: t.arm_time_s,
                approach_time_s: t.approach_time_s,
                base_time_s: t.base_time_s,
                whole_body_time_s: t.whole_body_time_s,
                whole_body: config.motion.whole_body,
                dwell_time_s: t.dwell_time_s,
                motion_limits: config.motion.limits,
                unplanned_moves: t.unplanned,
                rrt_moves: t.detours,
                drill_cycle: config.motion.drill_cycle.is_on(),
                feed_time_s: t.feed_time_s,
                motion_lower_bound_s: t.lower_bound_s,
                max_line_deviation_m: t.max_line_deviation_m,
                hole_radius_m: config.collision.hole_radius_m,
                margins: Clearance {
                    scene_m: config.collision.margin_m,
                    self_m: config.collision.self_margin_m,
                    base_m: config.collision.base_margin_m,
                },
                min_clearance: c.at_samples,
                min_clearance_between_samples: c.between_samples,
            };
            (Some(t.samples), Some(m), t.timeline)
        }
        None => (None, None, Vec::new()),
    };
    let plan = Plan {
        format: file::PLAN_FORMAT.into(),
        task: task.name.clone(),
        robot: PlanRobot::of(robot),
        standoff_m: config.standoff_m,
        targets: task.targets.iter().map(PlanTarget::from).collect(),
        unreachable: unreachable.iter().map(|(t, _)| *t).collect(),
        unreachable_reasons: listed(task, &unreachable),
        regions,
        metrics: Metrics {
            clusters: clusters.clusters.len(),
            floor_points: bigraph.floor.points.len() + bigraph.floor.dropped,
            floor_points_blocked: bigraph.floor.dropped,
            bigraph_edges: bigraph.edges(),
            ik_repairs: clusters.ik_repairs,
            refined_away: clusters.refined_away,
            moved_for_margin: clusters.moved_for_margin,
            yaw_repairs: clusters.yaw_repairs,
            banned_floor_points: clusters.banned_floor_points,
            robustness,
            sequence: sequence_metrics,
            motion: motion_metrics,
            method: placement.figures,
        },
        clusters: clusters.clusters,
        cover: clusters.cover,
        base_tour,
        visits,
        trajectory: samples,
    };
    (plan, timeline)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scene class measured first up to a nearer cap gives the full cap's figures, whatever
    /// that cap: below the trajectory's smallest clearance (everything measured again in full),
    /// just above it (most intervals measured again), the plan's own, and nearly the full one.
    #[test]
    fn a_near_cap_changes_no_clearance_figure() {
        let robot = crate::robot::presets::preset("vs087-ridgeback-drill").unwrap();
        let task = crate::task::scenarios::wing();
        let config = PlanConfig::default();
        let out = run(&robot, &task, &config, &CoverPlacement, &|_, _, _| {}).unwrap();
        let model = collision_model(&robot, &scene_of(&task, &config).unwrap(), &config).unwrap();
        let (samples, visits) = (out.plan.trajectory.unwrap(), out.plan.visits.unwrap());
        let full = clearances(&model, &samples, &visits, &task.targets, CLEARANCE_CAP_M);
        let m = out.plan.metrics.motion.unwrap();
        assert_eq!(
            (m.min_clearance, m.min_clearance_between_samples),
            (full.at_samples, full.between_samples)
        );
        let smallest = full.at_samples.scene_m;
        assert!(smallest < 0.03, "{smallest}");
        for near in [0.5 * smallest, smallest + 1e-4, smallest + 0.002, 0.03, 0.045] {
            let c = clearances(&model, &samples, &visits, &task.targets, near);
            assert_eq!((c.at_samples, c.between_samples), (full.at_samples, full.between_samples), "{near}");
        }
    }
}
