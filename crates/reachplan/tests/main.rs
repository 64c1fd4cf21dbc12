//! Integration tests: one binary, one module per stage.

mod common;
mod cover;
mod robot;
