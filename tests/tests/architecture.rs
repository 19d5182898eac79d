//! The layout's invariants (docs/ARCHITECTURE.md), read from the sources: the crates depend on
//! each other in one direction only (protocol <- agents <- orchestrator <- lab <- cli, coverage
//! alone, field on coverage), and no files of a crate import each other in a circle.

use std::path::{Path, PathBuf};

use arson_tests::architecture::{arson_dependencies, circles, import_graph};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// Each crate's folder, package name, and the ARSOn crates it may depend on.
const LAYERS: [(&str, &str, &[&str]); 7] = [
    ("protocol", "arson-protocol", &[]),
    ("coverage", "arson-coverage", &[]),
    ("field", "arson-field", &["arson-coverage"]),
    ("agents", "arson-agents", &["arson-protocol"]),
    (
        "orchestrator",
        "arson-orchestrator",
        &["arson-agents", "arson-protocol"],
    ),
    (
        "lab",
        "arson-lab",
        &[
            "arson-agents",
            "arson-coverage",
            "arson-orchestrator",
            "arson-protocol",
        ],
    ),
    (
        "cli",
        "arson-cli",
        &[
            "arson-agents",
            "arson-coverage",
            "arson-field",
            "arson-lab",
            "arson-orchestrator",
            "arson-protocol",
        ],
    ),
];

#[test]
fn crates_depend_on_each_other_in_one_direction() {
    for (dir, name, allowed) in LAYERS {
        let manifest = workspace().join(dir).join("Cargo.toml");
        let deps = arson_dependencies(&manifest).unwrap_or_else(|e| panic!("{e}"));
        for dep in &deps {
            assert!(
                allowed.contains(&dep.as_str()),
                "{name} depends on {dep}; it may depend only on {allowed:?}"
            );
        }
    }
}

#[test]
fn no_files_of_a_crate_import_each_other_in_a_circle() {
    let mut crates: Vec<&str> = LAYERS.iter().map(|(dir, _, _)| *dir).collect();
    crates.push("tests");
    for dir in crates {
        let src = workspace().join(dir).join("src");
        let graph = import_graph(&src);
        assert!(
            graph.len() > 1 || dir == "protocol",
            "{dir}: no modules read"
        );
        let found = circles(&graph);
        let shown: Vec<Vec<String>> = found
            .iter()
            .map(|c| {
                c.iter()
                    .map(|m| format!("{dir}::{}", m.join("::")))
                    .collect()
            })
            .collect();
        assert!(shown.is_empty(), "import circles in {dir}: {shown:?}");
    }
}
