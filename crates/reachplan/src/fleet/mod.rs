//! Several mobile manipulators on one workpiece (#39).
//!
//! - [`clock`]: the verifier: robots on one clock, how close they come ([`separation`]), and the
//!   timed waits that keep them apart ([`resolve_waits`]).
//! - [`split`]: the fleet's plan ([`plan`]): the targets shared among the robots, each robot
//!   planned by the one-robot pipeline with the others' places kept out, then all on one clock.
//! - [`mod@file`]: the fleet's plan file ([`FleetPlan`]).

pub mod clock;
pub mod file;
pub mod split;

pub use clock::*;
pub use file::{FLEET_FORMAT, FleetEntry, FleetMetrics, FleetPlan};
pub use split::{FleetOutcome, FleetParams, default_spacing, plan, spaced_homes};
