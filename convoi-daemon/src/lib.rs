//! The convoi daemon as a library: the pipeline above the robot-I/O seam,
//! shared by the `convoi` binary and the closed-loop tests.
// Unsafe code only where a module allows it by name (and says why).
#![deny(unsafe_code)]

pub mod logging;
pub mod pipeline;
pub mod replay;
pub mod report;
pub mod robot;
pub mod simulation;
pub mod stand_in;
