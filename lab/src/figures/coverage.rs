//! The picture of one coverage plan (chapter 3): observation points and every UAV's path.

use std::path::Path;

use plotters::prelude::*;

use super::common::{COLOURS, FigureError, PALETTE, err};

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
