//! The placement methods by name, and the paper's Table II measured: reachplan's own method and
//! both baselines on one task, same robot, limits and collision model.
//!
//! This module sits above the pipeline ([`crate::plan`]) and the baselines
//! ([`crate::baselines`]): [`Method`] names a method, [`Method::placement`] makes it, [`run`]
//! plans with it, and [`compare`] runs every method on a task. The paper's own Table II figures
//! are here too ([`Method::paper_table_ii`]), for tables that put them beside the measured ones.

use serde::{Deserialize, Serialize};

use crate::baselines::{ClusterRtsp, SphereClustering};
use crate::error::Result;
use crate::motion::trajectory::MotionLimits;
use crate::plan::{self, CoverPlacement, Outcome, PlacementMethod, PlanConfig, Progress, Stage};
use crate::robot::Robot;
use crate::task::Task;

/// Which method plans the base poses (and, for Cluster-RTSP, the sequence).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// reachplan's own: set cover over the bigraph, azimuth windows, RoboTSP-style sequencing.
    #[default]
    Reachplan,
    /// Baseline 1: sphere clustering by graph colouring, then the same sequencing.
    SphereClustering,
    /// Baseline 2: Cluster-RTSP's joint-space clustering and sequencing.
    ClusterRtsp,
}

crate::choice!(Method, "method", {
    Reachplan => "reachplan" []: "Set cover over the bigraph with azimuth windows, then RoboTSP-style sequencing",
    SphereClustering => "baseline1" []: "Baseline 1: RoboTSP + sphere clustering (MoboTSP)",
    ClusterRtsp => "baseline2" []: "Baseline 2: Cluster-RTSP with a base pose per configuration cluster",
});

impl Method {
    /// The method as a value the pipeline runs.
    pub fn placement(self) -> Box<dyn PlacementMethod> {
        match self {
            Method::Reachplan => Box::new(CoverPlacement),
            Method::SphereClustering => Box::new(SphereClustering),
            Method::ClusterRtsp => Box::new(ClusterRtsp::default()),
        }
    }

    /// A description for tables.
    pub fn table_name(self) -> &'static str {
        match self {
            Method::Reachplan => "reachplan (set cover + azimuth windows)",
            Method::SphereClustering => "Baseline 1: RoboTSP + sphere clustering",
            Method::ClusterRtsp => "Baseline 2: Cluster-RTSP",
        }
    }

    /// The paper's Table II row for this method on the one-sided wing: base poses, planning time
    /// (s), motion time (s).
    pub fn paper_table_ii(self) -> (usize, f64, f64) {
        match self {
            Method::Reachplan => (2, 49.7, 225.4),
            Method::SphereClustering => (8, 51.8, 265.0),
            Method::ClusterRtsp => (70, 368.1, 323.5),
        }
    }
}

/// Plans `task` with the method named `method` ([`plan::run`] with [`Method::placement`]).
pub fn run(
    robot: &Robot,
    task: &Task,
    config: &PlanConfig,
    method: Method,
    progress: Progress,
) -> Result<Outcome> {
    plan::run(robot, task, config, &*method.placement(), progress)
}

/// One row of Table II: a method's result on a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    /// The method.
    pub method: Method,
    /// Base poses (clusters).
    pub base_poses: usize,
    /// Wall time of everything after the (offline, cached) database: clusters, sequence, motion, s.
    pub planning_time_s: f64,
    /// The trajectory's duration, s.
    pub motion_time_s: f64,
    /// The sequence's configuration cost (s at full joint speed).
    pub configuration_cost: f64,
    /// Base travel of the base tour, m.
    pub base_travel_m: f64,
    /// The limits the motion obeys.
    pub motion_limits: MotionLimits,
}

/// Runs every method of Table II through the motion stage with `config` otherwise unchanged;
/// `done`, an outcome of `config` with one method that went through motion, stands for that
/// method's run instead of planning it again.
pub fn compare(
    robot: &Robot,
    task: &Task,
    config: &PlanConfig,
    progress: Progress,
    done: Option<(Method, &Outcome)>,
) -> Result<Vec<CompareRow>> {
    let config = PlanConfig { stage: Stage::Motion, ..config.clone() };
    <Method as crate::choice::Choice>::ALL
        .iter()
        .map(|&method| {
            let reused = done.filter(|(m, o)| *m == method && o.plan.metrics.motion.is_some());
            let planned;
            let o = match reused {
                Some((_, o)) => o,
                None => {
                    planned = run(robot, task, &config, method, progress)?;
                    &planned
                }
            };
            let m = &o.plan.metrics;
            Ok(CompareRow {
                method,
                base_poses: o.plan.clusters.len(),
                planning_time_s: o.timing.planning_s,
                motion_time_s: m.motion.as_ref().map_or(0.0, |x| x.motion_time_s),
                configuration_cost: m.sequence.as_ref().map_or(0.0, |s| s.configuration_cost),
                base_travel_m: m.sequence.as_ref().map_or(0.0, |s| s.base_travel_m),
                motion_limits: config.motion.limits,
            })
        })
        .collect()
}

/// The rows as `compare.json` and `bench compare --json` hold them:
/// `{"rows": [{"method", "base_poses", "planning_time_s", "motion_time_s", …, "paper": {…}}]}`.
pub fn rows_json(rows: &[CompareRow]) -> String {
    let rows: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            let (b, p, m) = r.method.paper_table_ii();
            serde_json::json!({
                "method": r.method,
                "base_poses": r.base_poses,
                "planning_time_s": r.planning_time_s,
                "motion_time_s": r.motion_time_s,
                "configuration_cost_s": r.configuration_cost,
                "base_travel_m": r.base_travel_m,
                "paper": {"base_poses": b, "planning_time_s": p, "motion_time_s": m},
            })
        })
        .collect();
    serde_json::json!({ "rows": rows }).to_string()
}

/// Table II as Markdown, the paper's figures beside the measured ones.
pub fn table_markdown(rows: &[CompareRow], task: &Task, robot: &str) -> String {
    use std::fmt::Write;
    let limits = rows.first().map(|r| r.motion_limits).unwrap_or_default();
    let mut md = format!(
        "Table II on `{}` ({} targets), {robot}, {limits:?} motion limits; planning = everything after the cached \
         database, in this run.\n\n| method | base poses | planning (s) | motion (s) | paper: base poses | paper: \
         planning (s) | paper: motion (s) |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n",
        task.name,
        task.targets.len()
    );
    for r in rows {
        let (b, p, m) = r.method.paper_table_ii();
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {b} | {p:.1} | {m:.1} |",
            r.method.table_name(),
            r.base_poses,
            r.planning_time_s,
            r.motion_time_s
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::choice::Choice;

    #[test]
    fn each_method_is_named_as_its_placement_names_itself() {
        for &m in Method::ALL {
            assert_eq!(m.placement().name(), m.name());
            assert_eq!(m.name().parse::<Method>().unwrap(), m);
        }
        assert!(
            "simplex"
                .parse::<Method>()
                .unwrap_err()
                .to_string()
                .contains("known: reachplan, baseline1, baseline2")
        );
    }
}
