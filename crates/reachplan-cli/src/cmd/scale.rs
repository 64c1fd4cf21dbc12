//! `reachplan bench scale`: the `panel` scenario at growing sizes through clustering,
//! sequencing or motion, with time per stage and peak memory per size.
//!
//! Each size runs in a child process of the same binary (`bench scale --one N`), which prints
//! one JSON line with its stage times and its own peak resident set size (`VmHWM` of
//! `/proc/self/status`, read after the plan is built): the parent's allocations and the other
//! sizes never count. The reachability database is loaded (or built) by the parent first, so
//! the children find it in the cache and its build time and memory are not part of a size.

use anyhow::Context;
use reachplan::bigraph::BigraphMode;
use reachplan::cover::SolverKind;
use reachplan::plan::config::{BigraphConfig, ClusterConfig};
use reachplan::plan::{self, CoverPlacement, PlanConfig};

use super::args::choice;
use reachplan::task::scenarios;
use std::process::Command;

use crate::outln;

/// Stages that can end a scale run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScaleStage {
    /// Bigraph, cover, azimuth split and base poses.
    Cluster,
    /// Also base tour, target tours, IK and configuration paths.
    Sequence,
    /// Through motion with `plan`'s defaults (the IK-exact bigraph, robust placement, the
    /// refinement, the configuration-space search, the drilling cycle, every move planned and
    /// its clearances measured); `--grid-m`, `--solver` and `--cover-time-limit-s` are not
    /// used.
    Motion,
}

/// Arguments of `reachplan bench scale`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Panel sizes (targets).
    #[arg(long, default_value = "10000,100000,1000000", value_delimiter = ',')]
    sizes: Vec<usize>,
    /// The last stage to run.
    #[arg(long, value_enum, default_value = "sequence")]
    stage: ScaleStage,
    /// Floor grid spacing, m.
    #[arg(long, default_value_t = 0.05)]
    grid_m: f64,
    /// Set-cover solver (`plan`'s is `lrg`, which its work budget decides as the greedy's own
    /// rule decides `greedy`).
    #[arg(long, default_value = "greedy", value_parser = choice::<SolverKind>())]
    solver: SolverKind,
    /// Set-cover time limit, s.
    #[arg(long, default_value_t = 10.0)]
    cover_time_limit_s: f64,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object per size (one per line) instead of a table.
    #[arg(long)]
    json: bool,
    /// Run one size in this process and print its JSON line (what the parent spawns).
    #[arg(long, hide = true)]
    one: Option<usize>,
}

fn config(a: &Args) -> PlanConfig {
    if a.stage == ScaleStage::Motion {
        return PlanConfig { stage: plan::Stage::Motion, seed: a.seed, ..PlanConfig::default() };
    }
    PlanConfig {
        stage: match a.stage {
            ScaleStage::Cluster => plan::Stage::Cluster,
            ScaleStage::Sequence | ScaleStage::Motion => plan::Stage::Sequence,
        },
        // The geometric bigraph without the tolerance or the refinement: the stages whose scaling
        // this measures (IK per edge and robust reach are `bench robust`'s, at 10⁴).
        bigraph: BigraphConfig { mode: BigraphMode::Geometric, grid_m: Some(a.grid_m) },
        base_tolerance: reachplan::robot::BaseTolerance::ZERO,
        cluster: ClusterConfig {
            solver: a.solver,
            cover_time_limit_s: a.cover_time_limit_s,
            refine: false,
            maximise_margin: false,
            ..ClusterConfig::default()
        },
        seed: a.seed,
        ..PlanConfig::default()
    }
}

/// `VmHWM` (peak resident set size) of this process, bytes.
pub(crate) fn peak_rss_bytes() -> anyhow::Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status")
        .context("peak memory is read from /proc/self/status, which only Linux has")?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:")).context("no VmHWM in /proc/self/status")?;
    let kb: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .context("VmHWM is not a number of kB")?;
    Ok(kb * 1024)
}

/// User plus system CPU time of this process, s (`/proc/self/stat`, in clock ticks of 1/100 s,
/// Linux's `USER_HZ`).
pub(crate) fn cpu_seconds() -> anyhow::Result<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").context("reading /proc/self/stat")?;
    // Fields after the command name (which may hold spaces) start at the state, field 3.
    let rest = stat.rsplit_once(')').context("no command name in /proc/self/stat")?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| -> anyhow::Result<f64> {
        Ok(f.get(k - 3).context("/proc/self/stat is short")?.parse::<f64>()?)
    };
    Ok((ticks(14)? + ticks(15)?) / 100.0)
}

/// FNV-1a, 64 bits: a digest of the plan file that equal runs share.
fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The load average over 1, 5 and 15 minutes, as `/proc/loadavg` gives it.
pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// One size in this process: the JSON line.
fn one(a: &Args, n: usize) -> anyhow::Result<serde_json::Value> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let task = scenarios::panel(n)?;
    // Through motion, the scene's home, as `plan --scenario panel` takes it (the trajectory
    // starts there); the other stages keep the robot's own, as before.
    let robot = if a.stage == ScaleStage::Motion {
        reachplan::plan::config::resolve_home(robot, &task.scene, "panel", &Default::default())?
    } else {
        robot
    };
    let o = plan::run(&robot, &task, &config(a), &CoverPlacement, &|_, _, _| {})?;
    let peak = peak_rss_bytes()?;
    let cpu = cpu_seconds()?;
    let p = &o.plan;
    let t = &o.timing;
    let seq = p.metrics.sequence.as_ref();
    Ok(serde_json::json!({
        "targets": p.targets.len(),
        "unreachable": p.unreachable.len(),
        "base_poses": p.clusters.len(),
        "cover": p.cover,
        "floor_points": p.metrics.floor_points,
        "bigraph_edges": p.metrics.bigraph_edges,
        "configurations": seq.map(|s| s.configurations),
        "configuration_cost": seq.map(|s| s.configuration_cost),
        "refused_configurations": seq.map(|s| s.refused_configurations),
        "robust_targets": p.metrics.robustness.robust_targets,
        "unplanned_moves": p.metrics.motion.as_ref().map(|m| m.unplanned_moves.len()),
        "motion_time_s": p.metrics.motion.as_ref().map(|m| m.motion_time_s),
        "timing": {
            "floor_s": t.floor_s,
            "bigraph_s": t.bigraph_s,
            "cover_s": t.cover_s,
            "split_s": t.azimuth_split_s,
            "ik_check_s": t.ik_check_s,
            "tours_s": t.tours_s,
            "ik_s": t.ik_s,
            "config_path_s": t.config_path_s,
            "robust_reach_s": t.robust_reach_s,
            "refine_s": t.refine_s,
            "robustness_s": t.robustness_s,
            "config_search_s": t.config_search_s,
            "motion_s": t.motion_s,
            "planning_s": t.planning_s,
        },
        "peak_rss_bytes": peak,
        "cpu_s": cpu,
        "plan_digest": digest(p.to_json().as_bytes()),
    }))
}

/// Runs `reachplan bench scale`.
pub fn run(a: Args) -> anyhow::Result<()> {
    if let Some(n) = a.one {
        outln!("{}", one(&a, n)?);
        return Ok(());
    }
    anyhow::ensure!(
        std::path::Path::new("/proc/self/status").exists(),
        "bench scale reads peak memory from /proc/<pid>/status, which only Linux has"
    );
    anyhow::ensure!(!a.sizes.is_empty(), "--sizes: give at least one size");
    // The database into the cache first: the children then only load it.
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let c = config(&a);
    let cache = reachplan::reach::file::cache_dir();
    for band in c.reach.bands(c.region.band_width_deg) {
        reachplan::reach::file::load_or_build(&robot, &band, &cache, &|_, _| {})?;
    }
    let exe = std::env::current_exe().context("finding the reachplan binary")?;
    let stage = match a.stage {
        ScaleStage::Cluster => "cluster",
        ScaleStage::Sequence => "sequence",
        ScaleStage::Motion => "motion",
    };
    if !a.json {
        let settings = if a.stage == ScaleStage::Motion {
            "plan's defaults".to_string()
        } else {
            format!("grid {} m, solver {}", a.grid_m, a.solver)
        };
        outln!(
            "Panel scenario through {stage} (vs087-ridgeback-drill, {settings}, seed {}; {} threads; load average {} at the start)",
            a.seed,
            rayon::current_num_threads(),
            load_average()
        );
        outln!(
            "| targets | base poses | bigraph (s) | cover (s) | robust reach (s) | split + IK check (s) | tours (s) | IK (s) | configuration path (s) | motion (s) | total (s) | CPU (s) | peak memory (MiB) |"
        );
        outln!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    }
    let mut rows = Vec::new();
    for &n in &a.sizes {
        let out = Command::new(&exe)
            .args(["bench", "scale", "--one", &n.to_string(), "--stage", stage])
            .args(["--grid-m", &a.grid_m.to_string(), "--solver", a.solver.name()])
            .args(["--cover-time-limit-s", &a.cover_time_limit_s.to_string(), "--seed", &a.seed.to_string()])
            .output()
            .with_context(|| format!("running {} for {n} targets", exe.display()))?;
        anyhow::ensure!(out.status.success(), "{n} targets: {}", String::from_utf8_lossy(&out.stderr).trim());
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)
            .with_context(|| format!("{n} targets: the child's output is not JSON"))?;
        if a.json {
            outln!("{v}");
        } else {
            let t = &v["timing"];
            let s = |k: &str| t[k].as_f64().unwrap_or(0.0);
            outln!(
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {:.0} |",
                v["targets"],
                v["base_poses"],
                s("floor_s") + s("bigraph_s"),
                s("cover_s"),
                s("robust_reach_s"),
                s("split_s") + s("ik_check_s"),
                s("tours_s"),
                s("ik_s"),
                s("config_path_s"),
                s("motion_s"),
                s("planning_s"),
                v["cpu_s"].as_f64().unwrap_or(0.0),
                v["peak_rss_bytes"].as_f64().unwrap_or(0.0) / (1024.0 * 1024.0)
            );
        }
        rows.push(v);
    }
    if !a.json && rows.len() >= 2 {
        // Growth exponents between consecutive sizes: time ∝ n^a, memory ∝ n^b.
        for w in rows.windows(2) {
            let n = |v: &serde_json::Value| v["targets"].as_f64().unwrap_or(1.0);
            let t = |v: &serde_json::Value| v["timing"]["planning_s"].as_f64().unwrap_or(1.0);
            let c = |v: &serde_json::Value| v["cpu_s"].as_f64().unwrap_or(1.0);
            let m = |v: &serde_json::Value| v["peak_rss_bytes"].as_f64().unwrap_or(1.0);
            let r = (n(&w[1]) / n(&w[0])).ln();
            outln!(
                "growth {} → {} targets: time ∝ n^{:.2}, CPU time ∝ n^{:.2}, peak memory ∝ n^{:.2}",
                w[0]["targets"],
                w[1]["targets"],
                (t(&w[1]) / t(&w[0])).ln() / r,
                (c(&w[1]) / c(&w[0])).ln() / r,
                (m(&w[1]) / m(&w[0])).ln() / r
            );
        }
        outln!("load average {} at the end", load_average());
    }
    Ok(())
}
