//! ⑦ Motion: collision checking, joint-space paths and their time parameterisation.
//!
//! [`collision`] is the robot (capsules, base box) against the scene (boxes, workpiece mesh),
//! with a segment check whose resolution bounds the swept distance; [`rrt`] plans collision-free
//! joint-space paths with RRT-Connect and shortcutting. (Base moves arrive with issue #7.)

pub mod collision;
pub mod rrt;
pub mod spline;
pub mod topp;
