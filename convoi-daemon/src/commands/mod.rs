//! The subcommands that run the robot side: one file per command, each
//! owning its arguments.

pub mod run;
pub mod sim_serve;
