//! ⑦ Motion: joint-space paths, their time parameterisation, base moves and the trajectory.
//!
//! - [`spline`]: joint paths (a not-a-knot cubic spline through waypoints).
//! - [`topp`]: TOPP-RA, time-optimal parameterisation under velocity and acceleration limits.
//! - [`base_path`]: base moves that keep the footprint clear (straight, else lattice A*).
//! - [`trajectory`]: the time-stamped trajectory of a sequenced plan.

pub mod base_path;
pub mod spline;
pub mod topp;
pub mod trajectory;
