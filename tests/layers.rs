//! The library's dependency order: every module under src/ uses only the modules
//! listed before it in the numbered layer list of src/lib.rs's doc (a module may use
//! itself). References are read as text: every `crate::NAME` in code (comments and
//! `#[cfg(test)]` modules left out), and the names inside `use crate::{...}` groups.
//! A test module may use anything; a doc link to a higher layer is not an import.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The layer list of src/lib.rs: `//! N. [`name`]...` lines, and further
/// `[`name`]` links on the same line (modules of one layer), in order.
fn layers(lib: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for line in lib.lines() {
        let Some(rest) = line.trim_start().strip_prefix("//!") else {
            continue;
        };
        let rest = rest.trim_start();
        let Some((number, tail)) = rest.split_once(". ") else {
            continue;
        };
        if number.is_empty() || !number.chars().all(|c| c.is_ascii_digit()) {
            continue;
        }
        let names: Vec<String> = tail
            .split("[`")
            .skip(1)
            .filter_map(|piece| piece.split_once("`]").map(|(name, _)| name.to_string()))
            .filter(|name| name.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
            .collect();
        out.push(names);
    }
    out
}

/// The code of a source file without comments and without its `#[cfg(test)]` module.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules `code` refers to through `crate::`.
fn references(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.push(name);
                }
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.push(name);
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_module_uses_only_the_layers_below_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let order = layers(&lib);
    assert!(order.len() >= 10, "the layer list of lib.rs: {order:?}");
    let rank: BTreeMap<String, usize> = order
        .iter()
        .enumerate()
        .flat_map(|(i, names)| names.iter().map(move |n| (n.clone(), i)))
        .collect();
    // Every module lib.rs declares is in the list.
    for line in lib.lines() {
        if let Some(name) = line.strip_prefix("pub mod ") {
            let name = name.trim_end_matches(';');
            assert!(
                rank.contains_key(name),
                "module {name} is declared in lib.rs but not in its layer list"
            );
        }
    }
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut violations = Vec::new();
    for file in files {
        let relative = file.strip_prefix(&src).unwrap();
        let top = relative
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        let Some(&own) = rank.get(&top) else {
            continue; // lib.rs, main.rs and the binary's modules
        };
        let text = std::fs::read_to_string(&file).unwrap();
        for used in references(&code(&text)) {
            if used == top {
                continue;
            }
            match rank.get(&used) {
                Some(&r) if r < own => {}
                Some(_) => violations.push(format!(
                    "{} (layer {}) uses {used} (layer {})",
                    relative.display(),
                    own + 1,
                    rank[&used] + 1
                )),
                None => violations.push(format!(
                    "{} uses crate::{used}, which is in no layer",
                    relative.display()
                )),
            }
        }
    }
    violations.sort();
    violations.dedup();
    assert!(
        violations.is_empty(),
        "imports against the layer order of lib.rs:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_reader_of_references_sees_groups_paths_and_skips_comments() {
    let text = "use crate::a::B;\n// crate::z is a comment\nuse crate::{b, c::D};\nfn f() { crate::d::e(); }\n#[cfg(test)]\nmod tests { use crate::y; }";
    let mut refs = references(&code(text));
    refs.sort();
    assert_eq!(refs, ["a", "b", "c", "d"]);
    let lib = "//! 1. [`a`]: x\n//! 2. [`b`], [`c`]: y\n//! not a layer [`z`]\n";
    assert_eq!(
        layers(lib),
        vec![vec!["a".to_string()], vec!["b".into(), "c".into()]]
    );
}
