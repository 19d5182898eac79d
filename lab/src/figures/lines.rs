//! Lines of a statistic against a numeric axis, with 95% confidence intervals as error bars: one
//! panel, or small multiples (one panel per value of a facet) sharing their scales, the legend
//! beside the data, reference lines dashed.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;

use super::axis::{AxisScale, from_zero};
use super::common::{COLOURS, FigureError, Line, PALETTE, draw_err, err};

/// One panel of a line figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Facet {
    /// Its title (the facet's value; empty for a figure of one panel).
    pub title: String,
    /// Its lines; references are drawn dashed in grey shades, the others in colour.
    pub lines: Vec<Line>,
}

/// A line figure.
#[derive(Debug, Clone, PartialEq)]
pub struct LineFigure {
    /// The figure's title.
    pub title: String,
    /// What x is.
    pub x_desc: String,
    /// What y is, with its unit.
    pub y_desc: String,
    /// Log x: `None` leaves it to the data (more than two decades).
    pub log_x: Option<bool>,
    /// Log y.
    pub log_y: bool,
    /// The panels.
    pub facets: Vec<Facet>,
}

impl LineFigure {
    /// The series lines of the panel that has the most.
    pub fn most_lines(&self) -> usize {
        self.facets
            .iter()
            .map(|f| f.lines.iter().filter(|l| !l.reference).count())
            .max()
            .unwrap_or(0)
    }

    /// Whether its points fit a log y axis: every mean and lower end above 0 (else the figure
    /// is drawn on a linear y axis).
    pub fn log_y_possible(&self) -> bool {
        self.facets
            .iter()
            .flat_map(|f| f.lines.iter().flat_map(|l| l.points.iter()))
            .all(|p| p.1 > 0.0 && p.2 > 0.0)
    }
}

const PANEL: (u32, u32) = (520, 360);
const LEGEND_ROW: u32 = 20;

/// Draws `figure` to `path` (SVG). Fails when a panel has more lines than colours
/// ([`COLOURS`]): facet the figure instead.
pub fn line_figure(path: &Path, figure: &LineFigure) -> Result<(), FigureError> {
    let e = err(path);
    if figure.most_lines() > COLOURS {
        return Err(e(format!(
            "{} lines in one panel, more than the {COLOURS} colours that tell them apart",
            figure.most_lines()
        )));
    }
    let points = || {
        figure
            .facets
            .iter()
            .flat_map(|f| f.lines.iter().flat_map(|l| l.points.iter()))
    };
    let x = AxisScale::of(points().map(|p| p.0), figure.log_x);
    let y_max = points().map(|p| p.3.max(p.1)).fold(0.0, f64::max);
    let (y_top, all_zero) = from_zero(y_max);
    let y_log = figure.log_y && figure.log_y_possible();
    let y_min_pos = points().map(|p| p.2.min(p.1)).fold(f64::INFINITY, f64::min);

    // The legend: every label once, in order of appearance.
    let mut legend: Vec<(String, usize, bool)> = Vec::new();
    let (mut colour, mut grey) = (0, 0);
    for l in figure.facets.iter().flat_map(|f| &f.lines) {
        if legend.iter().any(|(label, ..)| *label == l.label) {
            continue;
        }
        let k = if l.reference { &mut grey } else { &mut colour };
        legend.push((l.label.clone(), *k, l.reference));
        *k += 1;
    }
    let style_of = |label: &str| {
        legend
            .iter()
            .find(|(l, ..)| l == label)
            .map_or((0, false), |(_, k, r)| (*k, *r))
    };
    let longest = legend
        .iter()
        .map(|(l, ..)| l.chars().count())
        .max()
        .unwrap_or(0);
    let legend_w = (longest as u32 * 7 + 60).clamp(120, 360);

    let n = figure.facets.len().max(1);
    // Two by two for four panels, else rows of up to three.
    let columns = if n == 4 { 2 } else { n.min(3) };
    let rows = n.div_ceil(columns);
    let title_h = 44;
    let size = (
        PANEL.0 * columns as u32 + legend_w,
        (PANEL.1 * rows as u32 + title_h).max(legend.len() as u32 * LEGEND_ROW + title_h + 40),
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err(path))?;
    let title = if all_zero && !figure.title.trim().is_empty() {
        format!("{} (every value is 0)", figure.title)
    } else {
        figure.title.clone()
    };
    let root = super::common::title_band(root, &title, 22).map_err(draw_err(path))?;
    let (plots, legend_area) = root.split_horizontally(PANEL.0 * columns as u32);
    let areas = plots.split_evenly((rows, columns));
    let (x_lo, x_hi) = x.padded();
    let y_lo = y_min_pos * 0.8;
    for (facet, area) in figure.facets.iter().zip(&areas) {
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .caption(&facet.title, ("sans-serif", 16));
        let args = PanelArgs {
            path,
            facet,
            x: &x,
            y_desc: &figure.y_desc,
            x_desc: &figure.x_desc,
            style_of: &style_of,
        };
        match (x.log, y_log) {
            (false, false) => draw_panel(builder, x_lo..x_hi, 0.0..y_top, &args),
            (true, false) => draw_panel(builder, (x_lo..x_hi).log_scale(), 0.0..y_top, &args),
            (false, true) => draw_panel(builder, x_lo..x_hi, (y_lo..y_top).log_scale(), &args),
            (true, true) => draw_panel(
                builder,
                (x_lo..x_hi).log_scale(),
                (y_lo..y_top).log_scale(),
                &args,
            ),
        }?;
    }
    draw_legend(&legend_area, &legend, path)?;
    root.present().map_err(draw_err(path))
}

struct PanelArgs<'a> {
    path: &'a Path,
    facet: &'a Facet,
    x: &'a AxisScale,
    x_desc: &'a str,
    y_desc: &'a str,
    style_of: &'a dyn Fn(&str) -> (usize, bool),
}

/// The colour of series `k`, or of reference `k` (shades of grey).
fn colour(k: usize, reference: bool) -> RGBColor {
    if reference {
        const GREYS: [RGBColor; 4] = [
            RGBColor(0, 0, 0),
            RGBColor(90, 90, 90),
            RGBColor(150, 150, 150),
            RGBColor(40, 40, 40),
        ];
        GREYS[k % GREYS.len()]
    } else {
        PALETTE[k % COLOURS]
    }
}

/// The dash and gap lengths (pixels) of reference `k`: each reference its own pattern, so two
/// greys never need telling apart by shade alone.
fn dashes(k: usize) -> (u32, u32) {
    const DASHES: [(u32, u32); 4] = [(7, 5), (2, 3), (12, 4), (4, 8)];
    DASHES[k % DASHES.len()]
}

fn draw_panel<X, Y>(
    mut builder: ChartBuilder<'_, '_, SVGBackend<'_>>,
    x_range: X,
    y_range: Y,
    a: &PanelArgs<'_>,
) -> Result<(), FigureError>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = draw_err(a.path);
    let mut chart = builder.build_cartesian_2d(x_range, y_range).map_err(&e)?;
    let x = *a.x;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.1))
        .x_labels(x.labels())
        .y_labels(6)
        .x_label_formatter(&|v| x.label(*v))
        .y_label_formatter(&|v| super::axis::tick(*v))
        .x_desc(a.x_desc)
        .y_desc(a.y_desc)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(&e)?;
    for line in &a.facet.lines {
        let (k, reference) = (a.style_of)(&line.label);
        let c = colour(k, reference);
        let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0, p.1)).collect();
        if reference {
            chart
                .draw_series(DashedLineSeries::new(
                    pts.clone(),
                    dashes(k).0,
                    dashes(k).1,
                    c.stroke_width(2),
                ))
                .map_err(&e)?;
            chart
                .draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 4, c.filled())))
                .map_err(&e)?;
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(&e)?;
        chart
            .draw_series(
                line.points
                    .iter()
                    .filter(|p| p.3 > p.2)
                    .map(|p| ErrorBar::new_vertical(p.0, p.2, p.1, p.3, c.stroke_width(1), 6)),
            )
            .map_err(&e)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(&e)?;
    }
    Ok(())
}

/// Draws the legend rows beside the panels: a line sample (dashed for references) and the label.
fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    legend: &[(String, usize, bool)],
    path: &Path,
) -> Result<(), FigureError> {
    let e = draw_err(path);
    for (row, (label, k, reference)) in legend.iter().enumerate() {
        let y = 60 + row as i32 * LEGEND_ROW as i32;
        let c = colour(*k, *reference);
        if *reference {
            let (dash, gap) = dashes(*k);
            let mut x0 = 8;
            while x0 < 36 {
                let x1 = (x0 + dash as i32).min(36);
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2)))
                    .map_err(&e)?;
                x0 = x1 + gap as i32;
            }
            area.draw(&TriangleMarker::new((22, y), 4, c.filled()))
                .map_err(&e)?;
        } else {
            area.draw(&PathElement::new(vec![(8, y), (36, y)], c.stroke_width(2)))
                .map_err(&e)?;
            area.draw(&Circle::new((22, y), 3, c.filled()))
                .map_err(&e)?;
        }
        area.draw(&Text::new(
            label.clone(),
            (44, y - 7),
            ("sans-serif", 13).into_font().color(&BLACK),
        ))
        .map_err(&e)?;
    }
    Ok(())
}
