//! Integration tests: one binary, one module per stage.

mod baselines;
mod cad;
mod cluster;
mod collision;
mod collision_mesh;
mod common;
mod cover;
mod export;
mod fleet;
mod fleet_plan;
mod fuzz_seeds;
mod gtsp;
mod ik;
mod imports;
mod motion;
mod mtsp;
mod reach;
mod redundant;
mod robot;
mod sequence;
mod sequencing;
mod size;
mod snapshot;
mod task;
mod urdf;
mod verify;
