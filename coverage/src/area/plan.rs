//! Closed paths for M UAVs over an [`Area`]'s observation points, from and back to a depot
//! anywhere outside the holes; every leg goes around the holes ([`Router`]).
//!
//! - `boxes` (after thesis 3-3-2's Boxes): the points, column by column from the left, cut into
//!   M strips of equal point counts; each UAV sweeps its strip line by line (rows or columns,
//!   whichever is shorter for that strip), lines taken from the end nearer the depot, each line
//!   entered at its end nearer the UAV.
//! - `baseline`: one nearest-neighbour tour from the depot improved by 2-opt (straight-line
//!   distances) and cut into M pieces of equal flown length, each closed through the depot.
//! - `best`: of those built, the one with the shortest longest path (the search's duration),
//!   every UAV flying if any manages.
//!
//! The rectangle's Hamiltonian cycle, Lanes and Flower rely on the lattice being whole, so they
//! are not offered here.

use super::Area;
use super::points::{ObservationPoint, observation_points};
use super::route::Router;
use crate::Method;
use crate::certify_area::{self, AreaVerdict};

/// Largest number of points the baseline takes on (2-opt is O(N^2) per pass).
pub const BASELINE_MAX_POINTS: usize = 20_000;

/// Why no plan was built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AreaPlanError {
    /// A method that needs the whole rectangle.
    #[error(
        "{method} needs a whole rectangle of points; an area from a file takes boxes, baseline \
         or best"
    )]
    NotForAreas {
        /// The method asked for.
        method: &'static str,
    },
    /// No UAV.
    #[error("at least one UAV is needed")]
    NoUav,
    /// The radius is not a positive length.
    #[error("the sensor radius {r_m} m is invalid: a positive length in metres")]
    BadRadius {
        /// The radius asked for.
        r_m: f64,
    },
    /// The depot is in a no-fly zone.
    #[error("the depot ({x_m:.1}, {y_m:.1}) m is inside a hole of the area (a no-fly zone)")]
    DepotInHole {
        /// East, metres.
        x_m: f64,
        /// North, metres.
        y_m: f64,
    },
    /// Too many points for the baseline.
    #[error("the baseline takes at most {BASELINE_MAX_POINTS} points ({points} here)")]
    TooBigForBaseline {
        /// Points of the area.
        points: usize,
    },
    /// No way between two positions (cannot happen for positions outside the holes).
    #[error("no way around the holes from ({:.1}, {:.1}) to ({:.1}, {:.1}) m", .from[0], .from[1], .to[0], .to[1])]
    NoWay {
        /// Start, metres.
        from: [f64; 2],
        /// End, metres.
        to: [f64; 2],
    },
}

/// A plan over an area: its observation points and, per UAV, every position it flies through
/// (the points in order and the corners it bends at around holes), from the depot back to it.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaPlan {
    /// The method that built it (never [`Method::Best`]).
    pub method: Method,
    /// Sensor radius, metres.
    pub r_m: f64,
    /// The depot, metres.
    pub depot_m: [f64; 2],
    /// The observation points.
    pub points: Vec<ObservationPoint>,
    /// Per UAV, its waypoints in metres, from the depot back to it.
    pub paths: Vec<Vec<[f64; 2]>>,
}

impl AreaPlan {
    /// Length of each path, metres.
    pub fn lengths_m(&self) -> Vec<f64> {
        self.paths.iter().map(|p| length(p)).collect()
    }

    /// The plan's certificate: checked by [`crate::certify_area`] against `area`'s polygons.
    pub fn certificate(&self, area: &Area) -> AreaCertificate {
        let points: Vec<[f64; 2]> = self.points.iter().map(|p| p.pos_m).collect();
        let verdict =
            certify_area::check(area.parts(), self.r_m, self.depot_m, &points, &self.paths);
        AreaCertificate {
            method: self.method.name(),
            uavs: self.paths.len() as u32,
            points: self.points.len() as u64,
            moved_points: self.points.iter().filter(|p| p.moved).count() as u64,
            radius_m: self.r_m,
            depot_m: self.depot_m,
            surface_m2: area.surface_m2(),
            lattice_length_m: self.points.len() as f64 * 3f64.sqrt() * self.r_m,
            waypoints: self.paths.iter().map(|p| p.len() as u64).sum(),
            observation_points_m: points,
            paths: self.paths.clone(),
            verdict,
        }
    }
}

/// An area plan as it is reported: the paths, their lengths, and the independent validator's
/// verdict ([`AreaVerdict`]: lengths, makespan, the sampling of the area, violations).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AreaCertificate {
    /// The method.
    pub method: &'static str,
    /// UAVs.
    pub uavs: u32,
    /// Observation points.
    pub points: u64,
    /// Of them, those moved off their hexagon's centre (at the edges and shores).
    pub moved_points: u64,
    /// Sensor radius `r`, metres.
    pub radius_m: f64,
    /// The depot, metres.
    pub depot_m: [f64; 2],
    /// The area's surface (holes left out), square metres.
    pub surface_m2: f64,
    /// `N sqrt(3) r`: what the points would cost as one T-graph edge each (the rectangle's lower
    /// bound; not one here, where moved points may be closer together), metres.
    pub lattice_length_m: f64,
    /// Waypoints of all paths (points, bends around holes, the depot at both ends).
    pub waypoints: u64,
    /// The observation points, metres.
    pub observation_points_m: Vec<[f64; 2]>,
    /// Per UAV, its waypoints in metres, from the depot back to it.
    pub paths: Vec<Vec<[f64; 2]>>,
    /// The validator's verdict.
    #[serde(flatten)]
    pub verdict: AreaVerdict,
}

fn length(path: &[[f64; 2]]) -> f64 {
    path.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Builds the plan of `method` for `uavs` UAVs over `area` with sensor radius `r_m`, from
/// `depot_m` (default: the observation point nearest the area's lower-left, south-west, corner).
pub fn plan_area(
    area: &Area,
    r_m: f64,
    depot_m: Option<[f64; 2]>,
    uavs: u32,
    method: Method,
) -> Result<AreaPlan, AreaPlanError> {
    if !(r_m.is_finite() && r_m > 0.0) {
        return Err(AreaPlanError::BadRadius { r_m });
    }
    if uavs == 0 {
        return Err(AreaPlanError::NoUav);
    }
    if !matches!(method, Method::Boxes | Method::Baseline | Method::Best) {
        return Err(AreaPlanError::NotForAreas {
            method: method.name(),
        });
    }
    let points = observation_points(area, r_m);
    let corner = [area.bounds().min().x, area.bounds().min().y];
    let depot_m = depot_m.unwrap_or_else(|| {
        points
            .iter()
            .map(|p| p.pos_m)
            .min_by(|p, q| dist(*p, corner).total_cmp(&dist(*q, corner)))
            .unwrap_or(corner)
    });
    if area.in_hole(depot_m) {
        return Err(AreaPlanError::DepotInHole {
            x_m: depot_m[0],
            y_m: depot_m[1],
        });
    }
    let router = Router::new(area.holes());
    plan_points(&router, points, r_m, depot_m, uavs, method)
}

/// [`plan_area`] over points already laid out.
pub fn plan_points(
    router: &Router,
    points: Vec<ObservationPoint>,
    r_m: f64,
    depot_m: [f64; 2],
    uavs: u32,
    method: Method,
) -> Result<AreaPlan, AreaPlanError> {
    let orders = match method {
        Method::Boxes => boxes(&points, depot_m, uavs),
        Method::Baseline => baseline(router, &points, depot_m, uavs)?,
        Method::Best => {
            let mut best: Option<((bool, f64), AreaPlan)> = None;
            for m in [Method::Boxes, Method::Baseline] {
                let Ok(p) = plan_points(router, points.clone(), r_m, depot_m, uavs, m) else {
                    continue;
                };
                let idle = p.paths.iter().any(|x| x.len() == 1);
                let makespan = p.lengths_m().into_iter().fold(0.0, f64::max);
                if best
                    .as_ref()
                    .is_none_or(|((i, l), _)| (idle, makespan) < (*i, *l))
                {
                    best = Some(((idle, makespan), p));
                }
            }
            return best
                .map(|(_, p)| p)
                .ok_or(AreaPlanError::TooBigForBaseline {
                    points: points.len(),
                });
        }
        other => {
            return Err(AreaPlanError::NotForAreas {
                method: other.name(),
            });
        }
    };
    let mut paths = Vec::with_capacity(orders.len());
    for order in orders {
        paths.push(fly(
            router,
            depot_m,
            order.iter().map(|&k| points[k].pos_m),
        )?);
    }
    Ok(AreaPlan {
        method,
        r_m,
        depot_m,
        points,
        paths,
    })
}

/// Depot, every position in turn around the holes, depot.
fn fly(
    router: &Router,
    depot: [f64; 2],
    stops: impl Iterator<Item = [f64; 2]>,
) -> Result<Vec<[f64; 2]>, AreaPlanError> {
    let mut path = vec![depot];
    for to in stops.chain(std::iter::once(depot)) {
        let from = path[path.len() - 1];
        if from == to {
            continue;
        }
        let way = router
            .leg(from, to)
            .ok_or(AreaPlanError::NoWay { from, to })?;
        path.extend(way);
    }
    if path.len() == 1 {
        return Ok(path);
    }
    if path[path.len() - 1] != depot {
        path.push(depot);
    }
    Ok(path)
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

/// Per UAV, the indices of its points in flying order (empty for an idle UAV).
fn boxes(points: &[ObservationPoint], depot: [f64; 2], uavs: u32) -> Vec<Vec<usize>> {
    let mut by_column: Vec<usize> = (0..points.len()).collect();
    by_column.sort_by(|&a, &b| {
        let (p, q) = (&points[a], &points[b]);
        (p.cell[0], p.cell[1])
            .cmp(&(q.cell[0], q.cell[1]))
            .then(p.pos_m[1].total_cmp(&q.pos_m[1]))
            .then(p.pos_m[0].total_cmp(&q.pos_m[0]))
    });
    let n = by_column.len();
    let m = (uavs as usize).min(n);
    let mut out = Vec::with_capacity(uavs as usize);
    let mut start = 0;
    for k in 0..m {
        let end = n * (k + 1) / m;
        let strip = &by_column[start..end];
        start = end;
        let by_rows = sweep(points, strip, depot, true);
        let by_columns = sweep(points, strip, depot, false);
        let cost = |order: &[usize]| {
            let mut here = depot;
            let mut total = 0.0;
            for &k in order.iter() {
                total += dist(here, points[k].pos_m);
                here = points[k].pos_m;
            }
            total + dist(here, depot)
        };
        out.push(if cost(&by_rows) <= cost(&by_columns) {
            by_rows
        } else {
            by_columns
        });
    }
    out.resize(uavs as usize, Vec::new());
    out
}

/// The points of `strip` line by line (rows or columns of the lattice), lines from the end
/// nearer `depot`, each line entered at its end nearer the position reached.
fn sweep(
    points: &[ObservationPoint],
    strip: &[usize],
    depot: [f64; 2],
    by_rows: bool,
) -> Vec<usize> {
    let (line, along) = if by_rows { (1, 0) } else { (0, 1) };
    let mut sorted = strip.to_vec();
    sorted.sort_by(|&a, &b| {
        let (p, q) = (&points[a], &points[b]);
        p.cell[line]
            .cmp(&q.cell[line])
            .then(p.pos_m[along].total_cmp(&q.pos_m[along]))
    });
    let mut lines: Vec<Vec<usize>> = sorted
        .chunk_by(|&a, &b| points[a].cell[line] == points[b].cell[line])
        .map(<[usize]>::to_vec)
        .collect();
    let near = |l: &Vec<usize>| {
        let ends = [l[0], l[l.len() - 1]];
        ends.iter()
            .map(|&k| dist(depot, points[k].pos_m))
            .fold(f64::INFINITY, f64::min)
    };
    if let (Some(first), Some(last)) = (lines.first(), lines.last())
        && near(last) < near(first)
    {
        lines.reverse();
    }
    let mut here = depot;
    let mut order = Vec::with_capacity(strip.len());
    for mut l in lines {
        if dist(here, points[l[l.len() - 1]].pos_m) < dist(here, points[l[0]].pos_m) {
            l.reverse();
        }
        here = points[l[l.len() - 1]].pos_m;
        order.extend(l);
    }
    order
}

/// Nearest neighbour from the depot, 2-opt on straight-line distances, cut into `uavs` pieces of
/// equal flown length (around the holes).
fn baseline(
    router: &Router,
    points: &[ObservationPoint],
    depot: [f64; 2],
    uavs: u32,
) -> Result<Vec<Vec<usize>>, AreaPlanError> {
    let n = points.len();
    if n > BASELINE_MAX_POINTS {
        return Err(AreaPlanError::TooBigForBaseline { points: n });
    }
    let pos = |k: usize| if k == n { depot } else { points[k].pos_m };
    // The tour over the points and the depot (index n), starting at the depot.
    let mut left: Vec<usize> = (0..n).collect();
    let mut tour = Vec::with_capacity(n + 1);
    tour.push(n);
    while !left.is_empty() {
        let here = pos(tour[tour.len() - 1]);
        let (k, _) = left
            .iter()
            .enumerate()
            .min_by(|(_, a), (_, b)| dist(here, pos(**a)).total_cmp(&dist(here, pos(**b))))
            .unwrap_or((0, &0));
        tour.push(left.swap_remove(k));
    }
    let len = tour.len();
    let mut improved = len >= 4;
    while improved {
        improved = false;
        for i in 0..len - 2 {
            for j in i + 2..len {
                let (a, b) = (pos(tour[i]), pos(tour[i + 1]));
                let (c, d) = (pos(tour[j]), pos(tour[(j + 1) % len]));
                if (j + 1) % len == i {
                    continue;
                }
                if dist(a, c) + dist(b, d) < dist(a, b) + dist(c, d) - 1e-9 {
                    tour[i + 1..=j].reverse();
                    improved = true;
                }
            }
        }
    }
    // Flown length up to each point, and cuts at equal shares of the closed tour.
    let mut upto = vec![0.0; len];
    for k in 1..len {
        let (from, to) = (pos(tour[k - 1]), pos(tour[k]));
        upto[k] = upto[k - 1]
            + router
                .length_m(from, to)
                .ok_or(AreaPlanError::NoWay { from, to })?;
    }
    let back = pos(tour[len - 1]);
    let total = upto[len - 1]
        + router.length_m(back, depot).ok_or(AreaPlanError::NoWay {
            from: back,
            to: depot,
        })?;
    let m = (uavs as usize).min(n.max(1));
    let mut out = Vec::with_capacity(uavs as usize);
    let mut from = 1;
    for k in 0..m {
        let share = total * (k + 1) as f64 / m as f64;
        let to = if k + 1 == m {
            len
        } else {
            upto.partition_point(|&l| l <= share).clamp(from, len)
        };
        out.push(tour[from..to].to_vec());
        from = to;
    }
    out.resize(uavs as usize, Vec::new());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::area::tests::field_with_lake;

    #[test]
    fn every_method_visits_every_point_and_keeps_out_of_the_lake() {
        let area = field_with_lake();
        let router = Router::new(area.holes());
        for method in [Method::Boxes, Method::Baseline, Method::Best] {
            for uavs in [1, 3] {
                let p = plan_area(&area, 40.0, Some([0.0, 0.0]), uavs, method)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(p.paths.len(), uavs as usize);
                for path in &p.paths {
                    assert_eq!(path.first(), Some(&[0.0, 0.0]));
                    assert_eq!(path.last(), Some(&[0.0, 0.0]));
                    for w in path.windows(2) {
                        assert!(
                            router.clear(w[0], w[1]),
                            "{method:?}: {w:?} crosses the lake"
                        );
                    }
                }
                let c = p.certificate(&area);
                assert!(
                    c.verdict.valid,
                    "{method:?} x {uavs}: {:?}",
                    c.verdict.violations
                );
                assert_eq!(c.verdict.uncovered, 0);
                assert!(
                    c.verdict.makespan_m > 0.0 && c.verdict.total_length_m >= c.verdict.makespan_m
                );
                for q in &p.points {
                    assert!(
                        p.paths.iter().flatten().any(|w| *w == q.pos_m),
                        "{method:?} misses {q:?}"
                    );
                }
            }
        }
        assert_eq!(
            plan_area(&area, 40.0, Some([500.0, 300.0]), 2, Method::Boxes),
            Err(AreaPlanError::DepotInHole {
                x_m: 500.0,
                y_m: 300.0
            })
        );
        assert!(matches!(
            plan_area(&area, 40.0, None, 2, Method::Lanes),
            Err(AreaPlanError::NotForAreas { method: "lanes" })
        ));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        #[test]
        fn plans_over_l_shaped_fields_with_a_triangular_lake_certify(
            w in 300.0f64..1500.0,
            h in 300.0f64..1500.0,
            lake in (0.05f64..0.2, 0.05f64..0.2, 0.05f64..0.25),
            r in 25.0f64..120.0,
            uavs in 1u32..6,
            method in 0usize..3,
        ) {
            use geo::{LineString, MultiPolygon, Polygon};
            // An L: the top-right quarter cut away; a triangle lake in the bottom-left quarter.
            let outer: LineString<f64> = vec![
                (0.0, 0.0), (w, 0.0), (w, h / 2.0), (w / 2.0, h / 2.0), (w / 2.0, h), (0.0, h),
                (0.0, 0.0),
            ].into();
            let (cx, cy, size) = (lake.0 * w, lake.1 * h, lake.2 * w.min(h));
            let hole: LineString<f64> = vec![
                (cx, cy), (cx + size, cy), (cx + size / 3.0, cy + size), (cx, cy),
            ].into();
            let area = Area::new(MultiPolygon(vec![Polygon::new(outer, vec![hole])]))
                .unwrap_or_else(|e| panic!("{e}"));
            let method = [Method::Boxes, Method::Baseline, Method::Best][method];
            let p = plan_area(&area, r, Some([w, 0.0]), uavs, method).unwrap_or_else(|e| panic!("{e}"));
            let c = p.certificate(&area);
            proptest::prop_assert!(c.verdict.valid, "{:?}", c.verdict.violations);
            proptest::prop_assert_eq!(c.paths.len(), uavs as usize);
        }
    }
}
