//! Regions of the grid for M UAVs (issue 15): the cells in snake order (row by row, every other
//! row reversed, so consecutive cells are neighbours) cut into M contiguous runs, either of equal
//! size once and for all (`split`) or of equal posterior mass at every decision (`mass`).

use crate::belief::CONFIRMED_WEIGHT;
use crate::grid::Grid;

/// The cell at place `k` of the snake order of `grid`.
pub fn snake_cell(grid: &Grid, k: usize) -> u32 {
    let a = grid.a as usize;
    let (y, i) = (k / a, k % a);
    let x = if y % 2 == 0 { i } else { a - 1 - i };
    (y * a + x) as u32
}

/// Whether `cell` is in UAV `uav`'s region of the equal split of `grid` among `agents` UAVs:
/// place `k` of the snake order belongs to UAV `k * M / cells` (runs of `cells / M` cells, the
/// longer ones last).
pub fn in_split(grid: &Grid, cell: u32, uav: u32, agents: u32) -> bool {
    let a = grid.a as usize;
    let (x, y) = (cell as usize % a, cell as usize / a);
    let k = y * a + if y % 2 == 0 { x } else { a - 1 - x };
    (k * agents as usize / grid.cells()) as u32 == uav
}

/// UAV `uav`'s region of the equal-mass split among `agents` UAVs, as a mask over the cells: the
/// unconfirmed cells in snake order, each with its posterior as mass, go to the UAV whose share
/// `[u W / M, (u + 1) W / M)` of the total mass `W` holds the middle of the cell's mass. Empty when
/// no cell's middle falls in its share (one cell holds more than a share), or when every cell is
/// confirmed.
pub fn mass_region(
    grid: &Grid,
    posteriors: &[f64],
    weights: &[f64],
    uav: u32,
    agents: u32,
    mask: &mut Vec<bool>,
) {
    let cells = grid.cells();
    mask.clear();
    mask.resize(cells, false);
    let mass = |cell: u32| {
        if weights[cell as usize] == CONFIRMED_WEIGHT {
            0.0
        } else {
            posteriors[cell as usize]
        }
    };
    let total: f64 = (0..cells).map(|k| mass(snake_cell(grid, k))).sum();
    if total <= 0.0 {
        return;
    }
    let (lo, hi) = (
        total * f64::from(uav) / f64::from(agents),
        total * f64::from(uav + 1) / f64::from(agents),
    );
    let mut before = 0.0;
    for k in 0..cells {
        let cell = snake_cell(grid, k);
        let m = mass(cell);
        let middle = before + m / 2.0;
        if m > 0.0 && middle >= lo && (middle < hi || uav + 1 == agents) {
            mask[cell as usize] = true;
        }
        before += m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(a: u32, b: u32) -> Grid {
        Grid {
            a,
            b,
            cell_m: 100.0,
        }
    }

    #[test]
    fn the_snake_order_visits_every_cell_once_through_neighbours() {
        let g = grid(4, 3);
        let order: Vec<u32> = (0..12).map(|k| snake_cell(&g, k)).collect();
        assert_eq!(order, vec![0, 1, 2, 3, 7, 6, 5, 4, 8, 9, 10, 11]);
        for w in order.windows(2) {
            let (a, b) = (g.coords(w[0]), g.coords(w[1]));
            assert_eq!(a.0.abs_diff(b.0) + a.1.abs_diff(b.1), 1);
        }
    }

    #[test]
    fn the_equal_split_gives_every_cell_to_one_uav_in_runs_of_equal_size() {
        let g = grid(10, 10);
        for m in [1, 2, 3, 4, 7, 10] {
            let mut sizes = vec![0; m as usize];
            for cell in 0..100 {
                let owners: Vec<u32> = (0..m).filter(|&u| in_split(&g, cell, u, m)).collect();
                assert_eq!(owners.len(), 1, "cell {cell}, M = {m}");
                sizes[owners[0] as usize] += 1;
            }
            let (min, max) = (sizes.iter().min(), sizes.iter().max());
            assert!(max.zip(min).is_some_and(|(a, b)| a - b <= 1), "{sizes:?}");
        }
        // UAV 0 holds the start corner, and its run is contiguous in snake order.
        assert!(in_split(&g, 0, 0, 4));
        assert!(in_split(&g, snake_cell(&g, 24), 0, 4));
        assert!(in_split(&g, snake_cell(&g, 25), 1, 4));
    }

    #[test]
    fn equal_mass_regions_partition_the_unconfirmed_cells_by_posterior() {
        let g = grid(4, 1);
        // Masses 0.1, 0.1, 0.6, 0.2 (total 1.0); cell 1 confirmed in the second case.
        let post = [0.1, 0.1, 0.6, 0.2];
        let mut weights = post.to_vec();
        let regions = |weights: &[f64], m: u32| -> Vec<Vec<bool>> {
            (0..m)
                .map(|u| {
                    let mut mask = Vec::new();
                    mass_region(&g, &post, weights, u, m, &mut mask);
                    mask
                })
                .collect()
        };
        // Middles at 0.05, 0.15, 0.5, 0.9: halves [0, 0.5) and [0.5, 1].
        assert_eq!(
            regions(&weights, 2),
            vec![
                vec![true, true, false, false],
                vec![false, false, true, true]
            ]
        );
        weights[1] = CONFIRMED_WEIGHT;
        // Total 0.9, middles 0.05, 0.45, 0.8: thirds [0, 0.3), [0.3, 0.6), [0.6, 0.9].
        assert_eq!(
            regions(&weights, 3),
            vec![
                vec![true, false, false, false],
                vec![false, false, true, false],
                vec![false, false, false, true]
            ]
        );
        // More UAVs than the mass splits into: some regions are empty.
        let four = regions(&weights, 4);
        assert!(four.iter().any(|r| r.iter().all(|&c| !c)));
        let all_confirmed = vec![CONFIRMED_WEIGHT; 4];
        assert!(regions(&all_confirmed, 2).iter().flatten().all(|&c| !c));
    }
}
