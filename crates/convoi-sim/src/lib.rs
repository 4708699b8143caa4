//! convoi-sim
