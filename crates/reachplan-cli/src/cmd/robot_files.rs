//! `reachplan bench robot-files DIR`: every robot file of a folder plans a task with the
//! defaults, as a user's first `reachplan plan --robot-file F` would, beside the VS-087 preset
//! in the same run.

use std::path::{Path, PathBuf};

use reachplan::plan::{self, CoverPlacement, PlanConfig};
use reachplan::robot::{Robot, description};

use crate::outln;

/// Arguments of `reachplan bench robot-files`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A folder of robot files: `DIR/*.toml` and `DIR/*/robot.toml` (read in path order).
    dir: PathBuf,
    /// Folders searched for `package://` meshes, before each file's own `arm.package_path`.
    #[arg(long = "package-path", value_name = "DIR")]
    package_path: Vec<PathBuf>,
    /// The task (a built-in scenario).
    #[arg(long, default_value = "wing")]
    scenario: String,
}

/// One arm's row.
struct Row {
    name: String,
    ik: String,
    front: String,
    home: String,
    outcome: Result<(usize, usize, f64), String>,
    planning_s: f64,
}

/// The robot files of `dir`, in path order.
fn robot_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "toml") {
            files.push(p);
        } else if p.join("robot.toml").is_file() {
            files.push(p.join("robot.toml"));
        }
    }
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{}: no *.toml or */robot.toml robot file", dir.display());
    Ok(files)
}

/// The robot of `path`, meshes searched in `package_path` first.
fn read_robot(path: &Path, package_path: &[PathBuf]) -> anyhow::Result<Robot> {
    let (mut file, source, dir) = description::read(path)?;
    super::robot_args::add_package_path(&mut file, package_path)?;
    Ok(file.build_for(&source, &dir, description::Uses::Everything)?.0)
}

/// Plans `task` with `robot` at the defaults (the home resolved as `plan` does).
fn plan_one(robot: Robot, task: &reachplan::task::Task, scenario: &str) -> Row {
    let (front, how) = reachplan::reach::arm_front(&robot);
    let mut row = Row {
        name: robot.name.clone(),
        ik: robot.arm.ik.kind().to_string(),
        front: format!("{:.0}° ({how})", front.to_degrees().round() + 0.0),
        home: String::new(),
        outcome: Err(String::new()),
        planning_s: f64::NAN,
    };
    let home = plan::config::resolve_home(robot, &task.scene, scenario, &Default::default());
    let robot = match home {
        Ok(r) => r,
        Err(e) => {
            row.outcome = Err(e.to_string());
            return row;
        }
    };
    let q: Vec<String> = robot.home.arm.iter().map(|v| format!("{:.0}", v.to_degrees())).collect();
    let from = match &robot.home_source.arm {
        reachplan::robot::HomeSource::Derived { .. } => "derived".to_string(),
        other => other.to_string(),
    };
    row.home = format!("({})° from {from}", q.join(", "));
    let config = PlanConfig::default();
    row.outcome = match plan::run(&robot, task, &config, &CoverPlacement, &|_, _, _| {}) {
        Ok(o) => {
            row.planning_s = o.timing.planning_s;
            let visits = o.plan.visits.as_ref().map_or(0, Vec::len);
            Ok((
                o.plan.clusters.len(),
                visits,
                o.plan.metrics.motion.as_ref().map_or(f64::NAN, |m| m.motion_time_s),
            ))
        }
        Err(e) => Err(plan::describe_error(&e, None, None, &robot)),
    };
    row
}

/// Every robot file of the folder plans the task with the defaults (fresh reachability
/// databases are built where none is cached; their time is not the planning time), after the
/// VS-087 preset as the baseline of the same run: IK solver, where the arm faces at zero, the
/// arm home and where it came from, base poses, targets visited, motion time, or the error.
pub fn run(a: Args) -> anyhow::Result<()> {
    let files = robot_files(&a.dir)?;
    let task = reachplan::task::scenarios::scenario(&a.scenario)?;
    outln!(
        "| robot | IK | faces at zero | arm home | base poses | visits | motion (s) | planning (s) | × VS-087 | error |"
    );
    outln!("|---|---|---|---|---:|---:|---:|---:|---:|---|");
    let baseline = plan_one(reachplan::robot::presets::preset("vs087-ridgeback-drill")?, &task, &a.scenario);
    let base_s = baseline.planning_s;
    let rows = std::iter::once(Ok(baseline)).chain(files.iter().map(|f| {
        read_robot(f, &a.package_path)
            .map(|r| plan_one(r, &task, &a.scenario))
            .map_err(|e| (f.display().to_string(), format!("{e:#}")))
    }));
    let (mut planned, mut total) = (0, 0);
    for row in rows {
        total += 1;
        match row {
            Ok(r) => {
                let (poses, visits, motion, error) = match &r.outcome {
                    Ok((p, v, m)) => (p.to_string(), v.to_string(), format!("{m:.1}"), String::new()),
                    Err(e) => ("–".into(), "–".into(), "–".into(), e.replace('|', "/")),
                };
                planned += usize::from(r.outcome.is_ok());
                outln!(
                    "| {} | {} | {} | {} | {poses} | {visits} | {motion} | {:.2} | {:.1} | {error} |",
                    r.name,
                    r.ik,
                    r.front,
                    r.home,
                    r.planning_s,
                    r.planning_s / base_s
                );
            }
            Err((file, e)) => outln!("| {file} | – | – | – | – | – | – | – | – | {} |", e.replace('|', "/")),
        }
    }
    outln!("\n{planned} of {total} planned (the VS-087 preset included)");
    Ok(())
}
