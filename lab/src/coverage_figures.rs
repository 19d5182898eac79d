//! Chapter 3's figures (MODEL section 11): Fig 3-3 (the overlap ratio), Fig 3-14 and 3-15 (the
//! best multi-UAV method and its loss ratio over M and sqrt(N)) from the thesis's formulas and
//! from built, certified paths, the built map as CSV, and a picture of each method's paths; and
//! the waypoints of one plan as CSV.

use std::path::Path;

use rayon::prelude::*;

use arson_coverage::hex::HexGrid;
use arson_coverage::study::{
    Best, COMPARED, built_best, formula_best, overlap_curve, overlap_limit, square_area_grid,
};
use arson_coverage::{Method, PlanError, plan};

use crate::coverage_plots::{MapCell, method_map, overlap_figure};
use crate::figures::FigureError;

/// Why the figures were not all written.
#[derive(Debug, thiserror::Error)]
pub enum CoverageFiguresError {
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The built map's CSV could not be written.
    #[error("writing built_map.csv: {0}")]
    Csv(#[from] csv::Error),
    /// The built map's CSV could not be flushed.
    #[error("writing built_map.csv: {0}")]
    Io(#[from] std::io::Error),
    /// A method's picture had no plan.
    #[error("planning a method's picture: {0}")]
    Plan(#[from] PlanError),
}

/// How often each method is best on one map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapWins {
    /// `formula` or `built`.
    pub label: &'static str,
    /// Cells of the map that have a best method.
    pub cells: usize,
    /// Per compared method, its name and the cells where it is best.
    pub wins: Vec<(&'static str, usize)>,
}

/// How many (M, sqrt(N)) cells the built map of [`write()`] plans: what its `on_cell` counts.
pub fn built_cells(built_sqrt_n: u32) -> u64 {
    100 * u64::from(built_sqrt_n / 10)
}

/// Writes every figure into `out` (which must exist), the built maps up to
/// `sqrt(N) = built_sqrt_n` in steps of 10; returns the win counts of the formula map and of the
/// built map. `on_cell` is called as each cell of the built map is planned (from any thread).
pub fn write(
    out: &Path,
    built_sqrt_n: u32,
    on_cell: &(dyn Fn() + Sync),
) -> Result<Vec<MapWins>, CoverageFiguresError> {
    let svg = |name: &str| out.join(name);
    overlap_figure(&svg("fig3-3.svg"), &overlap_curve(100), overlap_limit())?;

    let formula: Vec<MapCell> = (1..=100u32)
        .flat_map(|m| {
            (1..=200u32).map(move |k| {
                let s = f64::from(k) * 5.0;
                MapCell {
                    m,
                    sqrt_n_lo: s - 5.0,
                    sqrt_n_hi: s,
                    best: formula_best(m, s),
                }
            })
        })
        .collect();
    let title = "best method by the thesis's formulas (3-28, 3-51, 3-53)";
    method_map(
        &svg("fig3-14-formula.svg"),
        &format!("Fig 3-14: {title}"),
        &formula,
        false,
    )?;
    method_map(
        &svg("fig3-15-formula.svg"),
        "Fig 3-15: loss ratio E_loss / N of the best method, formulas",
        &formula,
        true,
    )?;

    let steps: Vec<u32> = (1..=built_sqrt_n / 10).map(|k| k * 10).collect();
    let built: Vec<(u32, u32, Option<Best>)> = (1..=100u32)
        .into_par_iter()
        .flat_map_iter(|m| {
            steps.iter().map(move |&s| {
                let best = built_best(m, s);
                on_cell();
                (m, s, best)
            })
        })
        .collect();
    let cells: Vec<MapCell> = built
        .iter()
        .filter_map(|&(m, s, b)| {
            b.map(|best| MapCell {
                m,
                sqrt_n_lo: f64::from(s) - 10.0,
                sqrt_n_hi: f64::from(s),
                best,
            })
        })
        .collect();
    method_map(
        &svg("fig3-14-built.svg"),
        "Fig 3-14: best method by built, certified paths (square area)",
        &cells,
        false,
    )?;
    method_map(
        &svg("fig3-15-built.svg"),
        "Fig 3-15: loss ratio of the best built plan",
        &cells,
        true,
    )?;
    let path = out.join("built_map.csv");
    let mut w = csv::Writer::from_path(&path)?;
    w.write_record(["m", "sqrt_n", "a", "b", "best", "loss_ratio"])?;
    for &(m, s, b) in &built {
        let g = square_area_grid(s);
        let (name, ratio) = b.map_or(("none".to_string(), String::new()), |b| {
            (
                COMPARED[b.method].name().to_string(),
                b.loss_ratio.to_string(),
            )
        });
        w.write_record([
            m.to_string(),
            s.to_string(),
            g.a.to_string(),
            g.b.to_string(),
            name,
            ratio,
        ])?;
    }
    w.flush()?;

    for (name, grid, uavs, method) in [
        ("hamiltonian", (9, 8), 1, Method::Hamiltonian),
        ("hamiltonian-odd", (9, 7), 1, Method::Hamiltonian),
        ("boxes", (30, 24), 4, Method::Boxes),
        ("flower", (30, 24), 4, Method::Flower),
        ("lanes", (30, 24), 4, Method::Lanes),
        ("baseline", (30, 24), 4, Method::Baseline),
    ] {
        let g = HexGrid {
            a: grid.0,
            b: grid.1,
            r_m: 1.0,
        };
        let cert = plan(g, uavs, method)?.certificate();
        crate::figures::coverage_picture(&svg(&format!("paths-{name}.svg")), &cert)?;
    }
    let count = |cells: &[MapCell], k: usize| cells.iter().filter(|c| c.best.method == k).count();
    Ok([("formula", &formula), ("built", &cells)]
        .into_iter()
        .map(|(label, cells)| MapWins {
            label,
            cells: cells.len(),
            wins: COMPARED
                .iter()
                .enumerate()
                .map(|(k, m)| (m.name(), count(cells, k)))
                .collect(),
        })
        .collect())
}

/// Writes every UAV's waypoints (`paths`, metres) to a CSV file: `uav, seq, x_m, y_m`.
pub fn write_waypoints(path: &Path, paths: &[Vec<[f64; 2]>]) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(["uav", "seq", "x_m", "y_m"])?;
    for (u, p) in paths.iter().enumerate() {
        for (k, [x, y]) in p.iter().enumerate() {
            w.write_record([u.to_string(), k.to_string(), x.to_string(), y.to_string()])?;
        }
    }
    w.flush()?;
    Ok(())
}
