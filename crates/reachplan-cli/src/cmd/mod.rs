//! One module per subcommand.

pub mod bench;
pub mod cover;
pub mod ik;
pub mod robot_args;
pub mod robots;
