//! ARCHITECTURE.md's code map is true to the code: every module file of the workspace's crates
//! is named there (`name`, `name.rs`, `dir/name.rs` or `name/`, in backticks), so a new module
//! cannot land without its line in the map.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The name a reader looks a file up by: its stem, or its folder's name for a `mod.rs`;
/// `None` for a crate root.
fn module_name(path: &Path) -> Option<String> {
    let stem = path.file_stem()?.to_str()?;
    match stem {
        "lib" | "main" => None,
        "mod" => path.parent()?.file_name()?.to_str().map(str::to_string),
        s => Some(s.to_string()),
    }
}

#[test]
fn every_module_is_in_the_code_map() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let map = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let mut files = Vec::new();
    for krate in ["mow-core", "mow-policy", "mow-train", "firmware-sim"] {
        rust_files(&root.join(krate).join("src"), &mut files);
    }
    assert!(files.len() > 30, "the crates' sources were found: {}", files.len());
    let missing: Vec<String> = files
        .iter()
        .filter_map(|f| module_name(f).map(|m| (f, m)))
        .filter(|(_, m)| {
            let names = [format!("`{m}`"), format!("/{m}.rs`"), format!("`{m}.rs`"), format!("{m}/`")];
            !names.iter().any(|n| map.contains(n.as_str()))
        })
        .map(|(f, m)| format!("{} (as `{m}`)", f.strip_prefix(root).unwrap().display()))
        .collect();
    assert!(missing.is_empty(), "ARCHITECTURE.md's code map lacks: {missing:#?}");
}
