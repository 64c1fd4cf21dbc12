//! Integration tests: one binary, one module per stage.

mod common;
mod robot;
mod task;
