//! What `arson coverage` shares between rectangles and areas from files: `--origin`, the export
//! options, and writing the missions (`arson_field::mission`).

use std::path::Path;

use anyhow::Context as _;
use geo::{Coord, LineString, MultiPolygon, Polygon};

use arson_field::frame::{LocalFrame, Origin};
use arson_field::mission::MissionPlan;

/// Parses `A,B` or `A,B,C` numbers.
pub(crate) fn numbers(
    text: &str,
    what: &str,
    allowed: &str,
    counts: &[usize],
) -> Result<Vec<f64>, String> {
    let bad = || format!("{what} {text:?} is invalid: {allowed}");
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    if !counts.contains(&v.len()) || v.iter().any(|x| !x.is_finite()) {
        return Err(bad());
    }
    Ok(v)
}

/// `--origin LAT,LON[,ALT]`.
pub(crate) fn parse_origin(text: &str) -> Result<LocalFrame, String> {
    let allowed = "LAT,LON or LAT,LON,ALT (degrees north, degrees east, metres above the WGS84 \
                   ellipsoid), e.g. 46.52,6.57,400";
    let v = numbers(text, "--origin", allowed, &[2, 3])?;
    LocalFrame::new(Origin {
        lat_deg: v[0],
        lon_deg: v[1],
        alt_m: v.get(2).copied().unwrap_or(0.0),
    })
    .map_err(|e| format!("--origin {text:?} is invalid: {e}"))
}

/// The export options, checked.
pub(crate) struct Export {
    /// `--altitude-m`: above home, metres.
    pub altitude_m: f64,
    /// `--speed`, metres per second.
    pub speed_mps: Option<f64>,
}

/// Checks `--altitude-m` and `--speed`.
pub(crate) fn export_options(altitude_m: f64, speed: Option<f64>) -> Result<Export, String> {
    if !(altitude_m.is_finite() && altitude_m > 0.0 && altitude_m <= 10_000.0) {
        return Err(format!(
            "--altitude-m {altitude_m} is invalid: metres above home, 0 < A <= 10000"
        ));
    }
    if let Some(v) = speed
        && !(v.is_finite() && v > 0.0 && v <= 1000.0)
    {
        return Err(format!(
            "--speed {v} is invalid: metres per second, 0 < V <= 1000"
        ));
    }
    Ok(Export {
        altitude_m,
        speed_mps: speed,
    })
}

/// Writes the missions of a plan in metres of `frame` into `dir`; returns the file names.
pub(crate) fn export(dir: &Path, plan: &MissionPlan<'_>) -> anyhow::Result<Vec<String>> {
    let files = plan
        .write(dir)
        .with_context(|| format!("exporting the missions to {}", dir.display()))?;
    Ok(files
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect())
}

/// A rectangle `[0, lx] x [0, ly]` as a polygon, for exporting a rectangle's plan.
pub(crate) fn rectangle(lx_m: f64, ly_m: f64) -> MultiPolygon<f64> {
    let ring: LineString<f64> = vec![
        Coord { x: 0.0, y: 0.0 },
        Coord { x: lx_m, y: 0.0 },
        Coord { x: lx_m, y: ly_m },
        Coord { x: 0.0, y: ly_m },
        Coord { x: 0.0, y: 0.0 },
    ]
    .into();
    MultiPolygon(vec![Polygon::new(ring, vec![])])
}

/// Prints the validator's verdict (`valid_line`, or each violation) and where the missions went.
pub(crate) fn print_verdict(
    out: &mut dyn std::io::Write,
    valid: bool,
    valid_line: &str,
    violations: &[String],
    export_dir: Option<&Path>,
    exported: &[String],
) -> std::io::Result<()> {
    if valid {
        writeln!(out, "{valid_line}")?;
    } else {
        writeln!(out, "INVALID:")?;
        for v in violations {
            writeln!(out, "  {v}")?;
        }
    }
    if let Some(dir) = export_dir {
        writeln!(
            out,
            "exported to {}: {}",
            dir.display(),
            exported.join(", ")
        )?;
    }
    Ok(())
}
