//! `arson coverage --area-file`: coverage of an area drawn on a map (GeoJSON; holes are no-fly
//! zones), its certificate, and `--export` of its missions.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context as _;
use geo::BoundingRect as _;

use arson_coverage::Method;
use arson_coverage::area::Area;
use arson_coverage::area::plan::plan_area;
use arson_field::area_file::{Coordinates, centre_origin, read_polygons, to_local};
use arson_field::frame::LocalFrame;
use arson_field::mission::MissionPlan;

use crate::coverage::CoverageArgs;
use crate::export::{Export, export, export_options, numbers, parse_origin};
use crate::refuse::{Stop, exit_of};

/// Widest area the local frame is used for, metres (the plane's distortion grows with the cube
/// of the distance from the origin: docs/FIELD.md).
pub const MAX_EXTENT_M: f64 = 50_000.0;

/// Most observation points an area may need (estimated from its bounding box).
pub const MAX_AREA_POINTS: f64 = 2.0e6;

/// The options of `--area-file`, checked before the file is read.
struct AreaOptions {
    coordinates: Coordinates,
    r_m: f64,
    uavs: u32,
    method: Method,
    export: Export,
    origin: Option<LocalFrame>,
}

impl AreaOptions {
    /// The options, or the refusal of the first that is wrong.
    fn parse(args: &CoverageArgs) -> Result<Self, String> {
        let coordinates = match args.coordinates.as_str() {
            "wgs84" => Coordinates::Wgs84,
            "metres" | "meters" => Coordinates::LocalMetres,
            other => {
                return Err(format!(
                    "--coordinates {other:?} is unknown: wgs84 ([longitude, latitude] in \
                     degrees, GeoJSON's own) or metres ([east, north] of a local frame)"
                ));
            }
        };
        let r_m = match args.radius {
            Some(r) if r.is_finite() && r > 0.0 => r,
            Some(r) => {
                return Err(format!(
                    "--radius {r} is invalid: a positive length in metres"
                ));
            }
            None => return Err("--area-file needs --radius (the sensor radius r in metres)".into()),
        };
        let uavs = u32::try_from(args.uavs)
            .ok()
            .filter(|m| (1..=crate::coverage::MAX_UAVS).contains(m))
            .ok_or_else(|| {
                format!(
                    "--uavs {} is invalid: 1..={}",
                    args.uavs,
                    crate::coverage::MAX_UAVS
                )
            })?;
        let method = match &args.method {
            None => Method::Best,
            Some(name) => match Method::from_name(name) {
                Some(m @ (Method::Boxes | Method::Baseline | Method::Best)) => m,
                Some(_) => {
                    return Err(format!(
                        "--method {name:?} needs a whole rectangle of points; with --area-file: \
                         boxes, baseline or best"
                    ));
                }
                None => {
                    return Err(format!(
                        "--method {name:?} is unknown; with --area-file: boxes, baseline or best"
                    ));
                }
            },
        };
        Ok(AreaOptions {
            coordinates,
            r_m,
            uavs,
            method,
            export: export_options(args.altitude_m, args.speed)?,
            origin: args.origin.as_deref().map(parse_origin).transpose()?,
        })
    }
}

/// The area of `file` in metres, checked as a coverage area, and its frame (given, or the middle
/// of a WGS84 area; none for metres without `--origin`); or the refusal.
fn read_area(file: &Path, opts: &AreaOptions) -> Result<(Area, Option<LocalFrame>), String> {
    let named = |e: &dyn std::fmt::Display| format!("--area-file {}: {e}", file.display());
    let limit = arson_orchestrator::input::MAX_AREA_BYTES;
    let text = arson_orchestrator::input::read_text(file, limit, "GeoJSON area file")
        .map_err(|e| named(&e))?;
    let polygons = read_polygons(&text, opts.coordinates).map_err(|e| named(&e))?;
    let frame = match (opts.origin, opts.coordinates) {
        (Some(f), _) => Some(f),
        (None, Coordinates::Wgs84) => {
            centre_origin(&polygons).and_then(|o| LocalFrame::new(o).ok())
        }
        (None, Coordinates::LocalMetres) => None,
    };
    let area_m = match (opts.coordinates, &frame) {
        (Coordinates::Wgs84, Some(f)) => to_local(&polygons, f),
        _ => polygons,
    };
    if let Some(b) = area_m.bounding_rect()
        && b.width().max(b.height()) > MAX_EXTENT_M
    {
        return Err(named(&format!(
            "the area is {:.1} km across; at most {} km (the local frame's distortion grows \
             with distance: split the area)",
            b.width().max(b.height()) / 1000.0,
            MAX_EXTENT_M / 1000.0
        )));
    }
    let area = Area::new(area_m).map_err(|e| named(&e))?;
    let b = area.bounds();
    let r_m = opts.r_m;
    let estimate = b.width() * b.height() / (1.5 * 3f64.sqrt() * r_m * r_m);
    if estimate > MAX_AREA_POINTS {
        return Err(format!(
            "--radius {r_m} over this area needs about {estimate:.0} observation points; at most \
             {MAX_AREA_POINTS} (a larger radius gives fewer)"
        ));
    }
    Ok((area, frame))
}

/// `--depot` in metres of the area's frame, if given; or the refusal.
fn depot_m(
    args: &CoverageArgs,
    opts: &AreaOptions,
    frame: Option<&LocalFrame>,
) -> Result<Option<[f64; 2]>, String> {
    let Some(text) = &args.depot else {
        return Ok(None);
    };
    let allowed = match opts.coordinates {
        Coordinates::Wgs84 => "LAT,LON in degrees, e.g. 46.51,6.56",
        Coordinates::LocalMetres => "E,N in metres of the area's frame, e.g. 0,0",
    };
    let v = numbers(text, "--depot", allowed, &[2])?;
    Ok(Some(match (opts.coordinates, frame) {
        (Coordinates::Wgs84, Some(f)) => f.to_local(v[0], v[1]),
        _ => [v[0], v[1]],
    }))
}

/// Runs `arson coverage --area-file`: the options and the area checked, the plan made and
/// certified, then its outputs (`--csv`, `--svg`, `--export`) and its report.
pub(crate) fn area_command(args: &CoverageArgs, file: &Path) -> anyhow::Result<ExitCode> {
    exit_of(area_to(args, file, &mut std::io::stdout().lock()))
}

/// `arson coverage --area-file FILE` with its report written to `out` (for a program
/// embedding ARSOn, the Python package): the exit code, or why it did not run.
pub fn area_to(
    args: &CoverageArgs,
    file: &Path,
    out: &mut dyn std::io::Write,
) -> Result<ExitCode, Stop> {
    let opts = match AreaOptions::parse(args) {
        Ok(o) => o,
        Err(e) => return Err(Stop::refused(e)),
    };
    let (area, frame) = match read_area(file, &opts) {
        Ok(a) => a,
        Err(e) => return Err(Stop::refused(e)),
    };
    let planned = depot_m(args, &opts, frame.as_ref()).and_then(|depot| {
        plan_area(&area, opts.r_m, depot, opts.uavs, opts.method).map_err(|e| e.to_string())
    });
    let plan = match planned {
        Ok(p) => p,
        Err(e) => return Err(Stop::refused(e)),
    };
    if plan.points.len() < opts.uavs as usize {
        return Err(Stop::refused(format!(
            "--uavs {} is invalid: more UAVs than the area's {} observation points (at most {})",
            opts.uavs,
            plan.points.len(),
            plan.points.len()
        )));
    }
    if args.export.is_some() && frame.is_none() {
        return Err(Stop::refused(
            "--export of an area in metres needs --origin LAT,LON[,ALT] (where its 0,0 is)",
        ));
    }
    let cert = plan.certificate(&area);
    if let Some(path) = &args.csv {
        arson_lab::coverage_figures::write_waypoints(path, &cert.paths)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let makespan_s = opts.export.speed_mps.map(|v| cert.verdict.makespan_m / v);
    if let Some(path) = &args.svg {
        draw(path, &area, &cert, makespan_s)
            .with_context(|| format!("drawing {}", path.display()))?;
    }
    let mut exported = Vec::new();
    if let (Some(dir), Some(frame)) = (&args.export, &frame) {
        let mission = MissionPlan {
            frame,
            area_m: area.parts(),
            depot_m: plan.depot_m,
            points_m: &cert.observation_points_m,
            paths_m: &cert.paths,
            altitude_m: opts.export.altitude_m,
            speed_mps: opts.export.speed_mps,
        };
        exported = export(dir, &mission)?;
    }
    let report = Report {
        args,
        file,
        opts: &opts,
        area: &area,
        frame: frame.as_ref(),
        depot_m: plan.depot_m,
        cert: &cert,
        makespan_s,
        exported: &exported,
    };
    if args.json {
        report.json(out)?;
    } else {
        report.text(out)?;
    }
    Ok(if cert.verdict.valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// What `arson coverage --area-file` reports of a plan.
struct Report<'a> {
    args: &'a CoverageArgs,
    file: &'a Path,
    opts: &'a AreaOptions,
    area: &'a Area,
    frame: Option<&'a LocalFrame>,
    depot_m: [f64; 2],
    cert: &'a arson_coverage::area::plan::AreaCertificate,
    makespan_s: Option<f64>,
    exported: &'a [String],
}

impl Report<'_> {
    /// The certificate as one JSON object (`--json`).
    fn json(&self, out: &mut dyn std::io::Write) -> anyhow::Result<()> {
        let mut v = serde_json::to_value(self.cert)?;
        v["area_file"] = self.file.display().to_string().into();
        v["coordinates"] = self.args.coordinates.clone().into();
        v["origin"] = serde_json::to_value(self.frame.map(|f| f.origin()))?;
        v["depot_wgs84"] = serde_json::to_value(self.frame.map(|f| f.to_wgs84(self.depot_m)))?;
        v["holes"] = self.area.holes().len().into();
        v["speed_mps"] = serde_json::to_value(self.opts.export.speed_mps)?;
        v["altitude_m"] = self.opts.export.altitude_m.into();
        v["makespan_s"] = serde_json::to_value(self.makespan_s)?;
        v["exported"] = serde_json::to_value(self.exported)?;
        v["arson"] = crate::build_info::provenance();
        serde_json::to_writer(&mut *out, &v)?;
        writeln!(out)?;
        Ok(())
    }

    /// The certificate in words.
    fn text(&self, out: &mut dyn std::io::Write) -> anyhow::Result<()> {
        let (cert, r_m) = (self.cert, self.opts.r_m);
        let origin = self.frame.map_or("no geographic origin".to_string(), |f| {
            let o = f.origin();
            format!("origin {:.6}, {:.6}, {} m", o.lat_deg, o.lon_deg, o.alt_m)
        });
        writeln!(
            out,
            "coverage of {} ({}, {origin}): {} x {} UAV(s), {} points of r = {} m ({} moved at \
             edges and shores) over {:.3} km2 with {} hole(s)",
            self.file.display(),
            self.args.coordinates,
            cert.method,
            cert.uavs,
            cert.points,
            r_m,
            cert.moved_points,
            cert.surface_m2 / 1e6,
            self.area.holes().len()
        )?;
        let time = self.makespan_s.map_or(String::new(), |s| {
            format!(
                " ({s:.1} s at {} m/s)",
                self.opts.export.speed_mps.unwrap_or(0.0)
            )
        });
        writeln!(
            out,
            "length {:.1} m in all, longest path {:.1} m{time}; N sqrt(3) r = {:.1} m",
            cert.verdict.total_length_m, cert.verdict.makespan_m, cert.lattice_length_m
        )?;
        writeln!(
            out,
            "sampled {} points of the area (every {:.2} m): {} farther than r, farthest {:.4} r",
            cert.verdict.samples,
            cert.verdict.sample_spacing_m,
            cert.verdict.uncovered,
            cert.verdict.farthest_m / r_m
        )?;
        crate::export::print_verdict(
            out,
            cert.verdict.valid,
            "valid: every path closed at the depot, no waypoint or leg inside a hole, every \
             observation point visited, every sample within r",
            &cert.verdict.violations,
            self.args.export.as_deref(),
            self.exported,
        )?;
        Ok(())
    }
}

/// Draws the plan over the area (`--svg`).
fn draw(
    path: &Path,
    area: &Area,
    cert: &arson_coverage::area::plan::AreaCertificate,
    makespan_s: Option<f64>,
) -> Result<(), arson_lab::figures::FigureError> {
    let ring = |r: &geo::LineString<f64>| r.0.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>();
    let outlines: Vec<Vec<[f64; 2]>> = area.parts().0.iter().map(|p| ring(p.exterior())).collect();
    let holes: Vec<Vec<[f64; 2]>> = area.holes().iter().map(|h| ring(h.exterior())).collect();
    let uavs = if cert.uavs == 1 {
        "1 UAV".to_string()
    } else {
        format!("{} UAVs", cert.uavs)
    };
    let zones = match holes.len() {
        0 => String::new(),
        1 => ", 1 no-fly zone".to_string(),
        n => format!(", {n} no-fly zones"),
    };
    let title = format!(
        "{}: {uavs} over {} observation points (r = {} m){zones}",
        cert.method, cert.points, cert.radius_m
    );
    let time = makespan_s.map_or(String::new(), |s| format!(" ({:.0} s)", s));
    let subtitle = format!(
        "{:.2} km flown in all; the longest path, {:.2} km{time}, ends the search",
        cert.verdict.total_length_m / 1000.0,
        cert.verdict.makespan_m / 1000.0
    );
    arson_lab::figures::area_picture(
        path,
        &arson_lab::figures::AreaPicture {
            title: &title,
            subtitle: &subtitle,
            outlines: &outlines,
            holes: &holes,
            points: &cert.observation_points_m,
            paths: &cert.paths,
        },
    )
}
