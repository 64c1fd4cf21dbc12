//! `reachplan bench paper`: the paper's Table I, Fig. 6 and Fig. 7 reproduced, as Markdown plus
//! SVG plots with the paper's figures beside ours.

use reachplan::compare;
use reachplan::cover::SolverKind;
use reachplan::plan::config::{BigraphConfig, ClusterConfig};
use reachplan::plan::{self, CoverPlacement, PlanConfig, Stage};
use reachplan::reach::{ReachDatabase, ReachParams};
use reachplan::report::svg::line_chart;
use reachplan::task::{Task, scenarios};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use crate::outln;

/// Arguments of `reachplan bench paper`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder for `paper.md` and the plots.
    #[arg(long, default_value = "reachplan-out/paper")]
    out: PathBuf,
}

const SOLVERS: [SolverKind; 4] = [SolverKind::Greedy, SolverKind::Lpr, SolverKind::Lrg, SolverKind::Exact];

/// Runs the paper's benchmarks.
pub fn run(a: Args) -> anyhow::Result<()> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    let mut md = String::from(
        "# The paper's benchmarks, reproduced\n\nRobot `vs087-ridgeback-drill`, the built-in wing task; this machine, this run.\n\n",
    );
    // Table I.
    md += "## Table I: reachability database\n\n| voxel (m) | voxels | valid | reachplan (s) | paper voxels | paper (s) |\n|---:|---:|---:|---:|---:|---:|\n";
    for (v, pv, ps) in
        [(0.04, 74004, 1765.2), (0.05, 40204, 943.5), (0.07, 15902, 366.6), (0.10, 6332, 126.1)]
    {
        let t = Instant::now();
        let db =
            ReachDatabase::build(&robot, &ReachParams { voxel_m: v, ..ReachParams::default() }, &|_, _| {})?;
        let _ = writeln!(
            md,
            "| {v} | {} | {} | {:.3} | {pv} | {ps} |",
            db.grid.len(),
            db.valid_count(),
            t.elapsed().as_secs_f64()
        );
    }
    // Fig. 6: clusters and time per solver against the number of targets and the grid size.
    let wing = scenarios::wing();
    // Coarse grids can leave a hole without a floor point: those runs plan the rest and say so.
    let cluster_run =
        |task: &Task, grid: f64, solver: SolverKind| -> anyhow::Result<(usize, f64, f64, usize)> {
            let cfg = PlanConfig {
                stage: Stage::Cluster,
                bigraph: BigraphConfig { grid_m: Some(grid), ..BigraphConfig::default() },
                cluster: ClusterConfig { solver, ..ClusterConfig::default() },
                allow_unreachable: true,
                ..PlanConfig::paper_placement()
            };
            let o = plan::run(&robot, task, &cfg, &CoverPlacement, &|_, _, _| {})?;
            Ok((
                o.plan.clusters.len(),
                o.plan.cover.lower_bound.unwrap_or(0.0),
                o.timing.planning_s * 1e3,
                o.plan.unreachable.len(),
            ))
        };
    let sizes = [50usize, 100, 150, 200, 250, 300, 336];
    let grids = [0.05, 0.075, 0.10, 0.125, 0.15, 0.20];
    let fig = |title: &str,
               xs: &[f64],
               make: &dyn Fn(f64) -> Task,
               grid_of: &dyn Fn(f64) -> f64,
               xl: &str|
     -> anyhow::Result<String> {
        let mut table = format!(
            "| {xl} | {} | lower bound | unreachable |\n|---:|{}---:|---:|\n",
            SOLVERS.map(|s| format!("{s} clusters / ms")).join(" | "),
            "---:|".repeat(SOLVERS.len())
        );
        let mut clusters: Vec<(String, Vec<(f64, f64)>)> =
            SOLVERS.iter().map(|s| (s.to_string(), Vec::new())).collect();
        let mut times = clusters.clone();
        let mut bound = Vec::new();
        for &x in xs {
            let task = make(x);
            let mut cells = Vec::new();
            let mut lb = 0.0f64;
            let mut lost = 0;
            for (k, s) in SOLVERS.iter().enumerate() {
                let (n, b, ms, u) = cluster_run(&task, grid_of(x), *s)?;
                lost = u;
                clusters[k].1.push((x, n as f64));
                times[k].1.push((x, ms));
                lb = lb.max(b);
                cells.push(format!("{n} / {ms:.1}"));
            }
            bound.push((x, lb));
            let _ = writeln!(table, "| {x} | {} | {lb} | {lost} |", cells.join(" | "));
        }
        clusters.push(("lower bound".into(), bound));
        let slug = title.to_lowercase().replace([' ', ','], "-");
        reachplan::io::write_atomic(
            &a.out.join(format!("{slug}-clusters.svg")),
            line_chart(&format!("{title}: clusters"), xl, "base poses", &clusters).as_bytes(),
        )?;
        reachplan::io::write_atomic(
            &a.out.join(format!("{slug}-time.svg")),
            line_chart(&format!("{title}: planning time"), xl, "ms (database excluded)", &times).as_bytes(),
        )?;
        Ok(format!("{table}\n![]({slug}-clusters.svg) ![]({slug}-time.svg)\n\n"))
    };
    md += "## Fig. 6a: clusters and time against the number of targets (0.10 m grid)\n\nThe first N holes of the wing. Paper: LRg gives the fewest clusters (4 at 336), seconds per run.\n\n";
    md += &fig(
        "Fig 6a",
        &sizes.map(|n| n as f64),
        &|n| Task {
            targets: wing.targets[..n as usize].to_vec(),
            name: format!("wing-{n}"),
            scene: wing.scene.clone(),
        },
        &|_| 0.10,
        "targets",
    )?;
    md += "## Fig. 6b: clusters and time against the grid size (336 targets)\n\n";
    md += &fig("Fig 6b", &grids, &|_| wing.clone(), &|g| g, "grid (m)")?;
    // Fig. 7: planning time per stage of the whole pipeline.
    let o = plan::run(&robot, &wing, &PlanConfig::default(), &CoverPlacement, &|_, _, _| {})?;
    let t = &o.timing;
    md += "## Fig. 7: planning time per stage (wing, whole pipeline)\n\nThe paper: about 100 s in all for this task.\n\n| stage | ms |\n|---|---:|\n";
    for (n, s) in [
        ("database load", t.database_s),
        ("bigraph", t.bigraph_s),
        ("set cover", t.cover_s),
        ("azimuth split", t.azimuth_split_s),
        ("tours", t.tours_s),
        ("IK", t.ik_s + t.ik_check_s),
        ("configuration path", t.config_path_s),
        ("motion planning + time parameterisation", t.motion_s + t.collision_setup_s),
        ("total", t.total_s),
    ] {
        let _ = writeln!(md, "| {n} | {:.1} |", s * 1e3);
    }
    if let Some(m) = &o.plan.metrics.motion {
        let _ = writeln!(
            md,
            "\nMotion time {:.1} s with the full limits (the paper, with its code's limits: 414 s).",
            m.motion_time_s
        );
    }
    // Table II: the baselines on the one-sided wing, under the paper code's limits.
    let one_side = reachplan::task::scenarios::scenario("wing-one-side")?;
    let mut cfg = PlanConfig::default();
    cfg.motion.limits = reachplan::motion::trajectory::MotionLimits::PaperCode;
    // The paper's composition: point-to-point visits at the 0.04 m standoff, no drilling cycle.
    cfg.motion.drill_cycle = reachplan::motion::trajectory::DrillCycle::Off;
    md += "\n## Table II: the baselines (`reachplan bench compare`)\n";
    // Both sequencing schemes in the same run.
    let per = cfg.sequence.config_search_per_target;
    for (scheme, n) in [
        ("the task-space tour and its layered graph (RoboTSP's scheme)", 0),
        ("then the configuration-space search", per),
    ] {
        cfg.sequence.config_search_per_target = n;
        let rows = compare::compare(&robot, &one_side, &cfg, &|_, _, _| {}, None)?;
        let _ = writeln!(md, "\nSequencing: {scheme} ({n} iterations per target).\n");
        md += &compare::table_markdown(&rows, &one_side, &robot.name);
    }
    reachplan::io::write_atomic(&a.out.join("paper.md"), md.as_bytes())?;
    outln!("{md}");
    outln!("wrote {}/paper.md and its plots", a.out.display());
    Ok(())
}
