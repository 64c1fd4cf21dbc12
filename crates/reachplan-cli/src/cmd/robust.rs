//! `reachplan bench robust`: base poses, lower bound, robust targets and time with and without
//! the localisation tolerance, on the paper's two tasks and a 10⁴-target panel.

use reachplan::bigraph::BigraphMode;
use reachplan::plan::config::BigraphConfig;
use reachplan::plan::{self, CoverPlacement, PlanConfig, Stage};
use reachplan::robot::BaseTolerance;
use reachplan::task::scenarios;

use crate::outln;

/// Arguments of `reachplan bench robust`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Targets of the panel.
    #[arg(long, default_value_t = 10_000)]
    panel: usize,
}

/// The cluster stage of each task with tolerance 0 and the default tolerance, on the exact
/// bigraph (and the paper's region for reference): base poses (and the cover's, on the grid,
/// before the refinement), the cover's lower bound, the targets reached from every check pose,
/// and the placement's time (bigraph, cover, robust reach, split, post-check and refinement),
/// with the ratio of the robust placement to the plain exact one, both without the refinement.
pub fn run(a: Args) -> anyhow::Result<()> {
    let robot = reachplan::robot::presets::preset("vs087-ridgeback-drill")?;
    outln!("Robust base poses (vs087-ridgeback-drill, cluster stage, default margins and standoff)");
    outln!(
        "| task | bigraph | tolerance | base poses (cover on the grid) | lower bound | robust targets | placement (ms) | robust reach (ms) | refinement (ms) | placement without refinement, × plain exact |"
    );
    outln!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|");
    let tasks = [scenarios::wing(), scenarios::wing_one_side(), scenarios::panel(a.panel)?];
    for task in tasks {
        let mut plain_s = None;
        let runs = [
            (BigraphMode::Exact, BaseTolerance::ZERO),
            (BigraphMode::Exact, BaseTolerance::default()),
            (BigraphMode::Geometric, BaseTolerance::default()),
        ];
        for (mode, tolerance) in runs {
            let config = PlanConfig {
                stage: Stage::Cluster,
                bigraph: BigraphConfig { mode, ..BigraphConfig::default() },
                base_tolerance: tolerance,
                allow_unreachable: true,
                ..PlanConfig::default()
            };
            let o = plan::run(&robot, &task, &config, &CoverPlacement, &|_, _, _| {})?;
            let (p, t) = (&o.plan, &o.timing);
            let placement_s = t.bigraph_s + t.placement_s;
            let unrefined_s = placement_s - t.refine_s;
            if mode == BigraphMode::Exact && tolerance.is_zero() {
                plain_s = Some(unrefined_s);
            }
            let r = &p.metrics.robustness;
            outln!(
                "| {} | {mode} | {} | {} ({}) | {} | {} / {} | {:.1} | {:.1} | {:.1} | {} |",
                task.name,
                if tolerance.is_zero() {
                    "0".to_string()
                } else {
                    format!("±{:.0} mm, ±{:.1}°", 1e3 * tolerance.xy_m, tolerance.yaw_deg)
                },
                p.clusters.len(),
                p.cover.cost,
                p.cover.lower_bound.map_or("–".into(), |b| b.to_string()),
                r.robust_targets,
                r.targets,
                placement_s * 1e3,
                t.robust_reach_s * 1e3,
                t.refine_s * 1e3,
                plain_s.map_or("–".into(), |b| format!("{:.2}", unrefined_s / b)),
            );
        }
    }
    Ok(())
}
