//! `reachplan bench cluster`: clusters, lower bound and time for every solver and both bigraph
//! modes on the paper's two tasks.

use reachplan::bigraph::BigraphMode;
use reachplan::cluster::ClusterMethod;
use reachplan::cover::SolverKind;
use reachplan::plan::config::{BigraphConfig, ClusterConfig};
use reachplan::plan::{self, CoverPlacement, PlanConfig, Stage};
use reachplan::task::scenarios;

use super::args::choice;
use crate::outln;

/// Arguments of `reachplan bench cluster`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Floor grid sizes, m.
    #[arg(long, default_value = "0.10,0.05", value_delimiter = ',')]
    grid_m: Vec<f64>,
    /// Solvers.
    #[arg(long, default_value = "greedy,lpr,lrg,exact", value_delimiter = ',', value_parser = choice::<SolverKind>())]
    solvers: Vec<SolverKind>,
}

/// Clusters, bound and time for every solver and both bigraph modes on the paper's two tasks.
pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    outln!("Clusters on the paper's tasks (vs087-ridgeback-drill, voxel 0.05 m; paper: wing 4, one-sided 2)");
    outln!(
        "| task | grid (m) | bigraph | edges | solver | clusters | cover | lower bound | status | planning (ms) | cover (ms) |"
    );
    outln!("|---|---:|---|---:|---|---:|---:|---:|---|---:|---:|");
    for task in [scenarios::wing(), scenarios::wing_one_side()] {
        for &g in &a.grid_m {
            for mode in [BigraphMode::Geometric, BigraphMode::Exact] {
                let runs = a.solvers.iter().map(|&s| (ClusterMethod::AzimuthColumns, s)).chain(
                    a.solvers
                        .iter()
                        .filter(|&&s| s == SolverKind::Lrg)
                        .map(|&s| (ClusterMethod::CoverThenSplit, s)),
                );
                for (method, solver) in runs {
                    let config = PlanConfig {
                        stage: Stage::Cluster,
                        bigraph: BigraphConfig { mode, grid_m: Some(g) },
                        cluster: ClusterConfig { method, solver, ..ClusterConfig::default() },
                        ..PlanConfig::paper_placement()
                    };
                    let o = plan::run(&robot, &task, &config, &CoverPlacement, &|_, _, _| {})?;
                    let p = &o.plan;
                    outln!(
                        "| {} | {g} | {mode} | {} | {solver}{} | {} | {} | {} | {} | {:.1} | {:.1} |",
                        task.name,
                        p.metrics.bigraph_edges,
                        if method == ClusterMethod::CoverThenSplit { " (paper split)" } else { "" },
                        p.clusters.len(),
                        p.cover.cost,
                        p.cover.lower_bound.map_or("–".into(), |b| b.to_string()),
                        p.cover.status,
                        o.timing.planning_s * 1e3,
                        o.timing.cover_s * 1e3
                    );
                }
            }
        }
    }
    Ok(())
}
