//! What runs leave for people to look at: trajectory plots (PNG) with the
//! scenario drawn under them, metric tables (Markdown, CSV) written by one
//! table writer, and the live view (the recorder's tap into Foxglove).

pub mod eval_tables;
pub mod live_view;
pub mod plot;
pub mod run_tables;
pub mod scenario_layers;
pub mod table;
