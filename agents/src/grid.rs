//! The search grid (MODEL section 1): `A x B` square cells, waypoints at cell centres.
//!
//! Cells are addressed by their linear index `i = b * A + a` with 0-based `a` along x and `b`
//! along y (the thesis's 1-based `(a, b)` is `(a + 1, b + 1)`). Distances are exact functions of
//! the integer offsets between cells.

use nalgebra::Point2;

/// Geometry of the search area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Cells along x, `A >= 1`.
    pub a: u32,
    /// Cells along y, `B >= 1`.
    pub b: u32,
    /// Cell width `d_cell`, metres.
    pub cell_m: f64,
}

impl Grid {
    /// Number of cells `A * B`.
    pub fn cells(&self) -> usize {
        self.a as usize * self.b as usize
    }

    /// The linear index of 0-based column `ax` and row `by`.
    pub fn index(&self, ax: u32, by: u32) -> u32 {
        by * self.a + ax
    }

    /// The 0-based column and row of `cell`.
    pub fn coords(&self, cell: u32) -> (u32, u32) {
        (cell % self.a, cell / self.a)
    }

    /// The thesis's 1-based `(a, b)` of `cell`.
    pub fn one_based(&self, cell: u32) -> [u32; 2] {
        let (ax, by) = self.coords(cell);
        [ax + 1, by + 1]
    }

    /// The waypoint of `cell`: its centre, metres.
    pub fn centre_m(&self, cell: u32) -> Point2<f64> {
        let (ax, by) = self.coords(cell);
        Point2::new(
            (f64::from(ax) + 0.5) * self.cell_m,
            (f64::from(by) + 0.5) * self.cell_m,
        )
    }

    /// Absolute column and row offsets between two cells.
    pub fn offset(&self, from: u32, to: u32) -> (u32, u32) {
        let (fa, fb) = self.coords(from);
        let (ta, tb) = self.coords(to);
        (fa.abs_diff(ta), fb.abs_diff(tb))
    }

    /// The diagonal of the area, `l_max = sqrt(l_x^2 + l_y^2)`, metres.
    pub fn l_max_m(&self) -> f64 {
        let lx = f64::from(self.a) * self.cell_m;
        let ly = f64::from(self.b) * self.cell_m;
        (lx * lx + ly * ly).sqrt()
    }

    /// Straight-line distance between the waypoints of two cells, metres.
    pub fn distance_m(&self, from: u32, to: u32) -> f64 {
        let (dx, dy) = self.offset(from, to);
        offset_distance_m(dx, dy, self.cell_m)
    }

    /// The cell one step from `cell` in direction `(dx, dy)`, or `None` off the grid.
    pub fn step(&self, cell: u32, dx: i32, dy: i32) -> Option<u32> {
        let (ax, by) = self.coords(cell);
        let nx = ax.checked_add_signed(dx)?;
        let ny = by.checked_add_signed(dy)?;
        (nx < self.a && ny < self.b).then(|| self.index(nx, ny))
    }
}

/// The distance of an integer cell offset, metres.
pub fn offset_distance_m(dx: u32, dy: u32, cell_m: f64) -> f64 {
    let sq = u64::from(dx) * u64::from(dx) + u64::from(dy) * u64::from(dy);
    (sq as f64).sqrt() * cell_m
}

/// Per-offset tables of a grid.
#[derive(Debug, Clone)]
pub struct OffsetTable {
    a: usize,
    /// Distance of each absolute offset, metres, indexed by `dy * A + dx`.
    distance_m: Vec<f64>,
    /// The greedy distance factor `(l_max - d) / l_max` (4-18) of the signed column offsets
    /// `-(A-1)..=A-1`, one row of `2A - 1` per absolute row offset `dy`. The factors of a whole
    /// grid row seen from column `px` are then one contiguous slice.
    greedy_factor: Vec<f64>,
    /// On grids of at most [`FULL_TABLE_MAX_CELLS`] cells: the factor of every cell seen from
    /// every cell, `N` rows of `N`, so that greedy is one pass over two contiguous arrays.
    full_factor: Option<Vec<f64>>,
}

/// Largest grid, in cells, whose full `N x N` greedy factor table is kept (0.5 MiB).
pub const FULL_TABLE_MAX_CELLS: usize = 256;

impl OffsetTable {
    /// Builds the tables of `grid`.
    pub fn new(grid: &Grid) -> Self {
        let l_max = grid.l_max_m();
        let mut distance_m = Vec::with_capacity(grid.cells());
        for dy in 0..grid.b {
            for dx in 0..grid.a {
                distance_m.push(offset_distance_m(dx, dy, grid.cell_m));
            }
        }
        let a = grid.a as usize;
        let mut greedy_factor = Vec::with_capacity((2 * a - 1) * grid.b as usize);
        for dy in 0..grid.b as usize {
            for k in 0..2 * a - 1 {
                let dx = k.abs_diff(a - 1);
                greedy_factor.push((l_max - distance_m[dy * a + dx]) / l_max);
            }
        }
        let mut table = Self {
            a,
            distance_m,
            greedy_factor,
            full_factor: None,
        };
        if grid.cells() <= FULL_TABLE_MAX_CELLS {
            let mut full = Vec::with_capacity(grid.cells() * grid.cells());
            for from in 0..grid.cells() as u32 {
                let (px, py) = grid.coords(from);
                for by in 0..grid.b {
                    full.extend_from_slice(table.greedy_row(by.abs_diff(py), px));
                }
            }
            table.full_factor = Some(full);
        }
        table
    }

    /// Distance of offset `(dx, dy)`, metres.
    pub fn distance_m(&self, dx: u32, dy: u32) -> f64 {
        self.distance_m[dy as usize * self.a + dx as usize]
    }

    /// Every cell's greedy factor seen from `from`, by linear index, on small grids.
    pub fn greedy_factors_from(&self, from: u32) -> Option<&[f64]> {
        let n = self.distance_m.len();
        let full = self.full_factor.as_ref()?;
        let start = from as usize * n;
        Some(&full[start..start + n])
    }

    /// The greedy factors of the cells of a grid row at row offset `dy`, seen from column `px`:
    /// entry `ax` is the factor of offset `(|ax - px|, dy)`.
    pub fn greedy_row(&self, dy: u32, px: u32) -> &[f64] {
        let start = dy as usize * (2 * self.a - 1) + (self.a - 1 - px as usize);
        &self.greedy_factor[start..start + self.a]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_and_coords_round_trip_with_thesis_convention() {
        let g = Grid {
            a: 5,
            b: 3,
            cell_m: 100.0,
        };
        assert_eq!(g.index(0, 0), 0);
        assert_eq!(g.index(4, 0), 4);
        assert_eq!(g.index(0, 1), 5);
        for c in 0..15 {
            let (a, b) = g.coords(c);
            assert_eq!(g.index(a, b), c);
        }
        assert_eq!(g.one_based(7), [3, 2]);
        assert_eq!(g.centre_m(7), Point2::new(250.0, 150.0));
    }

    #[test]
    fn distances_and_steps() {
        let g = Grid {
            a: 10,
            b: 10,
            cell_m: 100.0,
        };
        assert_eq!(g.distance_m(0, 0), 0.0);
        assert_eq!(g.distance_m(0, 1), 100.0);
        assert_eq!(g.distance_m(0, 11), 2f64.sqrt() * 100.0);
        assert!((g.l_max_m() - 1000.0 * 2f64.sqrt()).abs() < 1e-9);
        assert_eq!(g.step(0, -1, 0), None);
        assert_eq!(g.step(0, 0, -1), None);
        assert_eq!(g.step(9, 1, 0), None);
        assert_eq!(g.step(0, 1, 0), Some(1));
        assert_eq!(g.step(0, 0, 1), Some(10));
        let t = OffsetTable::new(&g);
        assert_eq!(t.distance_m(3, 4), 500.0);
        assert_eq!(t.greedy_row(0, 0)[0], 1.0);
        let l_max = g.l_max_m();
        for (dy, px) in [(0, 0), (3, 9), (9, 4)] {
            let row = t.greedy_row(dy, px);
            for ax in 0..10u32 {
                let d = offset_distance_m(ax.abs_diff(px), dy, 100.0);
                assert_eq!(row[ax as usize], (l_max - d) / l_max);
            }
        }
    }
}
