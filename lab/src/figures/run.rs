//! The picture of one traced run: the final belief as a heatmap on a log scale with its colour
//! bar, each UAV's path (older legs fainter, so a long run stays readable), the start, the fires,
//! the found fires and the false confirmations, each in the legend.

use std::path::Path;

use plotters::prelude::*;

use super::common::{FigureError, draw_err, uav_colour};

/// One traced run, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPicture {
    /// Figure title.
    pub title: String,
    /// `[A, B]`.
    pub grid: [u32; 2],
    /// The prior of a cell (white on the colour scale).
    pub prior: f64,
    /// Final posterior per cell, by linear index (0-based `(a, b)` -> `b * A + a`).
    pub posterior: Vec<f64>,
    /// Each UAV's waypoints in order, 1-based cells.
    pub paths: Vec<Vec<[u32; 2]>>,
    /// Fire cells, 1-based.
    pub fires: Vec<[u32; 2]>,
    /// Cells confirmed by some UAV, 1-based.
    pub confirmed: Vec<[u32; 2]>,
}

/// Decades of posterior below the prior the colour scale spans.
const DECADES_BELOW: f64 = 3.0;

/// The colour of posterior `p` with prior `prior`: white at the prior, blues below it (searched,
/// nothing seen), yellow to dark red above it; log scale.
pub fn belief_colour(p: f64, prior: f64) -> RGBColor {
    const BELOW: [(u8, u8, u8); 5] = [
        (255, 255, 255),
        (198, 219, 239),
        (107, 174, 214),
        (33, 113, 181),
        (8, 48, 107),
    ];
    const ABOVE: [(u8, u8, u8); 5] = [
        (255, 255, 255),
        (254, 217, 118),
        (253, 141, 60),
        (227, 26, 28),
        (128, 0, 38),
    ];
    let ramp = |stops: &[(u8, u8, u8); 5], f: f64| {
        let x = f.clamp(0.0, 1.0) * 4.0;
        let i = (x.floor() as usize).min(3);
        let w = x - i as f64;
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * w).round() as u8;
        let (a, b) = (stops[i], stops[i + 1]);
        RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    };
    let lp = prior.log10();
    let l = if p > 0.0 {
        p.log10()
    } else {
        f64::NEG_INFINITY
    };
    if l >= lp {
        ramp(&ABOVE, if lp >= 0.0 { 1.0 } else { (l - lp) / -lp })
    } else {
        ramp(&BELOW, (lp - l) / DECADES_BELOW)
    }
}

/// The chart of the grid: cell k (1-based) centred on k.
type GridChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// What drawing on the SVG backend fails with.
type DrawError = DrawingAreaErrorKind<std::io::Error>;

/// The side panel of the picture.
type SidePanel<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Colour of a fire found (a true confirmation).
const FOUND: RGBColor = RGBColor(26, 150, 65);

/// Colour of a false confirmation.
const FALSE_CONFIRMATION: RGBColor = RGBColor(197, 27, 125);

/// Draws a traced run to `path`: the belief map, the paths, the marks, then the side panel's
/// colour bar and legend.
pub fn run_picture(path: &Path, pic: &RunPicture) -> Result<(), FigureError> {
    let svg = draw_run(pic, path)?;
    std::fs::write(path, svg).map_err(|x| super::common::err(path)(x.to_string()))
}

/// [`run_picture`] as SVG text (an environment's `render()` rasterises it).
pub fn run_picture_svg(pic: &RunPicture) -> Result<String, FigureError> {
    draw_run(pic, Path::new("the run picture"))
}

/// The SVG text of `pic`; errors name `path`.
fn draw_run(pic: &RunPicture, path: &Path) -> Result<String, FigureError> {
    let e = draw_err(path);
    let [a, b] = pic.grid;
    let cell_px = (640 / a.max(b)).clamp(4, 80);
    let side = 230;
    let (w, h) = (a * cell_px + 70, b * cell_px + 80);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w + side, h.max(420))).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let root = super::common::title_band(root, &pic.title, 18).map_err(&e)?;
        let (map, panel) = root.split_horizontally(w);
        let mut chart = ChartBuilder::on(&map)
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(40)
            .build_cartesian_2d(0.5f64..f64::from(a) + 0.5, 0.5f64..f64::from(b) + 0.5)
            .map_err(&e)?;
        draw_belief(&mut chart, pic).map_err(&e)?;
        draw_paths(&mut chart, pic).map_err(&e)?;
        let mark = (cell_px / 4).max(3);
        draw_marks(&mut chart, pic, mark).map_err(&e)?;
        draw_colour_bar(&panel, pic.prior).map_err(&e)?;
        draw_legend(&panel, pic.paths.len()).map_err(&e)?;
        root.present().map_err(&e)?;
    }
    Ok(svg)
}

/// The axes and the final belief, a cell a rectangle.
fn draw_belief(chart: &mut GridChart<'_, '_>, pic: &RunPicture) -> Result<(), DrawError> {
    let [a, b] = pic.grid;
    let ticks = |n: u32| n.min(10) as usize;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(ticks(a))
        .y_labels(ticks(b))
        .x_label_formatter(&|x| cell_label(*x))
        .y_label_formatter(&|y| cell_label(*y))
        .x_desc("a (cell column)")
        .y_desc("b (cell row)")
        .label_style(("sans-serif", 12))
        .draw()?;
    chart.draw_series(
        (0..b)
            .flat_map(|by| (0..a).map(move |ax| (ax, by)))
            .map(|(ax, by)| {
                let p = pic
                    .posterior
                    .get((by * a + ax) as usize)
                    .copied()
                    .unwrap_or(pic.prior);
                let (x, y) = (f64::from(ax) + 0.5, f64::from(by) + 0.5);
                Rectangle::new(
                    [(x, y), (x + 1.0, y + 1.0)],
                    belief_colour(p, pic.prior).filled(),
                )
            }),
    )?;
    Ok(())
}

/// The centre of a 1-based cell on the chart.
fn centre(c: [u32; 2]) -> (f64, f64) {
    (f64::from(c[0]), f64::from(c[1]))
}

/// Each UAV's path from the start, a colour each, nudged a little so overlapping paths stay
/// visible, older legs fainter.
fn draw_paths(chart: &mut GridChart<'_, '_>, pic: &RunPicture) -> Result<(), DrawError> {
    let m = pic.paths.len().max(1) as f64;
    for (uav, waypoints) in pic.paths.iter().enumerate() {
        let colour = uav_colour(uav, pic.paths.len());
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
        // Oldest first, so that later legs are drawn over earlier ones.
        for &(k, alpha) in legs_to_draw(waypoints).iter().rev() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![points[k], points[k + 1]],
                colour.mix(alpha).stroke_width(2),
            )))?;
        }
    }
    Ok(())
}

/// The legs of a path to draw, newest first, each with its strength: the last 30 legs at full
/// strength, earlier ones fading to 0.2. A leg flown again is drawn once, as strong as its
/// latest flight: the figure of a long run holds at most one line per pair of neighbouring
/// cells, not one per decision (a run of a million decisions drew a 30 MB SVG that took 0.5 GB
/// to render). Leg `k` ends at waypoint `k` (leg 0 starts at the start cell).
fn legs_to_draw(waypoints: &[[u32; 2]]) -> Vec<(usize, f64)> {
    let legs = waypoints.len();
    let mut drawn = std::collections::BTreeSet::new();
    let mut latest: Vec<(usize, f64)> = Vec::new();
    for k in (0..legs).rev() {
        let ends = if k == 0 {
            [[1, 1], waypoints[0]]
        } else {
            [waypoints[k - 1], waypoints[k]]
        };
        let key = if ends[0] <= ends[1] {
            ends
        } else {
            [ends[1], ends[0]]
        };
        if drawn.insert(key) {
            let age = legs - k;
            let alpha = if age <= 30 {
                1.0
            } else {
                (30.0 / age as f64).max(0.2)
            };
            latest.push((k, alpha));
        }
    }
    latest
}

/// The start, the fires, the fires found and the false confirmations.
fn draw_marks(chart: &mut GridChart<'_, '_>, pic: &RunPicture, mark: u32) -> Result<(), DrawError> {
    // The start marks the centre of its cell, unless a fire or a confirmation marks that centre
    // too: then it moves to the cell's corner, smaller, so neither hides the other.
    let crowded = pic.fires.contains(&[1, 1]) || pic.confirmed.contains(&[1, 1]);
    let (start, start_size) = if crowded {
        let (x, y) = centre([1, 1]);
        ((x - 0.3, y - 0.3), mark as i32)
    } else {
        (centre([1, 1]), mark as i32 + 3)
    };
    chart.draw_series(std::iter::once(TriangleMarker::new(
        start,
        start_size,
        BLACK.filled(),
    )))?;
    chart.draw_series(pic.fires.iter().map(|&c| {
        let (x, y) = centre(c);
        Rectangle::new(
            [(x - 0.44, y - 0.44), (x + 0.44, y + 0.44)],
            BLACK.stroke_width(3),
        )
    }))?;
    chart.draw_series(
        pic.confirmed
            .iter()
            .filter(|c| pic.fires.contains(c))
            .map(|&c| Circle::new(centre(c), mark, FOUND.filled())),
    )?;
    chart.draw_series(
        pic.confirmed
            .iter()
            .filter(|c| !pic.fires.contains(c))
            .map(|&c| Cross::new(centre(c), mark, FALSE_CONFIRMATION.stroke_width(3))),
    )?;
    Ok(())
}

/// The side panel's colour bar of the final belief, on a log scale, with the prior marked.
fn draw_colour_bar(panel: &SidePanel<'_>, prior: f64) -> Result<(), DrawError> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let small = ("sans-serif", 11).into_font().color(&BLACK);
    panel.draw(&Text::new("final belief (log scale)", (10, 20), font))?;
    let (x0, x1, y0, bar_h) = (12i32, 212i32, 40i32, 16i32);
    let lp = prior.log10();
    let lo = lp - DECADES_BELOW;
    let at = |l: f64| x0 + ((l - lo) / -lo * f64::from(x1 - x0)).round() as i32;
    for x in x0..x1 {
        let l = lo + f64::from(x - x0) / f64::from(x1 - x0) * -lo;
        panel.draw(&Rectangle::new(
            [(x, y0), (x + 1, y0 + bar_h)],
            belief_colour(10f64.powf(l), prior).filled(),
        ))?;
    }
    panel.draw(&Rectangle::new(
        [(x0, y0), (x1, y0 + bar_h)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    for d in (lo.ceil() as i32)..=0 {
        let x = at(f64::from(d));
        if (x - at(lp)).abs() < 14 {
            continue;
        }
        panel.draw(&PathElement::new(
            vec![(x, y0 + bar_h), (x, y0 + bar_h + 4)],
            BLACK,
        ))?;
        let label = if d == 0 {
            "1".to_string()
        } else {
            format!("1e{d}")
        };
        panel.draw(&Text::new(label, (x - 10, y0 + bar_h + 6), small.clone()))?;
    }
    let xp = at(lp);
    panel.draw(&PathElement::new(
        vec![(xp, y0 - 4), (xp, y0 + bar_h + 4)],
        BLACK.stroke_width(2),
    ))?;
    panel.draw(&Text::new(
        format!("prior {}", super::axis::tick(prior)),
        (xp - 30, y0 + bar_h + 20),
        small,
    ))?;
    Ok(())
}

/// The side panel's legend: the marks, then a line per UAV (the first 12).
fn draw_legend(panel: &SidePanel<'_>, uavs: usize) -> Result<(), DrawError> {
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let small = ("sans-serif", 11).into_font().color(&BLACK);
    let row =
        |y: i32, label: &str| panel.draw(&Text::new(label.to_string(), (40, y - 7), font.clone()));
    let mut y = 120;
    panel.draw(&Rectangle::new(
        [(14, y - 7), (28, y + 7)],
        BLACK.stroke_width(3),
    ))?;
    row(y, "fire")?;
    y += 24;
    panel.draw(&Circle::new((21, y), 6, FOUND.filled()))?;
    row(y, "fire found (confirmed)")?;
    y += 24;
    panel.draw(&Cross::new((21, y), 6, FALSE_CONFIRMATION.stroke_width(3)))?;
    row(y, "false confirmation")?;
    y += 24;
    panel.draw(&TriangleMarker::new((21, y), 7, BLACK.filled()))?;
    row(y, "start (cell 1, 1)")?;
    y += 24;
    let shown = uavs.min(12);
    for uav in 0..shown {
        let c = uav_colour(uav, uavs);
        panel.draw(&PathElement::new(vec![(10, y), (32, y)], c.stroke_width(2)))?;
        row(y, &format!("UAV {uav}"))?;
        y += 20;
    }
    if uavs > shown {
        row(y, &format!("... {uavs} UAVs in all"))?;
        y += 20;
    }
    panel.draw(&Text::new("older legs fainter", (10, y + 4), small))?;
    Ok(())
}

/// The number of the cell centred at `x`, else nothing.
fn cell_label(x: f64) -> String {
    if (x - x.round()).abs() < 1e-6 && x >= 1.0 {
        format!("{}", x.round() as i64)
    } else {
        String::new()
    }
}
