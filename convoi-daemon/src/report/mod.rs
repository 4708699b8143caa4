//! What runs leave for people to look at: trajectory plots (PNG) and metric tables.

pub mod plot;
