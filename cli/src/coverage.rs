//! `arson coverage`: plans deterministic coverage (thesis chapter 3) and prints its certificate.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use arson_coverage::hex::HexGrid;
use arson_coverage::{Method, plan};

use crate::refuse::{Stop, exit_of, refuse};

/// Options of `arson coverage`.
#[derive(Debug, Args)]
pub struct CoverageArgs {
    /// The rectangle to cover, metres, e.g. 2000x1500 (with --radius).
    #[arg(long, value_name = "LXxLY", conflicts_with = "hex")]
    pub area: Option<String>,
    /// An area drawn on a map: a GeoJSON Polygon or MultiPolygon (or a Feature or
    /// FeatureCollection of them); its holes are no-fly zones that no path enters. With --radius.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["area", "hex"])]
    pub area_file: Option<PathBuf>,
    /// How --area-file's coordinates are given: wgs84 ([longitude, latitude] in degrees,
    /// GeoJSON's own) or metres ([east, north] of a local frame).
    #[arg(long, value_name = "FRAME", default_value = "wgs84")]
    pub coordinates: String,
    /// Where every UAV takes off and lands, with --area-file: LAT,LON (degrees) for a WGS84
    /// area, E,N (metres) for one in metres [default: the observation point nearest the area's
    /// south-west corner]. A rectangle's depot is W_hexa(1,1).
    #[arg(
        long,
        value_name = "LAT,LON",
        requires = "area_file",
        allow_hyphen_values = true
    )]
    pub depot: Option<String>,
    /// The local east-north frame's origin, LAT,LON or LAT,LON,ALT (degrees; metres above the
    /// WGS84 ellipsoid, the missions' home altitude, default 0) [default: the middle of a WGS84 area's
    /// bounding box; needed by --export for an area in metres or a rectangle, whose 0,0 it is].
    #[arg(long, value_name = "LAT,LON,ALT", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Write the missions into this folder: per UAV uav-N.plan (QGroundControl) and
    /// uav-N.waypoints (QGC WPL 110), and plan.geojson and plan.kml for the whole plan.
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
    /// Flying altitude of the exported missions, metres above home.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    pub altitude_m: f64,
    /// Speed over ground, metres per second: set in the exported missions, and the longest
    /// path's duration is printed [default: none; the autopilot keeps its own].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// The grid of observation points, e.g. 40x30 (A points per row, B rows).
    #[arg(long, value_name = "AxB")]
    pub hex: Option<String>,
    /// Sensor radius r, metres [default: 1 with --hex; needed with --area].
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// UAVs M, all starting and ending at the depot W_hexa(1,1); at most one per observation
    /// point.
    #[arg(
        long,
        value_name = "UAVS",
        visible_alias = "agents",
        default_value_t = 1,
        allow_negative_numbers = true
    )]
    pub uavs: i64,
    /// hamiltonian (one UAV), boxes, flower, lanes, best (the fewest edges with every UAV flying)
    /// or baseline (a general routing heuristic, N <= 20 000) [default: hamiltonian for one UAV,
    /// else best].
    #[arg(long, value_name = "NAME")]
    pub method: Option<String>,
    /// Print the certificate as JSON (paths included).
    #[arg(long)]
    pub json: bool,
    /// Draw the points and every UAV's path to this SVG file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Write every UAV's waypoints in metres (uav, seq, x_m, y_m) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
}

/// A validated `arson coverage` request.
struct Request {
    grid: HexGrid,
    /// The rectangle asked for, metres (the grid's own with --hex).
    area_m: (f64, f64),
    uavs: u32,
    method: Method,
}

fn pair(text: &str, what: &str, allowed: &str) -> Result<(f64, f64), String> {
    let bad = || format!("{what} {text:?} is invalid: {allowed}");
    let (a, b) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    Ok((a, b))
}

fn validate(args: &CoverageArgs) -> Result<Request, String> {
    let radius = |default: Option<f64>| -> Result<f64, String> {
        match args.radius.or(default) {
            Some(r) if r.is_finite() && r > 0.0 => Ok(r),
            Some(r) => Err(format!(
                "--radius {r:?} is invalid: a positive length in metres"
            )),
            None => Err("--area needs --radius (the sensor radius r in metres)".into()),
        }
    };
    let (grid, area_m) = match (&args.area, &args.hex) {
        (Some(area), None) => {
            let (lx, ly) = pair(
                area,
                "--area",
                "LXxLY in metres, both positive, e.g. 2000x1500",
            )?;
            if !(lx.is_finite() && ly.is_finite() && lx > 0.0 && ly > 0.0) {
                return Err(format!("--area {area:?} is invalid: both sides positive"));
            }
            let r = radius(None)?;
            let grid = HexGrid::for_area(lx, ly, r)
                .filter(|g| g.points() <= MAX_POINTS)
                .ok_or_else(|| {
                    format!(
                        "--area {area:?} with --radius {r:?} needs more than {MAX_POINTS} points"
                    )
                })?;
            (grid, (lx, ly))
        }
        (None, Some(hex)) => {
            let (a, b) = pair(hex, "--hex", "AxB with whole numbers A, B >= 2, e.g. 40x30")?;
            let whole = |x: f64| x.fract() == 0.0 && (2.0..=f64::from(u32::MAX)).contains(&x);
            if !whole(a) || !whole(b) {
                return Err(format!(
                    "--hex {hex:?} is invalid: AxB with whole numbers A, B >= 2"
                ));
            }
            let grid = HexGrid {
                a: a as u32,
                b: b as u32,
                r_m: radius(Some(1.0))?,
            };
            if grid.points() > MAX_POINTS {
                return Err(format!("--hex {hex:?}: more than {MAX_POINTS} points"));
            }
            (grid, grid.covered_m())
        }
        _ => return Err("give the area to cover: --area LXxLY --radius R, or --hex AxB".into()),
    };
    if grid.a < 2 || grid.b < 2 {
        return Err(format!(
            "the area needs a {}x{} grid: A and B must be at least 2 for closed paths (a smaller \
             radius gives more points)",
            grid.a, grid.b
        ));
    }
    let uavs = u32::try_from(args.uavs)
        .ok()
        .filter(|m| (1..=MAX_UAVS).contains(m))
        .ok_or_else(|| format!("--uavs {} is invalid: 1..={MAX_UAVS}", args.uavs))?;
    let points = u64::from(grid.a) * u64::from(grid.b);
    if u64::from(uavs) > points {
        return Err(format!(
            "--uavs {uavs} is invalid: more UAVs than the {points} observation points of the \
             {}x{} grid (at most {points})",
            grid.a, grid.b
        ));
    }
    let method = match &args.method {
        None if uavs == 1 => Method::Hamiltonian,
        None => Method::Best,
        Some(name) => Method::from_name(name)
            .ok_or_else(|| format!("--method {name:?} is unknown: {}", Method::NAMES))?,
    };
    Ok(Request {
        grid,
        area_m,
        uavs,
        method,
    })
}

/// Largest number of observation points a plan may have.
pub const MAX_POINTS: u64 = 100_000_000;

/// Largest number of UAVs.
pub const MAX_UAVS: u32 = 100_000;

/// Runs `arson coverage`.
pub(crate) fn coverage_command(args: &CoverageArgs) -> anyhow::Result<ExitCode> {
    exit_of(coverage_to(args, &mut std::io::stdout().lock()))
}

/// `arson coverage` (not `--area-file`) with its report written to `out` (for a program
/// embedding ARSOn, the Python package): the exit code, or why it did not run.
pub fn coverage_to(args: &CoverageArgs, out: &mut dyn Write) -> Result<ExitCode, Stop> {
    if args.coordinates != "wgs84" {
        return Err(Stop::refused("--coordinates is for --area-file"));
    }
    let export_opts = match crate::export::export_options(args.altitude_m, args.speed) {
        Ok(e) => e,
        Err(e) => return Err(Stop::refused(e)),
    };
    let frame = match args
        .origin
        .as_deref()
        .map(crate::export::parse_origin)
        .transpose()
    {
        Ok(f) => f,
        Err(e) => return Err(Stop::refused(e)),
    };
    if args.export.is_some() && frame.is_none() {
        return Err(Stop::refused(
            "--export of a rectangle needs --origin LAT,LON[,ALT]: where its corner 0,0 is",
        ));
    }
    let req = match validate(args) {
        Ok(r) => r,
        Err(e) => return Err(Stop::refused(e)),
    };
    let built = match plan(req.grid, req.uavs, req.method) {
        Ok(p) => p,
        Err(e) => return Err(Stop::refused(e)),
    };
    let cert = built.certificate();
    let g = req.grid;
    // Ten samples per r along each side, at most 3000 per side (coarser on big areas).
    let per_side = ((req.area_m.0.max(req.area_m.1) / g.r_m) * 10.0).clamp(50.0, 3000.0) as u32;
    let check = g.coverage_check(req.area_m.0, req.area_m.1, per_side);
    if let Some(path) = &args.csv {
        arson_lab::coverage_figures::write_waypoints(path, &cert.paths)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.svg {
        arson_lab::figures::coverage_picture(path, &cert)
            .with_context(|| format!("drawing {}", path.display()))?;
    }
    let mut exported = Vec::new();
    if let (Some(dir), Some(frame)) = (&args.export, &frame) {
        // The rectangle the points cover (3-7, 3-8), which holds the one asked for.
        let (lx, ly) = g.covered_m();
        let area = crate::export::rectangle(lx, ly);
        let points: Vec<[f64; 2]> = (0..g.b)
            .flat_map(|j| (0..g.a).map(move |i| [i, j]))
            .map(|v| {
                let p = g.position_m(v);
                [p.x, p.y]
            })
            .collect();
        let depot = g.position_m([0, 0]);
        let mission = arson_field::mission::MissionPlan {
            frame,
            area_m: &area,
            depot_m: [depot.x, depot.y],
            points_m: &points,
            paths_m: &cert.paths,
            altitude_m: export_opts.altitude_m,
            speed_mps: export_opts.speed_mps,
        };
        exported = crate::export::export(dir, &mission)?;
    }
    let makespan_m = cert.makespan_edges as f64 * g.dx_m();
    let makespan_s = export_opts.speed_mps.map(|v| makespan_m / v);
    if args.json {
        let mut v = serde_json::to_value(&cert)?;
        v["makespan_m"] = makespan_m.into();
        v["total_length_m"] = (cert.edges_total as f64 * g.dx_m()).into();
        v["speed_mps"] = serde_json::to_value(export_opts.speed_mps)?;
        v["altitude_m"] = export_opts.altitude_m.into();
        v["makespan_s"] = serde_json::to_value(makespan_s)?;
        v["origin"] = serde_json::to_value(frame.map(|f| f.origin()))?;
        v["exported"] = serde_json::to_value(&exported)?;
        v["coverage_check"] = serde_json::to_value(check)?;
        v["overlap_ratio"] = g.overlap_ratio().into();
        v["area_m"] = serde_json::json!([req.area_m.0, req.area_m.1]);
        v["arson"] = crate::build_info::provenance();
        serde_json::to_writer(&mut *out, &v)?;
        writeln!(out)?;
    } else {
        let (lx, ly) = g.covered_m();
        writeln!(
            out,
            "coverage: {} x {} UAV(s), {}x{} = {} points of r = {} m covering {:.1} x {:.1} m \
             (asked {:.1} x {:.1} m), overlap ratio {:.4}",
            cert.method,
            cert.uavs,
            g.a,
            g.b,
            cert.points,
            g.r_m,
            lx,
            ly,
            req.area_m.0,
            req.area_m.1,
            g.overlap_ratio()
        )?;
        writeln!(
            out,
            "edges {} in all (lower bound N = {}, loss {}, thesis formula {}), longest path {} \
             edges ({:.1} m)",
            cert.edges_total,
            cert.points,
            cert.loss_edges,
            cert.formula_loss_edges
                .map_or("none".to_string(), |f| format!("{f:.1}")),
            cert.makespan_edges,
            makespan_m
        )?;
        if let Some(s) = makespan_s {
            writeln!(
                out,
                "longest path {s:.1} s at {} m/s",
                export_opts.speed_mps.unwrap_or(0.0)
            )?;
        }
        writeln!(
            out,
            "sampled {} points of the area: {} farther than r, farthest {:.4} r",
            check.samples,
            check.uncovered,
            check.farthest_m / g.r_m
        )?;
        crate::export::print_verdict(
            out,
            cert.valid,
            "valid: every path closed at the depot, every step one edge, every point visited",
            &cert.violations,
            args.export.as_deref(),
            &exported,
        )?;
    }
    Ok(if cert.valid && check.uncovered == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Options of `arson coverage-figures`.
#[derive(Debug, Args)]
pub struct CoverageFiguresArgs {
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Largest sqrt(N) of the maps from built paths (steps of 10).
    #[arg(long, value_name = "K", default_value_t = 200)]
    pub built_sqrt_n: u32,
}

/// Runs `arson coverage-figures`: Fig 3-3, 3-14 and 3-15 from the formulas and from built paths,
/// and a picture of each method.
pub(crate) fn coverage_figures_command(
    args: &CoverageFiguresArgs,
    ui: &crate::ui::Ui,
) -> anyhow::Result<ExitCode> {
    if !(10..=2000).contains(&args.built_sqrt_n) {
        return Ok(refuse(&format!(
            "--built-sqrt-n {} is invalid: 10..=2000",
            args.built_sqrt_n
        )));
    }
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let bar = ui.bar(
        arson_lab::coverage_figures::built_cells(args.built_sqrt_n),
        "{elapsed_precise} [{bar:40}] {pos}/{len} plans of the built map, ETA {eta}",
    );
    let maps = arson_lab::coverage_figures::write(out, args.built_sqrt_n, &|| bar.inc(1));
    bar.finish_and_clear();
    let maps = maps?;
    let mut stdout = std::io::stdout().lock();
    for map in &maps {
        let wins: Vec<String> = map
            .wins
            .iter()
            .map(|(name, n)| format!("{name} {n}"))
            .collect();
        writeln!(
            stdout,
            "{} map: {} cells, best: {}",
            map.label,
            map.cells,
            wins.join(", ")
        )?;
    }
    writeln!(stdout, "figures in {}", out.display())?;
    Ok(ExitCode::SUCCESS)
}
