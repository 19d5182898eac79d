//! A per-cell prior (issue 19, thesis 5-2's prior knowledge of the terrain): every cell starts
//! the search at its own fire probability instead of one prior for all. A cell of prior 0 (a
//! lake) holds no fire: no policy picks it as a waypoint, and the planner moves a waypoint that
//! falls on one to the nearest cell above 0.

use crate::grid::Grid;

/// Why a map of priors was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PriorMapError {
    /// Not one value per cell.
    #[error("{got} values for a grid of {cells} cells")]
    Length {
        /// Values given.
        got: usize,
        /// Cells of the grid.
        cells: usize,
    },
    /// A value that is not a probability below 1.
    #[error("cell {cell}: prior {value:?} is invalid: a probability, 0 <= p < 1")]
    Value {
        /// The linear index of the cell.
        cell: usize,
        /// The value.
        value: f64,
    },
    /// Every cell is 0.
    #[error("every cell's prior is 0: there is nowhere to search")]
    Empty,
}

/// The prior of every cell, with the nearest cell above 0 of every cell.
#[derive(Debug, Clone, PartialEq)]
pub struct PriorMap {
    values: Vec<f64>,
    /// Per cell: itself when its prior is above 0, else the nearest cell whose prior is (by
    /// centre distance, the lowest index among ties).
    nearest_open: Vec<u32>,
    max: f64,
    mean: f64,
}

impl PriorMap {
    /// The map of `values` (linear index order, `i = b A + a`) over `grid`.
    pub fn new(grid: &Grid, values: Vec<f64>) -> Result<Self, PriorMapError> {
        let cells = grid.cells();
        if values.len() != cells {
            return Err(PriorMapError::Length {
                got: values.len(),
                cells,
            });
        }
        if let Some((cell, &value)) = values
            .iter()
            .enumerate()
            .find(|(_, p)| !(0.0..1.0).contains(*p))
        {
            return Err(PriorMapError::Value { cell, value });
        }
        if values.iter().all(|&p| p == 0.0) {
            return Err(PriorMapError::Empty);
        }
        let nearest_open = nearest_open(grid, &values);
        let max = values.iter().copied().fold(0.0, f64::max);
        let mean = values.iter().sum::<f64>() / cells as f64;
        Ok(Self {
            values,
            nearest_open,
            max,
            mean,
        })
    }

    /// The prior of `cell`.
    pub fn prior(&self, cell: u32) -> f64 {
        self.values[cell as usize]
    }

    /// Every cell's prior, by linear index.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Whether `cell` may hold a fire (its prior is above 0).
    pub fn is_open(&self, cell: u32) -> bool {
        self.values[cell as usize] > 0.0
    }

    /// `cell` itself when it is open, else the nearest open cell (by centre distance, the lowest
    /// index among ties).
    pub fn nearest_open(&self, cell: u32) -> u32 {
        self.nearest_open[cell as usize]
    }

    /// The largest prior.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The mean prior over the cells.
    pub fn mean(&self) -> f64 {
        self.mean
    }
}

/// For every cell, the nearest open cell: a search in square rings of growing Chebyshev radius
/// around each closed cell, which stops once no farther ring can hold a nearer cell.
fn nearest_open(grid: &Grid, values: &[f64]) -> Vec<u32> {
    let (a, b) = (i64::from(grid.a), i64::from(grid.b));
    let open = |x: i64, y: i64| values[(y * a + x) as usize] > 0.0;
    (0..grid.cells() as u32)
        .map(|cell| {
            if values[cell as usize] > 0.0 {
                return cell;
            }
            let (cx, cy) = grid.coords(cell);
            let (cx, cy) = (i64::from(cx), i64::from(cy));
            // (squared distance, index) of the best so far.
            let mut best: Option<(i64, u32)> = None;
            for r in 1..=a.max(b) {
                // Every cell of ring r is at least r away: nothing nearer can follow.
                if best.is_some_and(|(d2, _)| d2 < r * r) {
                    break;
                }
                for y in (cy - r).max(0)..=(cy + r).min(b - 1) {
                    // The top and bottom rows of the ring whole, its sides' two cells otherwise.
                    let step = if (y - cy).abs() == r {
                        1
                    } else {
                        2 * r as usize
                    };
                    for x in (cx - r..=cx + r).step_by(step) {
                        if (0..a).contains(&x) && open(x, y) {
                            let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                            let index = (y * a + x) as u32;
                            if best.is_none_or(|(bd, bi)| (d2, index) < (bd, bi)) {
                                best = Some((d2, index));
                            }
                        }
                    }
                }
            }
            best.map_or(cell, |(_, index)| index)
        })
        .collect()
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
    fn nearest_open_cells_agree_with_a_search_of_every_cell() {
        let g = grid(9, 7);
        // A lake in the middle and a closed west column.
        let values: Vec<f64> = (0..63u32)
            .map(|c| {
                let (x, y) = g.coords(c);
                if x == 0 || ((2..7).contains(&x) && (1..6).contains(&y)) {
                    0.0
                } else {
                    0.02
                }
            })
            .collect();
        let map = PriorMap::new(&g, values.clone()).unwrap_or_else(|e| panic!("{e}"));
        for cell in 0..63u32 {
            let (cx, cy) = g.coords(cell);
            let expect = (0..63u32)
                .filter(|&c| values[c as usize] > 0.0)
                .min_by_key(|&c| {
                    let (x, y) = g.coords(c);
                    (
                        u64::from(x.abs_diff(cx)).pow(2) + u64::from(y.abs_diff(cy)).pow(2),
                        c,
                    )
                })
                .unwrap_or(cell);
            assert_eq!(map.nearest_open(cell), expect, "cell {cell}");
            assert!(map.is_open(map.nearest_open(cell)));
        }
        assert_eq!(map.max(), 0.02);
    }

    #[test]
    fn bad_maps_are_refused_by_name() {
        let g = grid(2, 2);
        assert_eq!(
            PriorMap::new(&g, vec![0.1; 3]),
            Err(PriorMapError::Length { got: 3, cells: 4 })
        );
        assert_eq!(
            PriorMap::new(&g, vec![0.1, 1.0, 0.0, 0.0]),
            Err(PriorMapError::Value {
                cell: 1,
                value: 1.0
            })
        );
        assert!(matches!(
            PriorMap::new(&g, vec![0.1, f64::NAN, 0.0, 0.0]),
            Err(PriorMapError::Value { cell: 1, .. })
        ));
        assert_eq!(PriorMap::new(&g, vec![0.0; 4]), Err(PriorMapError::Empty));
    }
}
