//! Coverage of a real area: a polygon (or several) in local metres whose holes are no-fly zones
//! (lakes, buildings, restricted airspace), with the depot anywhere outside the holes.
//!
//! - [`Area`]: the checked polygons and their holes.
//! - [`points`]: hexagonal observation points laid over the area, moved or split at its edges so
//!   that every point of the area is within the sensor radius of one and none is inside a hole.
//! - [`route`]: legs between two positions that go around the holes (a visibility graph).
//! - [`plan`]: closed paths for M UAVs from the depot (`boxes`, `baseline`, `best`).
//!
//! The plans are checked by [`crate::certify_area`], which shares no code with these modules.

pub mod plan;
pub mod points;
pub mod route;

use geo::{
    Area as _, BoundingRect, ContainsProperly, Intersects, MultiPolygon, Point, Polygon, Rect,
    Validation,
};

/// Why a set of polygons is not an area.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AreaError {
    /// No polygon, or polygons of no extent.
    #[error("the area is empty: it needs a polygon with a positive surface")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("the area has a coordinate that is not a finite number")]
    NotFinite,
    /// Self-intersecting rings, overlapping parts, holes outside their polygon, ...
    #[error("the area is not a valid polygon: {0}")]
    Invalid(String),
    /// A part lies in a hole of another part, so it could only be reached over a no-fly zone.
    #[error(
        "part {part} of the area lies inside a hole (a no-fly zone) of part {of}: it cannot be \
         reached without crossing the hole; plan it as an area of its own"
    )]
    IslandInHole {
        /// The island, 0-based.
        part: usize,
        /// The part whose hole holds it, 0-based.
        of: usize,
    },
}

/// An area to cover, metres in a local east-north frame: polygons with holes, checked valid.
#[derive(Debug, Clone, PartialEq)]
pub struct Area {
    parts: MultiPolygon<f64>,
    holes: Vec<Polygon<f64>>,
    bounds: Rect<f64>,
}

impl Area {
    /// Checks `parts` (valid polygons, none inside another's hole) and keeps their holes as the
    /// no-fly zones.
    pub fn new(parts: MultiPolygon<f64>) -> Result<Area, AreaError> {
        let finite = parts.0.iter().all(|p| {
            std::iter::once(p.exterior())
                .chain(p.interiors())
                .flat_map(|ring| ring.coords())
                .all(|c| c.x.is_finite() && c.y.is_finite())
        });
        if !finite {
            return Err(AreaError::NotFinite);
        }
        if parts.0.is_empty() {
            return Err(AreaError::Empty);
        }
        if let Err(e) = parts.check_validation() {
            return Err(AreaError::Invalid(e.to_string()));
        }
        if parts.unsigned_area() <= 0.0 {
            return Err(AreaError::Empty);
        }
        for (k, part) in parts.0.iter().enumerate() {
            for (o, other) in parts.0.iter().enumerate() {
                let inside = other
                    .interiors()
                    .iter()
                    .any(|ring| Polygon::new(ring.clone(), vec![]).intersects(part));
                if o != k && inside {
                    return Err(AreaError::IslandInHole { part: k, of: o });
                }
            }
        }
        let holes = parts
            .0
            .iter()
            .flat_map(|p| p.interiors().iter().cloned())
            .map(|ring| Polygon::new(ring, vec![]))
            .collect();
        let bounds = parts.bounding_rect().ok_or(AreaError::Empty)?;
        Ok(Area {
            parts,
            holes,
            bounds,
        })
    }

    /// The polygons, holes included.
    pub fn parts(&self) -> &MultiPolygon<f64> {
        &self.parts
    }

    /// The no-fly zones: every hole of every part, as a polygon.
    pub fn holes(&self) -> &[Polygon<f64>] {
        &self.holes
    }

    /// The bounding rectangle, metres.
    pub fn bounds(&self) -> Rect<f64> {
        self.bounds
    }

    /// Surface to cover (holes left out), square metres.
    pub fn surface_m2(&self) -> f64 {
        self.parts.unsigned_area()
    }

    /// Whether `p` is in the area, its edges and the holes' edges included.
    pub fn covers(&self, p: [f64; 2]) -> bool {
        self.parts.intersects(&Point::new(p[0], p[1]))
    }

    /// Whether `p` is strictly inside a hole (on its edge is allowed).
    pub fn in_hole(&self, p: [f64; 2]) -> bool {
        let p = Point::new(p[0], p[1]);
        self.holes.iter().any(|h| h.contains_properly(&p))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use geo::{LineString, polygon};

    /// A 1000 x 600 m field with a 300 x 200 m lake in the middle.
    pub(crate) fn field_with_lake() -> Area {
        let outer: LineString<f64> = vec![
            (0.0, 0.0),
            (1000.0, 0.0),
            (1000.0, 600.0),
            (0.0, 600.0),
            (0.0, 0.0),
        ]
        .into();
        let lake: LineString<f64> = vec![
            (350.0, 200.0),
            (650.0, 200.0),
            (650.0, 400.0),
            (350.0, 400.0),
            (350.0, 200.0),
        ]
        .into();
        Area::new(MultiPolygon(vec![Polygon::new(outer, vec![lake])]))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn holes_are_no_fly_zones_and_bad_polygons_are_refused() {
        let a = field_with_lake();
        assert_eq!(a.holes().len(), 1);
        assert!(a.in_hole([500.0, 300.0]));
        assert!(!a.in_hole([350.0, 300.0]), "the shore is not inside");
        assert!(a.covers([350.0, 300.0]) && !a.covers([500.0, 300.0]));
        assert!((a.surface_m2() - (600_000.0 - 60_000.0)).abs() < 1e-6);
        // A bow tie crosses itself.
        let bow =
            polygon![(x: 0.0, y: 0.0), (x: 10.0, y: 10.0), (x: 10.0, y: 0.0), (x: 0.0, y: 10.0)];
        assert!(matches!(
            Area::new(MultiPolygon(vec![bow])),
            Err(AreaError::Invalid(_))
        ));
        assert_eq!(Area::new(MultiPolygon(vec![])), Err(AreaError::Empty));
        let nan = polygon![(x: 0.0, y: 0.0), (x: f64::NAN, y: 10.0), (x: 10.0, y: 0.0)];
        assert_eq!(
            Area::new(MultiPolygon(vec![nan])),
            Err(AreaError::NotFinite)
        );
        // An island in the lake.
        let island = polygon![(x: 450.0, y: 250.0), (x: 550.0, y: 250.0), (x: 550.0, y: 350.0), (x: 450.0, y: 350.0)];
        let mut parts = a.parts().clone();
        parts.0.push(island);
        assert_eq!(
            Area::new(parts),
            Err(AreaError::IslandInHole { part: 1, of: 0 })
        );
    }
}
