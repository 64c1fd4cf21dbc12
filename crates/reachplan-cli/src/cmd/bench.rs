//! `reachplan bench …`: whole-stage figures a user can rerun.

use clap::Subcommand;

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Inverse kinematics per call, for every preset.
    Ik(super::ik::BenchArgs),
    /// Set-cover solvers on the OR-Library instances of DIR, with the anchors of DIR/anchors.csv.
    Cover(super::cover::BenchArgs),
}

/// Runs a benchmark.
pub fn run(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Ik(a) => super::ik::bench(a),
        BenchCommand::Cover(a) => super::cover::bench(a),
    }
}
