//! What simulated runs leave for people to look at: trajectory plots (PNG)
//! with the scenario drawn under them, and metric tables (Markdown, CSV)
//! written by one table writer. It reads the simulator's results
//! (`simulation::RunMetrics`), and only the commands use it.

pub mod eval_tables;
pub mod plot;
pub mod run_tables;
pub mod scenario_layers;
pub mod table;
