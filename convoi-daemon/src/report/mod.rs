//! What runs leave for people to look at: trajectory plots (PNG), metric
//! tables, and the live view (the recorder's tap into Foxglove).

pub mod live_view;
pub mod plot;
