//! The documents name what exists: every path of ARCHITECTURE.md's code map is a file or
//! folder of the repository, and the document stays a map (at most about 15 kB).

use std::path::{Path, PathBuf};

/// The paths of the code map (the first fenced block after `## Code map`): each line's first
/// word, nested under the nearest less indented line that names a folder (`src/` then
/// `  schema/` is `src/schema/`).
fn code_map_paths(text: &str) -> Vec<PathBuf> {
    let start = text
        .find("## Code map")
        .expect("ARCHITECTURE.md has a code map");
    let block = text[start..]
        .split("```")
        .nth(1)
        .expect("the code map is a fenced block");
    let mut stack: Vec<(usize, PathBuf)> = Vec::new();
    let mut paths = Vec::new();
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        let indent = line.len() - line.trim_start().len();
        let word = line.split_whitespace().next().unwrap_or_default();
        while stack.last().is_some_and(|(i, _)| *i >= indent) {
            stack.pop();
        }
        let path = match stack.last() {
            Some((_, dir)) => dir.join(word),
            None => PathBuf::from(word),
        };
        if word.ends_with('/') {
            stack.push((indent, path.clone()));
        }
        paths.push(path);
    }
    paths
}

#[test]
fn every_path_of_the_code_map_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let paths = code_map_paths(&text);
    assert!(paths.len() >= 20, "{paths:?}");
    let missing: Vec<&PathBuf> = paths.iter().filter(|p| !root.join(p).exists()).collect();
    assert!(
        missing.is_empty(),
        "the code map names missing paths: {missing:?}"
    );
    assert!(
        text.len() <= 16_000,
        "ARCHITECTURE.md is {} bytes: numbers and tuning belong in docs/PERFORMANCE.md",
        text.len()
    );
}

/// The reader of the code map nests folders and resets at lower indents (so that the test
/// above can fail).
#[test]
fn code_map_lines_nest_under_their_folders() {
    let text = "## Code map\n\n```\nsrc/   core\n  sim/   solvers\n    mod.rs   x\n  lib.rs   y\ncli/   z\n```\n";
    let p = code_map_paths(text);
    let want = ["src/", "src/sim/", "src/sim/mod.rs", "src/lib.rs", "cli/"];
    assert_eq!(p, want.iter().map(PathBuf::from).collect::<Vec<_>>());
}
