//! ARSOn in the field: areas drawn on a map, the local east-north frame they are planned in, and
//! the mission files a ground station loads.
//!
//! - [`frame`]: WGS84 to and from metres east and north of an origin.
//! - [`area_file`]: areas from GeoJSON (WGS84 or local metres); holes are no-fly zones.
//! - [`mission`]: a plan in metres as QGroundControl `.plan` and WPL 110 `.waypoints` per UAV,
//!   and as GeoJSON and KML for the whole plan.
//! - [`prior_zones`]: a per-cell prior map for the search from zones drawn on a map.
//!
//! The planning itself is `arson-coverage`'s (`arson_coverage::area`, called by the command
//! line with the areas read here); this crate converts and writes.

pub mod area_file;
pub mod frame;
pub mod mission;
pub mod prior_zones;
