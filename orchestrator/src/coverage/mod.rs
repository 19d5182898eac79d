//! Deterministic coverage (thesis chapter 3, SPEC section 11): the hexagonal observation points,
//! the single-UAV Hamiltonian cycle, and paths for M UAVs from a common depot, each plan checked
//! by an independent validator ([`certify`]) and reported as a [`Certificate`].
//!
//! Pure: no I/O, no clock. Paths are built over the points' indices ([`hex::Vertex`]) and turned
//! into metres for the certificate, which is what the validator reads.

pub mod boxes;
pub mod certify;
pub mod formulas;
pub mod hamiltonian;
pub mod hex;

use hex::{HexGrid, Vertex};

/// A way to plan the paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// One UAV: a Hamiltonian cycle of the T-graph.
    Hamiltonian,
    /// M vertical strips, one per UAV (Fig 3-8).
    Boxes,
    /// The built method with the fewest edges in all.
    Best,
}

impl Method {
    /// Every method a user can name.
    pub const NAMES: &'static str =
        "hamiltonian, boxes or best (flower and lanes are not built yet)";

    /// The method called `name`.
    pub fn from_name(name: &str) -> Option<Method> {
        match name {
            "hamiltonian" => Some(Method::Hamiltonian),
            "boxes" => Some(Method::Boxes),
            "best" => Some(Method::Best),
            _ => None,
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Hamiltonian => "hamiltonian",
            Method::Boxes => "boxes",
            Method::Best => "best",
        }
    }
}

/// Why no plan was built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The grid is too small for a cycle.
    #[error("a {a}x{b} grid has no closed path through every point: A and B must be at least 2")]
    TooSmall {
        /// Points per row.
        a: u32,
        /// Rows.
        b: u32,
    },
    /// The single-UAV method was asked for more UAVs.
    #[error("hamiltonian is the single-UAV method ({uavs} UAVs asked): use boxes or best")]
    OneUavOnly {
        /// UAVs asked for.
        uavs: u32,
    },
    /// No UAV.
    #[error("at least one UAV is needed")]
    NoUav,
}

/// A plan: one closed path per UAV, over point indices.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The method that built it (never [`Method::Best`]).
    pub method: Method,
    /// The grid.
    pub grid: HexGrid,
    /// Per UAV, its waypoints from the depot back to it.
    pub paths: Vec<Vec<Vertex>>,
}

/// Builds the plan of `method` for `uavs` UAVs over `grid`.
pub fn plan(grid: HexGrid, uavs: u32, method: Method) -> Result<Plan, PlanError> {
    if uavs == 0 {
        return Err(PlanError::NoUav);
    }
    let too_small = PlanError::TooSmall {
        a: grid.a,
        b: grid.b,
    };
    let paths = match method {
        Method::Hamiltonian if uavs > 1 => return Err(PlanError::OneUavOnly { uavs }),
        Method::Hamiltonian => vec![hamiltonian::cycle(0, grid.a, grid.b).ok_or(too_small)?],
        Method::Boxes => boxes::paths(grid.a, grid.b, uavs).ok_or(too_small)?,
        Method::Best => {
            // The only multi-UAV method built so far (it is the Hamiltonian cycle for one UAV).
            return plan(grid, uavs, Method::Boxes);
        }
    };
    Ok(Plan {
        method,
        grid,
        paths,
    })
}

/// A plan as it is reported: the paths in metres, their edge counts against the thesis's formula,
/// and the independent validator's verdict.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// The method.
    pub method: &'static str,
    /// UAVs.
    pub uavs: u32,
    /// Observation points `N`.
    pub points: u64,
    /// Grid size `[A, B]`.
    pub grid: [u32; 2],
    /// Sensor radius `r`, metres.
    pub radius_m: f64,
    /// Per UAV, its waypoints in metres `[x, y]`, from the depot back to it.
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Edges of all paths, each `sqrt(3) r` long.
    pub edges_total: u64,
    /// Edges on top of the lower bound `N`.
    pub loss_edges: i64,
    /// The thesis's closed form of the loss for this `N` and `M` (for a square area).
    pub formula_loss_edges: f64,
    /// Edges of the longest path: when the search is done.
    pub makespan_edges: u64,
    /// Whether the validator found nothing wrong.
    pub valid: bool,
    /// What the validator found wrong.
    pub violations: Vec<String>,
}

impl Plan {
    /// The plan's certificate: converted to metres and checked.
    pub fn certificate(&self) -> Certificate {
        let paths: Vec<Vec<[f64; 2]>> = self
            .paths
            .iter()
            .map(|p| {
                p.iter()
                    .map(|&v| {
                        let q = self.grid.position_m(v);
                        [q.x, q.y]
                    })
                    .collect()
            })
            .collect();
        let verdict = certify::check(self.grid.a, self.grid.b, self.grid.r_m, &paths);
        let n = self.grid.points();
        let m = self.paths.len() as f64;
        let formula = match self.method {
            Method::Hamiltonian => 0.0,
            Method::Boxes | Method::Best => formulas::boxes_loss(n as f64, m),
        };
        Certificate {
            method: self.method.name(),
            uavs: self.paths.len() as u32,
            points: n,
            grid: [self.grid.a, self.grid.b],
            radius_m: self.grid.r_m,
            paths,
            edges_total: verdict.edges_total,
            loss_edges: verdict.edges_total as i64 - n as i64,
            formula_loss_edges: formula,
            makespan_edges: verdict.makespan_edges,
            valid: verdict.valid,
            violations: verdict.violations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid(a: u32, b: u32) -> HexGrid {
        HexGrid { a, b, r_m: 25.0 }
    }

    #[test]
    fn the_hamiltonian_cycle_is_exactly_n_edges_in_every_parity_case() {
        for (a, b) in [
            (2, 2),
            (2, 3),
            (3, 2),
            (3, 3),
            (4, 4),
            (5, 4),
            (4, 5),
            (5, 5),
            (7, 9),
        ] {
            let c = plan(grid(a, b), 1, Method::Hamiltonian)
                .unwrap_or_else(|e| panic!("{e}"))
                .certificate();
            assert!(c.valid, "{a}x{b}: {:?}", c.violations);
            assert_eq!(c.edges_total, u64::from(a * b), "{a}x{b}");
            assert_eq!(c.loss_edges, 0);
        }
        assert_eq!(
            plan(grid(1, 5), 1, Method::Hamiltonian),
            Err(PlanError::TooSmall { a: 1, b: 5 })
        );
    }

    #[test]
    fn boxes_loses_a_times_m_minus_1_when_m_divides_a() {
        // 12 columns, 4 strips of 3: transits 2 (0 + 3 + 6 + 9) = 36 = A (M - 1).
        let c = plan(grid(12, 7), 4, Method::Boxes)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert!(c.valid, "{:?}", c.violations);
        assert_eq!(c.loss_edges, 36);
        // The last strip flies farthest: 9 there, 3 x 7 = 21 points, 9 back.
        assert_eq!(c.makespan_edges, 9 + 21 + 9);
        // More UAVs than strips of two columns: the rest stay at the depot.
        let c = plan(grid(5, 4), 4, Method::Boxes)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert!(c.valid, "{:?}", c.violations);
        assert_eq!(c.paths.iter().filter(|p| p.len() == 1).count(), 2);
    }

    proptest! {
        #[test]
        fn every_plan_is_valid(a in 2u32..40, b in 2u32..40, m in 1u32..12) {
            let method = if m == 1 { Method::Hamiltonian } else { Method::Boxes };
            let c = plan(grid(a, b), m, method).unwrap_or_else(|e| panic!("{e}")).certificate();
            prop_assert!(c.valid, "{}x{} M={}: {:?}", a, b, m, c.violations);
            prop_assert_eq!(c.paths.len(), m as usize);
            prop_assert!(c.edges_total >= c.points);
        }
    }
}
