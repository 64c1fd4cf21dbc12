//! `reachplan plan` and `reachplan init`: the whole pipeline on a built-in scenario or your own
//! files.

use reachplan::bigraph::BigraphMode;
use reachplan::cluster::ClusterMethod;
use reachplan::compare::{self, Method};
use reachplan::cover::SolverKind;
use reachplan::export::OutputFile;
use reachplan::motion::trajectory::{DrillCycle, MotionLimits, MotionParams};
use reachplan::plan::config::{BigraphConfig, ClusterConfig, RegionConfig, SequenceConfig};
use reachplan::plan::{MotionMetrics, Outcome, Plan, PlanConfig, Stage, Timing};
use reachplan::sequence::plan::TargetTour;
use reachplan::task::{Task, scenarios};
use std::path::{Path, PathBuf};

use super::args::{DbArgs, choice};
use super::progress::Bar;
use super::robot_args::RobotArgs;
use crate::outln;

mod fleet;

/// Arguments of `reachplan plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run configuration (TOML; `reachplan init` writes one). It sets the task, the robot and
    /// every parameter; a planning flag given beside it overrides the file's value for that
    /// key (the summary lists them). `--home-base` and `--home-deg` go in its `[home]` table
    /// instead.
    #[arg(
        long,
        conflicts_with_all = ["scenario", "targets", "scene", "robot", "robot_file", "urdf", "home_base", "home_deg"]
    )]
    config: Option<PathBuf>,
    /// A built-in scenario (default `wing`).
    #[arg(long, conflicts_with_all = ["targets", "scene"])]
    scenario: Option<String>,
    /// Number of targets of the `panel` scenario.
    #[arg(long, default_value_t = 10_000)]
    panel_targets: usize,
    /// Targets file (CSV or JSON).
    #[arg(long, requires = "scene")]
    targets: Option<PathBuf>,
    /// Scene file (JSON).
    #[arg(long, requires = "targets")]
    scene: Option<PathBuf>,
    #[command(flatten)]
    robot: RobotArgs,
    #[command(flatten)]
    db: DbArgs,
    /// Split polar ranges wider than this into bands, degrees.
    #[arg(long, default_value_t = 40.0)]
    band_width_deg: f64,
    /// Lowest target height of the region, m (default: the targets').
    #[arg(long, allow_hyphen_values = true)]
    z_min_m: Option<f64>,
    /// Highest target height of the region, m (default: the targets').
    #[arg(long, allow_hyphen_values = true)]
    z_max_m: Option<f64>,
    /// Safety distance in front of joint 1, m.
    #[arg(long, default_value_t = 0.40)]
    x_min_m: f64,
    /// Floor grid spacing, m (default: the scene's).
    #[arg(long, allow_hyphen_values = true)]
    grid_m: Option<f64>,
    /// How the bigraph decides reach: exact (IK from each floor point) or geometric (the
    /// paper's fitted region).
    #[arg(long, default_value = "exact", value_parser = choice::<BigraphMode>())]
    bigraph: BigraphMode,
    /// The paper's geometric reachable region (`--bigraph geometric`).
    #[arg(long, conflicts_with = "bigraph")]
    paper_region: bool,
    /// Set-cover solver.
    #[arg(long, default_value = "lrg", value_parser = choice::<SolverKind>())]
    solver: SolverKind,
    /// Set-cover time limit, s (a safety net: the work budget decides the cover).
    #[arg(long, default_value_t = 10.0)]
    cover_time_limit_s: f64,
    /// The set cover's work budget, in nonzeros visited: it, not the clock, decides the cover,
    /// so the plan is the same on any machine (10⁸ is about 0.6 s on a 10⁴-target problem).
    #[arg(long, default_value_t = reachplan::plan::config::DEFAULT_COVER_WORK)]
    cover_work: u64,
    /// Split sets by azimuth after the cover, as the paper does, instead of covering with
    /// (floor point, azimuth window) columns.
    #[arg(long)]
    paper_split: bool,
    /// Refinement off the grid: empty the smallest clusters into neighbours moved (±6 cm, ±2.5°)
    /// to a pose that reaches both clusters' targets as they were reached.
    #[arg(long, default_value = "on", value_parser = clap::builder::BoolishValueParser::new(),
          action = clap::ArgAction::Set, value_name = "on|off")]
    refine: bool,
    /// Then move each base pose whose targets are all reached robustly, off the grid, to where
    /// it survives the largest multiple of the localisation tolerance (up to 4×).
    #[arg(long, default_value = "off", value_parser = clap::builder::BoolishValueParser::new(),
          action = clap::ArgAction::Set, value_name = "on|off")]
    maximise_margin: bool,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Roll step of the IK checks, degrees.
    #[arg(long, default_value_t = 30.0)]
    ik_roll_step_deg: f64,
    /// The pre-pose's tool-tip standoff from the target along the direction, m: the drilling
    /// cycle approaches from there; without it the pre-pose is the visit.
    #[arg(long, default_value_t = 0.04)]
    standoff_m: f64,
    /// The drilling cycle at each visit, from its pre-pose along the hole's axis: `drill`
    /// (`on`; G81: rapid to the R-plane, feed to depth, rapid retract), `dwell` (G82: with
    /// `--dwell-s`), `peck` (G83: pecks of `--peck-m`, back to the R-plane after each), `ream`
    /// (G85: feed out to the R-plane too); `off`: point-to-point visits at the standoff (the
    /// paper's composition; the bit's end is then exempt from the workpiece test).
    #[arg(long, default_value = "drill", value_parser = choice::<DrillCycle>())]
    drill_cycle: DrillCycle,
    /// The R-plane's clearance above the surface, m: the cycle feeds from there (rapid from the
    /// pre-pose to it).
    #[arg(long, default_value_t = 0.005)]
    r_plane_m: f64,
    /// The hole's depth below the surface, m (0: the target on the surface).
    #[arg(long, default_value_t = 0.0)]
    depth_m: f64,
    /// Each peck's depth of a `peck` cycle, m.
    #[arg(long, default_value_t = 0.002)]
    peck_m: f64,
    /// Blended transfers: between two holes of a base pose, the retract, the transfer and the
    /// next approach are one motion through a rounded corner above both R-planes, where that is
    /// collision-free (the arm stops only at the holes; the wing's motion 166.6 s instead of
    /// 203.7 s, its planning 1.3× longer). `off` (default): it stops at every pre-pose.
    #[arg(long, default_value = "off", value_parser = clap::builder::BoolishValueParser::new(),
          action = clap::ArgAction::Set, value_name = "on|off")]
    blend_transfers: bool,
    /// Whole-body moves: between clusters the base and the arm move together where that is
    /// collision-free (else the arm goes home for the base move). `off`: the arm goes home for
    /// every base move (the paper's composition).
    #[arg(long, default_value = "on", value_parser = clap::builder::BoolishValueParser::new(),
          action = clap::ArgAction::Set, value_name = "on|off")]
    whole_body: bool,
    /// The feed: the tool tip's speed limit from the R-plane to the hole's depth (and back out,
    /// reaming), m/s.
    #[arg(long, default_value_t = 0.1)]
    approach_speed_m_s: f64,
    /// Plan the reachable targets when some are unreachable.
    #[arg(long)]
    allow_unreachable: bool,
    /// The base's localisation error `xy_m,yaw_deg`: every target must stay reachable
    /// (collision-free IK) from the corners of the box `±xy_m` in x and y, `±yaw_deg` in yaw
    /// around its base pose; the plan reports what each base pose survives. `0,0`: off.
    #[arg(long, default_value = "0.02,1", value_name = "XY_M,YAW_DEG")]
    base_tolerance: String,
    /// Write the plan even when some moves cannot be planned collision-free: they are marked
    /// unplanned in plan.json and get no motion (the trajectory is split into
    /// trajectory.partN.csv pieces). Without it such a run fails and writes nothing.
    #[arg(long)]
    allow_partial: bool,
    /// Stop after this stage (default: every stage that exists).
    #[arg(long, value_parser = choice::<Stage>())]
    stage: Option<Stage>,
    /// Target tour: per cluster through the home point, or the paper's global path.
    #[arg(long, default_value = "per_cluster", value_parser = choice::<TargetTour>())]
    target_tour: TargetTour,
    /// Virtual distance scale h_scale ≥ 1 of the global target tour.
    #[arg(long, default_value_t = 1.0)]
    h_scale: f64,
    /// Iterated-local-search kicks per target of the target tours.
    #[arg(long, default_value_t = 10)]
    tour_kicks_per_node: u64,
    /// Subdivisions of the IK roll step around each chosen roll for a second configuration path (1: off)
    #[arg(long, default_value_t = 6)]
    roll_refine: u32,
    /// Iterations per target of the configuration-space search of each cluster's order and
    /// configurations (0: off: the task-space tour and its configuration path)
    #[arg(long, default_value_t = reachplan::plan::config::DEFAULT_CONFIG_SEARCH_PER_TARGET)]
    config_search_per_target: u64,
    /// Motion limits.
    #[arg(long, default_value = "full", value_parser = choice::<MotionLimits>())]
    motion_limits: MotionLimits,
    /// Dwell at each target (drilling), s.
    #[arg(long, default_value_t = 0.0)]
    dwell_s: f64,
    /// Largest time between trajectory samples, s.
    #[arg(long, default_value_t = 0.02)]
    sample_dt_s: f64,
    /// TOPP-RA grid points per straight piece.
    #[arg(long, default_value_t = 100)]
    topp_grid_points: usize,
    /// Clearance of the arm and tool from the scene and the workpiece, m.
    #[arg(long, default_value_t = 0.01)]
    margin_m: f64,
    /// Clearance of the robot from itself, m.
    #[arg(long, default_value_t = 0.005)]
    self_margin_m: f64,
    /// Clearance of the base from the scene and the workpiece, m.
    #[arg(long, default_value_t = 0.02)]
    base_margin_m: f64,
    /// Radius of the cylinder around a hole's axis inside which the bit may touch the workpiece
    /// during that hole's drilling cycle, m.
    #[arg(long, default_value_t = 0.01)]
    hole_radius_m: f64,
    /// Largest motion of any robot point between two samples of a segment check, m.
    #[arg(long, default_value_t = 0.005)]
    collision_resolution_m: f64,
    /// RRT-Connect samples before giving up on an arm move.
    #[arg(long, default_value_t = 5000)]
    rrt_iterations: usize,
    /// RRT-Connect step, rad.
    #[arg(long, default_value_t = 0.3)]
    rrt_step_rad: f64,
    /// Planning method: reachplan's, or a baseline of the paper's Table II.
    #[arg(long, default_value = "reachplan", value_parser = choice::<Method>())]
    method: Method,
    /// Also run every method of Table II on the task: `compare.json` and a table in the report.
    #[arg(long)]
    compare: bool,
    /// Robots working on the task at once, each a copy of the robot: the targets cut into equal
    /// shares along the part (following where one robot would stand for them), each share to
    /// the robot of the nearest home, each robot planned with the base poses of those before it
    /// kept out, each at its own home (the home moved `--home-spacing-m` to its right per
    /// robot), all on one clock, kept apart by `--robot-separation-m` (timed waits where their
    /// moves would meet; a meeting no wait clears is an error). Writes the fleet's `plan.json`
    /// and `plan.mcap` and each robot's files in `robot_K/`.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    robots: u32,
    /// The smallest distance between two robots' footprints at any moment, m (with `--robots`).
    #[arg(long, default_value_t = 0.3)]
    robot_separation_m: f64,
    /// The distance between neighbouring robots' homes, m (with `--robots`; default: the
    /// footprint's diagonal plus the separation, so that each can turn at home).
    #[arg(long)]
    home_spacing_m: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "reachplan-out")]
    out: PathBuf,
    /// Print a JSON summary instead of text.
    #[arg(long)]
    json: bool,
    /// No progress bars and no summary (errors still go to stderr).
    #[arg(long)]
    quiet: bool,
}

fn load_task(a: &Args) -> anyhow::Result<Task> {
    if let (Some(t), Some(s)) = (&a.targets, &a.scene) {
        return Ok(Task::from_files(t, s)?);
    }
    Ok(match a.scenario.as_deref().unwrap_or("wing") {
        "panel" => scenarios::panel(a.panel_targets)?,
        name => scenarios::scenario(name)?,
    })
}

/// Runs `reachplan plan`.
pub fn run(a: Args, given: &std::collections::BTreeSet<String>) -> anyhow::Result<()> {
    // Found out now rather than after the planning, when the first file is written.
    anyhow::ensure!(
        !a.out.exists() || a.out.is_dir(),
        "{}: exists and is not a folder (--out names the output folder)",
        a.out.display()
    );
    // The home resolves here, once, before the pipeline: flag or `[home]` over the scene's over
    // the robot's own.
    let run = match &a.config {
        Some(path) => {
            let c = reachplan::config::RunConfig::load(path)?;
            let source = path.display().to_string();
            let (config, overrides) =
                super::config_flags::overlay(&c.plan, &config_from_flags(&a)?, given, &source)?;
            let task = c.task()?;
            Run {
                robot: c.robot_at_home(&task)?,
                task,
                config,
                method: if given.contains("method") { a.method } else { c.method },
                files: (c.targets_path(), c.scene_path()),
                overrides: Some((source, overrides)),
            }
        }
        None => {
            // The parameters first: a bad flag is reported before any file is read.
            let config = config_from_flags(&a)?;
            let robot = a.robot.load("vs087-ridgeback-drill")?;
            let task = load_task(&a)?;
            let scene = match &a.scene {
                Some(p) => p.display().to_string(),
                None => format!("built-in {}", task.name),
            };
            let home = a.robot.urdf_parts.home_override()?;
            Run {
                robot: reachplan::plan::config::resolve_home(robot, &task.scene, &scene, &home)?,
                task,
                config,
                method: a.method,
                files: (a.targets.clone(), a.scene.clone()),
                overrides: None,
            }
        }
    };
    finish(a, run)
}

/// What a run plans, from a configuration file or the flags.
struct Run {
    robot: reachplan::robot::Robot,
    task: Task,
    config: PlanConfig,
    method: Method,
    /// The targets and scene files, where the task came from files.
    files: (Option<PathBuf>, Option<PathBuf>),
    /// With `--config`: the file, and the flags that overrode its keys.
    overrides: Option<(String, Vec<String>)>,
}

/// Names the file an error of the pipeline is about (see [`reachplan::plan::describe_error`]).
fn attribute(
    e: reachplan::Error,
    (targets, scene): &(Option<PathBuf>, Option<PathBuf>),
    robot: &reachplan::robot::Robot,
) -> anyhow::Error {
    anyhow::anyhow!(reachplan::plan::describe_error(&e, targets.as_deref(), scene.as_deref(), robot))
}

/// `base (x, y) m, yaw … from …; arm (…)° from …`.
fn home_line(robot: &reachplan::robot::Robot) -> String {
    let (b, q) = (robot.home.base, robot.home.arm);
    let arm: Vec<String> = q.iter().map(|v| format!("{:.1}", v.to_degrees())).collect();
    format!(
        "base ({:+.2}, {:+.2}) m, yaw {:+.1}° from {}; arm ({})° from {}",
        b.x,
        b.y,
        b.yaw.to_degrees(),
        robot.home_source.base,
        arm.join(", "),
        robot.home_source.arm
    )
}

fn config_from_flags(a: &Args) -> anyhow::Result<PlanConfig> {
    let c = PlanConfig {
        stage: a.stage.unwrap_or(Stage::Motion),
        seed: a.seed,
        ik_roll_step_deg: a.ik_roll_step_deg,
        standoff_m: a.standoff_m,
        allow_unreachable: a.allow_unreachable,
        base_tolerance: {
            let [xy_m, yaw_deg] = super::args::parse_list::<2>(&a.base_tolerance, "--base-tolerance")?;
            reachplan::robot::BaseTolerance { xy_m, yaw_deg }
        },
        reach: a.db.params()?,
        region: RegionConfig {
            band_width_deg: a.band_width_deg,
            z_min_m: a.z_min_m,
            z_max_m: a.z_max_m,
            x_min_m: a.x_min_m,
        },
        bigraph: BigraphConfig {
            mode: if a.paper_region { BigraphMode::Geometric } else { a.bigraph },
            grid_m: a.grid_m,
        },
        cluster: ClusterConfig {
            method: if a.paper_split { ClusterMethod::CoverThenSplit } else { ClusterMethod::AzimuthColumns },
            solver: a.solver,
            cover_time_limit_s: a.cover_time_limit_s,
            cover_work: a.cover_work,
            refine: a.refine,
            maximise_margin: a.maximise_margin,
        },
        sequence: SequenceConfig {
            target_tour: a.target_tour,
            h_scale: a.h_scale,
            tour_kicks_per_node: a.tour_kicks_per_node,
            roll_refine: a.roll_refine,
            config_search_per_target: a.config_search_per_target,
        },
        motion: MotionParams {
            limits: a.motion_limits,
            dwell_s: a.dwell_s,
            sample_dt_s: a.sample_dt_s,
            topp_grid_points: a.topp_grid_points,
            allow_partial: a.allow_partial,
            drill_cycle: a.drill_cycle,
            whole_body: a.whole_body,
            approach_speed_m_s: a.approach_speed_m_s,
            r_plane_m: a.r_plane_m,
            depth_m: a.depth_m,
            peck_m: a.peck_m,
            blend_transfers: a.blend_transfers,
            ..MotionParams::default()
        },
        collision: reachplan::motion::collision::CollisionParams {
            margin_m: a.margin_m,
            self_margin_m: a.self_margin_m,
            base_margin_m: a.base_margin_m,
            hole_radius_m: a.hole_radius_m,
            resolution_m: a.collision_resolution_m,
            ..PlanConfig::default().collision
        },
        rrt: reachplan::motion::rrt::RrtParams {
            seed: a.seed,
            max_iterations: a.rrt_iterations,
            step_rad: a.rrt_step_rad,
            ..Default::default()
        },
        cache_dir: None,
    };
    c.validate()?;
    Ok(c)
}

fn finish(a: Args, run: Run) -> anyhow::Result<()> {
    if a.robots > 1 {
        return fleet::finish(a, run);
    }
    let Run { robot, task, config, method, files, overrides } = run;
    let outcome = run_with_bars(&robot, &task, &config, method, a.quiet || a.json)
        .map_err(|e| attribute(e, &files, &robot))?;
    let comparison = if a.compare {
        let quiet = |_: &str, _: usize, _: usize| {};
        Some(
            compare::compare(&robot, &task, &config, &quiet, Some((method, &outcome)))
                .map_err(|e| attribute(e, &files, &robot))?,
        )
    } else {
        None
    };
    // Everything is computed: now write, each file atomically.
    let files = reachplan::export::files(&outcome, &task, &robot, comparison.as_deref(), &a.out)?;
    reachplan::export::write_all(&a.out, &files)?;
    if a.quiet && !a.json {
        return Ok(());
    }
    if a.json {
        print_json(&a.out, &outcome);
    } else {
        if let Some((file, flags)) = &overrides {
            let by = if flags.is_empty() {
                String::new()
            } else {
                format!("; from the command line: {}", flags.join(", "))
            };
            outln!("config       {file}{by}");
        }
        print_summary(&outcome, &robot, &config, &files, &a.out);
    }
    Ok(())
}

/// Runs the pipeline with one progress bar per stage that reports progress (`hidden`: none
/// shown).
fn run_with_bars(
    robot: &reachplan::robot::Robot,
    task: &Task,
    config: &PlanConfig,
    method: Method,
    hidden: bool,
) -> reachplan::Result<Outcome> {
    let bars = StageBars { bars: std::sync::Mutex::new(Vec::new()), hidden };
    let outcome = compare::run(robot, task, config, method, &|stage, d, n| bars.update(stage, d, n));
    bars.finish();
    outcome
}

/// One bar per stage that reports progress; each shows only after half a second.
struct StageBars {
    /// The stages' bars so far, the current one last.
    bars: std::sync::Mutex<Vec<(String, Bar)>>,
    /// No bar is shown.
    hidden: bool,
}

impl StageBars {
    /// Stage `stage` has done `d` of `n`: a new stage finishes the previous one's bar.
    fn update(&self, stage: &str, d: usize, n: usize) {
        let mut bars = self.bars.lock().unwrap_or_else(|e| e.into_inner());
        if bars.last().is_none_or(|(s, _)| s != stage) {
            if let Some((_, b)) = bars.last() {
                b.finish();
            }
            bars.push((stage.to_string(), Bar::new(stage, self.hidden)));
        }
        if let Some((_, b)) = bars.last() {
            b.update(d, n);
        }
    }

    /// Finishes every bar.
    fn finish(&self) {
        for (_, b) in self.bars.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            b.finish();
        }
    }
}

/// `--json`: the summary as one JSON object.
fn print_json(out: &Path, outcome: &Outcome) {
    let p = &outcome.plan;
    outln!(
        "{}",
        serde_json::json!({
            "out": out, "targets": p.targets.len(), "unreachable": p.unreachable.len(),
            "clusters": p.clusters.len(), "cover": p.cover, "metrics": p.metrics, "timing": outcome.timing,
            "home": p.robot.home,
        })
    );
}

/// The text summary: task, home, clusters, sequence, motion, times and the files written to
/// `out`.
fn print_summary(
    outcome: &Outcome,
    robot: &reachplan::robot::Robot,
    config: &PlanConfig,
    files: &[OutputFile],
    out: &Path,
) {
    let p = &outcome.plan;
    outln!(
        "task         {} on {}: {} targets, {} unreachable",
        p.task,
        p.robot.name,
        p.targets.len(),
        p.unreachable.len()
    );
    outln!("home         {}", home_line(robot));
    print_clusters(p, config);
    if let (Some(order), Some(m)) = (&p.base_tour, &p.metrics.sequence) {
        let names: Vec<String> = order.iter().map(|c| (c + 1).to_string()).collect();
        outln!(
            "sequence     base tour home → {} → home: {:.2} m, {:.1} s; tool path {:.2} m; configuration cost {:.2} s over {} configurations",
            names.join(" → "),
            m.base_travel_m,
            m.base_travel_s,
            m.task_path_m,
            m.configuration_cost,
            m.configurations
        );
    }
    if let Some(m) = &p.metrics.motion {
        let pieces =
            files.iter().filter(|f| f.name.starts_with("trajectory") && f.name.ends_with(".csv")).count();
        let cycle = p
            .visits
            .as_ref()
            .and_then(|v| v.first())
            .and_then(|v| v.cycle)
            .map_or(DrillCycle::Off, |c| c.kind);
        print_motion(m, pieces, cycle);
    }
    print_timing(&outcome.timing);
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    outln!("wrote        {}/{{{}}}", out.display(), names.join(", "));
}

/// The cover (its bound and what emptied or moved clusters) and a line per base pose.
fn print_clusters(p: &Plan, config: &PlanConfig) {
    let emptied = emptied_note(p);
    // With a tolerance the azimuth-window columns hold the targets they reach robustly.
    let robust_columns = !p.metrics.robustness.tolerance.is_zero()
        && config.cluster.method == reachplan::cluster::ClusterMethod::AzimuthColumns;
    let over = if robust_columns { "robust reach" } else { "the bigraph" };
    match p.cover.lower_bound {
        Some(bound) => outln!(
            "clusters     {} base poses (cover {} by {}, lower bound {bound} on {over}, {}{emptied})",
            p.clusters.len(),
            p.cover.cost,
            p.cover.solver,
            p.cover.status
        ),
        None => outln!(
            "clusters     {} base poses ({}, {}: no lower bound)",
            p.clusters.len(),
            p.cover.solver,
            p.cover.status
        ),
    }
    let robust = &p.metrics.robustness;
    for (k, c) in p.clusters.iter().enumerate() {
        outln!(
            "  {:>2}. base ({:+.2}, {:+.2}) m, yaw {:+6.1}°, {} targets, {}",
            k + 1,
            c.base.x,
            c.base.y,
            c.base.yaw.to_degrees(),
            c.targets.len(),
            robust.survives(k).unwrap_or_default()
        );
    }
    outln!("robustness   {}", robust.summary());
}

/// `; … emptied by …; … moved …`: the cover's sets the later steps emptied or moved.
fn emptied_note(p: &Plan) -> String {
    // The IK post-check may empty a cluster by moving its targets to others that reach them
    // beyond what the bigraph (and so its bound) knows.
    let refined = p.metrics.refined_away;
    let emptied = (p.cover.cost as usize).saturating_sub(p.clusters.len() + refined);
    let mut emptied =
        if emptied > 0 { format!("; {emptied} emptied by the IK post-check") } else { String::new() };
    if refined > 0 {
        emptied += &format!("; {refined} emptied by the refinement off the grid");
    }
    let moved = p.metrics.moved_for_margin;
    if moved > 0 {
        emptied += &format!("; {moved} moved off the grid to a larger margin");
    }
    emptied
}

/// The motion's times and clearances, and the unplanned moves of a partial plan (its
/// trajectory in `pieces` files).
fn print_motion(m: &MotionMetrics, pieces: usize, cycle: DrillCycle) {
    outln!(
        "motion       {:.1} s, at least {:.1} s for these moves ({:?} limits): transfers {:.1} s, drilling cycles {:.1} s (feed {:.1} s), base {:.1} s, base and arm together {:.1} s, dwell {:.1} s; {} arm moves around obstacles (RRT-Connect)",
        m.motion_time_s,
        m.motion_lower_bound_s,
        m.motion_limits,
        m.arm_time_s,
        m.approach_time_s,
        m.feed_time_s,
        m.base_time_s,
        m.whole_body_time_s,
        m.dwell_time_s,
        m.rrt_moves,
    );
    let (c, g) = (&m.min_clearance, &m.margins);
    outln!(
        "clearance    smallest {:.1} mm to the scene, {:.1} mm within the robot, {:.1} mm around the base (margins {:.0}, {:.0}, {:.0} mm); drilling cycle {}",
        1e3 * c.scene_m,
        1e3 * c.self_m,
        1e3 * c.base_m,
        1e3 * g.scene_m,
        1e3 * g.self_m,
        1e3 * g.base_m,
        cycle,
    );
    if !m.unplanned_moves.is_empty() {
        outln!(
            "PARTIAL      {} move(s) could not be planned and have no motion (the trajectory is split into {} pieces):",
            m.unplanned_moves.len(),
            pieces
        );
        for u in &m.unplanned_moves {
            outln!("             {} at t = {:.2} s", u.describe(), u.at_s);
        }
    }
}

/// The database's time and the planning time by stage.
fn print_timing(t: &Timing) {
    outln!(
        "time         database {:.3} s{}, planning {:.1} ms (bigraph {:.1}, cover {:.1}, robust reach {:.1}, split {:.1}, IK check {:.1}, refinement {:.1}, margin {:.1}, robustness {:.1}, tours {:.1}, IK {:.1}, configuration path {:.1}, motion {:.1})",
        t.database_s,
        if t.database_cached { " (cached)" } else { " (built)" },
        t.planning_s * 1e3,
        t.bigraph_s * 1e3,
        t.cover_s * 1e3,
        t.robust_reach_s * 1e3,
        t.azimuth_split_s * 1e3,
        t.ik_check_s * 1e3,
        t.refine_s * 1e3,
        t.margin_s * 1e3,
        t.robustness_s * 1e3,
        t.tours_s * 1e3,
        t.ik_s * 1e3,
        t.config_path_s * 1e3,
        t.motion_s * 1e3
    );
}

/// Arguments of `reachplan init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// Where to write the annotated configuration (default `reachplan.toml`; with
    /// `--robot-from-urdf`, `robot.toml`).
    out: Option<PathBuf>,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
    /// Write a robot description file for this URDF instead: the arm from the URDF; the mount,
    /// tool, base, home and limits from the flags below (the same flags as `plan --urdf`).
    #[arg(long, value_name = "URDF")]
    robot_from_urdf: Option<PathBuf>,
    #[command(flatten)]
    parts: super::robot_args::UrdfParts,
}

/// Writes the annotated run configuration, or a robot description file for a URDF.
pub fn init(a: InitArgs) -> anyhow::Result<()> {
    let default = if a.robot_from_urdf.is_some() { "robot.toml" } else { "reachplan.toml" };
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(default));
    anyhow::ensure!(!out.exists() || a.force, "{} exists (pass --force to overwrite)", out.display());
    let Some(urdf) = &a.robot_from_urdf else {
        if let Some(flag) = a.parts.first_given() {
            anyhow::bail!("{flag} describes a URDF arm: it needs --robot-from-urdf");
        }
        reachplan::io::write_atomic(&out, reachplan::config::TEMPLATE.as_bytes())?;
        outln!("wrote {}: edit it, then run `reachplan plan --config {}`", out.display(), out.display());
        return Ok(());
    };
    // The URDF must read before anything is written.
    reachplan::robot::SerialChain::from_urdf_file(urdf, a.parts.tip_link.as_deref())?;
    match super::robot_args::init_robot_file(&a.parts, urdf, &out)? {
        None => outln!(
            "wrote {}: check it, then run `reachplan plan --robot-file {}`",
            out.display(),
            out.display()
        ),
        Some(missing) => {
            outln!("wrote {}, which does not plan through motion yet — fill it in: {missing}", out.display())
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    #[test]
    fn the_flags_defaults_are_the_librarys_defaults() {
        let cli = crate::Cli::try_parse_from(["reachplan", "plan"]).unwrap();
        let crate::Command::Plan(args) = cli.command else { panic!("not plan") };
        let mut from_flags = super::config_from_flags(&args).unwrap();
        // The flags' RRT seed follows --seed; the library's default seeds are both 0.
        from_flags.rrt.seed = 0;
        assert_eq!(from_flags, reachplan::plan::PlanConfig::default());
    }
}
