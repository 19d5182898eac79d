//! Figures of a sweep, as SVG (drawn with plotters) and PNG (the SVG rendered with resvg): boxplots of search time like the thesis's Fig 4-5 to 4-9 (one panel
//! per cell, one box per policy) and line plots of the mean against a numeric axis with 95%
//! confidence intervals as error bars.
//!
//! Boxes span the quartiles (linear interpolation, as in `summary.csv`), the line is the median,
//! whiskers reach the most extreme runs within 1.5 IQR of the box, and runs beyond are outliers
//! (red plus signs), as in the thesis.

use std::path::Path;

use plotters::prelude::*;

use arson_orchestrator::scoring::{mean_ci95, quantile};

/// A failure drawing a figure.
#[derive(Debug, thiserror::Error)]
#[error("drawing {path}: {message}")]
pub struct FigureError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

/// One panel of boxplots: a title and, per policy, the search times in hours.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Panel title (the cell's axis values).
    pub title: String,
    /// `(policy, search times in hours)`, in the sweep's policy order.
    pub boxes: Vec<(String, Vec<f64>)>,
}

/// One line of a mean plot: a policy's `(x, mean, ci low, ci high)` points, hours.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// The policy.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// Lines one figure can tell apart by colour.
pub const COLOURS: usize = PALETTE.len();

const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(214, 39, 40),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The error maker of a figure written to `path`.
pub(crate) fn err(path: &Path) -> impl Fn(String) -> FigureError + '_ {
    move |message| FigureError {
        path: path.display().to_string(),
        message,
    }
}

/// Draws the legend of `chart` in its upper right corner, on a white ground of `opacity`.
pub(crate) fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    opacity: f64,
    path: &Path,
) -> Result<(), FigureError>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .draw()
        .map_err(|x| err(path)(x.to_string()))
}

/// Box statistics: `(q1, median, q3, whisker low, whisker high, outliers)`.
pub fn box_stats(values: &[f64]) -> (f64, f64, f64, f64, f64, Vec<f64>) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let (q1, med, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| *x >= lo_fence && *x <= hi_fence)
        .collect();
    let w_lo = inside.first().copied().unwrap_or(q1);
    let w_hi = inside.last().copied().unwrap_or(q3);
    let outliers = v
        .into_iter()
        .filter(|x| *x < lo_fence || *x > hi_fence)
        .collect();
    (q1, med, q3, w_lo, w_hi, outliers)
}

/// Draws `panels` in a grid of `columns` to `path`.
pub fn boxplots(
    path: &Path,
    title: &str,
    panels: &[Panel],
    columns: usize,
) -> Result<(), FigureError> {
    let e = err(path);
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let root =
        SVGBackend::new(path, (320 * columns as u32, 260 * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|x| e(x.to_string()))?;
    let areas = root.split_evenly((rows, columns));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let n = panel.boxes.len();
        let y_max = panel
            .boxes
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.05;
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0f64..y_max)
            .map_err(|x| e(x.to_string()))?;
        let labels: Vec<String> = panel.boxes.iter().map(|(p, _)| p.clone()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-9 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc("search time (h)")
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(|x| e(x.to_string()))?;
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
                    .map_err(|x| e(x.to_string()))?;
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
                    .map_err(|x| e(x.to_string()))?;
            }
            chart
                .draw_series(
                    outliers
                        .iter()
                        .map(|&y| Cross::new((x, y), 3, RED.stroke_width(1))),
                )
                .map_err(|x| e(x.to_string()))?;
        }
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// Draws lines with error bars (`(x, y, low, high)` points) against a numeric x axis to `path`.
pub fn mean_lines(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line],
) -> Result<(), FigureError> {
    let e = err(path);
    let xs = lines.iter().flat_map(|l| l.points.iter().map(|p| p.0));
    let (x_min, x_max) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (x_min, x_max) = if x_min.is_finite() {
        (x_min, x_max.max(x_min + 1e-9))
    } else {
        (0.0, 1.0)
    };
    let pad = (x_max - x_min) * 0.05;
    let y_max = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.3))
        .fold(0.0f64, f64::max)
        .max(1e-6)
        // Headroom for the legend above the data, a line of it per series.
        * (1.1 + 0.07 * lines.len().saturating_sub(2) as f64);
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((x_min - pad)..(x_max + pad), 0f64..y_max)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (i, line) in lines.iter().enumerate() {
        let c = PALETTE[i % COLOURS];
        chart
            .draw_series(LineSeries::new(
                line.points.iter().map(|p| (p.0, p.1)),
                c.stroke_width(2),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(&line.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(
                line.points
                    .iter()
                    .map(|p| ErrorBar::new_vertical(p.0, p.2, p.1, p.3, c.filled(), 6)),
            )
            .map_err(|x| e(x.to_string()))?;
    }
    legend(&mut chart, 0.9, path)?;
    root.present().map_err(|x| e(x.to_string()))
}

/// One traced run, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPicture {
    /// Figure title.
    pub title: String,
    /// `[A, B]`.
    pub grid: [u32; 2],
    /// Final posterior per cell, by linear index (0-based `(a, b)` -> `b * A + a`).
    pub posterior: Vec<f64>,
    /// Each UAV's waypoints in order, 1-based cells.
    pub paths: Vec<Vec<[u32; 2]>>,
    /// Fire cells, 1-based.
    pub fires: Vec<[u32; 2]>,
    /// Cells confirmed by some UAV, 1-based.
    pub confirmed: Vec<[u32; 2]>,
}

/// Draws a traced run: the final belief as a heatmap (white 0 to dark red 1), each UAV's path in
/// its own colour, the fires (red squares), found fires (green circles) and false confirmations
/// (black crosses).
pub fn run_picture(path: &Path, pic: &RunPicture) -> Result<(), FigureError> {
    let e = err(path);
    let [a, b] = pic.grid;
    let cell_px = (560 / a.max(b)).clamp(4, 80);
    let root = SVGBackend::new(path, (a * cell_px + 120, b * cell_px + 90)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&pic.title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0f64..f64::from(a), 0f64..f64::from(b))
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (cells; cell a spans a-1..a)")
        .y_desc("y (cells)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let heat = |p: f64| {
        let p = p.clamp(0.0, 1.0);
        RGBColor(
            255 - (p * 120.0) as u8,
            255 - (p * 235.0) as u8,
            255 - (p * 235.0) as u8,
        )
    };
    chart
        .draw_series(
            (0..b)
                .flat_map(|by| (0..a).map(move |ax| (ax, by)))
                .map(|(ax, by)| {
                    let p = pic
                        .posterior
                        .get((by * a + ax) as usize)
                        .copied()
                        .unwrap_or(0.0);
                    let (x, y) = (f64::from(ax), f64::from(by));
                    Rectangle::new([(x, y), (x + 1.0, y + 1.0)], heat(p).filled())
                }),
        )
        .map_err(|x| e(x.to_string()))?;
    let centre = |c: [u32; 2]| (f64::from(c[0]) - 0.5, f64::from(c[1]) - 0.5);
    let m = pic.paths.len().max(1) as f64;
    for (uav, waypoints) in pic.paths.iter().enumerate() {
        let colour = PALETTE[uav % COLOURS];
        // Nudge each UAV's path a little so overlapping paths stay visible.
        let nudge = if m > 1.0 {
            (uav as f64 / (m - 1.0) - 0.5) * 0.3
        } else {
            0.0
        };
        let points: Vec<(f64, f64)> = std::iter::once([1, 1])
            .chain(waypoints.iter().copied())
            .map(|c| {
                let (x, y) = centre(c);
                (x + nudge, y + nudge)
            })
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(
                points,
                colour.stroke_width(2),
            )))
            .map_err(|x| e(x.to_string()))?
            .label(format!("UAV {uav}"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
            });
    }
    chart
        .draw_series(pic.fires.iter().map(|&c| {
            let (x, y) = (f64::from(c[0]) - 1.0, f64::from(c[1]) - 1.0);
            Rectangle::new(
                [(x + 0.05, y + 0.05), (x + 0.95, y + 0.95)],
                RED.stroke_width(3),
            )
        }))
        .map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(
            pic.confirmed
                .iter()
                .filter(|c| pic.fires.contains(c))
                .map(|&c| Circle::new(centre(c), (cell_px / 4).max(3), GREEN.stroke_width(3))),
        )
        .map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(
            pic.confirmed
                .iter()
                .filter(|c| !pic.fires.contains(c))
                .map(|&c| Cross::new(centre(c), (cell_px / 4).max(3), BLACK.stroke_width(3))),
        )
        .map_err(|x| e(x.to_string()))?;
    legend(&mut chart, 0.85, path)?;
    root.present().map_err(|x| e(x.to_string()))
}

/// The system's fonts, loaded once, with `sans-serif` mapped to the first sans family found.
fn font_db() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_system_fonts();
        if let Ok(extra) = std::env::var("ARSON_FONT") {
            let _ = db.load_font_file(extra);
        }
        let sans = db
            .faces()
            .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
            .find(|name| name.contains("Sans") && !name.contains("Mono"));
        if let Some(name) = sans {
            db.set_sans_serif_family(name);
        } else {
            tracing::warn!(
                "no sans-serif font found: PNG figures will have no text (set ARSON_FONT to a .ttf)"
            );
        }
        std::sync::Arc::new(db)
    })
    .clone()
}

/// Renders the SVG figure `svg` to the PNG `png`, at twice its size.
pub fn svg_to_png(svg: &Path, png: &Path) -> Result<(), FigureError> {
    let e = err(png);
    let text = std::fs::read_to_string(svg).map_err(|x| e(x.to_string()))?;
    let options = resvg::usvg::Options {
        fontdb: font_db(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(&text, &options).map_err(|x| e(x.to_string()))?;
    let size = tree.size().to_int_size();
    let scale = 2.0;
    let (w, h) = (
        (size.width() as f32 * scale) as u32,
        (size.height() as f32 * scale) as u32,
    );
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(w, h).ok_or_else(|| e(format!("cannot allocate {w}x{h}")))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap.save_png(png).map_err(|x| e(x.to_string()))
}

/// `(mean, ci low, ci high)` of `values` (the mean itself for the bounds with fewer than 2).
pub fn mean_with_ci(values: &[f64]) -> (f64, f64, f64) {
    let (m, ci) = mean_ci95(values);
    let [lo, hi] = ci.unwrap_or([m, m]);
    (m, lo, hi)
}

/// Draws a coverage plan: the observation points (small circles, for up to 20 000 of them) and
/// every UAV's path in its own colour, the depot marked.
pub fn coverage_picture(
    path: &Path,
    cert: &arson_coverage::Certificate,
) -> Result<(), FigureError> {
    let e = err(path);
    let all = cert.paths.iter().flatten();
    let (x_max, y_max) = all.fold((0f64, 0f64), |(x, y), p| (x.max(p[0]), y.max(p[1])));
    let r = cert.radius_m;
    let (w, h) = (x_max + r, y_max + r);
    let scale = 760.0 / w.max(h);
    let root = SVGBackend::new(path, ((w * scale) as u32 + 90, (h * scale) as u32 + 80))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let title = format!(
        "{} x {} UAV(s), N = {}, {} edges (loss {}), longest {}",
        cert.method, cert.uavs, cert.points, cert.edges_total, cert.loss_edges, cert.makespan_edges
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..w, 0f64..h)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    if cert.points <= 20_000 {
        let [a, b] = cert.grid;
        let s3 = 3f64.sqrt();
        chart
            .draw_series((0..b).flat_map(|j| {
                (0..a).map(move |i| {
                    let shift = if j % 2 == 0 { 0.5 } else { 0.0 };
                    let p = (
                        s3 * r * (f64::from(i) + shift),
                        r * (1.5 * f64::from(j) + 0.5),
                    );
                    Circle::new(p, 2, BLACK.mix(0.4))
                })
            }))
            .map_err(|x| e(x.to_string()))?;
    }
    for (u, p) in cert.paths.iter().enumerate() {
        let colour = PALETTE[u % COLOURS];
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|q| (q[0], q[1])),
                colour.stroke_width(2),
            ))
            .map_err(|x| e(x.to_string()))?;
    }
    if let Some(depot) = cert.paths.first().and_then(|p| p.first()) {
        chart
            .draw_series(std::iter::once(Circle::new(
                (depot[0], depot[1]),
                6,
                BLACK.filled(),
            )))
            .map_err(|x| e(x.to_string()))?;
    }
    root.present().map_err(|x| e(x.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_statistics_follow_the_thesis_rule() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 100.0];
        let (q1, med, q3, lo, hi, out) = box_stats(&v);
        assert_eq!((q1, med, q3), (3.0, 5.0, 7.0));
        assert_eq!((lo, hi), (1.0, 8.0));
        assert_eq!(out, vec![100.0]);
    }
}
