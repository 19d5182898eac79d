//! A prior map from zones drawn on a map (issue 19): a GeoJSON FeatureCollection whose features
//! are Polygons or MultiPolygons with a number property `prior` (a probability in `[0, 1)`: 0 for
//! a lake, higher for dry grass), mapped onto the search grid. Each cell takes the prior of the
//! first zone (in file order) that holds its centre, and `outside` where none does. The grid's
//! cell `(1, 1)` has its south-west corner at the frame's origin, `x` east and `y` north, as
//! `arson run`'s grid of `d_cell`-metre cells.

use geo::{Contains, Coord, MultiPolygon, Point, Validation};
use geojson::GeoJson;

use crate::area_file::{Coordinates, geometry_polygons, to_local};
use crate::frame::LocalFrame;

/// Why the zones were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ZonesError {
    /// Not GeoJSON.
    #[error("not GeoJSON: {0}")]
    Parse(String),
    /// Not a FeatureCollection.
    #[error("zones are a FeatureCollection of Polygon or MultiPolygon features with a `prior`")]
    NotACollection,
    /// A feature that is not a zone.
    #[error("feature {feature}: {what}")]
    Feature {
        /// The feature, 0-based.
        feature: usize,
        /// What is wrong with it.
        what: String,
    },
    /// WGS84 zones without a frame to put them on the grid.
    #[error("zones in WGS84 need --origin LAT,LON (where the grid's south-west corner is)")]
    NoFrame,
}

/// The grid the zones are mapped onto.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Cells along x (east), `A`.
    pub a: u32,
    /// Cells along y (north), `B`.
    pub b: u32,
    /// Cell width, metres.
    pub cell_m: f64,
}

/// The per-cell prior, in linear index order (`i = (b - 1) A + (a - 1)`), of the zones in
/// `text` over `grid`, `outside` where no zone holds a cell's centre.
pub fn zones_prior(
    text: &str,
    coordinates: Coordinates,
    frame: Option<&LocalFrame>,
    grid: Grid,
    outside: f64,
) -> Result<Vec<f64>, ZonesError> {
    let json: GeoJson = text
        .parse()
        .map_err(|e: geojson::Error| ZonesError::Parse(e.to_string()))?;
    let GeoJson::FeatureCollection(fc) = json else {
        return Err(ZonesError::NotACollection);
    };
    let mut zones: Vec<(MultiPolygon<f64>, f64)> = Vec::with_capacity(fc.features.len());
    for (k, f) in fc.features.iter().enumerate() {
        let bad = |what: String| ZonesError::Feature { feature: k, what };
        let given = f.property("prior");
        let prior = given
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| bad("no number property `prior`".into()))?;
        if !(0.0..1.0).contains(&prior) {
            // The number in JSON's shortest form (`1e+308`, not 309 digits).
            let shown = given.map(ToString::to_string).unwrap_or_default();
            return Err(bad(format!(
                "prior {shown} is invalid: a probability, 0 <= p < 1"
            )));
        }
        let value = f
            .geometry
            .as_ref()
            .map(|g| &g.value)
            .ok_or_else(|| bad("no geometry".into()))?;
        let shape: MultiPolygon<f64> = match geometry_polygons(value, coordinates) {
            Some(Ok(shape)) => shape,
            Some(Err(e)) => return Err(bad(e.to_string())),
            None => {
                return Err(bad(format!(
                    "a {}: a zone is a Polygon or MultiPolygon",
                    value.type_name()
                )));
            }
        };
        // As `arson coverage` checks an area: a ring that crosses itself (a bow tie) has no
        // inside to speak of, and which cells it holds would be an accident of the algorithm.
        if let Err(e) = shape.check_validation() {
            return Err(bad(format!("not a valid polygon: {e}")));
        }
        let shape = match coordinates {
            Coordinates::LocalMetres => shape,
            Coordinates::Wgs84 => to_local(&shape, frame.ok_or(ZonesError::NoFrame)?),
        };
        zones.push((shape, prior));
    }
    let mut map = Vec::with_capacity(grid.a as usize * grid.b as usize);
    for y in 0..grid.b {
        for x in 0..grid.a {
            let centre = Point::from(Coord {
                x: (f64::from(x) + 0.5) * grid.cell_m,
                y: (f64::from(y) + 0.5) * grid.cell_m,
            });
            let p = zones
                .iter()
                .find(|(shape, _)| shape.contains(&centre))
                .map_or(outside, |(_, p)| *p);
            map.push(p);
        }
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_take_the_first_zone_holding_their_centre() {
        // A 4 x 2 grid of 10 m cells: a lake over the two western cells of row 1, dry grass over
        // the eastern half, the rest at the outside prior.
        let zones = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"prior": 0},
             "geometry": {"type": "Polygon", "coordinates": [[[0,0],[20,0],[20,10],[0,10],[0,0]]]}},
            {"type": "Feature", "properties": {"prior": 0.3},
             "geometry": {"type": "Polygon", "coordinates": [[[15,0],[40,0],[40,20],[15,20],[15,0]]]}}
        ]}"#;
        let grid = Grid {
            a: 4,
            b: 2,
            cell_m: 10.0,
        };
        let map = zones_prior(zones, Coordinates::LocalMetres, None, grid, 0.05)
            .unwrap_or_else(|e| panic!("{e}"));
        // Row 1: lake, lake (its centre 15,5 is in the lake, first), grass, grass; row 2: outside,
        // grass (centre 15,15 is on the grass edge: not inside), grass, grass.
        assert_eq!(map, [0.0, 0.0, 0.3, 0.3, 0.05, 0.05, 0.3, 0.3]);
        let no_prior = r#"{"type": "FeatureCollection", "features": [{"type": "Feature",
            "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1],[0,0]]]}}]}"#;
        assert!(matches!(
            zones_prior(no_prior, Coordinates::LocalMetres, None, grid, 0.05),
            Err(ZonesError::Feature { feature: 0, .. })
        ));
        assert_eq!(
            zones_prior(zones, Coordinates::Wgs84, None, grid, 0.05),
            Err(ZonesError::NoFrame)
        );
    }

    /// Issue 32: `prior-map --zones` took a self-intersecting zone (a bow tie) that `coverage`
    /// refuses as an area.
    #[test]
    fn a_zone_that_crosses_itself_is_refused_naming_the_feature() {
        let grid = Grid {
            a: 4,
            b: 2,
            cell_m: 10.0,
        };
        let bow = r#"{"type": "FeatureCollection", "features": [
            {"type": "Feature", "properties": {"prior": 0.2},
             "geometry": {"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1],[0,1],[0,0]]]}},
            {"type": "Feature", "properties": {"prior": 0.3},
             "geometry": {"type": "Polygon", "coordinates": [[[0,0],[40,20],[40,0],[0,20],[0,0]]]}}]}"#;
        let e = zones_prior(bow, Coordinates::LocalMetres, None, grid, 0.05);
        assert!(
            matches!(&e, Err(ZonesError::Feature { feature: 1, what }) if what.contains("not a valid polygon")),
            "{e:?}"
        );
    }
}
