//! Boxplots of search time, one panel per cell of a sweep and one box per policy, every panel on
//! the same y scale so that panels can be compared.

use std::path::Path;

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;

use super::axis::{from_zero, tick};
use super::common::{COLOURS, FigureError, PALETTE, box_stats, draw_err};
use super::style::FigureStyle;

/// One panel of boxplots: a title and, per policy, the values (in the figure's unit).
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title (the cell's axis values).
    pub title: String,
    /// `(policy, values)`, in the sweep's policy order.
    pub boxes: Vec<(String, Vec<f64>)>,
}

/// The most panels side by side.
pub const MAX_COLUMNS: usize = 6;

/// Draws `panels` in rows of `columns` (at most [`MAX_COLUMNS`]) to `path`, on one y scale
/// described by `y_desc`: linear from 0, or logarithmic when `log_y` and every value is above 0
/// (else linear: check with [`log_possible`] to say so), sized and lettered as `style` says.
pub fn boxplots(
    path: &Path,
    title: &str,
    y_desc: &str,
    panels: &[Panel],
    columns: usize,
    log_y: bool,
    style: &FigureStyle,
) -> Result<(), FigureError> {
    let e = draw_err(path);
    let columns = columns.clamp(1, panels.len().clamp(1, MAX_COLUMNS));
    let rows = panels.len().div_ceil(columns).max(1);
    let values = || {
        panels
            .iter()
            .flat_map(|p| p.boxes.iter().flat_map(|(_, v)| v.iter().copied()))
    };
    let y_max = values().fold(0.0f64, f64::max);
    let (y_top, all_zero) = from_zero(y_max);
    let log_y = log_y && log_possible(panels);
    let title_h = if title.trim().is_empty() {
        0
    } else {
        style.title_px() * 2
    };
    let size = style
        .size_px
        .unwrap_or((300 * columns as u32, 250 * rows as u32 + title_h));
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let title = if all_zero && !title.trim().is_empty() {
        format!("{title} (every value is 0)")
    } else {
        title.to_string()
    };
    let root = super::common::title_band(root, &title, style.title_px()).map_err(&e)?;
    let areas = root.split_evenly((rows, columns));
    let y_min = values().fold(f64::INFINITY, f64::min);
    for (k, (panel, area)) in panels.iter().zip(areas.iter()).enumerate() {
        let n = panel.boxes.len();
        // The y description on the first panel of each row only: the scale is shared.
        let first_in_row = k % columns == 0;
        let mut builder = ChartBuilder::on(area);
        builder
            .caption(&panel.title, ("sans-serif", style.axis_px()))
            .margin(8)
            .x_label_area_size(style.font_px * 2 + 2)
            .y_label_area_size(if first_in_row {
                style.font_px * 5
            } else {
                style.font_px * 4
            });
        let x_range = -0.5f64..(n as f64 - 0.5);
        let y_desc = first_in_row.then_some(y_desc);
        if log_y {
            let range = (y_min * 0.8)..(y_max * 1.25);
            draw_panel(
                path,
                builder,
                x_range,
                range.log_scale(),
                panel,
                y_desc,
                style,
            )?;
        } else {
            draw_panel(path, builder, x_range, 0f64..y_top, panel, y_desc, style)?;
        }
    }
    root.present().map_err(&e)
}

/// Whether `panels` can be drawn on a log y axis: every value above 0.
pub fn log_possible(panels: &[Panel]) -> bool {
    panels
        .iter()
        .flat_map(|p| p.boxes.iter().flat_map(|(_, v)| v.iter()))
        .all(|&v| v > 0.0)
}

fn draw_panel<Y>(
    path: &Path,
    mut builder: ChartBuilder<'_, '_, SVGBackend<'_>>,
    x_range: std::ops::Range<f64>,
    y_range: Y,
    panel: &Panel,
    y_desc: Option<&str>,
    style: &FigureStyle,
) -> Result<(), FigureError>
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = draw_err(path);
    let n = panel.boxes.len();
    let mut chart = builder.build_cartesian_2d(x_range, y_range).map_err(&e)?;
    let labels: Vec<String> = panel.boxes.iter().map(|(p, _)| p.clone()).collect();
    let x_label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-9 && i >= 0.0 {
            labels.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let y_label = |v: &f64| tick(*v);
    let mut mesh = chart.configure_mesh();
    mesh.disable_x_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(BLACK.mix(0.1))
        .x_labels(n)
        .y_labels(6)
        .x_label_formatter(&x_label)
        .y_label_formatter(&y_label)
        .label_style(("sans-serif", style.font_px * 12 / 13))
        .axis_desc_style(("sans-serif", style.axis_px()));
    if let Some(desc) = y_desc {
        mesh.y_desc(desc);
    }
    mesh.draw().map_err(&e)?;
    for (i, (_, values)) in panel.boxes.iter().enumerate() {
        if values.is_empty() {
            continue;
        }
        let c = PALETTE[i % COLOURS];
        let (q1, med, q3, w_lo, w_hi, outliers) = box_stats(values);
        let x = i as f64;
        let w = 0.3;
        // Degenerate shapes (an empty box, a whisker of length 0) are left out: renderers
        // refuse them.
        if q3 > q1 {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - w, q1), (x + w, q3)],
                    c.mix(0.3).filled(),
                )))
                .map_err(&e)?;
        }
        let lines = [
            vec![
                (x - w, q1),
                (x + w, q1),
                (x + w, q3),
                (x - w, q3),
                (x - w, q1),
            ],
            vec![(x - w, med), (x + w, med)],
            vec![(x, q3), (x, w_hi)],
            vec![(x, q1), (x, w_lo)],
            vec![(x - w / 2.0, w_hi), (x + w / 2.0, w_hi)],
            vec![(x - w / 2.0, w_lo), (x + w / 2.0, w_lo)],
        ];
        for (k, l) in lines.into_iter().enumerate() {
            if l.windows(2).all(|p| p[0] == p[1]) {
                continue;
            }
            let style = if k == 1 {
                c.stroke_width(2)
            } else {
                c.stroke_width(1)
            };
            chart
                .draw_series(std::iter::once(PathElement::new(l, style)))
                .map_err(&e)?;
        }
        chart
            .draw_series(
                outliers
                    .iter()
                    .map(|&y| Cross::new((x, y), 3, RED.stroke_width(1))),
            )
            .map_err(&e)?;
    }
    Ok(())
}
