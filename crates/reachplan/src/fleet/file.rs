//! The fleet's plan file (`plan.json` of `reachplan plan --robots N`): the task's targets, one
//! entry per robot holding what a one-robot plan holds (its robot, clusters, base tour, visits,
//! trajectory on the shared clock and metrics) with its share of the targets and its waits, and
//! the fleet's own metrics.

use serde::{Deserialize, Serialize};

use super::clock::Wait;
use crate::plan::{Plan, PlanTarget};
use crate::task::Task;

/// The fleet plan file's format tag.
pub const FLEET_FORMAT: &str = "reachplan.fleet/1";

/// A fleet's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetPlan {
    /// `reachplan.fleet/1`.
    pub format: String,
    /// Task name.
    pub task: String,
    /// The task's targets in input order (the entries' `task_targets` index them).
    pub targets: Vec<PlanTarget>,
    /// The targets no robot reaches, task indices.
    pub unreachable: Vec<usize>,
    /// One entry per robot.
    pub fleet: Vec<FleetEntry>,
    /// The fleet's numbers.
    pub metrics: FleetMetrics,
}

/// One robot's part of a fleet's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetEntry {
    /// Its share of the task's targets, task indices ascending: its plan's target `i` is the
    /// task's `task_targets[i]`.
    pub task_targets: Vec<usize>,
    /// Its waits on the shared clock (in its trajectory as `wait` samples).
    pub waits: Vec<Wait>,
    /// Its plan: targets numbered in its share, trajectory on the shared clock.
    #[serde(flatten)]
    pub plan: Plan,
}

/// A fleet's numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetMetrics {
    /// Robots.
    pub robots: usize,
    /// Base poses of all robots.
    pub clusters: usize,
    /// The last robot's finish on the shared clock, s (motion stage).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub makespan_s: Option<f64>,
    /// The largest of the robots' motion lower bounds: no timing of these moves finishes
    /// sooner, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub makespan_lower_bound_s: Option<f64>,
    /// The robots' motion lower bounds summed over the robot count: no split of these moves
    /// among the robots finishes sooner, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balanced_lower_bound_s: Option<f64>,
    /// All waits, s.
    pub wait_s: f64,
    /// The smallest distance held between two footprints on the shared clock, m (at least the
    /// separation: the check refuses a plan whose robots come nearer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint_separation_m: Option<f64>,
    /// The smallest distance held between two robots' bodies (arm, tool and base), m: exact
    /// below [`BODY_EXACT_WITHIN_M`](super::clock::BODY_EXACT_WITHIN_M), a lower bound above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_separation_m: Option<f64>,
    /// Planning passes (targets handed to a neighbour start another).
    pub passes: usize,
}

impl FleetMetrics {
    /// The numbers of `entries`; `clock`: the smallest footprint and body distances, through the
    /// motion stage.
    pub fn of(entries: &[FleetEntry], clock: Option<(f64, f64)>, passes: usize) -> Self {
        let motion: Vec<_> = entries.iter().filter_map(|e| e.plan.metrics.motion.as_ref()).collect();
        let through = clock.is_some() && motion.len() == entries.len();
        let finish = |e: &FleetEntry| e.plan.trajectory.as_ref().and_then(|t| t.last()).map_or(0.0, |s| s.t);
        let bounds = motion.iter().map(|m| m.motion_lower_bound_s);
        let (footprint, body) = clock.map_or((None, None), |(f, b)| (Some(f), Some(b)));
        FleetMetrics {
            robots: entries.len(),
            clusters: entries.iter().map(|e| e.plan.clusters.len()).sum(),
            makespan_s: through.then(|| entries.iter().map(finish).fold(0.0, f64::max)),
            makespan_lower_bound_s: through.then(|| bounds.clone().fold(0.0, f64::max)),
            balanced_lower_bound_s: through.then(|| bounds.sum::<f64>() / entries.len() as f64),
            wait_s: entries.iter().flat_map(|e| &e.waits).map(|w| w.wait_s).fold(0.0, |a, b| a + b),
            footprint_separation_m: footprint,
            body_separation_m: body,
            passes,
        }
    }
}

impl FleetPlan {
    /// The plan file of `entries` on `task`.
    pub fn new(task: &Task, unreachable: Vec<usize>, fleet: Vec<FleetEntry>, metrics: FleetMetrics) -> Self {
        let targets = task.targets.iter().map(PlanTarget::from).collect();
        FleetPlan {
            format: FLEET_FORMAT.into(),
            task: task.name.clone(),
            targets,
            unreachable,
            fleet,
            metrics,
        }
    }

    /// The plan as JSON, one line (deterministic).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}
