//! `arson coverage` with the real binary: certificates in JSON, waypoints in CSV, a picture, and
//! bad input refused with exit code 2.

use std::process::Output;

use arson_tests::ipc::arson_output;
use serde_json::Value;

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn certificate(args: &[&str]) -> Value {
    let mut all = vec!["coverage", "--json"];
    all.extend_from_slice(args);
    serde_json::from_str(&ok(&arson_output(&all))).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_certificate_says_what_was_built_and_that_it_is_valid() {
    for (args, method, uavs) in [
        (&["--hex", "9x7"][..], "hamiltonian", 1),
        (
            &["--hex", "30x24", "--uavs", "3", "--method", "boxes"][..],
            "boxes",
            3,
        ),
        (
            &["--hex", "30x24", "--uavs", "3", "--method", "lanes"][..],
            "lanes",
            3,
        ),
        (
            &["--area", "2000x1500", "--radius", "60", "--uavs", "5"][..],
            "",
            5,
        ),
    ] {
        let c = certificate(args);
        for key in [
            "method",
            "uavs",
            "points",
            "radius_m",
            "paths",
            "edges_total",
            "loss_edges",
            "formula_loss_edges",
            "makespan_edges",
            "valid",
            "violations",
        ] {
            assert!(c.get(key).is_some(), "{args:?}: no {key}");
        }
        if !method.is_empty() {
            assert_eq!(c["method"], method, "{args:?}");
        }
        assert_eq!(c["uavs"], uavs);
        assert_eq!(c["valid"], true, "{args:?}: {}", c["violations"]);
        assert_eq!(c["violations"].as_array().map(Vec::len), Some(0));
        assert_eq!(c["coverage_check"]["uncovered"], 0, "{args:?}");
        let paths = c["paths"].as_array().cloned().unwrap_or_default();
        assert_eq!(paths.len(), uavs);
        let steps: u64 = paths
            .iter()
            .map(|p| p.as_array().map_or(0, |p| p.len() as u64 - 1))
            .sum();
        assert_eq!(c["edges_total"].as_u64(), Some(steps));
        let n = c["points"].as_i64().unwrap_or(0);
        assert_eq!(c["loss_edges"].as_i64(), Some(steps as i64 - n));
        // Every path from the depot back to it.
        let depot = &paths[0][0];
        for p in &paths {
            let p = p.as_array().cloned().unwrap_or_default();
            assert_eq!(p.first(), Some(depot));
            assert_eq!(p.last(), Some(depot));
        }
    }
    // One UAV: the Hamiltonian cycle, exactly N edges.
    let c = certificate(&["--hex", "9x7"]);
    assert_eq!(
        (c["edges_total"].as_u64(), c["loss_edges"].as_i64()),
        (Some(63), Some(0))
    );
}

#[test]
fn waypoints_go_to_csv_and_paths_to_svg() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let csv = dir.path().join("w.csv");
    let svg = dir.path().join("p.svg");
    let (c, s) = (csv.to_str().unwrap_or(""), svg.to_str().unwrap_or(""));
    let text = ok(&arson_output(&[
        "coverage", "--hex", "12x8", "--uavs", "2", "--method", "lanes", "--csv", c, "--svg", s,
    ]));
    assert!(text.contains("valid"), "{text}");
    let rows = std::fs::read_to_string(&csv).unwrap_or_else(|e| panic!("{e}"));
    let mut lines = rows.lines();
    assert_eq!(lines.next(), Some("uav,seq,x_m,y_m"));
    let cert = certificate(&["--hex", "12x8", "--uavs", "2", "--method", "lanes"]);
    let waypoints: usize = cert["paths"].as_array().map_or(0, |p| {
        p.iter().map(|p| p.as_array().map_or(0, Vec::len)).sum()
    });
    assert_eq!(lines.count(), waypoints);
    let picture = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{e}"));
    assert!(picture.contains("<svg"));
    for text in [
        "Lanes: 2 UAVs over N = 96 observation points (r = 1 m)",
        "UAV 2: ",
        "depot (start and end)",
        "sensor footprint (radius r)",
    ] {
        assert!(picture.contains(text), "the picture lacks {text:?}");
    }
}

#[test]
fn bad_coverage_input_is_refused_with_exit_code_2() {
    for (args, names) in [
        (&["--hex", "1x9"][..], "--hex"),
        (&["--hex", "4.5x9"][..], "--hex"),
        (&["--area", "100x100"][..], "--radius"),
        (&["--area", "100x-5", "--radius", "3"][..], "--area"),
        (&["--hex", "8x8", "--radius", "0"][..], "--radius"),
        (&["--hex", "8x8", "--uavs", "0"][..], "--uavs"),
        (&["--hex", "8x8", "--method", "spiral"][..], "--method"),
        (
            &["--hex", "8x8", "--uavs", "3", "--method", "hamiltonian"][..],
            "hamiltonian",
        ),
        (
            &["--hex", "7x7", "--uavs", "2", "--method", "lanes"][..],
            "lanes",
        ),
        (&["--area", "10x10", "--radius", "100"][..], "at least 2"),
        (&[][..], "--area"),
    ] {
        let mut all = vec!["coverage"];
        all.extend_from_slice(args);
        let out = arson_output(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(names), "{args:?}: {err}");
    }
}
