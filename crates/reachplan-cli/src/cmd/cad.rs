//! `reachplan bench cad`: the wing through motion with its workpiece at CAD resolution (the same
//! surface, its mesh subdivided), against the coarse mesh in the same invocation.

use reachplan::cover::SolverKind;
use reachplan::plan::{self, CoverPlacement, Outcome, PlanConfig};
use reachplan::task::scenarios;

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
