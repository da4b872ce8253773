//! The layers of vd-sim's library source (docs/DESIGN.md §8.1), checked on the source text:
//! every top-level module names only the modules below it (`crate::<module>` paths, doc links
//! included; test code excluded), so the imports run one way and no module reaches, directly or
//! through others, a module that reaches it back. The binary (`src/bin/vd-sim/`) is a client of
//! the public API and is not scanned.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom first: a module may name the modules of the layers below its own.
const LAYERS: &[&[&str]] = &[
    &["error"],
    &["names", "toml_io"],
    &["plant"],
    &["record", "scenario", "controller"],
    &["config"],
    &["flight"],
    &["mcap_log", "report"],
    &["batch", "sitl"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// `crate::<name>` paths in the non-test code of every file below `dir`, by top-level module.
fn references(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                // `src/bin/`: the `vd-sim` binary, its own crate over the library's public API
                if path != src.join("bin") {
                    stack.push(path);
                }
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap();
            let first = rel
                .components()
                .next()
                .unwrap()
                .as_os_str()
                .to_string_lossy();
            let top = first.trim_end_matches(".rs").to_string();
            if top == "lib" || top == "main" || rel.ends_with("tests.rs") {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            let names = out.entry(top.clone()).or_default();
            for line in code.lines() {
                let line = line.trim_start();
                // in comments only intra-doc links count (`[`crate::x`]`, `](crate::x)`)
                let patterns: &[&str] = if line.starts_with("//") {
                    &["[`crate::", "(crate::"]
                } else {
                    &["crate::"]
                };
                for pattern in patterns {
                    let mut rest = line;
                    while let Some(i) = rest.find(pattern) {
                        rest = &rest[i + pattern.len()..];
                        let name: String = rest
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '{')
                            .collect();
                        if name != top {
                            names.insert(name);
                        }
                    }
                }
            }
        }
    }
    out
}

#[test]
fn modules_import_only_the_layers_below_them() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let refs = references(&src);
    let mut errors = Vec::new();
    for (module, names) in &refs {
        let Some(own) = layer_of(module) else {
            errors.push(format!("`{module}` is in no layer of LAYERS"));
            continue;
        };
        for name in names {
            match layer_of(name) {
                Some(l) if l < own => {}
                Some(_) => errors.push(format!("`{module}` names `crate::{name}`, not below it")),
                None => errors.push(format!(
                    "`{module}` names `crate::{name}`: name a module of a lower layer, not a \
                     re-export of the crate root"
                )),
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    // every layer's modules exist
    for module in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(refs.contains_key(*module), "no module `{module}` in src/");
    }
}
