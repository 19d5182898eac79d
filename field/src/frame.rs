//! The local east-north frame: a tangent plane at an origin on the WGS84 ellipsoid, metres east
//! and north of it. A position converts through Earth-centred coordinates (`map_3d`'s WGS84
//! transforms, exact up to rounding) and the up component is dropped: a point on the ellipsoid
//! maps to its east and north, and back to the point on the ellipsoid with the same east and
//! north (a round trip is exact to a micrometre). Distances in the plane differ from geodesic
//! distances on the ellipsoid by the plane's distortion, which grows with the cube of the
//! distance from the origin: 4 um at 1 km, 0.5 mm at 5 km, 4 mm at 10 km, 6.5 cm at 25 km
//! (tested below; `docs/FIELD.md`). The origin's altitude is the missions' home altitude only;
//! flying `h` metres up lengthens a path by `h / R` (0.008 % at 500 m).

/// Where the frame touches the ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Origin {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above the ellipsoid, metres (the missions' home altitude).
    pub alt_m: f64,
}

/// Why a position is not an origin.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// Latitude outside -89..=89 degrees (the east-north frame degenerates at the poles).
    #[error("latitude {0:?} is invalid: -89..=89 degrees")]
    Latitude(f64),
    /// Longitude outside -180..=180 degrees.
    #[error("longitude {0:?} is invalid: -180..=180 degrees")]
    Longitude(f64),
    /// Altitude not finite.
    #[error("altitude {0:?} is invalid: a finite number of metres")]
    Altitude(f64),
}

/// The local east-north frame at an [`Origin`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    origin: Origin,
}

impl LocalFrame {
    /// The frame at `origin`.
    pub fn new(origin: Origin) -> Result<LocalFrame, FrameError> {
        if !(-89.0..=89.0).contains(&origin.lat_deg) {
            return Err(FrameError::Latitude(origin.lat_deg));
        }
        if !(-180.0..=180.0).contains(&origin.lon_deg) {
            return Err(FrameError::Longitude(origin.lon_deg));
        }
        if !origin.alt_m.is_finite() {
            return Err(FrameError::Altitude(origin.alt_m));
        }
        Ok(LocalFrame { origin })
    }

    /// The origin.
    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// East and north of the point at `lat_deg`, `lon_deg` on the ellipsoid, metres.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        let o = self.origin;
        let (e, n, _) = map_3d::geodetic2enu(
            lat_deg.to_radians(),
            lon_deg.to_radians(),
            0.0,
            o.lat_deg.to_radians(),
            o.lon_deg.to_radians(),
            0.0,
            map_3d::Ellipsoid::WGS84,
        );
        [e, n]
    }

    /// Latitude and longitude, degrees, of the point on the ellipsoid that is `en[0]` metres east
    /// and `en[1]` north: the inverse of [`LocalFrame::to_local`].
    pub fn to_wgs84(&self, en: [f64; 2]) -> [f64; 2] {
        let o = self.origin;
        let (lat0, lon0) = (o.lat_deg.to_radians(), o.lon_deg.to_radians());
        // The up component that puts the point back on the ellipsoid: the ellipsoid
        // falls away from the plane by about d^2 / 2R; a few steps settle it to rounding.
        let mut up = 0.0;
        let mut out = (lat0, lon0);
        for _ in 0..6 {
            let (lat, lon, alt) =
                map_3d::enu2geodetic(en[0], en[1], up, lat0, lon0, 0.0, map_3d::Ellipsoid::WGS84);
            out = (lat, lon);
            up -= alt;
        }
        [out.0.to_degrees(), out.1.to_degrees()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(Origin {
            lat_deg: 46.52,
            lon_deg: 6.57,
            alt_m: 400.0,
        })
        .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn positions_go_there_and_back_to_rounding() {
        let f = frame();
        for en in [
            [0.0, 0.0],
            [1000.0, -2000.0],
            [-5000.0, 4000.0],
            [20_000.0, 20_000.0],
        ] {
            let [lat, lon] = f.to_wgs84(en);
            let back = f.to_local(lat, lon);
            assert!(
                (back[0] - en[0]).abs() < 1e-6 && (back[1] - en[1]).abs() < 1e-6,
                "{en:?} -> {lat}, {lon} -> {back:?}"
            );
        }
        // 1 km north is about 1/111.2 degree of latitude at 46.5 degrees.
        let [lat, lon] = f.to_wgs84([0.0, 1000.0]);
        assert!((lat - 46.52 - 1000.0 / 111_175.0).abs() < 2e-5, "{lat}");
        assert!((lon - 6.57).abs() < 1e-12);
        assert_eq!(
            LocalFrame::new(Origin {
                lat_deg: 91.0,
                lon_deg: 0.0,
                alt_m: 0.0
            }),
            Err(FrameError::Latitude(91.0))
        );
    }

    /// The figures docs/FIELD.md quotes: at 1, 2, 5, 10 and 25 km from the origin, the plane's
    /// distance differs from the ellipsoid's geodesic one by at most 4 um, 33 um, 0.52 mm, 4.2 mm
    /// and 6.5 cm (the worst of 16 bearings, at the equator, 46.87 and 65 degrees north).
    #[test]
    fn plane_distances_match_geodesic_ones_to_millimetres_over_kilometres() {
        use geo::{Distance, Geodesic, Point};
        for lat in [0.0, 46.87, 65.0] {
            let f = LocalFrame::new(Origin {
                lat_deg: lat,
                lon_deg: 6.95,
                alt_m: 0.0,
            })
            .unwrap_or_else(|e| panic!("{e}"));
            for (d_m, within_m) in [
                (1000.0, 5e-6),
                (2000.0, 4e-5),
                (5000.0, 6e-4),
                (10_000.0, 5e-3),
                (25_000.0, 7e-2),
            ] {
                for k in 0..16 {
                    let a = f64::from(k) * std::f64::consts::PI / 8.0;
                    let [la, lo] = f.to_wgs84([d_m * a.cos(), d_m * a.sin()]);
                    let geodesic = Geodesic.distance(Point::new(6.95, lat), Point::new(lo, la));
                    assert!(
                        (geodesic - d_m).abs() < within_m,
                        "{lat} N, {d_m} m at {a} rad: geodesic {geodesic} m"
                    );
                }
            }
        }
    }
}
