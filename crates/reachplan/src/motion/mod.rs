//! ⑦ Motion: collision checking, joint-space paths, their time parameterisation, base moves and
//! the trajectory.
//!
//! - [`collision`]: the robot (capsules, drill, base box) against the scene (boxes, workpiece
//!   mesh) and itself, with a segment check whose resolution bounds the swept distance.
//! - [`drill`]: the drilling cycle's straight approach along a hole's axis.
//! - [`mesh_bvh`]: the workpiece mesh with a hierarchy of boxes that CAD resolution needs.
//! - [`rrt`]: collision-free joint-space paths by RRT-Connect and shortcutting.
//! - [`spline`]: joint paths (a not-a-knot cubic spline through waypoints).
//! - [`topp`]: TOPP-RA, time-optimal parameterisation under velocity and acceleration limits.
//! - [`base_path`]: base moves that keep the footprint clear (straight, else lattice A*).
//! - [`trajectory`]: the time-stamped trajectory of a sequenced plan.

pub mod base_path;
pub mod collision;
pub mod drill;
pub mod mesh_bvh;
pub mod rrt;
pub mod spline;
pub mod topp;
pub mod trajectory;
pub mod whole_body;
