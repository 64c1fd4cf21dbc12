//! # reachplan
//!
//! Plans where a mobile manipulator's base must stop, in which order, and which arm configuration
//! reaches each of many 5-D targets (a point plus a tool direction).
//!
//! The pipeline, one module per stage:
//!
//! ```text
//! robot (① kinematics) ─► reach (② database, region) ─► bigraph (③) ─► cover (④) ─► cluster (⑤)
//!   ─► sequence (⑥) ─► motion (⑦) ─► plan, report (⑧)
//! ```
//!
//! ```
//! use reachplan::robot::presets;
//! use reachplan::glam::DVec3;
//!
//! let robot = presets::preset("vs087-ridgeback-drill")?;
//! // All configurations reaching a point 0.6 m in front of the arm, drill pointing forward-down.
//! let base = robot.home.base;
//! let p = robot.arm_base(&base).transform_point(DVec3::new(0.6, 0.0, 0.5));
//! let dir = robot.arm_base(&base).transform_vector(DVec3::new(0.5, 0.0, -0.866)).normalize();
//! let configs = robot.ik_target(&base, p, dir, 30f64.to_radians())?;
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
pub mod cluster;
pub mod config;
pub mod cover;
pub(crate) mod deadline;
pub mod error;
pub mod motion;
pub mod plan;
pub mod reach;
pub mod report;
pub mod robot;
pub mod sequence;
pub mod task;

pub use error::{Error, Result};
pub use glam;
