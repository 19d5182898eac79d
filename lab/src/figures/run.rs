//! The picture of one traced run: the final belief as a heatmap on a log scale with its colour
//! bar, each UAV's path (older legs fainter, so a long run stays readable), the start, the fires,
//! the found fires and the false confirmations, each in the legend.

use std::path::Path;

use plotters::prelude::*;

use super::common::{COLOURS, FigureError, PALETTE, draw_err};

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

/// Draws a traced run to `path`.
pub fn run_picture(path: &Path, pic: &RunPicture) -> Result<(), FigureError> {
    let e = draw_err(path);
    let [a, b] = pic.grid;
    let cell_px = (640 / a.max(b)).clamp(4, 80);
    let side = 230;
    let (w, h) = (a * cell_px + 70, b * cell_px + 80);
    let root = SVGBackend::new(path, (w + side, h.max(420))).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let root = root.titled(&pic.title, ("sans-serif", 18)).map_err(&e)?;
    let (map, panel) = root.split_horizontally(w);
    let mut chart = ChartBuilder::on(&map)
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(40)
        // Cell k (1-based) is centred on k.
        .build_cartesian_2d(0.5f64..f64::from(a) + 0.5, 0.5f64..f64::from(b) + 0.5)
        .map_err(&e)?;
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
        .draw()
        .map_err(&e)?;
    chart
        .draw_series(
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
        )
        .map_err(&e)?;
    let centre = |c: [u32; 2]| (f64::from(c[0]), f64::from(c[1]));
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
        // Older legs fainter: the last 30 legs at full strength, earlier ones fading to 0.2. A
        // leg flown again is drawn once, as strong as its latest flight: the figure of a long
        // run holds at most one line per pair of neighbouring cells, not one per decision (a
        // run of a million decisions drew a 30 MB SVG that took 0.5 GB to render).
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
        // Oldest first, so that later legs are drawn over earlier ones.
        for &(k, alpha) in latest.iter().rev() {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![points[k], points[k + 1]],
                    colour.mix(alpha).stroke_width(2),
                )))
                .map_err(&e)?;
        }
    }
    let mark = (cell_px / 4).max(3);
    // The start marks the centre of its cell, unless a fire or a confirmation marks that centre
    // too: then it moves to the cell's corner, smaller, so neither hides the other.
    let crowded = pic.fires.contains(&[1, 1]) || pic.confirmed.contains(&[1, 1]);
    let (start, start_size) = if crowded {
        let (x, y) = centre([1, 1]);
        ((x - 0.3, y - 0.3), mark as i32)
    } else {
        (centre([1, 1]), mark as i32 + 3)
    };
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            start,
            start_size,
            BLACK.filled(),
        )))
        .map_err(&e)?;
    chart
        .draw_series(pic.fires.iter().map(|&c| {
            let (x, y) = centre(c);
            Rectangle::new(
                [(x - 0.44, y - 0.44), (x + 0.44, y + 0.44)],
                BLACK.stroke_width(3),
            )
        }))
        .map_err(&e)?;
    let found = RGBColor(26, 150, 65);
    let false_colour = RGBColor(197, 27, 125);
    chart
        .draw_series(
            pic.confirmed
                .iter()
                .filter(|c| pic.fires.contains(c))
                .map(|&c| Circle::new(centre(c), mark, found.filled())),
        )
        .map_err(&e)?;
    chart
        .draw_series(
            pic.confirmed
                .iter()
                .filter(|c| !pic.fires.contains(c))
                .map(|&c| Cross::new(centre(c), mark, false_colour.stroke_width(3))),
        )
        .map_err(&e)?;

    // The side panel: the colour bar, then the legend.
    let font = ("sans-serif", 13).into_font().color(&BLACK);
    let small = ("sans-serif", 11).into_font().color(&BLACK);
    panel
        .draw(&Text::new(
            "final belief (log scale)",
            (10, 20),
            font.clone(),
        ))
        .map_err(&e)?;
    let (x0, x1, y0, bar_h) = (12i32, 212i32, 40i32, 16i32);
    let lp = pic.prior.log10();
    let lo = lp - DECADES_BELOW;
    let at = |l: f64| x0 + ((l - lo) / -lo * f64::from(x1 - x0)).round() as i32;
    for x in x0..x1 {
        let l = lo + f64::from(x - x0) / f64::from(x1 - x0) * -lo;
        panel
            .draw(&Rectangle::new(
                [(x, y0), (x + 1, y0 + bar_h)],
                belief_colour(10f64.powf(l), pic.prior).filled(),
            ))
            .map_err(&e)?;
    }
    panel
        .draw(&Rectangle::new(
            [(x0, y0), (x1, y0 + bar_h)],
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(&e)?;
    for d in (lo.ceil() as i32)..=0 {
        let x = at(f64::from(d));
        if (x - at(lp)).abs() < 14 {
            continue;
        }
        panel
            .draw(&PathElement::new(
                vec![(x, y0 + bar_h), (x, y0 + bar_h + 4)],
                BLACK,
            ))
            .map_err(&e)?;
        let label = if d == 0 {
            "1".to_string()
        } else {
            format!("1e{d}")
        };
        panel
            .draw(&Text::new(label, (x - 10, y0 + bar_h + 6), small.clone()))
            .map_err(&e)?;
    }
    let xp = at(lp);
    panel
        .draw(&PathElement::new(
            vec![(xp, y0 - 4), (xp, y0 + bar_h + 4)],
            BLACK.stroke_width(2),
        ))
        .map_err(&e)?;
    panel
        .draw(&Text::new(
            format!("prior {}", super::axis::tick(pic.prior)),
            (xp - 30, y0 + bar_h + 20),
            small.clone(),
        ))
        .map_err(&e)?;
    let mut y = 120;
    let row = |panel: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
               y: i32,
               label: &str|
     -> Result<(), FigureError> {
        panel
            .draw(&Text::new(label.to_string(), (40, y - 7), font.clone()))
            .map_err(draw_err(path))
    };
    panel
        .draw(&Rectangle::new(
            [(14, y - 7), (28, y + 7)],
            BLACK.stroke_width(3),
        ))
        .map_err(&e)?;
    row(&panel, y, "fire")?;
    y += 24;
    panel
        .draw(&Circle::new((21, y), 6, found.filled()))
        .map_err(&e)?;
    row(&panel, y, "fire found (confirmed)")?;
    y += 24;
    panel
        .draw(&Cross::new((21, y), 6, false_colour.stroke_width(3)))
        .map_err(&e)?;
    row(&panel, y, "false confirmation")?;
    y += 24;
    panel
        .draw(&TriangleMarker::new((21, y), 7, BLACK.filled()))
        .map_err(&e)?;
    row(&panel, y, "start (cell 1, 1)")?;
    y += 24;
    let shown = pic.paths.len().min(12);
    for uav in 0..shown {
        let c = PALETTE[uav % COLOURS];
        panel
            .draw(&PathElement::new(vec![(10, y), (32, y)], c.stroke_width(2)))
            .map_err(&e)?;
        row(&panel, y, &format!("UAV {uav}"))?;
        y += 20;
    }
    if pic.paths.len() > shown {
        row(&panel, y, &format!("... {} UAVs in all", pic.paths.len()))?;
        y += 20;
    }
    panel
        .draw(&Text::new("older legs fainter", (10, y + 4), small.clone()))
        .map_err(&e)?;
    root.present().map_err(&e)
}

/// The number of the cell centred at `x`, else nothing.
fn cell_label(x: f64) -> String {
    if (x - x.round()).abs() < 1e-6 && x >= 1.0 {
        format!("{}", x.round() as i64)
    } else {
        String::new()
    }
}
