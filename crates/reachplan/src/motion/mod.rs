//! ⑦ Motion: joint-space paths and their time parameterisation.
//!
//! (Collision model, RRT-Connect and base moves arrive with issue #7.)

pub mod spline;
pub mod topp;
