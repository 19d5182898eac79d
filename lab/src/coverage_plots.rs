//! The chapter 3 figures (SVG): the overlap ratio (Fig 3-3), the best method and its loss ratio
//! over M and sqrt(N) (Fig 3-14, 3-15), from the formulas and from built paths; and
//! [`crate::figures::coverage_picture`] for one plan.

use std::path::Path;

use plotters::prelude::*;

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
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((1f64..n_max).log_scale(), 0f64..1f64)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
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
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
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

const METHOD_COLOURS: [RGBColor; 3] = [
    RGBColor(150, 150, 150),
    RGBColor(250, 250, 250),
    RGBColor(70, 110, 200),
];

/// Fig 3-14 (`loss = false`: the best method, Boxes grey, Flower white, Lanes blue) or Fig 3-15
/// (`loss = true`: its loss ratio, darker is lower) over `M` (x) and `sqrt(N)` (y).
pub fn method_map(
    path: &Path,
    title: &str,
    cells: &[MapCell],
    loss: bool,
) -> Result<(), FigureError> {
    let e = err(path);
    let m_max = cells.iter().map(|c| c.m).max().unwrap_or(1);
    let y_max = cells.iter().map(|c| c.sqrt_n_hi).fold(1.0, f64::max);
    let root = SVGBackend::new(path, (760, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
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
    if !loss {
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
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], ShapeStyle::from(c).filled())
                });
        }
        legend(&mut chart, 0.9, path)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}
