//! Lines of a statistic against a numeric axis, with 95% confidence intervals as error bars: one
//! panel, or small multiples (one panel per value of a facet) sharing their scales, the series
//! at one x drawn side by side (so no error bar hides another), each with its colour and its
//! marker shape, reference lines dashed in greys with hollow markers, the legend below the
//! panels, beside them or left out ([`FigureStyle`]).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;

use super::axis::{AxisScale, from_zero};
use super::common::{COLOURS, FigureError, Line, PALETTE, draw_err, err};
use super::style::{FigureStyle, LegendPlace, Marker};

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

/// How far apart the series of a panel are drawn at one x, as a share of the x axis: points of
/// different policies at the same x would hide each other's error bars.
const DODGE: f64 = 0.012;

/// One entry of the legend: the label, its style index and whether it is a reference.
type Entry = (String, usize, bool);

/// Draws `figure` to `path` (SVG), set as `style` says. Fails when a panel has more lines than
/// colours ([`COLOURS`]): facet the figure instead.
pub fn line_figure(
    path: &Path,
    figure: &LineFigure,
    style: &FigureStyle,
) -> Result<(), FigureError> {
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
    let mut legend: Vec<Entry> = Vec::new();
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
    let entry_w = |label: &str| style.text_px(label.chars().count()) + 56;

    let n = figure.facets.len().max(1);
    // Two by two for four panels, else rows of up to three.
    let columns = if n == 4 { 2 } else { n.min(3) };
    let rows = n.div_ceil(columns);
    let title_h = if figure.title.trim().is_empty() {
        0
    } else {
        style.title_px() * 2
    };
    let right_w = match style.legend {
        LegendPlace::Right => legend
            .iter()
            .map(|(l, ..)| entry_w(l))
            .max()
            .unwrap_or(0)
            .clamp(120, 420),
        _ => 0,
    };
    let plots_w = style.size_px.map_or(PANEL.0 * columns as u32, |(w, _)| {
        w.saturating_sub(right_w).max(100)
    });
    // Below: entries in rows as wide as the plots.
    let below_rows = match style.legend {
        LegendPlace::Below => legend_rows(&legend, plots_w, &entry_w),
        _ => Vec::new(),
    };
    let below_h = if !below_rows.is_empty() {
        below_rows.len() as u32 * style.line_px() + 16
    } else {
        0
    };
    let size = style.size_px.unwrap_or_else(|| {
        let h = PANEL.1 * rows as u32 + title_h + below_h;
        let right_h = legend.len() as u32 * style.line_px() + title_h + 40;
        let h = if style.legend == LegendPlace::Right {
            h.max(right_h)
        } else {
            h
        };
        (plots_w + right_w, h)
    });
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err(path))?;
    let title = if all_zero && !figure.title.trim().is_empty() {
        format!("{} (every value is 0)", figure.title)
    } else {
        figure.title.clone()
    };
    let root = super::common::title_band(root, &title, style.title_px()).map_err(draw_err(path))?;
    let (plots, legend_area) = root.split_horizontally(plots_w);
    let (plots, below_area) = {
        let h = plots.dim_in_pixel().1;
        plots.split_vertically(h.saturating_sub(below_h))
    };
    let areas = plots.split_evenly((rows, columns));
    let (x_lo, x_hi) = x.padded();
    let y_lo = y_min_pos * 0.8;
    for (facet, area) in figure.facets.iter().zip(&areas) {
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(10)
            .x_label_area_size(style.axis_px() * 3 + 2)
            .y_label_area_size(style.font_px * 5)
            .caption(&facet.title, ("sans-serif", style.caption_px()));
        let args = PanelArgs {
            path,
            facet,
            x: &x,
            x_range: (x_lo, x_hi),
            y_desc: &figure.y_desc,
            x_desc: &figure.x_desc,
            style_of: &style_of,
            style,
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
    match style.legend {
        LegendPlace::Right => {
            let at: Vec<(i32, i32)> = (0..legend.len())
                .map(|row| (0, 60 + (row as u32 * style.line_px()) as i32))
                .collect();
            draw_legend(&legend_area, &legend, &at, style, path)?;
        }
        LegendPlace::Below => {
            let mut at = Vec::new();
            for (row, entries) in below_rows.iter().enumerate() {
                let y = 8 + (row as u32 * style.line_px() + style.line_px() / 2) as i32;
                let mut x0 = 8i32;
                for &i in entries {
                    at.push((i, (x0, y)));
                    x0 += entry_w(&legend[i].0) as i32;
                }
            }
            at.sort_by_key(|(i, _)| *i);
            let at: Vec<(i32, i32)> = at.into_iter().map(|(_, p)| p).collect();
            draw_legend(&below_area, &legend, &at, style, path)?;
        }
        LegendPlace::None => {}
    }
    root.present().map_err(draw_err(path))
}

/// The legend's entries (by index) in rows that fit `width` pixels.
fn legend_rows(legend: &[Entry], width: u32, entry_w: &dyn Fn(&str) -> u32) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = 0;
    for (i, (label, ..)) in legend.iter().enumerate() {
        let w = entry_w(label);
        match rows.last_mut() {
            Some(row) if used + w <= width.saturating_sub(16) => {
                row.push(i);
                used += w;
            }
            _ => {
                rows.push(vec![i]);
                used = w;
            }
        }
    }
    rows
}

struct PanelArgs<'a> {
    path: &'a Path,
    facet: &'a Facet,
    x: &'a AxisScale,
    x_range: (f64, f64),
    x_desc: &'a str,
    y_desc: &'a str,
    style_of: &'a dyn Fn(&str) -> (usize, bool),
    style: &'a FigureStyle,
}

impl PanelArgs<'_> {
    /// Where series `j` of `n` is drawn at `x`: moved aside by its share of [`DODGE`], so the
    /// series at one x stand side by side, centred on it.
    fn dodged(&self, x: f64, j: usize, n: usize) -> f64 {
        let share = (j as f64 - (n as f64 - 1.0) / 2.0) * DODGE;
        let (lo, hi) = self.x_range;
        if self.x.log {
            x * (hi / lo).powf(share)
        } else {
            x + share * (hi - lo)
        }
    }
}

/// The colour of series `k`, or of reference `k` (shades of grey).
fn colour(k: usize, reference: bool) -> RGBColor {
    if reference {
        const GREYS: [RGBColor; 4] = [
            RGBColor(0, 0, 0),
            RGBColor(110, 110, 110),
            RGBColor(60, 60, 60),
            RGBColor(150, 150, 150),
        ];
        GREYS[k % GREYS.len()]
    } else {
        PALETTE[k % COLOURS]
    }
}

/// The dash and gap lengths (pixels) of reference `k`: each reference its own pattern (and its
/// own hollow marker), so two greys never need telling apart by shade alone.
fn dashes(k: usize) -> (u32, u32) {
    const DASHES: [(u32, u32); 4] = [(9, 5), (2, 4), (12, 7), (5, 9)];
    DASHES[k % DASHES.len()]
}

fn marker_of(k: usize, reference: bool) -> Marker {
    if reference {
        Marker::of_reference(k)
    } else {
        Marker::of_series(k)
    }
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
        .label_style(("sans-serif", a.style.font_px))
        .axis_desc_style(("sans-serif", a.style.axis_px()))
        .draw()
        .map_err(&e)?;
    let series = a.facet.lines.iter().filter(|l| !l.reference).count();
    let mut j = 0;
    for line in &a.facet.lines {
        let (k, reference) = (a.style_of)(&line.label);
        let c = colour(k, reference);
        let marker = marker_of(k, reference);
        if reference {
            let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (p.0, p.1)).collect();
            let (dash, gap) = dashes(k);
            chart
                .draw_series(DashedLineSeries::new(
                    pts.clone(),
                    dash,
                    gap,
                    c.stroke_width(2),
                ))
                .map_err(&e)?;
            crate::with_marker_shape!(marker, 3, c.into(), |make| chart
                .draw_series(pts.iter().map(|&p| EmptyElement::at(p) + make())))
            .map_err(&e)?;
            continue;
        }
        let at = |x: f64| a.dodged(x, j, series);
        let pts: Vec<(f64, f64)> = line.points.iter().map(|p| (at(p.0), p.1)).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(&e)?;
        chart
            .draw_series(
                line.points
                    .iter()
                    .filter(|p| p.3 > p.2)
                    .map(|p| ErrorBar::new_vertical(at(p.0), p.2, p.1, p.3, c.stroke_width(1), 6)),
            )
            .map_err(&e)?;
        crate::with_marker_shape!(marker, 3, c.into(), |make| chart
            .draw_series(pts.iter().map(|&p| EmptyElement::at(p) + make())))
        .map_err(&e)?;
        j += 1;
    }
    Ok(())
}

/// Draws the legend's entries at `at` (each entry's left end, at its text's middle): a line
/// sample (dashed for references) with its marker, and the label.
fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    legend: &[Entry],
    at: &[(i32, i32)],
    style: &FigureStyle,
    path: &Path,
) -> Result<(), FigureError> {
    let e = draw_err(path);
    for ((label, k, reference), &(x, y)) in legend.iter().zip(at) {
        let c = colour(*k, *reference);
        let (x0, x1) = (x + 8, x + 40);
        if *reference {
            let (dash, gap) = dashes(*k);
            let mut d0 = x0;
            while d0 < x1 {
                let d1 = (d0 + dash as i32).min(x1);
                area.draw(&PathElement::new(vec![(d0, y), (d1, y)], c.stroke_width(2)))
                    .map_err(&e)?;
                d0 = d1 + gap as i32;
            }
        } else {
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2)))
                .map_err(&e)?;
        }
        crate::with_marker_shape!(marker_of(*k, *reference), 3, c.into(), |make| area
            .draw(&(EmptyElement::at((x0 + 16, y)) + make())))
        .map_err(&e)?;
        area.draw(&Text::new(
            label.clone(),
            (x1 + 6, y - style.font_px as i32 / 2),
            ("sans-serif", style.font_px).into_font().color(&BLACK),
        ))
        .map_err(&e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure(lines: usize) -> LineFigure {
        let line = |k: usize| Line {
            label: format!("policy {k}"),
            points: vec![(1.0, 50.0, 40.0, 60.0), (2.0, 30.0, 20.0, 40.0)],
            reference: false,
        };
        LineFigure {
            title: "t".into(),
            x_desc: "M".into(),
            y_desc: "s".into(),
            log_x: None,
            log_y: false,
            facets: vec![Facet {
                title: String::new(),
                lines: (0..lines).map(line).collect(),
            }],
        }
    }

    fn drawn(figure: &LineFigure, style: &FigureStyle) -> String {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = dir.path().join("f.svg");
        line_figure(&path, figure, style).unwrap_or_else(|e| panic!("{e}"));
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    fn attr(element: &str, name: &str) -> f64 {
        let key = format!(" {name}=\"");
        element
            .split_once(&key)
            .and_then(|(_, rest)| rest.split_once('"'))
            .and_then(|(v, _)| v.parse().ok())
            .unwrap_or(f64::NAN)
    }

    /// The x of the centre of every error bar of the series in `colour` (plotters marks a
    /// bar's mean with an open circle of its colour).
    fn bar_centres(svg: &str, colour: &str) -> Vec<f64> {
        svg.split('<')
            .filter(|e| e.starts_with("circle") && e.contains(&format!("stroke=\"{colour}\"")))
            .map(|e| attr(e, "cx"))
            .collect()
    }

    /// Issue 35 item 7: policies at the same x hid each other's error bars. Two series of
    /// the same points are drawn side by side, symmetric about the x.
    #[test]
    fn series_at_one_x_are_drawn_side_by_side() {
        let svg = drawn(&figure(2), &FigureStyle::default());
        let a = bar_centres(&svg, "#1F77B4");
        let b = bar_centres(&svg, "#FF7F0E");
        assert_eq!((a.len(), b.len()), (2, 2), "{a:?} {b:?}");
        for (x0, x1) in a.iter().zip(&b) {
            assert!(x1 - x0 >= 4.0, "bars {x0} and {x1} overlap");
        }
        // One series alone stays on its x: centred, nothing to make room for.
        let alone = bar_centres(&drawn(&figure(1), &FigureStyle::default()), "#1F77B4");
        assert!(
            (alone[0] - (a[0] + b[0]) / 2.0).abs() <= 1.0,
            "{alone:?} {a:?} {b:?}"
        );
    }

    fn svg_size(svg: &str) -> (f64, f64) {
        let head = svg.split('>').next().unwrap_or("");
        (attr(head, "width"), attr(head, "height"))
    }

    /// Issue 35 item 7: the legend took about 40 % of the width. Below, it costs no width;
    /// beside, it does; none leaves it out; `--size` and `--font-size` are the figure's.
    #[test]
    fn the_legend_goes_below_by_default_and_size_and_text_are_as_asked() {
        let f = figure(3);
        let below = drawn(&f, &FigureStyle::default());
        assert_eq!(svg_size(&below).0, f64::from(PANEL.0));
        let right = drawn(
            &f,
            &FigureStyle {
                legend: LegendPlace::Right,
                ..FigureStyle::default()
            },
        );
        assert!(svg_size(&right).0 > f64::from(PANEL.0));
        let none = drawn(
            &f,
            &FigureStyle {
                legend: LegendPlace::None,
                ..FigureStyle::default()
            },
        );
        assert!(svg_size(&none).1 < svg_size(&below).1);
        assert!(below.contains("policy 2") && !none.contains("policy 2"));
        let sized = drawn(
            &f,
            &FigureStyle {
                size_px: Some((800, 600)),
                font_px: 20,
                ..FigureStyle::default()
            },
        );
        assert_eq!(svg_size(&sized), (800.0, 600.0));
        let biggest = |svg: &str| {
            svg.split('<')
                .filter(|e| e.starts_with("text"))
                .map(|e| attr(e, "font-size"))
                .fold(0.0, f64::max)
        };
        assert!(
            biggest(&sized) > biggest(&below) * 1.4,
            "the text did not grow"
        );
    }
}
