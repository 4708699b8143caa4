//! Shared test set-up.

pub mod http;
