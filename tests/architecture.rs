//! The layers, read from the source: the crate's top modules import only the ones below them,
//! and the files of `src/app` form layers too (no import cycle among them). Each file's
//! references to its siblings are read off its code (`super::NAME`, `crate::app::NAME`, and
//! the names inside `super::{...}`), comments left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn source_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `path` (or `path` itself when it is one).
fn rust_files(path: &Path) -> Vec<PathBuf> {
    if path.is_file() {
        return vec![path.to_path_buf()];
    }
    let mut files = Vec::new();
    let Ok(listing) = std::fs::read_dir(path) else {
        return files;
    };
    for entry in listing.flatten() {
        let child = entry.path();
        if child.is_dir() {
            files.extend(rust_files(&child));
        } else if child.extension().is_some_and(|e| e == "rs") {
            files.push(child);
        }
    }
    files.sort();
    files
}

/// The file's code, line by line, without `//` comments (doc comments included).
fn code_lines(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).expect("a source file");
    text.lines()
        .map(|line| match line.find("//") {
            Some(at) => line[..at].to_owned(),
            None => line.to_owned(),
        })
        .collect()
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The names that follow `prefix` in `line` (`prefix::NAME` and `prefix::{NAME, NAME::...}`).
fn names_after(line: &str, prefix: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut rest = line;
    while let Some(at) = rest.find(prefix) {
        // `super::` must not be the tail of a longer path segment (`xsuper::`).
        let before = rest[..at].chars().next_back();
        rest = &rest[at + prefix.len()..];
        if before.is_some_and(is_name_char) {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let inside = group.split('}').next().unwrap_or_default();
            for part in inside.split(',') {
                let name: String = part
                    .trim()
                    .chars()
                    .take_while(|c| is_name_char(*c))
                    .collect();
                names.push(name);
            }
        } else {
            names.push(rest.chars().take_while(|c| is_name_char(*c)).collect());
        }
    }
    names
}

/// The sibling modules each node refers to. A node is a file of `folder` (its stem) or a
/// folder in it (all its files together, whose siblings are one `super::` further up).
fn sibling_graph(folder: &Path, skip: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let mut nodes: BTreeMap<String, (Vec<PathBuf>, &str)> = BTreeMap::new();
    for entry in std::fs::read_dir(folder)
        .expect("a source folder")
        .flatten()
    {
        let path = entry.path();
        let Some(stem) = path.file_stem().map(|s| s.to_string_lossy().into_owned()) else {
            continue;
        };
        if skip.contains(&stem.as_str()) {
            continue;
        }
        if path.is_dir() {
            nodes.insert(stem, (rust_files(&path), "super::super::"));
        } else if path.extension().is_some_and(|e| e == "rs") {
            nodes.insert(stem, (vec![path], "super::"));
        }
    }
    let known: BTreeSet<String> = nodes.keys().cloned().collect();
    nodes
        .iter()
        .map(|(node, (files, up))| {
            let mut uses = BTreeSet::new();
            for file in files {
                for line in code_lines(file) {
                    for prefix in [*up, "crate::app::"] {
                        uses.extend(
                            names_after(&line, prefix)
                                .into_iter()
                                .filter(|name| known.contains(name) && name != node),
                        );
                    }
                }
            }
            (node.clone(), uses)
        })
        .collect()
}

/// A cycle of the graph, when it has one (a path that comes back to where it started).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        Open,
        Done,
    }
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        marks: &mut BTreeMap<String, Mark>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match marks.get(node) {
            Some(Mark::Done) => return None,
            Some(Mark::Open) => {
                let start = path.iter().position(|n| n == node).unwrap_or(0);
                let mut cycle = path[start..].to_vec();
                cycle.push(node.to_owned());
                return Some(cycle);
            }
            None => {}
        }
        marks.insert(node.to_owned(), Mark::Open);
        path.push(node.to_owned());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, marks, path) {
                return Some(cycle);
            }
        }
        path.pop();
        marks.insert(node.to_owned(), Mark::Done);
        None
    }
    let mut marks = BTreeMap::new();
    for node in graph.keys() {
        if let Some(cycle) = visit(node, graph, &mut marks, &mut Vec::new()) {
            return Some(cycle);
        }
    }
    None
}

#[test]
fn architecture_the_app_files_import_each_other_without_a_cycle() {
    // `mod.rs` declares and re-exports every file: it is above them all.
    let graph = sibling_graph(&source_root().join("app"), &["mod"]);
    assert!(graph.len() > 10, "the app's files are read: {graph:?}");
    assert!(
        graph.get("workbench").is_some_and(|uses| !uses.is_empty()),
        "the workbench's imports are read: {graph:?}"
    );
    if let Some(cycle) = find_cycle(&graph) {
        panic!("src/app imports in a cycle: {}", cycle.join(" -> "));
    }
}

#[test]
fn architecture_the_cycle_check_finds_a_cycle() {
    let graph: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec!["a"]),
    ]
    .into_iter()
    .map(|(node, uses)| {
        (
            node.to_owned(),
            uses.into_iter().map(str::to_owned).collect(),
        )
    })
    .collect();
    let cycle = find_cycle(&graph).expect("a cycle");
    assert_eq!(cycle.first(), cycle.last());
    assert_eq!(cycle.len(), 4, "{cycle:?}");
    assert_eq!(
        names_after(
            "use super::{a, b::C};  x = super::d::e(); // super::f",
            "super::"
        ),
        ["a", "b", "d", "f"]
    );
}

/// The crate's top modules, lowest first; a module may import only those before it (the
/// ones on the same rung are apart: neither imports the other).
const LAYERS: &[&[&str]] = &[
    &["model"],
    &["roi"],
    &["planner"],
    &["perception"],
    &["formats"],
    &["input", "store"],
    &["research"],
    &["record"],
    &["app"],
];

#[test]
fn architecture_the_crate_modules_import_only_lower_layers() {
    let rung_of = |module: &str| LAYERS.iter().position(|rung| rung.contains(&module));
    let mut upward = Vec::new();
    for (rung, modules) in LAYERS.iter().enumerate() {
        for module in *modules {
            let root = source_root();
            let mut files = rust_files(&root.join(module));
            files.extend(rust_files(&root.join(format!("{module}.rs"))));
            assert!(!files.is_empty(), "src/{module} is read");
            for file in files {
                for (number, line) in code_lines(&file).iter().enumerate() {
                    for used in names_after(line, "crate::") {
                        let Some(used_rung) = rung_of(&used) else {
                            continue;
                        };
                        if used != *module && used_rung >= rung {
                            upward.push(format!(
                                "{}:{}: {module} uses crate::{used}",
                                file.display(),
                                number + 1
                            ));
                        }
                    }
                }
            }
        }
    }
    assert!(
        upward.is_empty(),
        "imports that go up or across:\n{}",
        upward.join("\n")
    );
}
