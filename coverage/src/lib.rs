//! Deterministic coverage of a rectangle (or of a polygonal area with no-fly holes) by UAVs with perfect sensors (the thesis's chapter 3,
//! MODEL section 11): the hexagonal observation points, the single-UAV Hamiltonian cycle, and
//! closed paths for M UAVs from a common depot (Boxes, Flower, Lanes, and a general routing
//! baseline), each plan checked by an independent validator ([`certify`]) and reported as a
//! [`Certificate`].
//!
//! The crate stands alone: it depends on no other ARSOn crate, does no I/O and reads no clock.
//! Paths are built over the points' indices ([`hex::Vertex`]) and turned into metres for the
//! certificate, which is all the validator reads.
//!
//! - [`hex`]: the observation points, the T-graph, the covered rectangle, the sampling check.
//! - [`hamiltonian`], [`boxes`], [`flower`], [`lanes`], [`baseline`]: the constructions.
//! - [`formulas`]: the thesis's closed forms of each method's loss; [`study`]: the data of
//!   Fig 3-3, 3-14 and 3-15.
//! - [`certify`]: the validator, sharing no code with the constructions.
//! - [`area`]: the same for a real area (polygons in metres whose holes are no-fly zones), checked
//!   by [`certify_area`].
//!
//! # Example
//!
//! Four UAVs covering a 2 km x 1.5 km area with a 90 m sensor radius:
//!
//! ```
//! use arson_coverage::hex::HexGrid;
//! use arson_coverage::{Method, plan};
//!
//! let grid = HexGrid::for_area(2000.0, 1500.0, 90.0).expect("a positive area and radius");
//! let certificate = plan(grid, 4, Method::Best)?.certificate();
//! assert!(certificate.valid, "{:?}", certificate.violations);
//! assert_eq!(certificate.paths.len(), 4);
//! // Every point is visited, so no plan has fewer edges than points.
//! assert!(certificate.edges_total >= certificate.points);
//! # Ok::<(), arson_coverage::PlanError>(())
//! ```

pub mod area;
pub mod baseline;
pub mod boxes;
pub mod certify;
pub mod certify_area;
pub mod flower;
pub mod formulas;
pub mod hamiltonian;
pub mod hex;
pub mod lanes;
pub mod study;

use hex::{HexGrid, Vertex};

/// A way to plan the paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// One UAV: a Hamiltonian cycle of the T-graph.
    Hamiltonian,
    /// M vertical strips, one per UAV (Fig 3-8).
    Boxes,
    /// A line formation sweeping M lanes at a time (Fig 3-13).
    Lanes,
    /// M petals with their apex at the depot (Fig 3-9).
    Flower,
    /// A general routing heuristic (nearest neighbour, 2-opt, tour splitting), for comparison.
    Baseline,
    /// The built method with the fewest edges in all, every UAV flying if any method manages.
    Best,
}

impl Method {
    /// Every method a user can name.
    pub const NAMES: &'static str = "hamiltonian, boxes, flower, lanes, best or baseline";

    /// The method called `name`.
    pub fn from_name(name: &str) -> Option<Method> {
        match name {
            "hamiltonian" => Some(Method::Hamiltonian),
            "boxes" => Some(Method::Boxes),
            "lanes" => Some(Method::Lanes),
            "flower" => Some(Method::Flower),
            "baseline" => Some(Method::Baseline),
            "best" => Some(Method::Best),
            _ => None,
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Hamiltonian => "hamiltonian",
            Method::Boxes => "boxes",
            Method::Lanes => "lanes",
            Method::Flower => "flower",
            Method::Baseline => "baseline",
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
    /// The baseline is quadratic.
    #[error(
        "the baseline takes at most {} points ({points} asked): it is O(N^2) per 2-opt pass",
        baseline::MAX_POINTS
    )]
    TooBigForBaseline {
        /// Points of the grid.
        points: u64,
    },
    /// Lanes needs an even number of bands of UAV rows.
    #[error(
        "lanes cannot sweep a {a}x{b} grid: it needs 2 M' dividing B with A >= 3 M' (or the same \
         with A and B swapped) for some M' >= 1"
    )]
    NoLanes {
        /// Points per row.
        a: u32,
        /// Rows.
        b: u32,
    },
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
        Method::Hamiltonian => vec![hamiltonian::cycle(0, 0, grid.a, grid.b).ok_or(too_small)?],
        Method::Boxes => boxes::paths(grid.a, grid.b, uavs).ok_or(too_small)?,
        Method::Lanes => lanes::paths(grid.a, grid.b, uavs).ok_or(PlanError::NoLanes {
            a: grid.a,
            b: grid.b,
        })?,
        Method::Flower => flower::paths(&grid, uavs).ok_or(too_small)?,
        Method::Baseline => baseline::paths(&grid, uavs).ok_or(PlanError::TooBigForBaseline {
            points: grid.points(),
        })?,
        Method::Best => {
            // The built multi-UAV plan with the fewest edges among those in which every UAV
            // flies (idle UAVs would make any total smaller), then among the others (ties:
            // boxes, flower, lanes).
            let mut best: Option<((bool, u64), Plan)> = None;
            for m in [Method::Boxes, Method::Flower, Method::Lanes] {
                let Ok(p) = plan(grid, uavs, m) else {
                    continue;
                };
                let idle = p.paths.iter().any(|x| x.len() == 1);
                let edges: u64 = p.paths.iter().map(|x| x.len() as u64 - 1).sum();
                if best.as_ref().is_none_or(|(k, _)| (idle, edges) < *k) {
                    best = Some(((idle, edges), p));
                }
            }
            return best.map(|(_, p)| p).ok_or(too_small);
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
    /// The thesis's closed form of the loss for this `N` and `M` (for a square area); none for the
    /// baseline.
    pub formula_loss_edges: Option<f64>,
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
            Method::Hamiltonian => Some(0.0),
            Method::Boxes | Method::Best => Some(formulas::boxes_loss(n as f64, m)),
            Method::Lanes => Some(formulas::lanes_loss(m)),
            Method::Flower => Some(formulas::flower_loss(n as f64, m)),
            Method::Baseline => None,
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
        // More UAVs than strips of two columns: the strips are cut into boxes of two rows or more;
        // 5 x 4 holds 2 x 2 of them, so a fifth UAV stays at the depot.
        for (uavs, idle) in [(4, 0), (5, 1)] {
            let c = plan(grid(5, 4), uavs, Method::Boxes)
                .unwrap_or_else(|e| panic!("{e}"))
                .certificate();
            assert!(c.valid, "{:?}", c.violations);
            assert_eq!(c.paths.iter().filter(|p| p.len() == 1).count(), idle);
        }
        // 40 UAVs on 12 x 30: 6 strips, boxes of 4 or 6 rows up each; every UAV flies.
        let c = plan(grid(12, 30), 40, Method::Boxes)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert!(c.valid, "{:?}", c.violations);
        assert!(c.paths.iter().all(|p| p.len() > 1));
    }

    proptest! {
        #[test]
        fn every_baseline_plan_is_valid(a in 2u32..14, b in 2u32..14, m in 1u32..6) {
            let c = plan(grid(a, b), m, Method::Baseline).unwrap_or_else(|e| panic!("{e}")).certificate();
            prop_assert!(c.valid, "{}x{} M={}: {:?}", a, b, m, c.violations);
            prop_assert_eq!(c.formula_loss_edges, None);
        }

        #[test]
        fn every_plan_is_valid(a in 2u32..40, b in 2u32..40, m in 1u32..30) {
            let single = if m == 1 { Method::Hamiltonian } else { Method::Boxes };
            for method in [single, Method::Flower, Method::Lanes, Method::Best] {
                let Ok(p) = plan(grid(a, b), m, method) else {
                    // Lanes does not fit every grid; the others always build.
                    prop_assert_eq!(method, Method::Lanes);
                    continue;
                };
                let c = p.certificate();
                prop_assert!(c.valid, "{:?} {}x{} M={}: {:?}", method, a, b, m, c.violations);
                prop_assert_eq!(c.paths.len(), m as usize);
                prop_assert!(c.edges_total >= c.points);
            }
        }
    }
}

#[cfg(test)]
mod lanes_tests {
    use super::*;

    #[test]
    fn lanes_sweeps_in_formation_and_loses_only_near_the_depot() {
        let g = |a, b| HexGrid { a, b, r_m: 1.0 };
        for (a, b, m) in [(12, 8, 2), (30, 24, 3), (40, 40, 4), (9, 6, 3), (24, 30, 5)] {
            let c = plan(g(a, b), m, Method::Lanes)
                .unwrap_or_else(|e| panic!("{e}"))
                .certificate();
            assert!(c.valid, "{a}x{b} M={m}: {:?}", c.violations);
            assert!(c.paths.iter().all(|p| p.len() > 1), "every UAV flies");
            // The loss does not grow with the area: only the flights to and from the lanes.
            let m = i64::from(m);
            assert!(
                c.loss_edges <= 2 * m * m,
                "{a}x{b} M={m}: loss {}",
                c.loss_edges
            );
        }
        // 2 M' must divide the rows (or, transposed, the columns).
        assert!(plan(g(7, 7), 2, Method::Lanes).is_err());
        // 7 x 8 with 3 UAVs: 2 x 3 divides neither 8 nor 7, so 2 UAVs fly (2 x 2 divides 8).
        let c = plan(g(7, 8), 3, Method::Lanes)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert!(c.valid);
        assert_eq!(c.paths.iter().filter(|p| p.len() > 1).count(), 2);
    }
}
