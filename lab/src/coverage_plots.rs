//! The chapter 3 figures (SVG): the overlap ratio (Fig 3-3), the best method and its loss ratio
//! over M and sqrt(N) (Fig 3-14, 3-15), from the formulas and from built paths; and
//! [`crate::figures::coverage_picture`] for one plan.

use std::path::Path;

use plotters::prelude::*;

use crate::figures::axis::tick;
use crate::figures::common::{FigureError, err, legend};
use arson_coverage::study::{Best, COMPARED};

/// Fig 3-3: the overlap ratio against N, with its limit dashed.
pub fn overlap_figure(path: &Path, curve: &[(f64, f64)], limit: f64) -> Result<(), FigureError> {
    let e = err(path);
    let n_max = curve.last().map_or(1.0, |p| p.0);
    let root = SVGBackend::new(path, (720, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Fig 3-3: overlap ratio of the hexagonal grid",
            ("sans-serif", 18),
        )
        .margin(12)
        // Room for the last x tick's label at the right edge.
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((1f64..n_max).log_scale(), 0f64..1f64)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc("number of circles N (A = B)")
        .y_desc("(O_max - O_hex) / O_max")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(LineSeries::new(
            curve.iter().copied(),
            BLACK.stroke_width(2),
        ))
        .map_err(|x| e(x.to_string()))?
        .label("hexagonal grid")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(DashedLineSeries::new(
            [(1.0, limit), (n_max, limit)],
            6,
            4,
            BLACK.into(),
        ))
        .map_err(|x| e(x.to_string()))?
        .label(format!("limit 1 - 3 sqrt(3) / (2 pi) = {limit:.3}"))
        .legend(|(x, y)| {
            // Dashed, as the line it stands for.
            let dash = |x0: i32| PathElement::new(vec![(x0, 0), (x0 + 5, 0)], BLACK);
            EmptyElement::at((x, y)) + dash(0) + dash(8) + dash(16)
        });
    legend(&mut chart, 0.9, path)?;
    root.present().map_err(|x| e(x.to_string()))
}

/// One map cell: `M`, the `sqrt(N)` range it stands for, and the best method there.
#[derive(Debug, Clone, Copy)]
pub struct MapCell {
    /// UAVs.
    pub m: u32,
    /// `sqrt(N)` from.
    pub sqrt_n_lo: f64,
    /// `sqrt(N)` to.
    pub sqrt_n_hi: f64,
    /// The best method.
    pub best: Best,
}

/// Boxes grey, Flower orange, Lanes blue: apart in print and for colour-blind readers.
const METHOD_COLOURS: [RGBColor; 3] = [
    RGBColor(153, 153, 153),
    RGBColor(230, 159, 0),
    RGBColor(0, 114, 178),
];

/// Fig 3-14 (`loss = false`: the best method, Boxes grey, Flower orange, Lanes blue) or Fig 3-15
/// (`loss = true`: its loss ratio, darker is lower, with a colour bar) over `M` (x) and `sqrt(N)`
/// (y).
pub fn method_map(
    path: &Path,
    title: &str,
    cells: &[MapCell],
    loss: bool,
) -> Result<(), FigureError> {
    let e = err(path);
    let m_max = cells.iter().map(|c| c.m).max().unwrap_or(1);
    let y_max = cells.iter().map(|c| c.sqrt_n_hi).fold(1.0, f64::max);
    let bar_w = if loss { 110 } else { 0 };
    let root = SVGBackend::new(path, (760 + bar_w, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (root, bar) = root.split_horizontally(760);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.5f64..f64::from(m_max) + 0.5, 0f64..y_max)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .x_desc("UAVs M")
        .y_desc("sqrt(N)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    // Loss ratios on a log scale from 1e-4 (black) to 1 (white), in 24 shades.
    let shade = |r: f64| {
        let t = ((r.max(1e-4).log10() + 4.0) / 4.0).clamp(0.0, 1.0);
        let g = ((t * 23.0).round() / 23.0 * 255.0) as u8;
        RGBColor(g, g, g)
    };
    let colour = |b: &Best| {
        if loss {
            shade(b.loss_ratio)
        } else {
            METHOD_COLOURS[b.method % METHOD_COLOURS.len()]
        }
    };
    // Runs of equal colour in a column are drawn as one rectangle (small files).
    let mut runs: Vec<(u32, f64, f64, RGBColor)> = Vec::new();
    for c in cells {
        let col = colour(&c.best);
        match runs.last_mut() {
            Some(r) if r.0 == c.m && r.3 == col && (r.2 - c.sqrt_n_lo).abs() < 1e-9 => {
                r.2 = c.sqrt_n_hi;
            }
            _ => runs.push((c.m, c.sqrt_n_lo, c.sqrt_n_hi, col)),
        }
    }
    chart
        .draw_series(runs.iter().map(|&(m, lo, hi, col)| {
            let x = f64::from(m);
            Rectangle::new([(x - 0.5, lo), (x + 0.5, hi)], col.filled())
        }))
        .map_err(|x| e(x.to_string()))?;
    if loss {
        // The colour bar: the 24 shades from 1e-4 (black) to 1 (white), decades labelled.
        let (x0, y_top, h) = (14, 60, 380);
        let font = ("sans-serif", 12).into_font().color(&BLACK);
        bar.draw(&Text::new("loss ratio", (x0 - 4, y_top - 24), font.clone()))
            .map_err(|x| e(x.to_string()))?;
        for k in 0..24 {
            let r = 10f64.powf(-4.0 + 4.0 * (f64::from(k) + 0.5) / 24.0);
            let y1 = y_top + h - (k * h / 24);
            let y0 = y_top + h - ((k + 1) * h / 24);
            bar.draw(&Rectangle::new(
                [(x0, y0), (x0 + 22, y1)],
                shade(r).filled(),
            ))
            .map_err(|x| e(x.to_string()))?;
        }
        bar.draw(&Rectangle::new(
            [(x0, y_top), (x0 + 22, y_top + h)],
            BLACK.stroke_width(1),
        ))
        .map_err(|x| e(x.to_string()))?;
        for d in 0..=4 {
            let y = y_top + h - d * h / 4;
            let label = if d == 4 {
                "1".to_string()
            } else {
                format!("1e-{}", 4 - d)
            };
            bar.draw(&PathElement::new(vec![(x0 + 22, y), (x0 + 27, y)], BLACK))
                .map_err(|x| e(x.to_string()))?;
            bar.draw(&Text::new(label, (x0 + 30, y - 6), font.clone()))
                .map_err(|x| e(x.to_string()))?;
        }
    } else {
        for (k, method) in COMPARED.iter().enumerate() {
            let c = METHOD_COLOURS[k];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(0.0, 0.0), (0.0, 0.0)],
                    c.filled(),
                )))
                .map_err(|x| e(x.to_string()))?
                .label(method.name())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + Rectangle::new([(0, -6), (14, 6)], ShapeStyle::from(c).filled())
                        + Rectangle::new([(0, -6), (14, 6)], BLACK.stroke_width(1))
                });
        }
        legend(&mut chart, 0.9, path)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}
