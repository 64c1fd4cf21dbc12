//! ③–⑤ Planning up to the clusters, database load excluded: the wing at 0.10 m (goal ≤ 20 ms)
//! and a 10 000-target panel; `reachplan plan --scenario panel --panel-targets 100000 --grid-m
//! 0.05` is the large case.

use reachplan::plan::config::ClusterConfig;
use reachplan::plan::{self, CoverPlacement, PlanConfig, Stage};
use reachplan::robot::presets;
use reachplan::task::scenarios;

fn main() {
    divan::main();
}

fn config(solver: &str) -> PlanConfig {
    let cache = std::env::temp_dir().join("reachplan-bench-cache");
    PlanConfig {
        stage: Stage::Cluster,
        cluster: ClusterConfig { solver: solver.parse().unwrap(), ..ClusterConfig::default() },
        cache_dir: Some(cache),
        ..PlanConfig::default()
    }
}

#[divan::bench(args = ["greedy", "lpr", "lrg", "exact"], sample_count = 10)]
fn wing(bencher: divan::Bencher, solver: &str) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let task = scenarios::wing();
    let cfg = config(solver);
    plan::run(&robot, &task, &cfg, &CoverPlacement, &|_, _, _| {}).unwrap(); // fills the cache
    bencher.bench(|| {
        plan::run(&robot, &task, &cfg, &CoverPlacement, &|_, _, _| {}).unwrap().plan.clusters.len()
    });
}

#[divan::bench(sample_count = 5)]
fn panel_10k_greedy(bencher: divan::Bencher) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let task = scenarios::panel(10_000).unwrap();
    let cfg = config("greedy");
    plan::run(&robot, &task, &cfg, &CoverPlacement, &|_, _, _| {}).unwrap();
    bencher.bench(|| {
        plan::run(&robot, &task, &cfg, &CoverPlacement, &|_, _, _| {}).unwrap().plan.clusters.len()
    });
}
