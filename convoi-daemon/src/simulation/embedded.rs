//! The shipped platform files and catalogue, built into the binary so
//! `convoi demo` and `convoi eval` work from any directory.

use convoi_core::config::{Catalogue, PlatformConfig, parse_catalogue, parse_platform};
use convoi_sim::Family;

const TURTLEBOT2: &str = include_str!("../../../config/turtlebot2.toml");
const SPOT: &str = include_str!("../../../config/spot.toml");
const CATALOGUE: &str = include_str!("../../../config/contexts/default.toml");

/// The shipped platform for a scenario family: the TurtleBot 2 indoors, Spot outdoors
/// (as in the paper), with its name.
pub fn platform_for(family: Family) -> Result<(&'static str, PlatformConfig), String> {
    let (name, text) = match family {
        Family::Corridor | Family::People => ("turtlebot2", TURTLEBOT2),
        _ => ("spot", SPOT),
    };
    parse_platform(text)
        .map(|p| (name, p))
        .map_err(|e| format!("the built-in config/{name}.toml is invalid: {e}"))
}

/// The shipped context catalogue.
pub fn catalogue() -> Result<Catalogue, String> {
    parse_catalogue(CATALOGUE)
        .map_err(|e| format!("the built-in context catalogue is invalid: {e}"))
}
