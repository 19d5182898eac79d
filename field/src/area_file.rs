//! Areas from GeoJSON (RFC 7946): a Polygon or MultiPolygon geometry, a Feature holding one, or a
//! FeatureCollection of them (their polygons together), in WGS84 longitude and latitude, or, for
//! areas drawn in metres, the same structure with east and north in metres. A polygon's first
//! ring is its outline, the others its holes: the no-fly zones.

use geo::{Coord, LineString, MultiPolygon, Polygon};
use geojson::{GeoJson, GeometryValue};

use crate::frame::{LocalFrame, Origin};

/// How an area file's coordinates are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coordinates {
    /// `[longitude, latitude]` in degrees (GeoJSON's own).
    Wgs84,
    /// `[east, north]` in metres of a local frame.
    LocalMetres,
}

/// Why an area file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AreaFileError {
    /// Not GeoJSON.
    #[error("not GeoJSON: {0}")]
    Parse(String),
    /// A geometry that is not an area.
    #[error(
        "{what} holds a {kind}: an area is a Polygon or MultiPolygon (in a Feature or \
         FeatureCollection)"
    )]
    NotAnArea {
        /// Where it is (`the file`, `feature 3`).
        what: String,
        /// Its GeoJSON type.
        kind: &'static str,
    },
    /// A feature without a geometry.
    #[error("feature {0} has no geometry")]
    NoGeometry(usize),
    /// No polygon at all.
    #[error("the file holds no polygon")]
    Empty,
    /// A ring with fewer than 4 positions (3 corners and the closing repeat).
    #[error(
        "polygon {polygon}, ring {ring}: {positions} positions; a ring needs at least 4 (the first repeated last)"
    )]
    ShortRing {
        /// The polygon, 0-based.
        polygon: usize,
        /// The ring, 0-based (0 is the outline).
        ring: usize,
        /// Positions it has.
        positions: usize,
    },
    /// A position out of range or not finite.
    #[error("polygon {polygon}: position {position:?} is invalid: {allowed}")]
    BadPosition {
        /// The polygon, 0-based.
        polygon: usize,
        /// The position as given.
        position: Vec<f64>,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// The polygons of a GeoJSON text, coordinates as given (degrees or metres).
pub fn read_polygons(
    text: &str,
    coordinates: Coordinates,
) -> Result<MultiPolygon<f64>, AreaFileError> {
    let json: GeoJson = text
        .parse()
        .map_err(|e: geojson::Error| AreaFileError::Parse(e.to_string()))?;
    let mut raw: Vec<RawPolygon> = Vec::new();
    let mut take = |value: &GeometryValue, what: String| -> Result<(), AreaFileError> {
        let polygons = raw_polygons(value).ok_or_else(|| AreaFileError::NotAnArea {
            what,
            kind: value.type_name(),
        })?;
        raw.extend(polygons);
        Ok(())
    };
    match &json {
        GeoJson::Geometry(g) => take(&g.value, "the file".into())?,
        GeoJson::Feature(f) => {
            let g = f.geometry.as_ref().ok_or(AreaFileError::NoGeometry(0))?;
            take(&g.value, "the feature".into())?;
        }
        GeoJson::FeatureCollection(fc) => {
            for (k, f) in fc.features.iter().enumerate() {
                let g = f.geometry.as_ref().ok_or(AreaFileError::NoGeometry(k))?;
                take(&g.value, format!("feature {k}"))?;
            }
        }
    }
    if raw.is_empty() {
        return Err(AreaFileError::Empty);
    }
    checked_polygons(&raw, coordinates)
}

/// The polygons of one GeoJSON geometry (a Polygon or a MultiPolygon), each ring and position
/// checked as [`read_polygons`] checks them (polygons numbered from 0 within it); `None` for a
/// geometry of another type. The geojson crate's own conversion panics on a position of one
/// number (found by fuzzing the zones of `arson prior-map`).
pub fn geometry_polygons(
    value: &GeometryValue,
    coordinates: Coordinates,
) -> Option<Result<MultiPolygon<f64>, AreaFileError>> {
    raw_polygons(value).map(|raw| checked_polygons(&raw, coordinates))
}

/// A polygon's rings of positions, each position as the numbers given.
type RawPolygon = Vec<Vec<Vec<f64>>>;

/// The polygons of a Polygon or MultiPolygon geometry, unchecked; `None` for another type.
fn raw_polygons(value: &GeometryValue) -> Option<Vec<RawPolygon>> {
    let rings = |p: &Vec<Vec<geojson::Position>>| -> RawPolygon {
        p.iter()
            .map(|ring| ring.iter().map(|pos| pos.as_slice().to_vec()).collect())
            .collect()
    };
    match value {
        GeometryValue::Polygon { coordinates } => Some(vec![rings(coordinates)]),
        GeometryValue::MultiPolygon { coordinates } => {
            Some(coordinates.iter().map(rings).collect())
        }
        _ => None,
    }
}

/// Polygons from their rings of positions as given, each ring at least 4 positions of two (or
/// three) numbers within `coordinates`' range.
fn checked_polygons(
    raw: &[RawPolygon],
    coordinates: Coordinates,
) -> Result<MultiPolygon<f64>, AreaFileError> {
    let mut polygons = Vec::with_capacity(raw.len());
    for (k, rings) in raw.iter().enumerate() {
        let mut lines = Vec::with_capacity(rings.len());
        for (r, ring) in rings.iter().enumerate() {
            if ring.len() < 4 {
                return Err(AreaFileError::ShortRing {
                    polygon: k,
                    ring: r,
                    positions: ring.len(),
                });
            }
            let mut coords = Vec::with_capacity(ring.len());
            for pos in ring {
                let bad = |allowed| AreaFileError::BadPosition {
                    polygon: k,
                    position: pos.clone(),
                    allowed,
                };
                let (x, y) = match pos.as_slice() {
                    [x, y] | [x, y, _] => (*x, *y),
                    _ => return Err(bad("two numbers (a third, altitude, is ignored)")),
                };
                let ok = match coordinates {
                    Coordinates::Wgs84 => {
                        (-180.0..=180.0).contains(&x) && (-89.0..=89.0).contains(&y)
                    }
                    Coordinates::LocalMetres => x.is_finite() && y.is_finite(),
                };
                if !ok {
                    return Err(bad(match coordinates {
                        Coordinates::Wgs84 => {
                            "[longitude -180..=180, latitude -89..=89] in degrees (GeoJSON puts \
                             the longitude first)"
                        }
                        Coordinates::LocalMetres => "finite [east, north] in metres",
                    }));
                }
                coords.push(Coord { x, y });
            }
            lines.push(LineString::new(coords));
        }
        let exterior = lines.remove(0);
        polygons.push(Polygon::new(exterior, lines));
    }
    Ok(MultiPolygon(polygons))
}

/// The centre of the polygons' bounding box at altitude 0: the default origin of the local frame
/// (the middle keeps the plane's distortion smallest).
pub fn centre_origin(polygons_deg: &MultiPolygon<f64>) -> Option<Origin> {
    use geo::BoundingRect as _;
    let b = polygons_deg.bounding_rect()?;
    Some(Origin {
        lat_deg: (b.min().y + b.max().y) / 2.0,
        lon_deg: (b.min().x + b.max().x) / 2.0,
        alt_m: 0.0,
    })
}

/// Longest edge, degrees, left between corners before conversion (about 50 m).
pub const DENSIFY_DEG: f64 = 4.5e-4;

/// The polygons (longitude, latitude in degrees) in metres of `frame`. A GeoJSON edge is straight
/// in longitude and latitude (RFC 7946), which is slightly curved in metres (about 7 cm off the
/// chord in the middle of a 1 km edge at 47 degrees), so edges are first cut into pieces of at
/// most [`DENSIFY_DEG`]: the metres' polygon then follows the file's to well under a millimetre.
pub fn to_local(polygons_deg: &MultiPolygon<f64>, frame: &LocalFrame) -> MultiPolygon<f64> {
    use geo::{Densify as _, Euclidean, MapCoords as _};
    Euclidean
        .densify(polygons_deg, DENSIFY_DEG)
        .map_coords(|c| {
            let [e, n] = frame.to_local(c.y, c.x);
            Coord { x: e, y: n }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAKE: &str = r#"{"type": "FeatureCollection", "features": [{"type": "Feature",
        "properties": {"name": "field"}, "geometry": {"type": "Polygon", "coordinates": [
        [[6.56, 46.51], [6.58, 46.51], [6.58, 46.53], [6.56, 46.53], [6.56, 46.51]],
        [[6.565, 46.515], [6.57, 46.515], [6.57, 46.52], [6.565, 46.515]]]}}]}"#;

    #[test]
    fn a_feature_collection_gives_its_polygons_and_holes() {
        let p = read_polygons(LAKE, Coordinates::Wgs84).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.0.len(), 1);
        assert_eq!(p.0[0].interiors().len(), 1);
        let o = centre_origin(&p).unwrap_or_else(|| panic!("origin"));
        assert!((o.lat_deg - 46.52).abs() < 1e-12 && (o.lon_deg - 6.57).abs() < 1e-12);
        let frame = LocalFrame::new(o).unwrap_or_else(|e| panic!("{e}"));
        let m = to_local(&p, &frame);
        // 0.02 degrees of longitude at 46.52 N: about 1533 m; of latitude: about 2224 m.
        let b = geo::BoundingRect::bounding_rect(&m).unwrap_or_else(|| panic!("bounds"));
        assert!((b.width() - 1533.0).abs() < 3.0, "{}", b.width());
        assert!((b.height() - 2224.0).abs() < 3.0, "{}", b.height());
    }

    #[test]
    fn what_is_not_an_area_is_refused_by_name() {
        let line = r#"{"type": "LineString", "coordinates": [[0, 0], [1, 1]]}"#;
        assert_eq!(
            read_polygons(line, Coordinates::Wgs84),
            Err(AreaFileError::NotAnArea {
                what: "the file".into(),
                kind: "LineString"
            })
        );
        let swapped = r#"{"type": "Polygon", "coordinates": [[[46.5, 100.0], [46.6, 100.0], [46.6, 100.1], [46.5, 100.0]]]}"#;
        assert!(matches!(
            read_polygons(swapped, Coordinates::Wgs84),
            Err(AreaFileError::BadPosition { .. })
        ));
        // The same numbers are fine as metres.
        assert!(read_polygons(swapped, Coordinates::LocalMetres).is_ok());
        let short = r#"{"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [0, 0]]]}"#;
        assert!(matches!(
            read_polygons(short, Coordinates::LocalMetres),
            Err(AreaFileError::ShortRing { positions: 3, .. })
        ));
        assert!(matches!(
            read_polygons("{", Coordinates::Wgs84),
            Err(AreaFileError::Parse(_))
        ));
    }
}
