//! Mission files from a plan in metres: per UAV a QGroundControl `.plan` (JSON, the format QGC
//! writes: `fileType` `Plan`, a `mission` of `SimpleItem`s, a `geoFence` whose exclusion polygons
//! are the holes, `rallyPoints`) and a `.waypoints` file (the QGC WPL 110 text format that
//! ground stations and pymavlink read); for the whole plan `plan.geojson` (area, holes,
//! observation points, depot, one LineString per UAV) and `plan.kml`.
//!
//! Each UAV's mission: take off at the depot to the altitude, set the speed (if given), fly every
//! waypoint of its path (observation points and the corners it bends at around holes) at that
//! altitude, and land at the depot. Altitudes are relative to home (MAVLink frame 3,
//! `MAV_FRAME_GLOBAL_RELATIVE_ALT`); home is the depot at the origin's altitude.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use geo::{Coord, LineString, MultiPolygon, Point, Polygon};
use serde_json::{Value, json};

use crate::frame::LocalFrame;

/// MAVLink commands used.
const NAV_WAYPOINT: u16 = 16;
const NAV_LAND: u16 = 21;
const NAV_TAKEOFF: u16 = 22;
const DO_CHANGE_SPEED: u16 = 178;
/// `MAV_FRAME_GLOBAL` (home) and `MAV_FRAME_GLOBAL_RELATIVE_ALT` (the rest).
const FRAME_GLOBAL: u8 = 0;
const FRAME_RELATIVE_ALT: u8 = 3;
/// `MAV_AUTOPILOT_PX4` and `MAV_TYPE_QUADROTOR` in the `.plan` header.
const FIRMWARE_PX4: u8 = 12;
const VEHICLE_QUADROTOR: u8 = 2;

/// A plan in metres of a local frame, ready to export.
#[derive(Debug, Clone)]
pub struct MissionPlan<'a> {
    /// The frame the metres are in.
    pub frame: &'a LocalFrame,
    /// The area, metres (holes are its polygons' inner rings).
    pub area_m: &'a MultiPolygon<f64>,
    /// The depot, metres: take-off and landing of every UAV.
    pub depot_m: [f64; 2],
    /// The observation points, metres.
    pub points_m: &'a [[f64; 2]],
    /// Per UAV, its waypoints in metres from the depot back to it.
    pub paths_m: &'a [Vec<[f64; 2]>],
    /// Flying altitude above home, metres.
    pub altitude_m: f64,
    /// Speed over ground, metres per second; `None` leaves the autopilot's own.
    pub speed_mps: Option<f64>,
}

/// One MAVLink mission item.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item {
    /// `MAV_CMD`.
    pub command: u16,
    /// `MAV_FRAME`.
    pub frame: u8,
    /// Parameters 1 to 7 (5, 6, 7: latitude, longitude, altitude).
    pub params: [f64; 7],
}

/// Why files were not written.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Creating or writing a file (the cause says why; it is not repeated here, so that a
    /// chain of causes names it once).
    #[error("writing {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// Writing KML.
    #[error("writing KML: {0}")]
    Kml(String),
}

impl MissionPlan<'_> {
    fn wgs84(&self, p: [f64; 2]) -> [f64; 2] {
        self.frame.to_wgs84(p)
    }

    /// UAV `uav`'s mission items after home: take-off, speed, waypoints, landing. Empty for a UAV
    /// that stays at the depot.
    pub fn items(&self, uav: usize) -> Vec<Item> {
        let path = &self.paths_m[uav];
        if path.len() < 2 {
            return Vec::new();
        }
        let [lat, lon] = self.wgs84(self.depot_m);
        let alt = self.altitude_m;
        let mut items = vec![Item {
            command: NAV_TAKEOFF,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, 0.0, lat, lon, alt],
        }];
        if let Some(v) = self.speed_mps {
            // Speed type 1: ground speed; throttle -1: unchanged.
            items.push(Item {
                command: DO_CHANGE_SPEED,
                frame: FRAME_RELATIVE_ALT,
                params: [1.0, v, -1.0, 0.0, 0.0, 0.0, 0.0],
            });
        }
        for &p in &path[1..] {
            let [lat, lon] = self.wgs84(p);
            items.push(Item {
                command: NAV_WAYPOINT,
                frame: FRAME_RELATIVE_ALT,
                params: [0.0, 0.0, 0.0, 0.0, lat, lon, alt],
            });
        }
        items.push(Item {
            command: NAV_LAND,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, 0.0, lat, lon, 0.0],
        });
        items
    }

    /// UAV `uav`'s mission as a QGroundControl `.plan`.
    pub fn qgc_plan(&self, uav: usize) -> Value {
        let [lat, lon] = self.wgs84(self.depot_m);
        let items: Vec<Value> = self
            .items(uav)
            .iter()
            .enumerate()
            .map(|(k, it)| {
                let positional = it.command != DO_CHANGE_SPEED;
                let mut v = json!({
                    "autoContinue": true,
                    "command": it.command,
                    "doJumpId": k + 1,
                    "frame": it.frame,
                    "params": it.params,
                    "type": "SimpleItem",
                });
                if positional {
                    v["AMSLAltAboveTerrain"] = Value::Null;
                    v["Altitude"] = it.params[6].into();
                    v["AltitudeMode"] = 1.into();
                }
                v
            })
            .collect();
        let speed = self.speed_mps.unwrap_or(15.0);
        let fences: Vec<Value> = self
            .holes_m()
            .iter()
            .map(|hole| {
                let ring: Vec<[f64; 2]> = open_ring(hole.exterior())
                    .iter()
                    .map(|&p| self.wgs84(p))
                    .collect();
                json!({"inclusion": false, "polygon": ring, "version": 1})
            })
            .collect();
        json!({
            "fileType": "Plan",
            "geoFence": {"circles": [], "polygons": fences, "version": 2},
            "groundStation": "QGroundControl",
            "mission": {
                "cruiseSpeed": speed,
                "firmwareType": FIRMWARE_PX4,
                "globalPlanAltitudeMode": 1,
                "hoverSpeed": speed,
                "items": items,
                "plannedHomePosition": [lat, lon, self.frame.origin().alt_m],
                "vehicleType": VEHICLE_QUADROTOR,
                "version": 2,
            },
            "rallyPoints": {"points": [], "version": 2},
            "version": 1,
        })
    }

    /// UAV `uav`'s mission as QGC WPL 110 text: home first (item 0, absolute altitude), then
    /// [`MissionPlan::items`], tab-separated.
    pub fn wpl(&self, uav: usize) -> String {
        let [lat, lon] = self.wgs84(self.depot_m);
        let home = Item {
            command: NAV_WAYPOINT,
            frame: FRAME_GLOBAL,
            params: [0.0, 0.0, 0.0, 0.0, lat, lon, self.frame.origin().alt_m],
        };
        let mut out = String::from("QGC WPL 110\n");
        for (k, it) in std::iter::once(home).chain(self.items(uav)).enumerate() {
            let p = it.params;
            out.push_str(&format!(
                "{k}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.9}\t{:.9}\t{:.3}\t1\n",
                u8::from(k == 0),
                it.frame,
                it.command,
                p[0],
                p[1],
                p[2],
                p[3],
                p[4],
                p[5],
                p[6]
            ));
        }
        out
    }

    fn holes_m(&self) -> Vec<Polygon<f64>> {
        self.area_m
            .0
            .iter()
            .flat_map(|p| p.interiors().iter().cloned())
            .map(|ring| Polygon::new(ring, vec![]))
            .collect()
    }

    fn to_lon_lat<G: geo::MapCoords<f64, f64, Output = G>>(&self, g: &G) -> G {
        g.map_coords(|c| {
            let [lat, lon] = self.wgs84([c.x, c.y]);
            Coord { x: lon, y: lat }
        })
    }

    fn path_lines(&self) -> Vec<LineString<f64>> {
        self.paths_m
            .iter()
            .map(|p| LineString::new(p.iter().map(|q| Coord { x: q[0], y: q[1] }).collect()))
            .map(|l| self.to_lon_lat(&l))
            .collect()
    }

    /// The whole plan as a GeoJSON FeatureCollection in WGS84: the area (`role` `area`), each hole
    /// (`no-fly`), the depot, each observation point (`observation-point`, `index`), and each
    /// flying UAV's path (`path`, `uav`, `length_m`, `waypoints`).
    pub fn geojson(&self) -> String {
        use geojson::{Feature, FeatureCollection, Geometry, GeometryValue, JsonObject};
        let feature = |value: GeometryValue, props: Value| {
            let properties: Option<JsonObject> = props.as_object().cloned();
            Feature {
                geometry: Some(Geometry::new(value)),
                properties,
                ..Feature::default()
            }
        };
        let mut features = vec![feature(
            GeometryValue::from(&self.to_lon_lat(self.area_m)),
            json!({"role": "area"}),
        )];
        for (k, hole) in self.holes_m().iter().enumerate() {
            features.push(feature(
                GeometryValue::from(&self.to_lon_lat(hole)),
                json!({"role": "no-fly", "index": k}),
            ));
        }
        let [lat, lon] = self.wgs84(self.depot_m);
        features.push(feature(
            GeometryValue::from(&Point::new(lon, lat)),
            json!({"role": "depot"}),
        ));
        for (k, p) in self.points_m.iter().enumerate() {
            let [lat, lon] = self.wgs84(*p);
            features.push(feature(
                GeometryValue::from(&Point::new(lon, lat)),
                json!({"role": "observation-point", "index": k}),
            ));
        }
        for (u, line) in self.path_lines().iter().enumerate() {
            // A UAV that stays at the depot has no path (a LineString needs two positions).
            if line.0.len() < 2 {
                continue;
            }
            let length: f64 = self.paths_m[u]
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            features.push(feature(
                GeometryValue::from(line),
                json!({"role": "path", "uav": u, "length_m": length, "waypoints": line.0.len()}),
            ));
        }
        FeatureCollection {
            features,
            bbox: None,
            foreign_members: None,
        }
        .to_string()
    }

    /// The whole plan as KML 2.2: a placemark for the area (holes as inner boundaries), the
    /// depot, and each UAV's path at its altitude above ground.
    pub fn kml(&self) -> Result<String, ExportError> {
        use kml::types::{AltitudeMode, Geometry, Placemark};
        use kml::{Kml, KmlDocument, KmlVersion};
        let place = |name: String, geometry: Geometry<f64>| {
            Kml::Placemark(Placemark {
                name: Some(name),
                geometry: Some(geometry),
                ..Placemark::default()
            })
        };
        let mut elements = Vec::new();
        for (k, part) in self.area_m.0.iter().enumerate() {
            let poly: kml::types::Polygon<f64> = self.to_lon_lat(part).into();
            elements.push(place(format!("area {k}"), Geometry::Polygon(poly)));
        }
        let [lat, lon] = self.wgs84(self.depot_m);
        elements.push(place(
            "depot".into(),
            Geometry::Point(Point::new(lon, lat).into()),
        ));
        for (u, line) in self.path_lines().into_iter().enumerate() {
            if line.0.len() < 2 {
                continue;
            }
            let mut l: kml::types::LineString<f64> = line.into();
            for c in &mut l.coords {
                c.z = Some(self.altitude_m);
            }
            l.altitude_mode = AltitudeMode::RelativeToGround;
            elements.push(place(format!("uav {u}"), Geometry::LineString(l)));
        }
        let doc = Kml::KmlDocument(KmlDocument {
            version: KmlVersion::V22,
            attrs: [(
                "xmlns".to_string(),
                "http://www.opengis.net/kml/2.2".to_string(),
            )]
            .into_iter()
            .collect(),
            elements: vec![Kml::Document {
                attrs: Default::default(),
                elements,
            }],
        });
        let mut out = Vec::new();
        kml::KmlWriter::from_writer(&mut out)
            .write(&doc)
            .map_err(|e| ExportError::Kml(e.to_string()))?;
        String::from_utf8(out).map_err(|e| ExportError::Kml(e.to_string()))
    }

    /// Writes every file into `dir` (created if missing): `uav-<i>.plan` and `uav-<i>.waypoints`
    /// for each UAV that flies, `plan.geojson`, `plan.kml`. Returns the files written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ExportError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut written = Vec::new();
        // Each file is written under a temporary name beside it and renamed once whole: a
        // failed write (a full disk) leaves no cut mission behind, only the files before it.
        let mut put = |name: String, text: String| -> Result<(), ExportError> {
            let path = dir.join(&name);
            let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
            let whole = std::fs::File::create(&tmp)
                .and_then(|mut f| f.write_all(text.as_bytes()))
                .and_then(|()| std::fs::rename(&tmp, &path));
            if let Err(e) = whole {
                let _ = std::fs::remove_file(&tmp);
                return Err(io(&path)(e));
            }
            written.push(path);
            Ok(())
        };
        for u in 0..self.paths_m.len() {
            if self.items(u).is_empty() {
                continue;
            }
            let plan = serde_json::to_string_pretty(&self.qgc_plan(u)).unwrap_or_default();
            put(format!("uav-{u}.plan"), plan + "\n")?;
            put(format!("uav-{u}.waypoints"), self.wpl(u))?;
        }
        put("plan.geojson".into(), self.geojson() + "\n")?;
        put("plan.kml".into(), self.kml()?)?;
        Ok(written)
    }
}

/// A ring's corners without the closing repeat.
fn open_ring(ring: &LineString<f64>) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = ring.0.iter().map(|c| [c.x, c.y]).collect();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Origin;

    #[test]
    fn a_mission_takes_off_flies_its_path_and_lands_at_the_depot() {
        let frame = LocalFrame::new(Origin {
            lat_deg: 46.52,
            lon_deg: 6.57,
            alt_m: 400.0,
        })
        .unwrap_or_else(|e| panic!("{e}"));
        let outer: LineString<f64> = vec![
            (0.0, 0.0),
            (100.0, 0.0),
            (100.0, 100.0),
            (0.0, 100.0),
            (0.0, 0.0),
        ]
        .into();
        let hole: LineString<f64> = vec![
            (40.0, 40.0),
            (60.0, 40.0),
            (60.0, 60.0),
            (40.0, 60.0),
            (40.0, 40.0),
        ]
        .into();
        let area = MultiPolygon(vec![Polygon::new(outer, vec![hole])]);
        let paths = vec![
            vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 0.0]],
            vec![[0.0, 0.0]],
        ];
        let plan = MissionPlan {
            frame: &frame,
            area_m: &area,
            depot_m: [0.0, 0.0],
            points_m: &[[100.0, 0.0], [100.0, 100.0]],
            paths_m: &paths,
            altitude_m: 30.0,
            speed_mps: Some(8.0),
        };
        let items = plan.items(0);
        let commands: Vec<u16> = items.iter().map(|i| i.command).collect();
        assert_eq!(commands, [22, 178, 16, 16, 16, 21]);
        assert!(plan.items(1).is_empty(), "an idle UAV has no mission");
        let wpl = plan.wpl(0);
        let lines: Vec<&str> = wpl.lines().collect();
        assert_eq!(lines[0], "QGC WPL 110");
        assert_eq!(lines.len(), 1 + 1 + items.len());
        assert!(lines[1].starts_with("0\t1\t0\t16\t"), "{}", lines[1]);
        assert_eq!(lines[2].split('\t').count(), 12);
        let p = plan.qgc_plan(0);
        assert_eq!(p["fileType"], "Plan");
        assert_eq!(
            p["mission"]["items"].as_array().map(Vec::len),
            Some(items.len())
        );
        assert_eq!(p["geoFence"]["polygons"][0]["inclusion"], false);
        assert_eq!(
            p["geoFence"]["polygons"][0]["polygon"]
                .as_array()
                .map(Vec::len),
            Some(4)
        );
        let kml = plan.kml().unwrap_or_else(|e| panic!("{e}"));
        assert!(
            kml.contains("<LineString>") && kml.contains("innerBoundaryIs"),
            "{kml}"
        );
        let gj: Value = serde_json::from_str(&plan.geojson()).unwrap_or_else(|e| panic!("{e}"));
        // Area, hole, depot, two points, and the path of the one UAV that flies.
        assert_eq!(
            gj["features"].as_array().map(Vec::len),
            Some(1 + 1 + 1 + 2 + 1)
        );
    }
}
