//! Every repository path the documentation names exists: in README.md, ARCHITECTURE.md,
//! CONTRIBUTING.md and docs/*.md, each word in backticks and each link target that is a path
//! under `src/`, `tests/`, `benches/`, `docs/`, `assets/` or `sessions/` (a link relative to
//! its document, as a markdown viewer resolves it; a `file.rs:12` or `file.rs#anchor` taken as
//! its file). A glob
//! (`tests/hostile_*.rs`) must match at least one file.
//!
//! Not checked, on purpose: a placeholder the reader fills in, written in capitals
//! (`src/cli/NAME.rs`); what a command writes when run (`-o out/report.png` is not under
//! these roots); web addresses.

use std::path::{Path, PathBuf};

const ROOTS: [&str; 6] = [
    "src/",
    "tests/",
    "benches/",
    "docs/",
    "assets/",
    "sessions/",
];

fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The documents to check, as paths relative to the repository.
fn documents() -> Vec<PathBuf> {
    let root = repository();
    let mut documents: Vec<PathBuf> = ["README.md", "ARCHITECTURE.md", "CONTRIBUTING.md"]
        .iter()
        .map(PathBuf::from)
        .filter(|document| root.join(document).is_file())
        .collect();
    let mut guides: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|entry| PathBuf::from("docs").join(entry.file_name()))
                .filter(|path| path.extension().is_some_and(|e| e == "md"))
                .collect()
        })
        .unwrap_or_default();
    guides.sort();
    documents.extend(guides);
    documents
}

/// The words in backticks and the link targets of a markdown text.
fn mentions(text: &str) -> Vec<(String, bool)> {
    let mut found = Vec::new();
    for (index, piece) in text.split('`').enumerate() {
        if index % 2 == 1 {
            found.extend(
                piece
                    .split_whitespace()
                    .map(|word| (word.to_owned(), false)),
            );
        }
    }
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        if let Some(end) = rest.find(')') {
            found.push((rest[..end].trim().to_owned(), true));
        }
    }
    found
}

/// A mention as a path relative to the repository, when it names one under the roots.
fn repository_path(document: &Path, mention: &str, is_link: bool) -> Option<String> {
    let word = mention.trim_matches(|c: char| ",.;:()[]\"'".contains(c));
    if word.contains("://") || word.starts_with('#') || word.starts_with("mailto:") {
        return None;
    }
    let word = word.split('#').next().unwrap_or(word);
    // `src/main.rs:12` or `:12-20`: the file.
    let word = match word.rsplit_once(':') {
        Some((file, line)) if line.chars().all(|c| c.is_ascii_digit() || c == '-') => file,
        _ => word,
    };
    // A link is relative to its document, as a markdown viewer (GitHub's) resolves it: in
    // docs/, `assets/x.png` is docs/assets/x.png, and the repository's is `../assets/x.png`.
    let path = if is_link {
        let joined = document.parent().unwrap_or(Path::new("")).join(word);
        normalize(&joined)?
    } else {
        word.to_owned()
    };
    ROOTS
        .iter()
        .any(|root| path.starts_with(root))
        .then_some(path)
}

/// `docs/../src/x` -> `src/x`; none when it climbs out of the repository.
fn normalize(path: &Path) -> Option<String> {
    let mut parts: Vec<String> = Vec::new();
    for component in path.components() {
        match component {
            std::path::Component::ParentDir => {
                parts.pop()?;
            }
            std::path::Component::Normal(part) => parts.push(part.to_string_lossy().into_owned()),
            _ => {}
        }
    }
    Some(parts.join("/"))
}

/// A placeholder the reader fills in: a path segment in capitals (`NAME`, `FILE.rs`; a
/// markdown file such as `README.md` is a name, not a placeholder).
fn is_placeholder(path: &str) -> bool {
    path.split('/').any(|segment| {
        let (stem, extension) = segment.split_once('.').unwrap_or((segment, ""));
        extension != "md"
            && stem.len() > 1
            && stem.chars().all(|c| c.is_ascii_uppercase() || c == '_')
    })
}

/// Whether `name` matches `pattern`, whose `*` stands for any run of characters.
fn matches_glob(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((head, tail)) => {
            name.starts_with(head)
                && (head.len()..=name.len())
                    .any(|at| name.is_char_boundary(at) && matches_glob(tail, &name[at..]))
        }
    }
}

/// Whether `path` (perhaps with `*` in its segments) names at least one thing that exists.
fn exists(root: &Path, path: &str) -> bool {
    let mut candidates = vec![root.to_path_buf()];
    for segment in path.trim_end_matches('/').split('/') {
        candidates = candidates
            .iter()
            .flat_map(|folder| {
                if segment.contains('*') {
                    std::fs::read_dir(folder)
                        .map(|entries| {
                            entries
                                .filter_map(Result::ok)
                                .filter(|entry| {
                                    matches_glob(segment, &entry.file_name().to_string_lossy())
                                })
                                .map(|entry| entry.path())
                                .collect::<Vec<_>>()
                        })
                        .unwrap_or_default()
                } else {
                    let next = folder.join(segment);
                    if next.exists() {
                        vec![next]
                    } else {
                        Vec::new()
                    }
                }
            })
            .collect();
    }
    !candidates.is_empty()
}

#[test]
fn every_path_the_documentation_names_exists() {
    let root = repository();
    let documents = documents();
    assert!(
        documents.iter().any(|d| d == Path::new("README.md")),
        "the README is checked"
    );
    let mut checked = 0;
    let mut missing = Vec::new();
    for document in &documents {
        let text = std::fs::read_to_string(root.join(document)).expect("a readable document");
        for (mention, is_link) in mentions(&text) {
            let Some(path) = repository_path(document, &mention, is_link) else {
                continue;
            };
            if is_placeholder(&path) {
                continue;
            }
            checked += 1;
            if !exists(&root, &path) {
                missing.push(format!("{}: `{mention}`", document.display()));
            }
        }
    }
    assert!(
        checked > 10,
        "only {checked} paths found: is the extraction broken?"
    );
    missing.sort();
    missing.dedup();
    assert!(
        missing.is_empty(),
        "paths named in the documentation that do not exist:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_extraction_finds_code_spans_links_globs_and_lines() {
    let text = "See `src/main.rs:12`, [the method](method.md#stage-2), `tests/hostile_*.rs`, \
                `cargo test --test src/x`, `src/cli/NAME.rs` and <https://example.org/src/a>.";
    let document = Path::new("docs/guide.md");
    let paths: Vec<String> = mentions(text)
        .into_iter()
        .filter_map(|(mention, is_link)| repository_path(document, &mention, is_link))
        .collect();
    assert_eq!(
        paths,
        [
            "src/main.rs",
            "tests/hostile_*.rs",
            "src/x",
            "src/cli/NAME.rs",
            "docs/method.md"
        ]
    );
    assert!(is_placeholder("src/cli/NAME.rs"));
    assert!(!is_placeholder("src/cli/mod.rs"));
    assert!(!is_placeholder("docs/README.md"));
    let root = repository();
    assert!(exists(&root, "tests/hostile_*.rs"));
    assert!(exists(&root, "sessions/*/"));
    assert!(!exists(&root, "tests/no_such_*.rs"));
    assert!(!exists(&root, "src/no_such_module.rs"));
}
