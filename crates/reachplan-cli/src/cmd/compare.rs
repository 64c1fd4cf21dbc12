//! `reachplan bench compare`: the paper's Table II, measured: reachplan and both baselines on one
//! task, same robot, limits and collision model.

use reachplan::compare;
use reachplan::motion::trajectory::MotionLimits;
use reachplan::plan::PlanConfig;
use reachplan::task::scenarios;

use super::args::{DbArgs, choice};
use crate::outln;

/// Arguments of `reachplan bench compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The built-in scenario (the paper's comparison case is `wing-one-side`).
    #[arg(long, default_value = "wing-one-side")]
    scenario: String,
    /// Motion limits (the paper's motion times are under its code's limits).
    #[arg(long, default_value = "paper_code", value_parser = choice::<MotionLimits>())]
    motion_limits: MotionLimits,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    db: DbArgs,
    /// Whole-body moves between clusters (`off`: the arm goes home for every base move, the
    /// paper's composition).
    #[arg(long, default_value = "on", value_parser = clap::builder::BoolishValueParser::new(),
          action = clap::ArgAction::Set, value_name = "on|off")]
    whole_body: bool,
    /// Roll step of the IK checks and configuration paths, degrees (`plan`'s default).
    #[arg(long, default_value_t = 30.0)]
    ik_roll_step_deg: f64,
    /// Subdivisions of that step around each chosen roll for a second configuration path
    /// (`plan`'s default; 1: off).
    #[arg(long, default_value_t = 6)]
    roll_refine: u32,
    /// Iterations per target of the configuration-space search (`plan`'s default); the table
    /// is given for it and, beside it, for the task-space tour and its layered graph alone (0).
    #[arg(long, default_value_t = reachplan::plan::config::DEFAULT_CONFIG_SEARCH_PER_TARGET)]
    config_search_per_target: u64,
    /// Print `{"rows": [{"method", "base_poses", "planning_time_s", "motion_time_s", …}],
    /// "task_space_rows": […]}` (`rows` with the configuration-space search, `task_space_rows`
    /// without it).
    #[arg(long)]
    json: bool,
}

/// Runs `reachplan bench compare`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let task = scenarios::scenario(&a.scenario)?;
    let mut config = PlanConfig { reach: a.db.params()?, seed: a.seed, ..PlanConfig::default() };
    config.motion.limits = a.motion_limits;
    // The paper's composition: point-to-point visits at the 0.04 m standoff, no drilling cycle.
    config.motion.drill_cycle = reachplan::motion::trajectory::DrillCycle::Off;
    config.motion.whole_body = a.whole_body;
    config.rrt.seed = a.seed;
    config.ik_roll_step_deg = a.ik_roll_step_deg;
    config.sequence.roll_refine = a.roll_refine;
    // Both sequencing schemes in the same run: the task-space tour and its layered graph
    // (RoboTSP's), then with the configuration-space search.
    config.sequence.config_search_per_target = 0;
    let task_space = compare::compare(&robot, &task, &config, &|_, _, _| {}, None)?;
    config.sequence.config_search_per_target = a.config_search_per_target;
    let rows = compare::compare(&robot, &task, &config, &|_, _, _| {}, None)?;
    if a.json {
        let mut v: serde_json::Value = serde_json::from_str(&compare::rows_json(&rows))?;
        let t: serde_json::Value = serde_json::from_str(&compare::rows_json(&task_space))?;
        v["task_space_rows"] = t["rows"].clone();
        v["config_search_per_target"] = a.config_search_per_target.into();
        outln!("{v}");
        return Ok(());
    }
    outln!("Sequencing: the task-space tour and its layered graph of configurations (RoboTSP's scheme)\n");
    outln!("{}", compare::table_markdown(&task_space, &task, &robot.name));
    outln!(
        "Sequencing: then the configuration-space search ({} iterations per target: order and configurations together)\n",
        a.config_search_per_target
    );
    outln!("{}", compare::table_markdown(&rows, &task, &robot.name));
    Ok(())
}
