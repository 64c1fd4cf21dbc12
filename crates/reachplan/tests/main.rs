//! Integration tests: one binary, one module per stage.

mod common;
mod reach;
mod robot;
mod task;
