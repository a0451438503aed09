//! The library's layering, as `src/lib.rs` states it, checked over the
//! source: each top-level module names (`crate::…`) only modules before it
//! in [`LAYERS`], and no two files of one folder name each other
//! (`super::…`), so that every module can be read, tested and changed
//! without the ones that build on it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// `src/lib.rs`'s modules, lowest first: the order its doc gives.
const LAYERS: [&str; 21] = [
    "geometry",
    "fsutil",
    "photo",
    "stats",
    "parallel",
    "marker",
    "patches",
    "measure",
    "estimate",
    "site",
    "model",
    "model_file",
    "tune",
    "inference",
    "synth",
    "survey",
    "dataset",
    "evaluate",
    "train",
    "view",
    "app",
];

const SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src");

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without its comments, so that a doc link or a word in
/// prose is not taken for a use.
fn code(path: &Path) -> String {
    code_text_without_comments(&std::fs::read_to_string(path).unwrap())
}

fn code_text_without_comments(text: &str) -> String {
    text.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

fn identifier(text: &str) -> String {
    text.trim_start().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
}

/// The first identifier of each item of a `{a, b::c, d::{e, f}}` group
/// that `text` starts with.
fn group_heads(text: &str) -> Vec<String> {
    let (mut depth, mut item_start, mut heads) = (0, 1, Vec::new());
    for (i, c) in text.char_indices() {
        match c {
            '{' => depth += 1,
            '}' | ',' if depth == 1 => {
                heads.push(identifier(&text[item_start..i]));
                item_start = i + 1;
                if c == '}' {
                    break;
                }
            }
            '}' => depth -= 1,
            _ => {}
        }
    }
    heads
}

/// Every module named right after `prefix` in `code` (`prefix::name…` or
/// `prefix::{name, other…}`).
fn names_after(code: &str, prefix: &str) -> BTreeSet<String> {
    code.match_indices(prefix)
        .filter(|(i, _)| !code[..*i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':'))
        .flat_map(|(i, _)| {
            let rest = &code[i + prefix.len()..];
            if rest.starts_with('{') { group_heads(rest) } else { vec![identifier(rest)] }
        })
        .filter(|n| !n.is_empty() && n != "self")
        .collect()
}

/// The top-level module a file of `src/` belongs to (`None`: lib.rs and the
/// two faces' entry points, main.rs and bin/).
fn top_module(path: &Path) -> Option<String> {
    let rel = path.strip_prefix(SRC).unwrap();
    let first = rel.components().next()?.as_os_str().to_str()?.trim_end_matches(".rs").to_owned();
    (!["lib", "main", "bin"].contains(&first.as_str())).then_some(first)
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let mut files = Vec::new();
    rust_files(Path::new(SRC), &mut files);
    let rank: BTreeMap<&str, usize> = LAYERS.iter().enumerate().map(|(i, m)| (*m, i)).collect();
    let mut wrong = Vec::new();
    for path in &files {
        let Some(module) = top_module(path) else { continue };
        let Some(&own) = rank.get(module.as_str()) else { continue };
        for used in names_after(&code(path), "crate::") {
            if let Some(&r) = rank.get(used.as_str())
                && r > own
            {
                wrong.push(format!("{} uses {used}", path.strip_prefix(SRC).unwrap().display()));
            }
        }
    }
    let modules: BTreeSet<String> = files.iter().filter_map(|p| top_module(p)).collect();
    let layers: BTreeSet<String> = LAYERS.iter().map(|m| m.to_string()).collect();
    assert_eq!(modules, layers, "src/'s modules and the layers listed here differ: give a new module its layer");
    assert!(wrong.is_empty(), "uses of a higher layer:\n{}", wrong.join("\n"));
}

#[test]
fn no_two_files_of_a_folder_use_each_other() {
    let mut files = Vec::new();
    rust_files(Path::new(SRC), &mut files);
    // For every file but mod.rs: the siblings it names through `super::`.
    let mut uses: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    for path in files.iter().filter(|p| p.file_name().unwrap() != "mod.rs") {
        uses.insert(path.clone(), names_after(&code(path), "super::"));
    }
    let mut pairs = Vec::new();
    for (path, names) in &uses {
        let stem = path.file_stem().unwrap().to_str().unwrap();
        for name in names {
            let sibling = path.with_file_name(format!("{name}.rs"));
            if uses.get(&sibling).is_some_and(|theirs| theirs.contains(stem)) && stem < name.as_str() {
                pairs.push(format!("{} ⇄ {name}.rs", path.strip_prefix(SRC).unwrap().display()));
            }
        }
    }
    assert!(pairs.is_empty(), "files that use each other:\n{}", pairs.join("\n"));
}

#[test]
fn the_scan_sees_uses_in_paths_and_braces_but_not_in_comments() {
    let text = "use crate::geometry::Point;\nuse super::{stats::{A, B}, table as t, self};\nlet x = crate::measure::Roi::new();";
    let set = |names: &[&str]| names.iter().map(|n| n.to_string()).collect::<BTreeSet<_>>();
    assert_eq!(names_after(text, "crate::"), set(&["geometry", "measure"]));
    assert_eq!(names_after(text, "super::"), set(&["stats", "table"]));
    assert!(names_after(&code_text_without_comments("// crate::app::x\nlet y = 1;"), "crate::").is_empty());
}
