//! # reachplan
//!
//! Plans where a mobile manipulator's base must stop, in which order, and which arm configuration
//! and trajectory reach each of many 5-D targets (a point plus a tool direction).
//!
//! The pipeline, one module per stage ([`plan::run`] chains them):
//!
//! ```text
//! robot (① kinematics) ─► reach (② database, region) ─► bigraph (③) ─► cover (④) ─► cluster (⑤)
//!   ─► sequence (⑥) ─► motion (⑦) ─► plan (the plan file) ─► report
//! ```
//!
//! Plan the paper's one-sided wing through motion and check the plan against its promises:
//!
//! ```
//! use reachplan::{CoverPlacement, PlanConfig, presets, scenarios};
//!
//! let robot = presets::preset("vs087-ridgeback-drill")?;
//! let task = scenarios::scenario("wing-one-side")?;
//! let outcome = reachplan::plan::run(&robot, &task, &PlanConfig::default(), &CoverPlacement, &|_, _, _| {})?;
//! let plan = &outcome.plan;
//! assert!(plan.unreachable.is_empty());
//! assert_eq!(plan.clusters.len(), 1); // one base pose robust to ±2 cm, ±1° (the paper: 2)
//! // Every target is visited once; the visit's joints put the tool at its pre-pose (FK), the
//! // standoff before the target, from where the drilling cycle goes straight to it.
//! let visits = plan.visits.as_ref().unwrap();
//! assert_eq!(visits.len(), task.targets.len());
//! for v in visits {
//!     let base = plan.clusters[v.cluster].base;
//!     let tool = robot.tool_pose(&base, &v.joints);
//!     let target = &task.targets[v.target];
//!     let pre_pose = target.position - plan.standoff_m * target.direction;
//!     assert!((tool.translation - pre_pose).length() < 1e-6);
//!     assert!(robot.arm.within_limits(&v.joints));
//! }
//! let motion = plan.metrics.motion.as_ref().unwrap();
//! assert!(motion.unplanned_moves.is_empty() && motion.motion_time_s > 0.0);
//! # Ok::<(), reachplan::Error>(())
//! ```
//!
//! One stage on its own — every IK configuration reaching a 5-D target:
//!
//! ```
//! use reachplan::robot::{RollStep, presets};
//! use reachplan::glam::DVec3;
//!
//! let robot = presets::preset("vs087-ridgeback-drill")?;
//! let base = robot.home.base;
//! let p = robot.arm_base(&base).transform_point(DVec3::new(0.6, 0.0, 0.5));
//! let dir = robot.arm_base(&base).transform_vector(DVec3::new(0.5, 0.0, -0.866)).normalize();
//! let configs = robot.ik_target(&base, p, dir, RollStep::from_degrees(30.0)?);
//! assert!(!configs.is_empty());
//! for c in &configs {
//!     let tool = robot.tool_pose(&base, &c.joints);
//!     assert!((tool.translation - p).length() < 1e-9);
//!     assert!(tool.z_axis().angle_between(dir) < 1e-6);
//! }
//! # Ok::<(), reachplan::Error>(())
//! ```
#![deny(missing_docs)]

pub mod baselines;
pub mod bigraph;
pub mod choice;
pub mod cluster;
pub mod compare;
pub mod config;
pub mod cover;
pub(crate) mod deadline;
pub mod error;
pub mod export;
pub mod fleet;
pub mod io;
pub mod motion;
pub mod plan;
pub mod reach;
pub mod report;
pub mod robot;
pub mod sequence;
pub mod task;

pub use error::{Error, Result};
pub use glam;

pub use cluster::{Cluster, Clusters, PlacementInputs};
pub use compare::Method;
pub use cover::SolverKind;
pub use plan::{CoverPlacement, Outcome, Placement, PlacementMethod, Plan, PlanConfig, Stage};
pub use robot::{Robot, RollStep, presets};
pub use task::{Target, Task, scenarios};
