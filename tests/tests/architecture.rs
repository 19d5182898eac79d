//! The layout's invariants (docs/ARCHITECTURE.md), read from the sources: the crates depend on
//! each other in one direction only (protocol <- agents <- orchestrator <- lab <- cli, protocol
//! <- transport, coverage and field alone), the crates that need no transport compile
//! none, no files of a crate import each other in a circle, and the model does no I/O.

use std::path::{Path, PathBuf};

use arson_tests::architecture::{
    arson_dependencies, circles, import_graph, io_modules, unused_dependencies,
};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// Each crate's folder, package name, and the ARSOn crates it may depend on.
const LAYERS: [(&str, &str, &[&str]); 10] = [
    ("protocol", "arson-protocol", &[]),
    ("transport", "arson-transport", &["arson-protocol"]),
    ("coverage", "arson-coverage", &[]),
    ("field", "arson-field", &[]),
    (
        "agents",
        "arson-agents",
        &["arson-protocol", "arson-transport"],
    ),
    (
        "orchestrator",
        "arson-orchestrator",
        &["arson-agents", "arson-protocol", "arson-transport"],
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
            "arson-transport",
        ],
    ),
    (
        "python",
        "arson-python",
        &[
            "arson-agents",
            "arson-cli",
            "arson-lab",
            "arson-orchestrator",
            "arson-protocol",
            "arson-transport",
        ],
    ),
    (
        "decoders",
        "arson-decoders",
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

/// What `cargo tree --locked --offline --prefix none ARGS` prints (offline: the lock file's
/// crates are on the machine once the workspace has been built).
fn cargo_tree(args: &[&str]) -> String {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["tree", "--locked", "--offline", "--prefix", "none"])
        .args(args)
        .current_dir(workspace())
        .output()
        .unwrap_or_else(|e| panic!("cannot run cargo tree: {e}"));
    assert!(
        out.status.success(),
        "cargo tree {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The package names of a `cargo tree -f {p}` listing.
fn package_names(tree: &str) -> Vec<&str> {
    tree.lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect()
}

/// The crates that carry no message compile no transport library: the figures, the reports,
/// the coverage planner, the field formats and the decoders the fuzz targets build (issue 32:
/// the fuzz build compiled Zenoh and iceoryx2 for nothing; issue 33: lab compiled Zenoh).
#[test]
fn the_crates_without_a_transport_compile_neither_iceoryx2_nor_zenoh() {
    for package in [
        "arson-protocol",
        "arson-coverage",
        "arson-field",
        "arson-lab",
        "arson-decoders",
    ] {
        let tree = cargo_tree(&["-p", package, "-e", "normal", "-f", "{p}"]);
        let names = package_names(&tree);
        assert!(names.len() > 1, "cargo tree -p {package} listed nothing");
        let transports: Vec<&&str> = names
            .iter()
            .filter(|n| ["iceoryx2", "zenoh", "arson-transport"].contains(n))
            .collect();
        assert!(
            transports.is_empty(),
            "{package} compiles {transports:?}; only the `process` features may bring a transport"
        );
    }
    // The check reads what it should: the command line does compile both.
    let tree = cargo_tree(&["-p", "arson-cli", "-e", "normal", "-f", "{p}"]);
    for library in ["iceoryx2", "zenoh"] {
        assert!(
            package_names(&tree).contains(&library),
            "arson-cli's tree has no {library}: is the check broken?"
        );
    }
}

/// Dependencies kept although no code names them, each for its reason.
const KEPT_UNUSED: [(&str, &str); 1] = [(
    "regex_syntax",
    "one feature set with and without dev-dependencies (the workspace manifest says why)",
)];

/// Issue 33: `arson-agents` declared iceoryx2 and no file of it used it. Every dependency a
/// manifest declares is named by its code.
#[test]
fn every_declared_dependency_is_used() {
    let mut dirs: Vec<&str> = LAYERS.iter().map(|(dir, _, _)| *dir).collect();
    dirs.push("tests");
    let mut unused = Vec::new();
    for dir in dirs {
        let manifest = workspace().join(dir).join("Cargo.toml");
        for dep in unused_dependencies(&manifest).unwrap_or_else(|e| panic!("{e}")) {
            if !KEPT_UNUSED.iter().any(|(kept, _)| *kept == dep) {
                unused.push(format!("{dir}: {dep}"));
            }
        }
    }
    assert!(
        unused.is_empty(),
        "declared but named by no code (remove, or keep in KEPT_UNUSED with the reason): {unused:?}"
    );
}

#[test]
fn no_files_of_a_crate_import_each_other_in_a_circle() {
    // arson-decoders is one file: no circle to look for.
    let mut crates: Vec<&str> = LAYERS
        .iter()
        .map(|(dir, _, _)| *dir)
        .filter(|dir| *dir != "decoders")
        .collect();
    crates.push("tests");
    for dir in crates {
        let src = workspace().join(dir).join("src");
        let graph = import_graph(&src);
        assert!(
            graph.len() > 1 && graph.values().any(|edges| !edges.is_empty()),
            "{dir}: no modules or no imports read"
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

/// The model is pure (docs/ARCHITECTURE.md, invariants): of the crates that hold it, only these
/// modules (and what is under them) do I/O or read the wall clock.
const IO_ALLOWED: [(&str, &[&str]); 3] = [
    // The command loop of the agent process and the journal's files.
    ("agents", &["process", "journal"]),
    // Input files under a bound, and the multi-process engine.
    ("orchestrator", &["input", "engine::ipc"]),
    ("coverage", &[]),
];

#[test]
fn only_the_named_modules_do_io_or_read_the_wall_clock() {
    for (dir, allowed) in IO_ALLOWED {
        let found = io_modules(&workspace().join(dir).join("src"));
        for (module, marks) in &found {
            let name = module.join("::");
            let inside = allowed
                .iter()
                .any(|a| name == *a || name.starts_with(&format!("{a}::")));
            assert!(
                inside,
                "{dir}::{name} does I/O ({}); only {allowed:?} may (docs/ARCHITECTURE.md)",
                marks.join(", ")
            );
        }
        for a in allowed {
            assert!(
                found
                    .keys()
                    .any(|m| m.join("::") == *a || m.join("::").starts_with(&format!("{a}::"))),
                "{dir}::{a} is allowed I/O but does none: shorten the list and the doc"
            );
        }
    }
}

/// The size of each wire type, as the code has it.
fn wire_sizes() -> Vec<(&'static str, usize)> {
    use arson_protocol::agent_to_agent::{
        CatchupChunk, CatchupEntry, CatchupRequest, Evidence, PeerPacket, Plan,
    };
    use arson_protocol::agent_to_orchestrator::{Confirmation, Reply};
    use arson_protocol::orchestrator_to_agent::{
        Command, Control, Notice, Observation, PriorChunk, RunStart, Setup,
    };
    vec![
        ("Header", size_of::<arson_protocol::Header>()),
        ("Evidence", size_of::<Evidence>()),
        ("Plan", size_of::<Plan>()),
        ("PeerPacket", size_of::<PeerPacket>()),
        ("CatchupRequest", size_of::<CatchupRequest>()),
        ("CatchupEntry", size_of::<CatchupEntry>()),
        ("CatchupChunk", size_of::<CatchupChunk>()),
        ("Confirmation", size_of::<Confirmation>()),
        ("Reply", size_of::<Reply>()),
        ("Setup", size_of::<Setup>()),
        ("PriorChunk", size_of::<PriorChunk>()),
        ("RunStart", size_of::<RunStart>()),
        ("Observation", size_of::<Observation>()),
        ("Command", size_of::<Command>()),
        ("Notice", size_of::<Notice>()),
        ("Control", size_of::<Control>()),
    ]
}

/// Every "`Type` (N bytes" and "N-byte `Type`" in `text`, N as written (digits, maybe spaced).
fn stated_sizes(text: &str) -> Vec<(String, usize)> {
    let mut found = Vec::new();
    let words: Vec<&str> = text.split('`').collect();
    // words[odd] are inside backticks.
    for i in (1..words.len()).step_by(2) {
        let name = words[i];
        if !name.chars().all(|c| c.is_ascii_alphanumeric()) || name.is_empty() {
            continue;
        }
        let after = words.get(i + 1).copied().unwrap_or_default();
        if let Some(rest) = after.strip_prefix(" (")
            && let Some((n, _)) = rest.split_once(" bytes")
            && let Ok(v) = n.replace(' ', "").parse()
        {
            found.push((name.to_string(), v));
        }
        let before = words[i - 1];
        if let Some(head) = before.strip_suffix("-byte ") {
            let digits: String = head
                .chars()
                .rev()
                .take_while(|c| c.is_ascii_digit() || *c == ' ')
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect();
            if let Ok(v) = digits.trim().replace(' ', "").parse() {
                found.push((name.to_string(), v));
            }
        }
    }
    found
}

/// Issue 30: ARCHITECTURE and `transport.rs` (now `transport/src/ipc.rs`) gave `Command` as 112 bytes after it had grown to
/// 120. Every size the docs or the protocol's comments give a wire type is its `size_of`.
#[test]
fn the_sizes_the_docs_give_the_wire_types_are_theirs() {
    let sizes = wire_sizes();
    let root = workspace();
    let mut files: Vec<PathBuf> = vec![root.join("README.md")];
    for dir in ["docs", "protocol/src", "transport/src"] {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .unwrap_or_else(|e| panic!("{dir}: {e}"))
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "md" || e == "rs"))
            .collect();
        entries.sort();
        files.extend(entries);
    }
    let mut checked = 0;
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{e}"));
        // Comments in code span lines: join them so that a size split over two lines is read.
        let text = text
            .lines()
            .map(|l| {
                l.trim_start()
                    .trim_start_matches("///")
                    .trim_start_matches("//!")
            })
            .collect::<Vec<_>>()
            .join(" ");
        for (name, stated) in stated_sizes(&text) {
            if let Some((_, size)) = sizes.iter().find(|(n, _)| *n == name) {
                assert_eq!(
                    stated,
                    *size,
                    "{} says `{name}` is {stated} bytes; it is {size}",
                    file.display()
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 3,
        "only {checked} stated sizes found: is the scan broken?"
    );
}

#[test]
fn stated_sizes_are_read_in_both_forms() {
    assert_eq!(
        stated_sizes("the `Command` (1 480 bytes) and a 384-byte `PeerPacket`, `x` (no"),
        [
            ("Command".to_string(), 1480),
            ("PeerPacket".to_string(), 384)
        ]
    );
}

/// Each package built for the target (not the proc macros, build scripts and their dependencies,
/// which are built for the host with features of their own) and its features, as `cargo tree`
/// resolves them with the given kinds of dependency edges.
fn features_with(edges: &str) -> std::collections::BTreeMap<String, String> {
    let edges = format!("{edges},no-proc-macro");
    cargo_tree(&["--workspace", "-e", &edges, "-f", "{p}|{f}"])
        .lines()
        .filter_map(|l| l.trim_end_matches(" (*)").split_once('|'))
        .map(|(p, f)| (p.trim().to_string(), f.trim().to_string()))
        .collect()
}

/// Issue 30: the tests' dev-dependencies (proptest, tempfile, divan) turned on features of
/// regex-syntax, rustix and clap, so `cargo build --bins` and `cargo test` built two variants of
/// everything above them (tracing-subscriber, Zenoh, ARSOn's crates): minutes of a fresh
/// build. With the features the workspace manifest names, both builds are one.
#[test]
fn dev_dependencies_change_no_features_of_the_build() {
    let normal = features_with("normal");
    let with_dev = features_with("normal,dev");
    assert!(normal.len() > 100, "read only {} packages", normal.len());
    let changed: Vec<String> = normal
        .iter()
        .filter_map(|(p, f)| {
            let g = with_dev.get(p)?;
            (g != f).then(|| format!("{p}: [{f}] without dev-dependencies, [{g}] with them"))
        })
        .collect();
    assert!(
        changed.is_empty(),
        "dev-dependencies change features, so the build is made twice:\n{}",
        changed.join("\n")
    );
}
