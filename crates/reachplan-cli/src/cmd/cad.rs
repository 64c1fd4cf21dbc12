//! `reachplan bench cad`: the wing through motion with its workpiece at CAD resolution (the same
//! surface, its mesh subdivided), against the coarse mesh in the same invocation: the pipeline's
//! stages in this process, then the whole `reachplan plan` command on the task's files (targets
//! CSV, scene JSON, the mesh as binary STL), each mesh in a child process of the same binary that
//! reads the files, plans, writes the output folder and reports its own peak memory.

use reachplan::cover::SolverKind;
use reachplan::plan::{self, CoverPlacement, Outcome, PlanConfig};
use reachplan::task::{Task, scenarios};
use std::path::{Path, PathBuf};

use super::args::{DbArgs, choice};
use crate::outln;

/// Arguments of `reachplan bench cad`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Subdivision levels: each splits every triangle into four (832 triangles; level 5: 851 968).
    #[arg(long, default_value = "5,6", value_delimiter = ',')]
    levels: Vec<u32>,
    /// Set-cover solver.
    #[arg(long, default_value = "lrg", value_parser = choice::<SolverKind>())]
    solver: SolverKind,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    db: DbArgs,
    /// Print one JSON object per mesh (one per line) instead of a table.
    #[arg(long)]
    json: bool,
    /// Only the stages in this process (not the whole command in child processes).
    #[arg(long)]
    stages_only: bool,
    /// (Internal) run `plan` on the files of this folder and print its peak memory.
    #[arg(long, hide = true, value_name = "DIR")]
    whole_command: Option<PathBuf>,
}

/// The wing planned through motion with its mesh subdivided `levels` times: triangles and outcome.
fn wing(config: &PlanConfig, levels: u32) -> anyhow::Result<(usize, Outcome)> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let mut task = scenarios::scenario("wing")?;
    let w = task.scene.workpiece.as_mut().expect("the wing scenario has a workpiece");
    w.mesh = w.mesh.subdivided(levels);
    let triangles = w.mesh.triangles.len();
    Ok((triangles, plan::run(&robot, &task, config, &CoverPlacement, &|_, _, _| {})?))
}

/// Runs `reachplan bench cad`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(dir) = &a.whole_command {
        return whole_command_child(dir, &a);
    }
    stages(&a)?;
    if !a.stages_only {
        whole_commands(&a)?;
    }
    Ok(())
}

/// The stages in this process, one row per mesh.
fn stages(a: &Args) -> anyhow::Result<()> {
    let mut config = PlanConfig { reach: a.db.params()?, seed: a.seed, ..PlanConfig::default() };
    config.cluster.solver = a.solver;
    config.rrt.seed = a.seed;
    if !a.json {
        outln!(
            "Wing through motion (vs087-ridgeback-drill, solver {}, seed {}; {} threads; load average {}), its mesh subdivided",
            a.solver,
            a.seed,
            rayon::current_num_threads(),
            super::scale::load_average()
        );
        outln!(
            "| levels | triangles | collision model (s) | placement (s) | sequence (s) | motion (s) | total (s) | × coarse | base poses | same base poses |"
        );
        outln!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|");
    }
    // The coarse mesh first: the database is then cached for every later run.
    let mut base: Option<Outcome> = None;
    for levels in std::iter::once(0).chain(a.levels.iter().copied().filter(|&l| l > 0)) {
        let (triangles, o) = wing(&config, levels)?;
        let t = &o.timing;
        let coarse = base.as_ref().unwrap_or(&o);
        // The whole run (the cached database's load is milliseconds), collision model included.
        let ratio = t.total_s / coarse.timing.total_s;
        let same = o.plan.clusters.iter().map(|c| c.base).eq(coarse.plan.clusters.iter().map(|c| c.base));
        if a.json {
            outln!(
                "{}",
                serde_json::json!({
                    "levels": levels,
                    "triangles": triangles,
                    "base_poses": o.plan.clusters.len(),
                    "same_base_poses": same,
                    "ratio": ratio,
                    "timing": t,
                })
            );
        } else {
            outln!(
                "| {levels} | {triangles} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {ratio:.2} | {} | {} |",
                t.collision_setup_s,
                t.placement_s,
                t.tours_s + t.ik_s + t.config_path_s,
                t.motion_s,
                t.total_s,
                o.plan.clusters.len(),
                if same { "yes" } else { "no" }
            );
        }
        if base.is_none() {
            base = Some(o);
        }
    }
    Ok(())
}

/// The wing's task as `plan` reads it from files into `dir`: `targets.csv` (full precision),
/// `scene.json` and the workpiece subdivided `levels` times as `wing.stl` (binary, m).
fn write_task_files(task: &Task, levels: u32, dir: &Path) -> anyhow::Result<usize> {
    use std::fmt::Write;
    std::fs::create_dir_all(dir)?;
    let mut csv = String::from("name,x,y,z,dx,dy,dz\n");
    for t in &task.targets {
        let (p, d) = (t.position, t.direction);
        let _ = writeln!(csv, "{},{},{},{},{},{},{}", t.name, p.x, p.y, p.z, d.x, d.y, d.z);
    }
    reachplan::io::write_atomic(&dir.join("targets.csv"), csv.as_bytes())?;
    let s = &task.scene;
    let w = s.workpiece.as_ref().expect("the wing scenario has a workpiece");
    let mesh = w.mesh.subdivided(levels);
    reachplan::io::write_atomic(&dir.join("wing.stl"), &reachplan::task::stl::to_binary_stl(&mesh))?;
    let scene = serde_json::json!({
        "floor_region": { "x": s.floor.x_m, "y": s.floor.y_m, "grid_m": s.floor.grid_m },
        "base_home": s.base_home,
        "arm_home_deg": s.arm_home.map(|q| q.iter().map(|v| v.to_degrees()).collect::<Vec<_>>()),
        "obstacles_boxes": s.obstacles,
        "workpiece_mesh": { "file": "wing.stl" },
    });
    reachplan::io::write_atomic(&dir.join("scene.json"), serde_json::to_string_pretty(&scene)?.as_bytes())?;
    Ok(mesh.triangles.len())
}

/// The child: `reachplan plan --targets DIR/targets.csv --scene DIR/scene.json --out DIR/out
/// --solver S --seed N --quiet`, then one JSON line with this process's peak memory and CPU time.
fn whole_command_child(dir: &Path, a: &Args) -> anyhow::Result<()> {
    use clap::{CommandFactory, FromArgMatches};
    let path = |name: &str| dir.join(name).display().to_string();
    let (solver, seed) = (a.solver.to_string(), a.seed.to_string());
    let argv = ["reachplan", "plan", "--targets", &path("targets.csv"), "--scene", &path("scene.json")];
    let argv = argv.into_iter().map(String::from).chain([
        "--out".into(),
        path("out"),
        "--solver".into(),
        solver,
        "--seed".into(),
        seed,
        "--quiet".into(),
    ]);
    let matches = crate::Cli::command().try_get_matches_from(argv)?;
    let cli = crate::Cli::from_arg_matches(&matches)?;
    let crate::Command::Plan(args) = cli.command else { unreachable!("the arguments name `plan`") };
    let given = matches.subcommand_matches("plan").map(super::config_flags::given).unwrap_or_default();
    super::plan::run(*args, &given)?;
    let mcap = std::fs::metadata(dir.join("out").join(reachplan::export::mcap::FILE))?.len();
    outln!(
        "{}",
        serde_json::json!({
            "peak_rss_bytes": super::scale::peak_rss_bytes()?,
            "cpu_s": super::scale::cpu_seconds()?,
            "plan_mcap_bytes": mcap,
        })
    );
    Ok(())
}

/// The whole command per mesh, each in a child process: wall clock (process start to exit),
/// CPU, peak memory and `plan.mcap`'s size, against the coarse mesh's.
fn whole_commands(a: &Args) -> anyhow::Result<()> {
    use anyhow::Context;
    anyhow::ensure!(
        Path::new("/proc/self/status").exists(),
        "bench cad reads peak memory from /proc/<pid>/status, which only Linux has (--stages-only skips it)"
    );
    let exe = std::env::current_exe().context("finding the reachplan binary")?;
    let task = scenarios::scenario("wing")?;
    let root = std::env::temp_dir().join(format!("reachplan-bench-cad-{}", std::process::id()));
    if !a.json {
        outln!(
            "\nThe whole `reachplan plan --targets targets.csv --scene scene.json --out DIR` (read, plan, write), each mesh in its own process"
        );
        outln!(
            "| levels | triangles | wall (s) | × coarse | CPU (s) | peak memory (MiB) | × coarse | plan.mcap (MB) | × coarse |"
        );
        outln!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    }
    let mut coarse: Option<(f64, f64, f64)> = None;
    for levels in std::iter::once(0).chain(a.levels.iter().copied().filter(|&l| l > 0)) {
        let dir = root.join(format!("levels-{levels}"));
        let triangles = write_task_files(&task, levels, &dir)?;
        let start = std::time::Instant::now();
        let out = std::process::Command::new(&exe)
            .args(["bench", "cad", "--whole-command"])
            .arg(&dir)
            .args(["--solver", &a.solver.to_string(), "--seed", &a.seed.to_string()])
            .output()
            .context("running the plan command")?;
        let wall = start.elapsed().as_secs_f64();
        anyhow::ensure!(
            out.status.success(),
            "the plan command on {} failed: {}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let line = text.lines().last().context("the plan command printed nothing")?;
        let v: serde_json::Value =
            serde_json::from_str(line).context("reading the plan command's figures")?;
        let peak = v["peak_rss_bytes"].as_f64().unwrap_or(0.0);
        let mcap = v["plan_mcap_bytes"].as_f64().unwrap_or(0.0);
        let (w0, p0, m0) = *coarse.get_or_insert((wall, peak, mcap));
        let _ = std::fs::remove_dir_all(&dir);
        if a.json {
            outln!(
                "{}",
                serde_json::json!({
                    "whole_command": true,
                    "levels": levels,
                    "triangles": triangles,
                    "wall_s": wall,
                    "cpu_s": v["cpu_s"],
                    "peak_rss_bytes": peak,
                    "plan_mcap_bytes": mcap,
                    "wall_ratio": wall / w0,
                    "peak_ratio": peak / p0,
                    "plan_mcap_ratio": mcap / m0,
                })
            );
        } else {
            let mib = 1024.0 * 1024.0;
            outln!(
                "| {levels} | {triangles} | {wall:.2} | {:.2} | {:.2} | {:.0} | {:.2} | {:.2} | {:.2} |",
                wall / w0,
                v["cpu_s"].as_f64().unwrap_or(0.0),
                peak / mib,
                peak / p0,
                mcap / 1e6,
                mcap / m0
            );
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    Ok(())
}
