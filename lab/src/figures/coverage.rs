//! The picture of one coverage plan (chapter 3): observation points, their sensor footprints
//! when few, and every UAV's path, on equal x and y scales, with a legend beside the map.

use std::path::Path;

use plotters::prelude::*;

use super::axis::tick;
use super::common::map_chart;
use super::common::{FigureError, MapChart, draw_paths_and_depot, draw_uav_legend, err, map_frame};

/// Most observation points drawn as dots (beyond, the paths alone).
const MAX_DOTS: u64 = 20_000;
/// Most observation points whose footprint (a disc of radius r) is drawn.
const MAX_DISCS: u64 = 200;

/// How a method reads in a title.
fn method_title(method: &str) -> String {
    match method {
        "hamiltonian" => "Hamiltonian cycle".into(),
        "baseline" => "Baseline (one cycle cut into M)".into(),
        other => {
            let mut c = other.chars();
            c.next().map_or_else(String::new, |f| {
                f.to_uppercase().collect::<String>() + c.as_str()
            })
        }
    }
}

/// The two title lines of a plan: what it is, and what it costs.
fn titles(cert: &arson_coverage::Certificate) -> (String, String) {
    let uavs = if cert.uavs == 1 {
        "1 UAV".to_string()
    } else {
        format!("{} UAVs", cert.uavs)
    };
    let first = format!(
        "{}: {uavs} over N = {} observation points (r = {} m)",
        method_title(cert.method),
        cert.points,
        tick(cert.radius_m)
    );
    let above = match cert.loss_edges {
        0 => "none more than N".to_string(),
        k if k > 0 => format!("{k} more than N"),
        k => format!("{} fewer than N", -k),
    };
    let second = if cert.uavs == 1 {
        format!("{} legs of sqrt(3) r, {above}", cert.edges_total)
    } else {
        format!(
            "{} legs of sqrt(3) r in all, {above}; the longest path, {} legs, ends the search",
            cert.edges_total, cert.makespan_edges
        )
    };
    (first, second)
}

/// Draws a coverage plan: the observation points (dots, for up to 20 000 of them; with their
/// footprints for up to 200), every UAV's path in its own colour and the depot, with a legend.
pub fn coverage_picture(
    path: &Path,
    cert: &arson_coverage::Certificate,
) -> Result<(), FigureError> {
    let e = err(path);
    let r = cert.radius_m;
    let points = lattice_points(cert);
    let Some((x_lo, x_hi, y_lo, y_hi)) = extent(cert, &points) else {
        return Err(e("the plan has no waypoints to draw".into()));
    };
    let scale = (760.0 / (x_hi - x_lo)).min(560.0 / (y_hi - y_lo));
    let (first, second) = titles(cert);
    let (root, map_area, legend_area) = map_frame(
        path,
        (x_lo, x_hi, y_lo, y_hi),
        (760.0, 560.0),
        (&first, &second),
        230,
    )?;
    let mut chart = map_chart(&map_area, (x_lo, x_hi, y_lo, y_hi)).map_err(|x| e(x.to_string()))?;
    let discs = cert.points <= MAX_DISCS;
    let disc_px = discs.then(|| (r * scale).round() as i32);
    draw_plan(&mut chart, cert, &points, disc_px).map_err(|x| e(x.to_string()))?;
    draw_plan_legend(&legend_area, cert, !points.is_empty(), discs)
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))
}

/// Colour of a sensor footprint.
const FOOTPRINT: RGBColor = RGBColor(120, 120, 120);

/// The observation points of the plan's hexagonal lattice, when there are few enough to draw
/// ([`MAX_DOTS`]); else none.
fn lattice_points(cert: &arson_coverage::Certificate) -> Vec<(f64, f64)> {
    if cert.points > MAX_DOTS {
        return Vec::new();
    }
    let (r, s3) = (cert.radius_m, 3f64.sqrt());
    let [a, b] = cert.grid;
    (0..b)
        .flat_map(|j| {
            (0..a).map(move |i| {
                let shift = if j % 2 == 0 { 0.5 } else { 0.0 };
                (
                    s3 * r * (f64::from(i) + shift),
                    r * (1.5 * f64::from(j) + 0.5),
                )
            })
        })
        .collect()
}

/// The extent of everything drawn, with a radius of room (footprints fit inside); none when
/// there is nothing to draw.
fn extent(
    cert: &arson_coverage::Certificate,
    points: &[(f64, f64)],
) -> Option<(f64, f64, f64, f64)> {
    let r = cert.radius_m;
    let all = cert
        .paths
        .iter()
        .flatten()
        .map(|p| (p[0], p[1]))
        .chain(points.iter().copied());
    let (x_lo, x_hi, y_lo, y_hi) = all.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    x_lo.is_finite()
        .then_some((x_lo - r, x_hi + r, y_lo - r, y_hi + r))
}

/// The axes, the footprints (`disc_px` pixels across, when drawn), the points, every UAV's
/// path and the depot.
fn draw_plan(
    chart: &mut MapChart<'_, '_>,
    cert: &arson_coverage::Certificate,
    points: &[(f64, f64)],
    disc_px: Option<i32>,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()?;
    if let Some(px) = disc_px {
        chart.draw_series(
            points
                .iter()
                .map(|&p| Circle::new(p, px, FOOTPRINT.mix(0.5))),
        )?;
    }
    chart.draw_series(
        points
            .iter()
            .map(|&p| Circle::new(p, 2, BLACK.mix(0.45).filled())),
    )?;
    draw_paths_and_depot(chart, &cert.paths)
}

/// The legend: each UAV with its path's legs, then the marks (the points and footprints when
/// drawn).
fn draw_plan_legend(
    legend_area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    cert: &arson_coverage::Certificate,
    points: bool,
    discs: bool,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let (s3, r) = (3f64.sqrt(), cert.radius_m);
    let label = |u: usize| {
        let legs = cert.paths[u].len().saturating_sub(1);
        let length_m = legs as f64 * s3 * r;
        let length = if length_m >= 10_000.0 {
            format!("{:.1} km", length_m / 1000.0)
        } else {
            format!("{length_m:.0} m")
        };
        format!("UAV {}: {legs} legs, {length}", u + 1)
    };
    let mut y = draw_uav_legend(legend_area, cert.paths.len(), label, 8)?;
    let row = |y: &mut i32| {
        let at = *y;
        *y += 22;
        at
    };
    if points {
        let at = row(&mut y);
        legend_area.draw(&Circle::new((23, at), 2, BLACK.mix(0.45).filled()))?;
        legend_area.draw(&Text::new("observation point", (44, at - 7), font.clone()))?;
    }
    if discs {
        let at = row(&mut y) + 4;
        legend_area.draw(&Circle::new((23, at), 9, FOOTPRINT.mix(0.5)))?;
        legend_area.draw(&Text::new(
            "sensor footprint (radius r)",
            (44, at - 7),
            font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn titles_say_the_method_the_uavs_and_the_cost_in_words() {
        let g = arson_coverage::hex::HexGrid {
            a: 9,
            b: 8,
            r_m: 1.0,
        };
        let one = arson_coverage::plan(g, 1, arson_coverage::Method::Hamiltonian)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert_eq!(
            titles(&one),
            (
                "Hamiltonian cycle: 1 UAV over N = 72 observation points (r = 1 m)".to_string(),
                "72 legs of sqrt(3) r, none more than N".to_string()
            )
        );
        let four = arson_coverage::plan(g, 4, arson_coverage::Method::Flower)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        let (first, second) = titles(&four);
        assert!(first.starts_with("Flower: 4 UAVs over N = 72"), "{first}");
        assert!(
            second.ends_with(&format!(
                "the longest path, {} legs, ends the search",
                four.makespan_edges
            )),
            "{second}"
        );
    }
}
