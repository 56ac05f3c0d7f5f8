//! The import graph of ARCHITECTURE.md holds: every `crate::` path in the library's
//! sources points to a lower layer (or inside its own top-level module), so there is no
//! circle and no upward arrow. Reads the sources; runs in milliseconds.

use std::path::{Path, PathBuf};

/// The layers of ARCHITECTURE.md, bottom (0) up; the longest matching module path wins.
const LAYERS: &[(&str, u32)] = &[
    ("error", 0),
    ("random", 1),
    ("progress", 1),
    ("settings", 1),
    ("transfer", 1),
    ("scene", 2),
    ("image", 2),
    ("interop", 3),
    ("raster", 3),
    ("study::metrics", 3),
    ("study::flip", 3),
    ("rsm", 4),
    ("shading", 5),
    ("gather", 6),
    ("trace", 6),
    ("render", 7),
    ("export::import", 7),
    ("compare", 8),
    ("export", 8),
    ("study", 8),
    ("conform", 8),
];

/// Inside `rsm`, the order of its submodules (each imports only earlier ones).
const RSM_ORDER: &[&str] = &["faces", "frame", "cube", "shadow"];

fn layer(module: &str) -> Option<(u32, usize)> {
    LAYERS
        .iter()
        .filter(|(m, _)| module == *m || module.starts_with(&format!("{m}::")))
        .max_by_key(|(m, _)| m.len())
        .map(|&(m, l)| (l, m.len()))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file (`src/rsm/cube.rs` is `rsm::cube`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("under src");
    let mut parts: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.join("::")
}

/// The module paths named by `crate::a::b` in the code (not the comments) of `text`, before
/// its unit tests.
fn imports(text: &str) -> Vec<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or(text);
    let mut out = Vec::new();
    for line in code.lines() {
        let line = line.trim_start();
        if line.starts_with("//") {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let path: String = rest
                .chars()
                .take_while(|c| c.is_ascii_lowercase() || *c == '_' || *c == ':')
                .collect();
            let after = &rest[path.len()..];
            let path = path.trim_end_matches(':').to_string();
            // `crate::a::{b, c}`: the modules `a::b` and `a::c` (items read as modules
            // only where they name one; `a` itself otherwise).
            if let Some(group) = after.strip_prefix('{') {
                let inner = group.split('}').next().unwrap_or("");
                for name in inner.split(',').map(str::trim) {
                    let name = name.split_whitespace().next().unwrap_or("");
                    if name.is_empty() || name == "self" {
                        out.push(path.clone());
                    } else if name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
                        out.push(format!("{path}::{name}"));
                    } else {
                        out.push(path.clone());
                    }
                }
            } else if !path.is_empty() {
                out.push(path);
            }
        }
    }
    out
}

#[test]
fn every_import_points_down() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut wrong = Vec::new();
    for file in &files {
        let from = module_of(&src, file);
        // The program (`main.rs` and its `cmd` modules) is a crate of its own above the
        // library: it reaches the library only through `rsm_reference::`.
        if from == "main" || from == "lib" || from == "cmd" || from.starts_with("cmd::") {
            continue;
        }
        let Some((from_layer, _)) = layer(&from) else {
            wrong.push(format!("{from}: not in the table of layers"));
            continue;
        };
        let text = std::fs::read_to_string(file).expect("a readable source");
        for to in imports(&text) {
            let top = |m: &str| m.split("::").next().unwrap_or("").to_string();
            if top(&to) == top(&from) {
                // Inside `rsm`, the submodules' own order.
                let sub = |m: &str| m.split("::").nth(1).map(str::to_string);
                if top(&from) == "rsm"
                    && let (Some(a), Some(b)) = (sub(&from), sub(&to))
                {
                    let pos = |s: &str| RSM_ORDER.iter().position(|x| *x == s);
                    if let (Some(i), Some(j)) = (pos(&a), pos(&b))
                        && j > i
                    {
                        wrong.push(format!("{from} -> {to}: against rsm's order"));
                    }
                }
                continue;
            }
            match layer(&to) {
                Some((to_layer, _)) if to_layer < from_layer => {}
                Some((to_layer, _)) => wrong.push(format!(
                    "{from} (layer {from_layer}) -> {to} (layer {to_layer})"
                )),
                None => wrong.push(format!("{from} -> {to}: not in the table of layers")),
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against ARCHITECTURE.md:\n{}",
        wrong.join("\n")
    );
}
