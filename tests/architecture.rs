//! The dependency order `ARCHITECTURE.md` writes down holds: every top-level module of `src/` uses only
//! modules on the lines above its own (no cycles, no library module reaching into `cli`), and every module
//! is placed in the order.
mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The order block of `ARCHITECTURE.md`: one line per layer, modules of a layer separated by spaces.
fn layers() -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(common::root().join("ARCHITECTURE.md")).unwrap();
    let block = text
        .split("```order\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("ARCHITECTURE.md has an ```order block");
    block
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

/// The top-level modules of `src/` (files and folders, without `lib` and `main`).
fn modules() -> BTreeSet<String> {
    std::fs::read_dir(common::root().join("src"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            let name = p.file_stem()?.to_string_lossy().to_string();
            (p.is_dir() || p.extension().is_some_and(|x| x == "rs")).then_some(name)
        })
        .filter(|n| n != "lib" && n != "main")
        .collect()
}

/// Every `.rs` file under `path`.
fn sources(path: &Path, out: &mut Vec<std::path::PathBuf>) {
    if path.is_dir() {
        for e in std::fs::read_dir(path).unwrap() {
            sources(&e.unwrap().path(), out);
        }
    } else if path.extension().is_some_and(|x| x == "rs") {
        out.push(path.to_path_buf());
    }
}

/// The top-level modules that the code (not the comments) of `module` names as `crate::NAME`, in a path
/// or in a `crate::{a, b}` group.
fn uses(module: &str, known: &BTreeSet<String>) -> BTreeSet<String> {
    let src = common::root().join("src");
    let mut files = Vec::new();
    let dir = src.join(module);
    if dir.is_dir() {
        sources(&dir, &mut files);
    } else {
        files.push(src.join(format!("{module}.rs")));
    }
    let mut found = BTreeSet::new();
    for f in files {
        for line in std::fs::read_to_string(&f).unwrap().lines() {
            let code = line.split("//").next().unwrap_or("");
            for (k, _) in code.match_indices("crate::") {
                let rest = &code[k + "crate::".len()..];
                let names: Vec<&str> = match rest.strip_prefix('{') {
                    Some(group) => group
                        .split('}')
                        .next()
                        .unwrap_or("")
                        .split(',')
                        .map(|s| s.trim().split("::").next().unwrap_or(""))
                        .collect(),
                    None => vec![rest
                        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .next()
                        .unwrap_or("")],
                };
                for n in names {
                    if n != module && known.contains(n) {
                        found.insert(n.to_string());
                    }
                }
            }
        }
    }
    found
}

#[test]
fn every_module_uses_only_modules_above_it_in_the_architecture_order() {
    let layers = layers();
    let rank: BTreeMap<String, usize> = layers
        .iter()
        .enumerate()
        .flat_map(|(k, l)| l.iter().map(move |m| (m.clone(), k)))
        .collect();
    let known = modules();
    let unplaced: Vec<&String> = known.iter().filter(|m| !rank.contains_key(*m)).collect();
    assert!(
        unplaced.is_empty(),
        "modules missing from ARCHITECTURE.md's order: {unplaced:?}"
    );
    let stale: Vec<&String> = rank.keys().filter(|m| !known.contains(*m)).collect();
    assert!(
        stale.is_empty(),
        "ARCHITECTURE.md names modules src/ lacks: {stale:?}"
    );
    let mut wrong = Vec::new();
    for m in &known {
        for u in uses(m, &known) {
            if rank[&u] >= rank[m] {
                wrong.push(format!("{m} uses {u}"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "uses against the order of ARCHITECTURE.md:\n{}",
        wrong.join("\n")
    );
    // the check can fail: the command line uses the library below it
    assert!(uses("cli", &known).contains("task"));
}
