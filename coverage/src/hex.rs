//! The hexagonal observation points of thesis section 3-2 (MODEL section 11) and their T-graph.
//!
//! Point `(i, j)` (0-based; the thesis's `W_hexa(i + 1, j + 1)`) sits at
//! `x = sqrt(3) r i + sqrt(3) r / 2` in even rows `j` (the thesis's odd `b`), `x = sqrt(3) r i` in odd
//! rows, and `y = r (3/2 j + 1/2)`: rows `3/2 r` apart, points `sqrt(3) r` apart, every other row
//! shifted by half a spacing. The T-graph joins the points exactly `sqrt(3) r` apart: the row
//! neighbours `(i +- 1, j)`, the point straight above or below `(i, j +- 1)` (half a spacing to
//! the side), and one more each way: `(i + 1, j +- 1)` from an even row, `(i - 1, j +- 1)` from an
//! odd one. So the T-graph contains the `A x B` grid graph, plus one diagonal per pair of rows.

use nalgebra::Point2;

/// A rectangle of `a x b` hexagonal observation points of radius `r_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexGrid {
    /// Points per row, `A >= 1`.
    pub a: u32,
    /// Rows, `B >= 1`.
    pub b: u32,
    /// Sensor radius `r`, metres.
    pub r_m: f64,
}

/// A point of the grid by its 0-based indices `[i, j]` (column, row).
pub type Vertex = [u32; 2];

impl HexGrid {
    /// Number of points `N = A B`.
    pub fn points(&self) -> u64 {
        u64::from(self.a) * u64::from(self.b)
    }

    /// Spacing of the points in a row, `d_x = sqrt(3) r`, metres: the length of every T-graph edge.
    pub fn dx_m(&self) -> f64 {
        3f64.sqrt() * self.r_m
    }

    /// Spacing of the rows, `d_y = 3/2 r`, metres.
    pub fn dy_m(&self) -> f64 {
        1.5 * self.r_m
    }

    /// Where point `[i, j]` is, metres.
    pub fn position_m(&self, [i, j]: Vertex) -> Point2<f64> {
        let shift = if j % 2 == 0 { 0.5 } else { 0.0 };
        Point2::new(
            self.dx_m() * (f64::from(i) + shift),
            self.r_m * (1.5 * f64::from(j) + 0.5),
        )
    }

    /// The rectangle the points cover, `(l_x, l_y)` in metres from the origin (3-7, 3-8):
    /// `l_x = (A - 1/2) d_x`, `l_y = (B - 1) d_y + r` (checked by sampling:
    /// [`HexGrid::coverage_check`]).
    pub fn covered_m(&self) -> (f64, f64) {
        (
            (f64::from(self.a) - 0.5) * self.dx_m(),
            f64::from(self.b - 1) * self.dy_m() + self.r_m,
        )
    }

    /// The smallest grid whose covered rectangle (3-7, 3-8) holds `l_x x l_y` metres.
    pub fn for_area(lx_m: f64, ly_m: f64, r_m: f64) -> Option<HexGrid> {
        let dx = 3f64.sqrt() * r_m;
        let a = (lx_m / dx + 0.5).ceil().max(1.0);
        let b = ((ly_m - r_m) / (1.5 * r_m) + 1.0).ceil().max(1.0);
        (a <= f64::from(u32::MAX) && b <= f64::from(u32::MAX)).then_some(HexGrid {
            a: a as u32,
            b: b as u32,
            r_m,
        })
    }

    /// Whether `[i, j]` is a point of the grid.
    pub fn contains(&self, [i, j]: Vertex) -> bool {
        i < self.a && j < self.b
    }

    /// The T-graph neighbours of `v` inside the grid.
    pub fn neighbours(&self, v: Vertex) -> impl Iterator<Item = Vertex> + '_ {
        let [i, j] = v;
        let side = if j % 2 == 0 { 1i64 } else { -1 };
        let (i, j) = (i64::from(i), i64::from(j));
        [
            (i - 1, j),
            (i + 1, j),
            (i, j - 1),
            (i, j + 1),
            (i + side, j - 1),
            (i + side, j + 1),
        ]
        .into_iter()
        .filter(|&(x, y)| x >= 0 && y >= 0)
        .map(|(x, y)| [x as u32, y as u32])
        .filter(|&w| self.contains(w))
    }

    /// The overlap ratio (3-3): `(N pi r^2 - l_x l_y) / (N pi r^2)`, the share of the circles'
    /// combined area that covers something twice or lies outside the rectangle.
    pub fn overlap_ratio(&self) -> f64 {
        let (lx, ly) = self.covered_m();
        let circles = self.points() as f64 * std::f64::consts::PI * self.r_m * self.r_m;
        (circles - lx * ly) / circles
    }

    /// Samples the rectangle `l_x x l_y` (metres, from the origin) on a square lattice of
    /// `samples_per_side^2` points and finds the farthest any of them is from its nearest
    /// observation point.
    pub fn coverage_check(&self, lx_m: f64, ly_m: f64, samples_per_side: u32) -> CoverageCheck {
        let n = samples_per_side.max(2);
        let mut worst_m = 0.0f64;
        let mut uncovered = 0u64;
        let mut worst_at = Point2::new(0.0, 0.0);
        for sy in 0..n {
            let y = ly_m * f64::from(sy) / f64::from(n - 1);
            for sx in 0..n {
                let x = lx_m * f64::from(sx) / f64::from(n - 1);
                let d = self.nearest_distance_m(Point2::new(x, y));
                if d > self.r_m * (1.0 + 1e-9) {
                    uncovered += 1;
                }
                if d > worst_m {
                    worst_m = d;
                    worst_at = Point2::new(x, y);
                }
            }
        }
        CoverageCheck {
            samples: u64::from(n) * u64::from(n),
            uncovered,
            farthest_m: worst_m,
            farthest_at_m: [worst_at.x, worst_at.y],
        }
    }

    /// Distance from `p` to the nearest observation point, metres.
    fn nearest_distance_m(&self, p: Point2<f64>) -> f64 {
        let row = ((p.y / self.r_m - 0.5) / 1.5).round() as i64;
        let col = (p.x / self.dx_m()).round() as i64;
        let mut best = f64::INFINITY;
        for j in (row - 1)..=(row + 1) {
            for i in (col - 1)..=(col + 1) {
                if i < 0 || j < 0 || i >= i64::from(self.a) || j >= i64::from(self.b) {
                    continue;
                }
                let q = self.position_m([i as u32, j as u32]);
                best = best.min((q - p).norm());
            }
        }
        best
    }
}

/// What sampling a rectangle found.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoverageCheck {
    /// Sample points.
    pub samples: u64,
    /// Samples farther than `r` from every observation point.
    pub uncovered: u64,
    /// The largest distance of a sample to its nearest observation point, metres.
    pub farthest_m: f64,
    /// Where that sample is, metres.
    pub farthest_at_m: [f64; 2],
}

/// Appends a shortest T-graph path from the path's last point to `to` (without the start).
///
/// In doubled coordinates `X = 2 i + (1 if j is even)`, every step up or down changes `X` by one
/// (either way: straight or diagonal) and every step along a row by two, so a shortest path takes
/// its vertical steps towards `to`'s `X` and the rest along the row: `|dj| + max(0, |dX| - |dj|) / 2`
/// edges.
pub fn transit(path: &mut Vec<Vertex>, to: Vertex) {
    let Some(&[mut i, mut j]) = path.last() else {
        return;
    };
    let doubled = |i: u32, j: u32| 2 * i64::from(i) + i64::from(j.is_multiple_of(2));
    let target_x = doubled(to[0], to[1]);
    while j != to[1] {
        let x = doubled(i, j);
        let next_j = if to[1] > j { j + 1 } else { j - 1 };
        // The two points of the next row beside (i, j): X - 1 and X + 1.
        let want_right = target_x > x || (target_x == x && j % 2 == 1);
        // From an even row (X = 2i + 1): X - 1 is column i, X + 1 is column i + 1.
        // From an odd row (X = 2i): X - 1 is column i - 1, X + 1 is column i.
        i = match (j % 2 == 0, want_right) {
            (true, true) => i + 1,
            (true, false) => i,
            (false, true) => i,
            (false, false) => i - 1,
        };
        j = next_j;
        path.push([i, j]);
    }
    while i != to[0] {
        i = if to[0] > i { i + 1 } else { i - 1 };
        path.push([i, j]);
    }
}

/// T-graph distance between two points, edges (see [`transit`]).
pub fn distance(from: Vertex, to: Vertex) -> u64 {
    let doubled = |[i, j]: Vertex| 2 * i64::from(i) + i64::from(j % 2 == 0);
    let dy = i64::from(from[1]).abs_diff(i64::from(to[1]));
    let dx = doubled(from).abs_diff(doubled(to));
    dy + dx.saturating_sub(dy) / 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_follow_the_formula_with_r_restored() {
        let g = HexGrid {
            a: 3,
            b: 3,
            r_m: 2.0,
        };
        let s3 = 3f64.sqrt();
        assert_eq!(g.position_m([0, 0]), Point2::new(s3, 1.0));
        assert_eq!(g.position_m([1, 1]), Point2::new(2.0 * s3, 4.0));
        assert_eq!(g.position_m([2, 2]), Point2::new(5.0 * s3, 7.0));
    }

    #[test]
    fn every_t_graph_edge_is_sqrt3_r_and_no_other_pair_is_that_close() {
        let g = HexGrid {
            a: 5,
            b: 4,
            r_m: 1.0,
        };
        let all: Vec<Vertex> = (0..4).flat_map(|j| (0..5).map(move |i| [i, j])).collect();
        let mut edges = 0;
        for &v in &all {
            let nb: Vec<Vertex> = g.neighbours(v).collect();
            for &w in &all {
                let d = (g.position_m(v) - g.position_m(w)).norm();
                let close = (d - g.dx_m()).abs() < 1e-9;
                assert_eq!(close, nb.contains(&w), "{v:?} {w:?} at {d}");
                assert!(v == w || d > g.dx_m() - 1e-9, "closer than an edge");
            }
            edges += nb.len();
        }
        // Fig 3-5's 5 x 4 T-graph: 4 x 4 row edges, 3 x 5 straight and 3 x 4 diagonal ones.
        assert_eq!(edges / 2, 16 + 15 + 12);
    }

    #[test]
    fn the_points_cover_their_rectangle_and_the_overlap_ratio_tends_to_its_limit() {
        for (a, b) in [(2, 2), (3, 5), (10, 7)] {
            let g = HexGrid { a, b, r_m: 1.0 };
            let (lx, ly) = g.covered_m();
            let c = g.coverage_check(lx, ly, 301);
            assert_eq!(c.uncovered, 0, "{a}x{b}: {c:?}");
            // Slightly more is not covered: the corner is exactly r away.
            let c = g.coverage_check(lx * 1.01, ly * 1.01, 301);
            assert!(c.uncovered > 0, "{a}x{b}");
        }
        let limit = 1.0 - 3.0 * 3f64.sqrt() / (2.0 * std::f64::consts::PI);
        let big = HexGrid {
            a: 2000,
            b: 2000,
            r_m: 1.0,
        };
        assert!((big.overlap_ratio() - limit).abs() < 1e-3);
        // 2 x 2: (4 pi - 1.5 sqrt(3) x 2.5) / (4 pi) = 0.483; falling towards the limit.
        let ratio = |a| HexGrid { a, b: a, r_m: 1.0 }.overlap_ratio();
        assert!((ratio(2) - 0.483).abs() < 1e-3, "{}", ratio(2));
        assert!(ratio(2) > ratio(5) && ratio(5) > ratio(50) && ratio(50) > limit);
    }

    #[test]
    fn the_grid_for_an_area_covers_it() {
        for (lx, ly, r) in [
            (1000.0, 1000.0, 50.0),
            (333.0, 90.0, 7.5),
            (10.0, 10.0, 20.0),
        ] {
            let g = HexGrid::for_area(lx, ly, r).unwrap_or_else(|| panic!("grid"));
            let c = g.coverage_check(lx, ly, 401);
            assert_eq!(c.uncovered, 0, "{lx}x{ly} r {r}: {g:?} {c:?}");
            let (cx, cy) = g.covered_m();
            assert!(cx >= lx && cy >= ly);
        }
    }
}

#[cfg(test)]
mod transit_tests {
    use super::*;

    #[test]
    fn transit_is_a_shortest_path_of_edges() {
        let g = HexGrid {
            a: 9,
            b: 8,
            r_m: 1.0,
        };
        for from in [[0, 0], [3, 3], [8, 7], [0, 7], [5, 0]] {
            for to in [[0, 0], [4, 4], [8, 0], [1, 6], [8, 7], [2, 1]] {
                let mut p = vec![from];
                transit(&mut p, to);
                assert_eq!(p.last(), Some(&to));
                assert_eq!(p.len() as u64 - 1, distance(from, to), "{from:?} -> {to:?}");
                for w in p.windows(2) {
                    assert!(g.contains(w[1]), "{from:?} -> {to:?} leaves the grid");
                    assert!(
                        g.neighbours(w[0]).any(|n| n == w[1]),
                        "{w:?} is not an edge"
                    );
                }
            }
        }
    }
}
