//! The validity check of a plan over an area from a file, written apart from the code that lays
//! points and builds paths ([`crate::area`]): it reads the area's polygons, the radius, the
//! depot, the observation points and the paths in metres, and nothing else.
//!
//! A plan is valid when every path starts and ends at the depot, no waypoint is inside a hole
//! and no leg crosses one (a leg may run along a shore), every observation point is a waypoint
//! of some path, and sampling the area finds no point farther than `r` from every observation
//! point. Samples are laid row by row and kept where the row is inside the area by the even-odd
//! rule over all rings (holes are rings), so no point-in-polygon code of the planner is reused.

use geo::algorithm::coordinate_position::CoordPos;
use geo::algorithm::dimensions::Dimensions;
use geo::{BoundingRect, ContainsProperly, Coord, Line, MultiPolygon, Point, Polygon, Relate};

/// Violations listed one by one before the rest are only counted.
const LISTED: usize = 20;

/// Most samples of the coverage check (the spacing grows on big areas).
pub const MAX_SAMPLES: f64 = 4.0e6;

/// The verdict on an area plan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AreaVerdict {
    /// Length of each path, metres.
    pub lengths_m: Vec<f64>,
    /// All paths together, metres.
    pub total_length_m: f64,
    /// The longest path, metres: when the search is done.
    pub makespan_m: f64,
    /// Legs checked against the holes.
    pub legs: u64,
    /// Sample points of the area.
    pub samples: u64,
    /// Their spacing, metres.
    pub sample_spacing_m: f64,
    /// Samples farther than `r` from every observation point.
    pub uncovered: u64,
    /// The largest distance of a sample to its nearest observation point, metres.
    pub farthest_m: f64,
    /// Where that sample is, metres.
    pub farthest_at_m: [f64; 2],
    /// Whether nothing is wrong.
    pub valid: bool,
    /// What is wrong (the first few, then a count).
    pub violations: Vec<String>,
}

/// Checks `paths` over `area` (metres) with observation `points`, radius `r_m`, depot `depot_m`.
pub fn check(
    area: &MultiPolygon<f64>,
    r_m: f64,
    depot_m: [f64; 2],
    points: &[[f64; 2]],
    paths: &[Vec<[f64; 2]>],
) -> AreaVerdict {
    let tol = 1e-6 * r_m;
    let mut violations = Vec::new();
    let mut extra = 0usize;
    let mut note = |v: String| {
        if violations.len() < LISTED {
            violations.push(v);
        } else {
            extra += 1;
        }
    };
    let holes: Vec<Polygon<f64>> = area
        .0
        .iter()
        .flat_map(|p| p.interiors().iter().cloned())
        .map(|ring| Polygon::new(ring, vec![]))
        .collect();
    let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) <= tol;
    let mut lengths = Vec::with_capacity(paths.len());
    let mut legs = 0u64;
    for (u, path) in paths.iter().enumerate() {
        let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
            note(format!("UAV {u}: empty path"));
            lengths.push(0.0);
            continue;
        };
        if !close(first, depot_m) || !close(last, depot_m) {
            note(format!("UAV {u}: does not start and end at the depot"));
        }
        for (k, w) in path.iter().enumerate() {
            let at = Point::new(w[0], w[1]);
            if holes.iter().any(|h| h.contains_properly(&at)) {
                note(format!(
                    "UAV {u}, waypoint {k}: ({:.3}, {:.3}) is inside a hole",
                    w[0], w[1]
                ));
            }
        }
        let mut length = 0.0;
        for (k, s) in path.windows(2).enumerate() {
            legs += 1;
            length += (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
            let line = Line::new(
                Coord {
                    x: s[0][0],
                    y: s[0][1],
                },
                Coord {
                    x: s[1][0],
                    y: s[1][1],
                },
            );
            let crosses = holes.iter().any(|h| {
                let m = h.relate(&line);
                m.get(CoordPos::Inside, CoordPos::Inside) != Dimensions::Empty
            });
            if crosses {
                note(format!(
                    "UAV {u}, leg {}: ({:.3}, {:.3}) to ({:.3}, {:.3}) crosses a hole",
                    k + 1,
                    s[0][0],
                    s[0][1],
                    s[1][0],
                    s[1][1]
                ));
            }
        }
        lengths.push(length);
    }
    // Every observation point a waypoint: a hash of waypoints by cells of size tol.
    let key = |p: [f64; 2]| ((p[0] / tol).round() as i64, (p[1] / tol).round() as i64);
    let mut flown = std::collections::HashSet::new();
    for w in paths.iter().flatten() {
        let (x, y) = key(*w);
        for dx in -1..=1 {
            for dy in -1..=1 {
                flown.insert((x + dx, y + dy));
            }
        }
    }
    let missed: Vec<&[f64; 2]> = points
        .iter()
        .filter(|p| !flown.contains(&key(**p)))
        .collect();
    if let Some(p) = missed.first() {
        note(format!(
            "{} observation points never visited (the first: ({:.3}, {:.3}))",
            missed.len(),
            p[0],
            p[1]
        ));
    }
    let sampled = sample_coverage(area, r_m, points);
    if sampled.uncovered > 0 {
        note(format!(
            "{} of {} samples of the area are farther than r = {} m from every observation point \
             (the farthest {:.3} m, at ({:.3}, {:.3}))",
            sampled.uncovered,
            sampled.samples,
            r_m,
            sampled.farthest_m,
            sampled.farthest_at_m[0],
            sampled.farthest_at_m[1]
        ));
    }
    if extra > 0 {
        violations.push(format!("and {extra} more"));
    }
    let total = lengths.iter().sum();
    let makespan = lengths.iter().copied().fold(0.0, f64::max);
    AreaVerdict {
        lengths_m: lengths,
        total_length_m: total,
        makespan_m: makespan,
        legs,
        samples: sampled.samples,
        sample_spacing_m: sampled.spacing_m,
        uncovered: sampled.uncovered,
        farthest_m: sampled.farthest_m,
        farthest_at_m: sampled.farthest_at_m,
        valid: violations.is_empty(),
        violations,
    }
}

struct Sampled {
    samples: u64,
    spacing_m: f64,
    uncovered: u64,
    farthest_m: f64,
    farthest_at_m: [f64; 2],
}

/// Samples the area row by row, `r / 10` apart (wider beyond [`MAX_SAMPLES`]), and measures each
/// sample's distance to its nearest point.
fn sample_coverage(area: &MultiPolygon<f64>, r_m: f64, points: &[[f64; 2]]) -> Sampled {
    let mut out = Sampled {
        samples: 0,
        spacing_m: 0.0,
        uncovered: 0,
        farthest_m: 0.0,
        farthest_at_m: [0.0, 0.0],
    };
    let Some(b) = area.bounding_rect() else {
        return out;
    };
    let spacing = (r_m / 10.0).max((b.width() * b.height() / MAX_SAMPLES).sqrt());
    out.spacing_m = spacing;
    let edges: Vec<(Coord<f64>, Coord<f64>)> = area
        .0
        .iter()
        .flat_map(|p| std::iter::once(p.exterior()).chain(p.interiors()))
        .flat_map(|ring| ring.lines().map(|l| (l.start, l.end)))
        .collect();
    let buckets = Buckets::new(points, r_m);
    let rows = (b.height() / spacing).floor() as u64;
    for row in 0..=rows {
        // Half a spacing in from the edges, so no row runs along a horizontal edge by design.
        let y = b.min().y + spacing * (row as f64 + 0.5);
        if y > b.max().y {
            break;
        }
        let mut xs: Vec<f64> = edges
            .iter()
            .filter(|(a, c)| (a.y <= y) != (c.y <= y))
            .map(|(a, c)| a.x + (y - a.y) * (c.x - a.x) / (c.y - a.y))
            .collect();
        xs.sort_by(f64::total_cmp);
        for inside in xs.chunks_exact(2) {
            let first = ((inside[0] - b.min().x) / spacing).ceil() as i64;
            let last = ((inside[1] - b.min().x) / spacing).floor() as i64;
            for col in first..=last {
                let x = b.min().x + spacing * col as f64;
                let d = buckets.nearest_m([x, y]);
                out.samples += 1;
                if d > r_m * (1.0 + 1e-9) {
                    out.uncovered += 1;
                }
                if d > out.farthest_m {
                    out.farthest_m = d;
                    out.farthest_at_m = [x, y];
                }
            }
        }
    }
    out
}

/// Points in square buckets of side `r`, for nearest-point queries.
struct Buckets {
    side: f64,
    origin: [f64; 2],
    cols: i64,
    rows: i64,
    cells: Vec<Vec<[f64; 2]>>,
}

impl Buckets {
    fn new(points: &[[f64; 2]], side: f64) -> Buckets {
        let lo = points
            .iter()
            .fold([f64::INFINITY; 2], |a, p| [a[0].min(p[0]), a[1].min(p[1])]);
        let hi = points.iter().fold([f64::NEG_INFINITY; 2], |a, p| {
            [a[0].max(p[0]), a[1].max(p[1])]
        });
        let origin = if points.is_empty() { [0.0, 0.0] } else { lo };
        let cols = if points.is_empty() {
            1
        } else {
            ((hi[0] - lo[0]) / side) as i64 + 1
        };
        let rows = if points.is_empty() {
            1
        } else {
            ((hi[1] - lo[1]) / side) as i64 + 1
        };
        let mut cells = vec![Vec::new(); (cols * rows) as usize];
        for p in points {
            let (c, r) = (
                ((p[0] - origin[0]) / side) as i64,
                ((p[1] - origin[1]) / side) as i64,
            );
            cells[(r * cols + c) as usize].push(*p);
        }
        Buckets {
            side,
            origin,
            cols,
            rows,
            cells,
        }
    }

    /// Distance to the nearest point (infinite if there is none).
    fn nearest_m(&self, q: [f64; 2]) -> f64 {
        let c = ((q[0] - self.origin[0]) / self.side).floor() as i64;
        let r = ((q[1] - self.origin[1]) / self.side).floor() as i64;
        let mut best = f64::INFINITY;
        // Ring k of buckets holds every point within k sides; stop once the best is that close.
        for k in 0..=(self.cols.max(self.rows) + c.abs().max(r.abs())) {
            for y in (r - k)..=(r + k) {
                for x in (c - k)..=(c + k) {
                    let on_ring = (y - r).abs() == k || (x - c).abs() == k;
                    if !on_ring || x < 0 || y < 0 || x >= self.cols || y >= self.rows {
                        continue;
                    }
                    for p in &self.cells[(y * self.cols + x) as usize] {
                        best = best.min((p[0] - q[0]).hypot(p[1] - q[1]));
                    }
                }
            }
            if best <= k as f64 * self.side {
                break;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::LineString;

    fn square_with_hole() -> MultiPolygon<f64> {
        let outer: LineString<f64> = vec![
            (0.0, 0.0),
            (10.0, 0.0),
            (10.0, 10.0),
            (0.0, 10.0),
            (0.0, 0.0),
        ]
        .into();
        let hole: LineString<f64> =
            vec![(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0), (4.0, 4.0)].into();
        MultiPolygon(vec![Polygon::new(outer, vec![hole])])
    }

    #[test]
    fn a_broken_area_plan_is_refused_for_each_fault() {
        let area = square_with_hole();
        // Points 2 m apart with r = 2: every sample is within r.
        let points: Vec<[f64; 2]> = (0..6)
            .flat_map(|j| (0..6).map(move |i| [2.0 * f64::from(i), 2.0 * f64::from(j)]))
            .filter(|p| !(p[0] > 4.0 && p[0] < 6.0 && p[1] > 4.0 && p[1] < 6.0))
            .collect();
        let depot = [0.0, 0.0];
        // A path through every point, snaking row by row (along the hole's shore in rows 2 and
        // 3), back down the left edge.
        let mut good = vec![depot];
        for (j, row) in points.chunk_by(|p, q| p[1] == q[1]).enumerate() {
            if j % 2 == 0 {
                good.extend(row.iter().copied());
            } else {
                good.extend(row.iter().rev().copied());
            }
        }
        good.push(depot);
        let v = check(&area, 2.0, depot, &points, std::slice::from_ref(&good));
        assert!(v.valid, "{:?}", v.violations);
        assert_eq!(v.uncovered, 0);
        assert!(v.samples > 1000);
        // A leg through the hole.
        let across = vec![depot, [4.0, 5.0], [6.0, 5.0], depot];
        let v = check(&area, 2.0, depot, &[], &[across]);
        assert!(
            v.violations.iter().any(|s| s.contains("crosses a hole")),
            "{v:?}"
        );
        // A waypoint in it.
        let inside = vec![depot, [5.0, 5.0], depot];
        let v = check(&area, 2.0, depot, &[], &[inside]);
        assert!(v.violations.iter().any(|s| s.contains("inside a hole")));
        // Not closed, a point missed, the far corner uncovered.
        let open = vec![depot, [2.0, 0.0]];
        let v = check(&area, 2.0, depot, &points, &[open]);
        assert!(v.violations.iter().any(|s| s.contains("depot")));
        assert!(v.violations.iter().any(|s| s.contains("never visited")));
        let few = [[0.0, 0.0]];
        let v = check(&area, 2.0, depot, &few, &[vec![depot]]);
        assert!(v.uncovered > 0 && v.farthest_m > 10.0, "{v:?}");
    }
}
