//! Observation points over an [`Area`]: the hexagonal lattice of thesis section 3-2 laid from the
//! area's lower-left corner, each point standing for its hexagon (the points closer to it than to
//! any other: a regular hexagon of circumradius `r`, every point of which is within `r` of the
//! centre; the hexagons tile the plane).
//!
//! A hexagon that misses the area (or meets it only along an edge) gets no point. A hexagon whose
//! centre is in the area (its edges and the holes' shores included) keeps its centre. A hexagon
//! that meets the area but whose centre is outside it or in a hole has its point moved to the
//! point of `hexagon ∩ area` nearest the centre, if every point of that piece is still within
//! `r` of it; otherwise the hexagon is split into its six equilateral triangles of side `r`, and
//! each triangle that meets the area gets a point in `triangle ∩ area` (a triangle of side `r`
//! is within `r` of any of its points). So every point of the area is within `r` of a point, and
//! no point is inside a hole.

use geo::{
    Area as _, BooleanOps, BoundingRect, Closest, ClosestPoint, Coord, CoordsIter, Distance,
    Euclidean, InteriorPoint, Intersects, LineString, MultiPolygon, Point, Polygon,
};

use super::Area;

/// An observation point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ObservationPoint {
    /// Where it is, metres.
    pub pos_m: [f64; 2],
    /// Its lattice hexagon `[i, j]` (column, row; may be -1 at the left and bottom edges).
    pub cell: [i64; 2],
    /// Whether it was moved off the hexagon's centre (or the hexagon split).
    pub moved: bool,
}

/// The lattice centre of hexagon `[i, j]` for radius `r_m` from `corner`.
pub fn centre_m(corner: [f64; 2], r_m: f64, [i, j]: [i64; 2]) -> [f64; 2] {
    let shift = if j.rem_euclid(2) == 0 { 0.5 } else { 0.0 };
    [
        corner[0] + 3f64.sqrt() * r_m * (i as f64 + shift),
        corner[1] + r_m * (1.5 * j as f64 + 0.5),
    ]
}

/// The six corners of the hexagon around `c` (pointy top: corners at 30, 90, ... degrees).
fn corners(c: [f64; 2], r_m: f64) -> [[f64; 2]; 6] {
    std::array::from_fn(|k| {
        let a = (30.0 + 60.0 * k as f64).to_radians();
        [c[0] + r_m * a.cos(), c[1] + r_m * a.sin()]
    })
}

fn polygon(points: &[[f64; 2]]) -> Polygon<f64> {
    let ring: Vec<Coord<f64>> = points
        .iter()
        .chain(points.first())
        .map(|p| Coord { x: p[0], y: p[1] })
        .collect();
    Polygon::new(LineString::new(ring), vec![])
}

/// The observation points of `area` for sensor radius `r_m`, row by row from the bottom, left to
/// right.
pub fn observation_points(area: &Area, r_m: f64) -> Vec<ObservationPoint> {
    let b = area.bounds();
    let corner = [b.min().x, b.min().y];
    let (w, h) = (b.width(), b.height());
    let cols = (w / (3f64.sqrt() * r_m)).ceil() as i64 + 1;
    let rows = (h / (1.5 * r_m)).ceil() as i64 + 1;
    let rings: Vec<LineString<f64>> = area
        .parts()
        .0
        .iter()
        .flat_map(|p| std::iter::once(p.exterior().clone()).chain(p.interiors().iter().cloned()))
        .collect();
    let ring_boxes: Vec<_> = rings.iter().filter_map(|r| r.bounding_rect()).collect();
    let mut out = Vec::new();
    for j in -1..=rows {
        for i in -1..=cols {
            let c = centre_m(corner, r_m, [i, j]);
            let hex = corners(c, r_m);
            let (points, moved) = hexagon_points(area, c, &hex, r_m, &rings, &ring_boxes);
            out.extend(points.into_iter().map(|p| ObservationPoint {
                pos_m: p,
                cell: [i, j],
                moved,
            }));
        }
    }
    out
}

/// The points standing for the hexagon `hex` around `c`, and whether they are moved off `c`.
fn hexagon_points(
    area: &Area,
    c: [f64; 2],
    hex: &[[f64; 2]; 6],
    r_m: f64,
    rings: &[LineString<f64>],
    ring_boxes: &[geo::Rect<f64>],
) -> (Vec<[f64; 2]>, bool) {
    let tiny = 1e-9 * r_m * r_m;
    let centre_ok = area.covers(c) && !area.in_hole(c);
    // Far from every ring: the hexagon is wholly inside or wholly outside.
    let near_edge = rings.iter().zip(ring_boxes).any(|(ring, bx)| {
        let out_of_box = c[0] < bx.min().x - r_m
            || c[0] > bx.max().x + r_m
            || c[1] < bx.min().y - r_m
            || c[1] > bx.max().y + r_m;
        !out_of_box && Euclidean.distance(&Point::new(c[0], c[1]), ring) < r_m
    });
    if !near_edge {
        return (if centre_ok { vec![c] } else { Vec::new() }, false);
    }
    let piece = polygon(hex).intersection(area.parts());
    if piece.unsigned_area() <= tiny {
        return (Vec::new(), false);
    }
    if centre_ok {
        return (vec![c], false);
    }
    if let Some(p) = representative(area, &piece, c, r_m) {
        return (vec![p], true);
    }
    // Any point of a triangle of side r is within r of all of it.
    let split = (0..6)
        .filter_map(|k| {
            let piece = polygon(&[c, hex[k], hex[(k + 1) % 6]]).intersection(area.parts());
            (piece.unsigned_area() > tiny)
                .then(|| nearest_in(area, &piece, c))
                .flatten()
        })
        .collect();
    (split, true)
}

/// The point of `piece` nearest `c` (see [`nearest_in`]), if all of `piece` is within `r_m` of it.
fn representative(
    area: &Area,
    piece: &MultiPolygon<f64>,
    c: [f64; 2],
    r_m: f64,
) -> Option<[f64; 2]> {
    let p = nearest_in(area, piece, c)?;
    // The farthest point of a polygon from any point is one of its corners.
    let reach = piece
        .coords_iter()
        .map(|q| (q.x - p[0]).hypot(q.y - p[1]))
        .fold(0.0, f64::max);
    (reach <= r_m * (1.0 - 1e-9)).then_some(p)
}

/// The point of `piece` nearest `c`, nudged towards the piece's interior point until rounding
/// leaves it in the area and out of every hole (a nearest point lies on an edge).
fn nearest_in(area: &Area, piece: &MultiPolygon<f64>, c: [f64; 2]) -> Option<[f64; 2]> {
    let at = Point::new(c[0], c[1]);
    let inner = piece.interior_point()?;
    let p = match piece.closest_point(&at) {
        Closest::Intersection(p) | Closest::SinglePoint(p) => p,
        Closest::Indeterminate => inner,
    };
    [0.0, 1e-9, 1e-7, 1e-5, 1e-3, 1.0]
        .into_iter()
        .find_map(|t| {
            let q = [
                p.x() + t * (inner.x() - p.x()),
                p.y() + t * (inner.y() - p.y()),
            ];
            let qp = Point::new(q[0], q[1]);
            (piece.intersects(&qp) && area.covers(q) && !area.in_hole(q)).then_some(q)
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::area::tests::field_with_lake;

    #[test]
    fn points_cover_the_area_and_none_is_in_the_lake() {
        let area = field_with_lake();
        let r = 40.0;
        let pts = observation_points(&area, r);
        assert!(pts.iter().all(|p| !area.in_hole(p.pos_m)));
        assert!(pts.iter().all(|p| area.covers(p.pos_m)));
        assert!(
            pts.iter().any(|p| p.moved),
            "the shore and the edges move points"
        );
        // Every sample of the area within r of a point.
        for sy in 0..=120 {
            for sx in 0..=200 {
                let s = [
                    1000.0 * f64::from(sx) / 200.0,
                    600.0 * f64::from(sy) / 120.0,
                ];
                if area.in_hole(s) {
                    continue;
                }
                let d = pts
                    .iter()
                    .map(|p| (p.pos_m[0] - s[0]).hypot(p.pos_m[1] - s[1]))
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= r * (1.0 + 1e-9), "{s:?} is {d} m from every point");
            }
        }
        // About one point per hexagon of the surface: 540 000 m2 / (3 sqrt(3) / 2 r^2).
        let hexes = area.surface_m2() / (1.5 * 3f64.sqrt() * r * r);
        let n = pts.len() as f64;
        assert!(
            n > hexes && n < 1.4 * hexes,
            "{n} points for {hexes} hexagons"
        );
    }
}
