//! Integration tests: one binary, one module per stage.

mod cluster;
mod common;
mod cover;
mod motion;
mod reach;
mod robot;
mod sequence;
mod sequencing;
mod task;
