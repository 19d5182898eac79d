//! Coverage (4-3-3): a fixed ping-pong boustrophedon path.
//!
//! The ox order of a strip of columns `c0..c1` is row 1 left to right, row 2 right to left, and
//! so on; it is flown as `S_1 .. S_N, S_{N-1} .. S_1, S_2 ..` without repeating the end cells. The
//! first decision goes to `S_1`. With M UAVs the columns are split evenly (the first `A mod M`
//! strips one column wider) and UAV `j` covers strip `j`, flying straight from the common start
//! cell to its strip's first cell. The path ignores the belief; with a prior map, the cells of
//! prior 0 are left out of the ox order (a strip of none is no path: its UAV loiters).

use std::collections::VecDeque;

use super::context::DecisionContext;
use super::spec::{PolicyLimit, PolicySpec, RunInfo, SearchPolicy};
use crate::grid::Grid;
use crate::prior::PriorMap;

/// The columns `[first, first + width)` of UAV `uav_id`'s strip among `agents` strips.
pub fn strip_columns(a: u32, uav_id: u32, agents: u32) -> (u32, u32) {
    let base = a / agents;
    let extra = a % agents;
    let width = base + u32::from(uav_id < extra);
    let first = uav_id * base + uav_id.min(extra);
    (first, width)
}

/// The ox (boustrophedon) order of the strip's cells.
pub fn ox_order(grid: &Grid, first_col: u32, width: u32) -> Vec<u32> {
    let mut order = Vec::with_capacity(width as usize * grid.b as usize);
    for by in 0..grid.b {
        let cols = first_col..first_col + width;
        if by.is_multiple_of(2) {
            order.extend(cols.map(|ax| grid.index(ax, by)));
        } else {
            order.extend(cols.rev().map(|ax| grid.index(ax, by)));
        }
    }
    order
}

/// Position in `0..n` of step `k` of the ping-pong walk over `n` cells.
pub fn ping_pong(k: u64, n: u64) -> u64 {
    if n <= 1 {
        return 0;
    }
    let period = 2 * n - 2;
    let r = k % period;
    if r < n { r } else { period - r }
}

/// `coverage`.
pub static COVERAGE: PolicySpec = PolicySpec::new(
    "coverage",
    "ping-pong boustrophedon over the UAV's strip of columns (4-3-3)",
    |params| {
        Box::new(Coverage::new(
            params.grid,
            params.uav_id,
            params.agents,
            params.prior_map,
        ))
    },
)
.with_check(one_strip_per_uav);

/// Coverage gives each UAV a strip of whole columns: at most A UAVs.
fn one_strip_per_uav(agents: u32, grid: &Grid) -> Result<(), PolicyLimit> {
    if agents <= grid.a {
        return Ok(());
    }
    Err(PolicyLimit {
        option: "agents",
        value: agents.to_string(),
        allowed: format!(
            "at most A = {} for coverage, which gives each UAV a strip of columns",
            grid.a
        ),
    })
}

/// The coverage policy.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Coverage {
    order: Vec<u32>,
    step: u64,
}

impl Coverage {
    pub(crate) fn new(grid: &Grid, uav_id: u32, agents: u32, map: Option<&PriorMap>) -> Self {
        let (first, width) = strip_columns(grid.a, uav_id, agents);
        let mut order = ox_order(grid, first, width);
        if let Some(map) = map {
            order.retain(|&cell| map.is_open(cell));
        }
        Self { order, step: 0 }
    }

    /// The next waypoint of the strip (none when the strip has no open cell).
    pub fn advance(&mut self, route: &mut VecDeque<u32>) {
        route.clear();
        if let Some(&cell) = self
            .order
            .get(ping_pong(self.step, self.order.len() as u64) as usize)
        {
            route.push_back(cell);
        }
        self.step += 1;
    }
}

impl SearchPolicy for Coverage {
    fn start_run(&mut self, _run: &RunInfo<'_>) {
        self.step = 0;
    }

    fn decide(&mut self, _ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        self.advance(route);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ping_pong_does_not_repeat_end_cells() {
        let seq: Vec<u64> = (0..10).map(|k| ping_pong(k, 4)).collect();
        assert_eq!(seq, [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]);
        assert_eq!(ping_pong(5, 1), 0);
        assert_eq!(
            (0..4).map(|k| ping_pong(k, 2)).collect::<Vec<_>>(),
            [0, 1, 0, 1]
        );
    }

    #[test]
    fn ox_order_snakes_through_rows() {
        let g = Grid {
            a: 3,
            b: 3,
            cell_m: 1.0,
        };
        assert_eq!(ox_order(&g, 0, 3), [0, 1, 2, 5, 4, 3, 6, 7, 8]);
        assert_eq!(ox_order(&g, 1, 2), [1, 2, 5, 4, 7, 8]);
    }

    #[test]
    fn strips_split_columns_evenly_first_ones_wider() {
        assert_eq!(strip_columns(10, 0, 3), (0, 4));
        assert_eq!(strip_columns(10, 1, 3), (4, 3));
        assert_eq!(strip_columns(10, 2, 3), (7, 3));
        assert_eq!(strip_columns(10, 0, 1), (0, 10));
        let total: u32 = (0..4).map(|j| strip_columns(10, j, 4).1).sum();
        assert_eq!(total, 10);
    }

    #[test]
    fn first_decision_is_a_loiter_at_the_start_for_uav_zero() {
        let g = Grid {
            a: 4,
            b: 2,
            cell_m: 1.0,
        };
        let mut c = Coverage::new(&g, 0, 1, None);
        let mut route = VecDeque::new();
        let mut seen = Vec::new();
        for _ in 0..16 {
            c.advance(&mut route);
            seen.push(route[0]);
        }
        assert_eq!(seen, [0, 1, 2, 3, 7, 6, 5, 4, 5, 6, 7, 3, 2, 1, 0, 1]);
    }
}
