//! Integration tests: one binary, one module per stage.

mod common;
mod reach;
mod cover;
mod robot;
mod task;
