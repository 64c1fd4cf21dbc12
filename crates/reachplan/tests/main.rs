//! Integration tests: one binary, one module per stage.

mod cluster;
mod common;
mod cover;
mod reach;
mod robot;
mod sequence;
mod task;
