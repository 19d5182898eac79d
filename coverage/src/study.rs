//! The data of the thesis's chapter 3 figures: the overlap ratio against N (Fig 3-3), and the
//! best multi-UAV method with its loss ratio over M and sqrt(N) (Fig 3-14, 3-15), from the
//! closed forms and from built, certified paths.

use crate::formulas::{boxes_loss, flower_loss, lanes_loss};
use crate::hex::HexGrid;
use crate::{Method, plan};

/// The methods the maps compare, in tie order.
pub const COMPARED: [Method; 3] = [Method::Boxes, Method::Flower, Method::Lanes];

/// `(N, overlap ratio)` of square grids `A = B = 1..=max_a`.
pub fn overlap_curve(max_a: u32) -> Vec<(f64, f64)> {
    (1..=max_a)
        .map(|a| {
            let g = HexGrid { a, b: a, r_m: 1.0 };
            (g.points() as f64, g.overlap_ratio())
        })
        .collect()
}

/// The limit of the overlap ratio, `1 - 3 sqrt(3) / (2 pi)`.
pub fn overlap_limit() -> f64 {
    1.0 - 3.0 * 3f64.sqrt() / (2.0 * std::f64::consts::PI)
}

/// One cell of a map: the best method (index into [`COMPARED`]) and its loss over `N`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Best {
    /// Index into [`COMPARED`].
    pub method: usize,
    /// Edges on top of `N`, over `N`.
    pub loss_ratio: f64,
}

/// The best method by the thesis's formulas at `M` UAVs and `sqrt(N)` (Fig 3-14's rule: the
/// fewest edges; the formulas taken as written, whatever their assumptions).
pub fn formula_best(m: u32, sqrt_n: f64) -> Best {
    let (n, m) = (sqrt_n * sqrt_n, f64::from(m));
    let losses = [boxes_loss(n, m), flower_loss(n, m), lanes_loss(m)];
    best_of(&losses, n)
}

fn best_of(losses: &[f64], n: f64) -> Best {
    let (method, loss) =
        losses
            .iter()
            .copied()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |(bi, bl), (i, l)| if l < bl { (i, l) } else { (bi, bl) },
            );
    Best {
        method,
        loss_ratio: loss / n,
    }
}

/// The grid of about `sqrt_n^2` points on a square area (as the thesis's (3-24), (3-25)):
/// `A = (3/4)^(1/4) sqrt(N)` points per row, `B = (4/3)^(1/4) sqrt(N)` rows, at least 2 each.
pub fn square_area_grid(sqrt_n: u32) -> HexGrid {
    let s = f64::from(sqrt_n);
    HexGrid {
        a: ((0.75f64.powf(0.25) * s).round() as u32).max(2),
        b: ((0.75f64.powf(-0.25) * s).round() as u32).max(2),
        r_m: 1.0,
    }
}

/// The best method among the built, certified plans at `M` UAVs on [`square_area_grid`] in which
/// every UAV flies; `None` if there is none (Boxes needs two columns per UAV, Lanes `2 M`
/// dividing the rows or columns; Flower always fits).
pub fn built_best(m: u32, sqrt_n: u32) -> Option<Best> {
    let grid = square_area_grid(sqrt_n);
    let n = grid.points() as f64;
    let losses: Vec<f64> = COMPARED
        .iter()
        .map(|&method| match plan(grid, m, method) {
            // Only plans in which every UAV flies compete: idle UAVs would make any total
            // smaller, down to one UAV's Hamiltonian cycle.
            Ok(p) if p.paths.iter().all(|x| x.len() > 1) => {
                let c = p.certificate();
                if c.valid {
                    c.loss_edges as f64
                } else {
                    f64::INFINITY
                }
            }
            _ => f64::INFINITY,
        })
        .collect();
    losses
        .iter()
        .any(|l| l.is_finite())
        .then(|| best_of(&losses, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formula_best_follows_the_thesis_regions() {
        // Boxes where M nears sqrt(N) (Fig 3-14). Elsewhere the formulas as written give Lanes
        // (2 M^2 - 2 M), not Flower, whose (3-51) is also independent of N but grows as
        // 2.94 M^2, except at M = 2 (3.46 edges against 4).
        assert_eq!(COMPARED[formula_best(90, 100.0).method], Method::Boxes);
        assert_eq!(COMPARED[formula_best(2, 1000.0).method], Method::Flower);
        assert_eq!(COMPARED[formula_best(4, 1000.0).method], Method::Lanes);
        assert!((flower_loss(1e6, 2.0) - 3.46).abs() < 0.01);
        let c = overlap_curve(400);
        assert!((c[399].1 - overlap_limit()).abs() < 2e-3);
    }

    #[test]
    fn built_maps_certify_every_plan() {
        let b = built_best(3, 30).unwrap_or_else(|| panic!("no plan"));
        assert!(b.loss_ratio >= 0.0 && b.loss_ratio < 0.2, "{b:?}");
    }
}
