//! One module per subcommand.

pub mod bench;
pub mod ik;
pub mod robot_args;
pub mod robots;
