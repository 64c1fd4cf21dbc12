//! `reachplan bench compare`: the paper's Table II, measured: reachplan and both baselines on one
//! task, same robot, limits and collision model.

use reachplan::baselines::{self, CompareRow};
use reachplan::motion::trajectory::MotionLimits;
use reachplan::plan::PlanConfig;
use reachplan::task::scenarios;

use super::plan::LimitsArg;
use super::reach::DbArgs;
use crate::outln;

/// Arguments of `reachplan bench compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The built-in scenario (the paper's comparison case is `wing-one-side`).
    #[arg(long, default_value = "wing-one-side")]
    scenario: String,
    /// Motion limits (the paper's motion times are under its code's limits).
    #[arg(long, value_enum, default_value = "paper")]
    motion_limits: LimitsArg,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    db: DbArgs,
    /// Print `{"rows": [{"method", "base_poses", "planning_time_s", "motion_time_s", …}]}`.
    #[arg(long)]
    json: bool,
}

/// The rows as `bench compare --json` prints them.
pub fn rows_json(rows: &[CompareRow]) -> String {
    let rows: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let (b, p, m) = r.method.paper_table_ii();
            serde_json::json!({
                "method": r.method.name(),
                "base_poses": r.base_poses,
                "planning_time_s": r.planning_time_s,
                "motion_time_s": r.motion_time_s,
                "configuration_cost_s": r.configuration_cost,
                "base_travel_m": r.base_travel_m,
                "paper": {"base_poses": b, "planning_time_s": p, "motion_time_s": m},
            })
        })
        .collect();
    serde_json::json!({ "rows": rows }).to_string()
}

/// Runs `reachplan bench compare`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let task = scenarios::scenario(&a.scenario)?;
    let mut config = PlanConfig { reach: a.db.params()?, seed: a.seed, ..PlanConfig::default() };
    config.motion.limits = match a.motion_limits {
        LimitsArg::Full => MotionLimits::Full,
        LimitsArg::Paper => MotionLimits::PaperCode,
    };
    config.rrt.seed = a.seed;
    let rows = baselines::compare(&robot, &task, &config, &|_, _, _| {}, None)?;
    if a.json {
        outln!("{}", rows_json(&rows));
        return Ok(());
    }
    outln!("{}", table_markdown(&rows, &task, &robot.name));
    Ok(())
}

/// Table II as Markdown, the paper's figures beside the measured ones.
pub fn table_markdown(rows: &[CompareRow], task: &reachplan::task::Task, robot: &str) -> String {
    use std::fmt::Write;
    let limits = rows.first().map(|r| r.motion_limits).unwrap_or_default();
    let mut md = format!(
        "Table II on `{}` ({} targets), {robot}, {limits:?} motion limits; planning = everything after the cached \
         database, in this run.\n\n| method | base poses | planning (s) | motion (s) | paper: base poses | paper: \
         planning (s) | paper: motion (s) |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n",
        task.name,
        task.targets.len()
    );
    for r in rows {
        let (b, p, m) = r.method.paper_table_ii();
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {b} | {p:.1} | {m:.1} |",
            r.method.describe(),
            r.base_poses,
            r.planning_time_s,
            r.motion_time_s
        );
    }
    md
}
