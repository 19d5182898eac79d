//! The picture of a coverage plan over a real area: the area (green) and its no-fly holes (blue),
//! the observation points, every UAV's path and the depot, on equal east and north scales, with a
//! legend giving each path's length in metres.

use std::path::Path;

use plotters::prelude::*;

use super::axis::tick;
use super::common::map_chart;
use super::common::{
    FigureError, MapChart, draw_err, draw_paths_and_depot, draw_uav_legend, err, map_frame,
};

/// What an area picture shows, metres east and north of the plan's frame.
#[derive(Debug, Clone, Copy)]
pub struct AreaPicture<'a> {
    /// First title line (what was planned).
    pub title: &'a str,
    /// Second title line (what it costs).
    pub subtitle: &'a str,
    /// The outer rings of the area's polygons.
    pub outlines: &'a [Vec<[f64; 2]>],
    /// The holes (no-fly zones).
    pub holes: &'a [Vec<[f64; 2]>],
    /// The observation points.
    pub points: &'a [[f64; 2]],
    /// Per UAV, its waypoints from the depot back to it.
    pub paths: &'a [Vec<[f64; 2]>],
}

fn length_text(path: &[[f64; 2]]) -> String {
    let m: f64 = path
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    if m >= 10_000.0 {
        format!("{:.2} km", m / 1000.0)
    } else {
        format!("{m:.0} m")
    }
}

/// Draws `pic` to an SVG file at `path`.
pub fn area_picture(path: &Path, pic: &AreaPicture<'_>) -> Result<(), FigureError> {
    let e = draw_err(path);
    let Some((x_lo, x_hi, y_lo, y_hi)) = area_extent(pic) else {
        return Err(err(path)("the plan has no extent to draw".into()));
    };
    let (root, map_area, legend_area) = map_frame(
        path,
        (x_lo, x_hi, y_lo, y_hi),
        (760.0, 600.0),
        (pic.title, pic.subtitle),
        250,
    )?;
    let mut chart = map_chart(&map_area, (x_lo, x_hi, y_lo, y_hi)).map_err(&e)?;
    draw_area_plan(&mut chart, pic).map_err(&e)?;
    draw_area_legend(&legend_area, pic).map_err(&e)?;
    root.present().map_err(&e)
}

/// Colour of the area to search.
const LAND: RGBColor = RGBColor(214, 234, 200);

/// Colour of a no-fly zone.
const WATER: RGBColor = RGBColor(170, 205, 240);

/// The extent of the outlines, paths and points, padded by 3 % of the larger side; none when
/// they span nothing.
fn area_extent(pic: &AreaPicture<'_>) -> Option<(f64, f64, f64, f64)> {
    let all = pic
        .outlines
        .iter()
        .flatten()
        .chain(pic.paths.iter().flatten())
        .chain(pic.points);
    let (x_lo, x_hi, y_lo, y_hi) = all.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p[0]), b.max(p[0]), c.min(p[1]), d.max(p[1])),
    );
    if !x_lo.is_finite() || x_hi <= x_lo || y_hi <= y_lo {
        return None;
    }
    let pad = 0.03 * (x_hi - x_lo).max(y_hi - y_lo);
    Some((x_lo - pad, x_hi + pad, y_lo - pad, y_hi + pad))
}

/// The axes, the area and its holes with their outlines, the points, every UAV's path and the
/// depot.
fn draw_area_plan(
    chart: &mut MapChart<'_, '_>,
    pic: &AreaPicture<'_>,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("east (m)")
        .y_desc("north (m)")
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()?;
    let ring = |r: &Vec<[f64; 2]>| r.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    chart.draw_series(
        pic.outlines
            .iter()
            .map(|r| Polygon::new(ring(r), LAND.filled())),
    )?;
    chart.draw_series(
        pic.holes
            .iter()
            .map(|r| Polygon::new(ring(r), WATER.filled())),
    )?;
    for r in pic.outlines.iter().chain(pic.holes) {
        let mut closed = ring(r);
        closed.extend(closed.first().copied());
        chart.draw_series(std::iter::once(PathElement::new(closed, BLACK.mix(0.6))))?;
    }
    chart.draw_series(
        pic.points
            .iter()
            .map(|p| Circle::new((p[0], p[1]), 2, BLACK.mix(0.45).filled())),
    )?;
    draw_paths_and_depot(chart, pic.paths)
}

/// The legend: each UAV with its path's length, then the marks and the two fills.
fn draw_area_legend(
    legend_area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    pic: &AreaPicture<'_>,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let mut y = draw_uav_legend(
        legend_area,
        pic.paths.len(),
        |u| format!("UAV {}: {}", u + 1, length_text(&pic.paths[u])),
        22,
    )?;
    let mut row = || {
        let at = y;
        y += 22;
        at
    };
    let at = row();
    legend_area.draw(&Circle::new((23, at), 2, BLACK.mix(0.45).filled()))?;
    legend_area.draw(&Text::new("observation point", (44, at - 7), font.clone()))?;
    for (label, colour) in [("area to search", LAND), ("no-fly zone (hole)", WATER)] {
        let at = row();
        legend_area.draw(&Rectangle::new(
            [(12, at - 7), (34, at + 7)],
            colour.filled(),
        ))?;
        legend_area.draw(&Text::new(label, (44, at - 7), font.clone()))?;
    }
    Ok(())
}
