//! `arson prior-map`: a per-cell prior for `arson run --prior-map` from zones drawn on a map (a
//! GeoJSON FeatureCollection of Polygons with a `prior` property), mapped onto the search grid.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use arson_field::area_file::Coordinates;
use arson_field::prior_zones::{Grid, zones_prior};
use arson_orchestrator::config::readable_number;
use clap::Args;

use crate::export::parse_origin;
use crate::refuse::refuse;

/// The options of `arson prior-map`.
#[derive(Debug, Args)]
pub struct PriorMapArgs {
    /// The zones: a GeoJSON FeatureCollection of Polygon or MultiPolygon features, each with a
    /// number property `prior` (0 for a lake, higher for dry grass). A cell takes the prior of
    /// the first zone holding its centre.
    #[arg(long, value_name = "FILE")]
    pub zones: PathBuf,
    /// The search grid AxB, as arson run --grid.
    #[arg(long, value_name = "AxB")]
    pub grid: String,
    /// Cell width d_cell, metres, as arson run --cell-m.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 100.0,
        allow_negative_numbers = true
    )]
    pub cell_m: f64,
    /// The prior of a cell whose centre is in no zone (0 <= P < 1).
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub outside: f64,
    /// Where the grid's south-west corner is, LAT,LON or LAT,LON,ALT (required for zones in
    /// WGS84).
    #[arg(long, value_name = "LAT,LON")]
    pub origin: Option<String>,
    /// The zones' coordinates: wgs84 (longitude, latitude, GeoJSON's own) or metres (east,
    /// north of the grid's south-west corner).
    #[arg(long, value_name = "C", default_value = "wgs84")]
    pub coordinates: String,
    /// Write the map here instead of standard output.
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

/// Runs `arson prior-map`.
pub fn prior_map_command(args: &PriorMapArgs) -> anyhow::Result<ExitCode> {
    let coordinates = match args.coordinates.as_str() {
        "wgs84" => Coordinates::Wgs84,
        "metres" | "meters" => Coordinates::LocalMetres,
        other => {
            return Ok(refuse(&format!(
                "--coordinates {other:?} is unknown: wgs84 or metres"
            )));
        }
    };
    let (a, b) = match arson_orchestrator::config::parse_grid(&args.grid) {
        Ok(g) => g,
        Err(e) => return Ok(refuse(&e)),
    };
    if u64::from(a) * u64::from(b) > 1 << 24 {
        return Ok(refuse(&format!(
            "--grid {a}x{b} is too large for a map file: at most 2^24 cells"
        )));
    }
    if !(args.cell_m.is_finite() && args.cell_m > 0.0) {
        return Ok(refuse(&format!(
            "--cell-m {} is invalid: a positive length in metres",
            readable_number(args.cell_m.to_string())
        )));
    }
    if !(0.0..1.0).contains(&args.outside) {
        return Ok(refuse(&format!(
            "--outside {} is invalid: a probability, 0 <= p < 1",
            readable_number(args.outside.to_string())
        )));
    }
    let frame = match args.origin.as_deref().map(parse_origin).transpose() {
        Ok(f) => f,
        Err(e) => return Ok(refuse(&e)),
    };
    let limit = arson_orchestrator::input::MAX_AREA_BYTES;
    let text = match arson_orchestrator::input::read_text(&args.zones, limit, "GeoJSON zones file")
    {
        Ok(t) => t,
        Err(e) => return Ok(refuse(&format!("--zones {}: {e}", args.zones.display()))),
    };
    let grid = Grid {
        a,
        b,
        cell_m: args.cell_m,
    };
    let map = match zones_prior(&text, coordinates, frame.as_ref(), grid, args.outside) {
        Ok(m) => m,
        Err(e) => return Ok(refuse(&format!("--zones {}: {e}", args.zones.display()))),
    };
    if map.iter().all(|&p| p == 0.0) {
        return Ok(refuse(&format!(
            "--zones {}: every cell of the {a}x{b} grid is 0: nowhere to search (is --origin \
             the grid's south-west corner?)",
            args.zones.display()
        )));
    }
    let mut comment = vec![format!(
        "arson prior-map --zones {} --grid {a}x{b} --cell-m {} --outside {}",
        args.zones.display(),
        args.cell_m,
        args.outside
    )];
    if let Some(o) = frame.map(|f| f.origin()) {
        comment.push(format!(
            "grid south-west corner at {}, {} (cell (1, 1)); the first line is the northern row",
            o.lat_deg, o.lon_deg
        ));
    }
    let out = arson_orchestrator::prior_map::to_text(&map, a, &comment);
    match &args.output {
        Some(path) => std::fs::write(path, out)
            .with_context(|| format!("writing the map to {}", path.display()))?,
        None => print!("{out}"),
    }
    Ok(ExitCode::SUCCESS)
}
