//! `arson coverage --area-file` and `--export` with the real binary: an area with a lake gives
//! certified plans, and the exported missions pass parsers ARSOn did not write (pymavlink's
//! waypoint loader, the geojson package, shapely: `tests/python/check_mission.py`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arson_tests::ipc::arson_output;
use arson_tests::python::{field_python, mission_checker};
use serde_json::Value;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

fn lakeside() -> String {
    workspace()
        .join("experiments/field/lakeside.geojson")
        .display()
        .to_string()
}

fn text(p: &Path) -> &str {
    p.to_str()
        .unwrap_or_else(|| panic!("not UTF-8: {}", p.display()))
}

/// Runs `arson coverage --json` with `args`, requires success, and returns the certificate.
fn certificate(args: &[&str]) -> Value {
    let mut all = vec!["coverage", "--json"];
    all.extend_from_slice(args);
    let out = arson_output(&all);
    assert!(
        out.status.success(),
        "{args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs the outside checker on an export folder and the certificate written beside it.
fn check_with_python(dir: &Path, cert: &Value) -> Output {
    let cert_file = dir.join("certificate.json");
    std::fs::write(&cert_file, cert.to_string()).unwrap_or_else(|e| panic!("{e}"));
    Command::new(field_python())
        .arg(mission_checker())
        .arg(dir)
        .arg(&cert_file)
        .output()
        .unwrap_or_else(|e| panic!("cannot start the Python checker: {e}"))
}

fn refused(args: &[&str], says: &str) {
    let mut all = vec!["coverage"];
    all.extend_from_slice(args);
    let out = arson_output(&all);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(says), "{args:?}: {err}");
}

#[test]
fn an_area_with_a_lake_gives_certified_plans_whose_missions_pass_outside_parsers() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let area = lakeside();
    for (method, uavs) in [
        ("boxes", "1"),
        ("boxes", "4"),
        ("baseline", "3"),
        ("best", "4"),
    ] {
        let dir = tmp.path().join(format!("{method}-{uavs}"));
        let cert = certificate(&[
            "--area-file",
            &area,
            "--radius",
            "40",
            "--uavs",
            uavs,
            "--method",
            method,
            "--export",
            text(&dir),
            "--altitude-m",
            "45",
            "--speed",
            "12",
        ]);
        assert_eq!(
            cert["valid"], true,
            "{method} x {uavs}: {}",
            cert["violations"]
        );
        assert_eq!(cert["uncovered"], 0);
        assert_eq!(cert["holes"], 1);
        assert!(
            cert["moved_points"].as_u64() > Some(0),
            "the shore moves points"
        );
        let makespan = cert["makespan_m"].as_f64().unwrap_or(0.0);
        let seconds = cert["makespan_s"].as_f64().unwrap_or(0.0);
        assert!((seconds - makespan / 12.0).abs() < 1e-6);
        let out = check_with_python(&dir, &cert);
        let said = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{method} x {uavs}: {said}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(said.contains("load with pymavlink"), "{said}");
    }
    // The checker can fail: a waypoint moved into the lake (its middle, from the certificate's
    // own frame: the lake's centre is about 60 m east, 30 m south of the origin).
    let dir = tmp.path().join("best-4");
    let cert: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("certificate.json")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let origin = &cert["origin"];
    let (lat, lon) = (
        origin["lat_deg"].as_f64().unwrap_or(0.0) - 30.0 / 111_200.0,
        origin["lon_deg"].as_f64().unwrap_or(0.0) + 60.0 / 76_000.0,
    );
    let wpl = dir.join("uav-0.waypoints");
    let original = std::fs::read_to_string(&wpl).unwrap_or_else(|e| panic!("{e}"));
    let spoilt: Vec<String> = original
        .lines()
        .enumerate()
        .map(|(k, line)| {
            let mut f: Vec<String> = line.split('\t').map(str::to_string).collect();
            if k == 5 {
                f[8] = format!("{lat:.9}");
                f[9] = format!("{lon:.9}");
            }
            f.join("\t")
        })
        .collect();
    std::fs::write(&wpl, spoilt.join("\n") + "\n").unwrap_or_else(|e| panic!("{e}"));
    let out = check_with_python(&dir, &cert);
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        !out.status.success(),
        "a waypoint in the lake passed: {said}"
    );
    assert!(
        said.contains("in a hole") || said.contains("crosses a hole"),
        "{said}"
    );
}

#[test]
fn areas_in_metres_and_rectangles_export_with_an_origin() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    // A 600 x 400 m field in metres with a pond; the origin puts its 0,0 on the map.
    let file = tmp.path().join("field-m.geojson");
    std::fs::write(
        &file,
        r#"{"type": "Polygon", "coordinates": [
            [[0, 0], [600, 0], [600, 400], [0, 400], [0, 0]],
            [[250, 150], [350, 150], [300, 260], [250, 150]]]}"#,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let dir = tmp.path().join("metres");
    let cert = certificate(&[
        "--area-file",
        text(&file),
        "--coordinates",
        "metres",
        "--radius",
        "30",
        "--uavs",
        "2",
        "--depot",
        "0,0",
        "--origin",
        "-33.86,151.2,20",
        "--export",
        text(&dir),
    ]);
    assert_eq!(cert["valid"], true, "{}", cert["violations"]);
    assert_eq!(cert["depot_m"], serde_json::json!([0.0, 0.0]));
    let out = check_with_python(&dir, &cert);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // The home altitude is the origin's.
    let plan: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("uav-0.plan")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(plan["mission"]["plannedHomePosition"][2], 20.0);

    // A rectangle's plan exports too, given where its corner is.
    let dir = tmp.path().join("rectangle");
    let mut cert = certificate(&[
        "--area",
        "500x300",
        "--radius",
        "25",
        "--uavs",
        "3",
        "--origin",
        "47.0,8.0",
        "--export",
        text(&dir),
    ]);
    assert_eq!(cert["valid"], true);
    cert["holes"] = 0.into();
    cert["altitude_m"] = 30.0.into();
    let out = check_with_python(&dir, &cert);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );

    // The picture: the area, its hole and the paths.
    let svg = tmp.path().join("field.svg");
    certificate(&[
        "--area-file",
        text(&file),
        "--coordinates",
        "metres",
        "--radius",
        "30",
        "--uavs",
        "2",
        "--svg",
        text(&svg),
    ]);
    let drawn = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        drawn.contains("no-fly zone (hole)") && drawn.contains("UAV 2:"),
        "{drawn}"
    );
    assert!(
        drawn.contains("<polygon") || drawn.contains("<path"),
        "no shapes drawn"
    );

    // Refusals name what is wrong.
    let f = text(&file);
    refused(
        &[
            "--area-file",
            f,
            "--coordinates",
            "metres",
            "--radius",
            "30",
            "--export",
            text(&dir),
        ],
        "needs --origin",
    );
    refused(
        &[
            "--area-file",
            f,
            "--coordinates",
            "metres",
            "--radius",
            "30",
            "--depot",
            "300,200",
        ],
        "inside a hole",
    );
    refused(
        &[
            "--area-file",
            f,
            "--coordinates",
            "metres",
            "--radius",
            "30",
            "--method",
            "lanes",
        ],
        "boxes, baseline or best",
    );
    refused(&["--area-file", f, "--radius", "30"], "longitude");
    refused(
        &["--area-file", f, "--coordinates", "feet", "--radius", "30"],
        "wgs84",
    );
    refused(
        &["--area-file", f, "--coordinates", "metres"],
        "needs --radius",
    );
    refused(
        &[
            "--area",
            "500x300",
            "--radius",
            "25",
            "--export",
            text(&dir),
        ],
        "needs --origin",
    );
    refused(
        &["--area", "500x300", "--radius", "25", "--origin", "95,8"],
        "latitude",
    );
    let line = tmp.path().join("line.geojson");
    std::fs::write(
        &line,
        r#"{"type": "LineString", "coordinates": [[0, 0], [1, 1]]}"#,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    refused(
        &["--area-file", text(&line), "--radius", "30"],
        "LineString",
    );
    refused(
        &[
            "--area-file",
            text(&tmp.path().join("missing.geojson")),
            "--radius",
            "30",
        ],
        "missing.geojson",
    );
    // An endless input is read only up to its bound.
    refused(
        &["--area-file", "/dev/zero", "--radius", "30"],
        "the most a GeoJSON area file may hold",
    );
}
