//! Reading the workspace's own layout: which ARSOn crates each crate depends on, and the import
//! graph between the source files of one crate, to check that nothing imports in a circle.
//!
//! A file imports another when it names it by a path: `crate::a::b`, `super::x`, or a child
//! module `x::` that it declares with `mod x;`. `use` lines and paths in code count alike; unit
//! test modules (`#[cfg(test)] mod tests` to the end of a file) and comments do not.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A module of one crate, by its path from the crate root (`[]` is the root).
pub type ModulePath = Vec<String>;

/// The ARSOn crates (package names starting with `arson-`) that the manifest at `manifest`
/// names under `[dependencies]`.
pub fn arson_dependencies(manifest: &Path) -> Result<Vec<String>, String> {
    let text = std::fs::read_to_string(manifest)
        .map_err(|e| format!("reading {}: {e}", manifest.display()))?;
    let value: toml::Table = text
        .parse()
        .map_err(|e| format!("parsing {}: {e}", manifest.display()))?;
    let mut deps: Vec<String> = value
        .get("dependencies")
        .and_then(toml::Value::as_table)
        .map(|t| {
            t.keys()
                .filter(|k| k.starts_with("arson-"))
                .cloned()
                .collect()
        })
        .unwrap_or_default();
    deps.sort();
    Ok(deps)
}

fn module_of(src: &Path, file: &Path) -> ModulePath {
    let rel = file.strip_prefix(src).unwrap_or(file).with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts
        .last()
        .is_some_and(|l| l == "lib" || l == "main" || l == "mod")
    {
        parts.pop();
    }
    parts
}

/// The `.rs` files of a library's modules under `dir` (`src/bin/*` are separate crates).
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    rust_files_under(dir, out, true);
}

/// Every `.rs` file under `dir`, binaries included.
fn every_rust_file(dir: &Path, out: &mut Vec<PathBuf>) {
    rust_files_under(dir, out, false);
}

fn rust_files_under(dir: &Path, out: &mut Vec<PathBuf>, skip_bin: bool) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            if !(skip_bin && path.file_name().is_some_and(|n| n == "bin")) {
                rust_files_under(&path, out, skip_bin);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its comments (unit tests kept).
fn code_of_all(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The code of a file without its comments and its unit test module.
fn code_of(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    code_of_all(text)
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every path `head::a::b...` in `code` whose `head` stands alone (not after `::` or inside a
/// word), with brace groups `head::{a::b, c}` expanded one level.
fn paths_from(code: &str, head: &str) -> Vec<Vec<String>> {
    let mut found = Vec::new();
    let pattern = format!("{head}::");
    let mut start = 0;
    while let Some(i) = code[start..].find(&pattern) {
        let at = start + i;
        start = at + pattern.len();
        let before = code[..at].chars().next_back();
        if before.is_some_and(|c| is_ident(c) || c == ':') {
            continue;
        }
        let rest = &code[start..];
        if rest.starts_with('{') {
            let end = rest.find('}').unwrap_or(rest.len());
            for item in rest[1..end].split(',') {
                let parts: Vec<String> = item
                    .trim()
                    .split("::")
                    .map(|p| p.trim().to_string())
                    .filter(|p| !p.is_empty())
                    .collect();
                if !parts.is_empty() {
                    found.push(parts);
                }
            }
        } else {
            let mut len = 0;
            while len < rest.len() {
                if rest[len..].starts_with("::") {
                    len += 2;
                } else if rest[len..].starts_with(is_ident) {
                    len += 1;
                } else {
                    break;
                }
            }
            let parts: Vec<String> = rest[..len]
                .split("::")
                .filter(|p| !p.is_empty())
                .map(str::to_string)
                .collect();
            if !parts.is_empty() {
                found.push(parts);
            }
        }
    }
    found
}

/// The modules a file declares with `mod x;` (any visibility).
fn declared_children(code: &str) -> Vec<String> {
    code.lines()
        .filter_map(|l| {
            let l = l.trim();
            let l = l.strip_suffix(';')?;
            let name = l.rsplit_once("mod ")?.1.trim();
            let prefix = l.rsplit_once("mod ")?.0.trim();
            let visibility_only = prefix.is_empty() || prefix.starts_with("pub");
            (visibility_only && name.chars().all(is_ident)).then(|| name.to_string())
        })
        .collect()
}

/// The import graph between the files of the crate whose sources are under `src`.
pub fn import_graph(src: &Path) -> BTreeMap<ModulePath, Vec<ModulePath>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<ModulePath, String> = files
        .iter()
        .map(|f| {
            (
                module_of(src, f),
                code_of(&std::fs::read_to_string(f).unwrap_or_default()),
            )
        })
        .collect();
    let resolve = |path: &[String]| -> Option<ModulePath> {
        (1..=path.len())
            .rev()
            .map(|k| path[..k].to_vec())
            .find(|p| modules.contains_key(p))
    };
    let mut graph = BTreeMap::new();
    for (module, code) in &modules {
        let mut edges: Vec<ModulePath> = Vec::new();
        let parent: Vec<String> = module[..module.len().saturating_sub(1)].to_vec();
        for p in paths_from(code, "crate") {
            edges.extend(resolve(&p));
        }
        for p in paths_from(code, "super") {
            let full: Vec<String> = parent.iter().cloned().chain(p).collect();
            edges.extend(resolve(&full));
        }
        for child in declared_children(code) {
            let full: Vec<String> = module.iter().cloned().chain([child.clone()]).collect();
            if modules.contains_key(&full) && !paths_from(code, &child).is_empty() {
                edges.push(full);
            }
        }
        edges.retain(|e| e != module);
        edges.sort();
        edges.dedup();
        graph.insert(module.clone(), edges);
    }
    graph
}

/// The standard library's modules for files, streams, sockets, processes, the environment and
/// threads (sleeping): a path `std::<one of these>` (also inside `std::{...}`) is I/O.
pub const STD_IO_MODULES: [&str; 6] = ["fs", "io", "net", "process", "env", "thread"];

/// Names that are I/O or the wall clock wherever they stand: the clock types, files, printing.
pub const IO_WORDS: [&str; 8] = [
    "Instant",
    "SystemTime",
    "File",
    "OpenOptions",
    "println!",
    "eprintln!",
    "print!",
    "eprint!",
];

/// The dependencies of the manifest at `manifest` (normal, dev and build, by the name the code
/// uses: `-` as `_`, a `package =` rename by its key) that no Rust file of its package names as
/// a path (`name::`) or in a `use`: declared and unused. Comments do not count.
pub fn unused_dependencies(manifest: &Path) -> Result<Vec<String>, String> {
    let text = std::fs::read_to_string(manifest)
        .map_err(|e| format!("reading {}: {e}", manifest.display()))?;
    let value: toml::Table = text
        .parse()
        .map_err(|e| format!("parsing {}: {e}", manifest.display()))?;
    let mut declared: Vec<String> = ["dependencies", "dev-dependencies", "build-dependencies"]
        .iter()
        .filter_map(|t| value.get(*t).and_then(toml::Value::as_table))
        .flat_map(|t| t.keys().map(|k| k.replace('-', "_")))
        .collect();
    declared.sort();
    declared.dedup();
    let dir = manifest.parent().unwrap_or(Path::new("."));
    let mut files = Vec::new();
    for sub in ["src", "tests", "benches", "examples"] {
        every_rust_file(&dir.join(sub), &mut files);
    }
    let code: String = files
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .map(|t| code_of_all(&t))
        .collect::<Vec<_>>()
        .join("\n");
    Ok(declared
        .into_iter()
        .filter(|d| !names_crate(&code, d))
        .collect())
}

/// Whether `code` names the crate `name` as the head of a path (`name::...`, not `x::name::`
/// or `my_name::`) or in a `use name;`.
fn names_crate(code: &str, name: &str) -> bool {
    code.match_indices(name).any(|(at, _)| {
        let before = code[..at].chars().next_back();
        let rest = &code[at + name.len()..];
        !before.is_some_and(|c| is_ident(c) || c == ':')
            && (rest.starts_with("::") || (rest.starts_with(';') && code[..at].ends_with("use ")))
    })
}

/// Whether `code` holds `word` as a word of its own (not inside a longer name).
fn holds_word(code: &str, word: &str) -> bool {
    code.match_indices(word).any(|(at, _)| {
        let before = code[..at].chars().next_back();
        let after = code[at + word.len()..].chars().next();
        !before.is_some_and(is_ident) && (word.ends_with('!') || !after.is_some_and(is_ident))
    })
}

/// The marks of I/O in `code`: `std::<module>` for each module of [`STD_IO_MODULES`] it names,
/// then each of [`IO_WORDS`] it holds.
fn io_marks(code: &str) -> Vec<String> {
    let std_paths = paths_from(code, "std");
    STD_IO_MODULES
        .iter()
        .filter(|m| std_paths.iter().any(|p| p.first().is_some_and(|f| f == *m)))
        .map(|m| format!("std::{m}"))
        .chain(
            IO_WORDS
                .iter()
                .filter(|w| holds_word(code, w))
                .map(|w| w.to_string()),
        )
        .collect()
}

/// The modules of the crate whose sources are under `src` that do I/O or read the wall clock
/// (their code, without comments and unit tests, names one of [`STD_IO_MODULES`] or holds one of
/// [`IO_WORDS`]), with what marks them.
pub fn io_modules(src: &Path) -> BTreeMap<ModulePath, Vec<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files
        .iter()
        .filter_map(|f| {
            let marks = io_marks(&code_of(&std::fs::read_to_string(f).unwrap_or_default()));
            (!marks.is_empty()).then(|| (module_of(src, f), marks))
        })
        .collect()
}

/// The circles of `graph`: every strongly connected set of more than one module, each sorted.
pub fn circles(graph: &BTreeMap<ModulePath, Vec<ModulePath>>) -> Vec<Vec<ModulePath>> {
    // Kosaraju: finishing order on the graph, then components on the reversed graph.
    fn visit<'a>(
        v: &'a ModulePath,
        graph: &'a BTreeMap<ModulePath, Vec<ModulePath>>,
        seen: &mut Vec<&'a ModulePath>,
        order: &mut Vec<&'a ModulePath>,
    ) {
        if seen.contains(&v) {
            return;
        }
        seen.push(v);
        for w in graph.get(v).into_iter().flatten() {
            visit(w, graph, seen, order);
        }
        order.push(v);
    }
    let mut seen = Vec::new();
    let mut order = Vec::new();
    for v in graph.keys() {
        visit(v, graph, &mut seen, &mut order);
    }
    let mut reversed: BTreeMap<ModulePath, Vec<ModulePath>> = BTreeMap::new();
    for (v, ws) in graph {
        for w in ws {
            reversed.entry(w.clone()).or_default().push(v.clone());
        }
    }
    let mut assigned: Vec<&ModulePath> = Vec::new();
    let mut found = Vec::new();
    for v in order.into_iter().rev() {
        if assigned.contains(&v) {
            continue;
        }
        let mut component = Vec::new();
        let mut stack = vec![v];
        while let Some(x) = stack.pop() {
            if assigned.contains(&x) {
                continue;
            }
            assigned.push(x);
            component.push(x.clone());
            for w in reversed.get(x).into_iter().flatten() {
                if let Some(w) = graph.get_key_value(w).map(|(k, _)| k) {
                    stack.push(w);
                }
            }
        }
        if component.len() > 1 {
            component.sort();
            found.push(component);
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(files: &[(&str, &str)]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        for (path, text) in files {
            let p = dir.path().join(path);
            std::fs::create_dir_all(p.parent().unwrap_or(dir.path()))
                .unwrap_or_else(|e| panic!("{e}"));
            std::fs::write(p, text).unwrap_or_else(|e| panic!("{e}"));
        }
        dir
    }

    #[test]
    fn a_dependency_named_only_in_a_comment_or_nowhere_is_unused() {
        let dir = tree(&[
            (
                "Cargo.toml",
                "[package]\nname = \"x\"\n[dependencies]\nused-one = \"1\"\nin-a-use = \"1\"\n\
                 commented = \"1\"\nnowhere = \"1\"\n[dev-dependencies]\nin-a-bin = \"1\"\n",
            ),
            (
                "src/lib.rs",
                "use in_a_use;\nfn f() { used_one::g(); } // commented::h()\n",
            ),
            ("src/bin/b.rs", "fn main() { in_a_bin::run(); }\n"),
        ]);
        let unused =
            unused_dependencies(&dir.path().join("Cargo.toml")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(unused, ["commented", "nowhere"]);
    }

    fn names(c: &[Vec<ModulePath>]) -> Vec<Vec<String>> {
        c.iter()
            .map(|m| m.iter().map(|p| p.join("::")).collect())
            .collect()
    }

    #[test]
    fn io_is_found_by_its_marks_and_not_in_names_comments_or_tests() {
        let dir = tree(&[
            ("lib.rs", "pub mod a;\npub mod b;\npub mod c;\n"),
            (
                "a.rs",
                "use std::{fs, io::Read};\nfn f() { let t = std::time::Instant::now(); }\n",
            ),
            (
                "b.rs",
                "pub struct MapFile; // std::fs\nfn g() { let _ = Profile::new(); }\n\
                 #[cfg(test)]\nmod tests {\n    use std::fs;\n}\n",
            ),
            (
                "c.rs",
                "fn h() { eprintln!(\"x\"); std::fs::write(\"p\", b\"\").ok(); }\n",
            ),
        ]);
        let found = io_modules(dir.path());
        let named: Vec<String> = found
            .into_iter()
            .map(|(m, marks)| format!("{}: {}", m.join("::"), marks.join(" ")))
            .collect();
        assert_eq!(
            named,
            ["a: std::fs std::io Instant", "c: std::fs eprintln!"]
        );
    }

    #[test]
    fn a_circle_through_crate_paths_is_found() {
        let dir = tree(&[
            ("lib.rs", "pub mod a;\npub mod b;\npub mod c;\n"),
            ("a.rs", "use crate::b::Thing;\n"),
            ("b.rs", "pub fn f() { crate::a::g(); }\n"),
            ("c.rs", "use crate::a;\n"),
        ]);
        let c = circles(&import_graph(dir.path()));
        assert_eq!(names(&c), vec![vec!["a".to_string(), "b".to_string()]]);
    }

    #[test]
    fn a_child_and_its_parent_importing_each_other_is_a_circle() {
        let dir = tree(&[
            ("lib.rs", "pub mod p;\n"),
            ("p/mod.rs", "mod q;\npub use q::{Q, R};\npub struct P;\n"),
            ("p/q.rs", "use super::P;\npub struct Q;\n"),
        ]);
        let c = circles(&import_graph(dir.path()));
        assert_eq!(names(&c), vec![vec!["p".to_string(), "p::q".to_string()]]);
    }

    #[test]
    fn tests_comments_and_one_way_imports_make_no_circle() {
        let dir = tree(&[
            ("lib.rs", "pub mod a;\npub mod b;\n// crate::b::x\n"),
            ("a.rs", "use crate::b::X;\n"),
            (
                "b.rs",
                "pub struct X; // crate::a\n#[cfg(test)]\nmod tests {\n    use crate::a;\n}\n",
            ),
        ]);
        assert!(circles(&import_graph(dir.path())).is_empty());
    }
}
