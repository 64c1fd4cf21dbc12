//! Helpers shared by the integration tests.

use std::io::Write;
use std::path::PathBuf;

/// The shared data folder (`../shared/data` beside the repository, or `$REACHPLAN_SHARED_DATA`).
pub fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("REACHPLAN_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    dir.is_dir().then_some(dir)
}

/// The shared data folder, or a visible skip message (written past the test harness's capture).
pub fn shared_or_skip(test: &str) -> Option<PathBuf> {
    let d = shared_data();
    if d.is_none() {
        let _ = writeln!(
            std::io::stderr().lock(),
            "SKIPPED {test}: ../shared/data not found (set REACHPLAN_SHARED_DATA to run it)"
        );
    }
    d
}

/// Reads a CSV of numbers with a header line.
pub fn read_numeric_csv(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect()
}

/// The paper's robot: the VS-087 on the Ridgeback with the drill.
pub fn drill_robot() -> reachplan::robot::Robot {
    reachplan::robot::presets::preset("vs087-ridgeback-drill").unwrap()
}

/// The tests' database cache, shared by every test of the binary.
pub fn cache_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reach-cache")
}

/// The default configuration with the tests' cache, stopping after `stage`.
pub fn config_to(stage: reachplan::plan::Stage) -> reachplan::plan::PlanConfig {
    reachplan::plan::PlanConfig { stage, cache_dir: Some(cache_dir()), ..Default::default() }
}

/// Plans `task` with the drill robot and the method named `method`.
pub fn plan_with(
    task: &reachplan::task::Task,
    config: &reachplan::plan::PlanConfig,
    method: reachplan::compare::Method,
) -> reachplan::plan::Outcome {
    reachplan::compare::run(&drill_robot(), task, config, method, &|_, _, _| {}).unwrap()
}

/// Plans `task` with the drill robot and reachplan's own placement.
pub fn plan(task: &reachplan::task::Task, config: &reachplan::plan::PlanConfig) -> reachplan::plan::Outcome {
    plan_with(task, config, reachplan::compare::Method::Reachplan)
}

/// The 30° roll sampling of the pipeline's IK checks.
pub const ROLL_30: reachplan::robot::RollStep = reachplan::robot::RollStep::with_samples(12);
