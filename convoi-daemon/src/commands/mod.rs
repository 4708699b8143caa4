//! The subcommands: one file per command, each owning its arguments;
//! `main.rs` parses and dispatches.

pub mod bag;
pub mod check_config;
pub mod clip;
pub mod compare_paths;
pub mod demo;
pub mod eval;
pub mod mark;
pub mod models;
pub mod replay;
pub mod run;
pub mod sim;
pub mod sim_serve;
pub mod values;
pub mod vlm;
