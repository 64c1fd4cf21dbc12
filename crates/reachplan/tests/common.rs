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
