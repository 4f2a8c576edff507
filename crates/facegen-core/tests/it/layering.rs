//! The import structure of facegen-core: every module imports only modules below it in the
//! stage order, so there are no cycles. Read from the source as text (`use crate::...` and
//! `crate::module::...` paths outside comments and outside the `#[cfg(test)]` tail of a file);
//! names re-exported at the crate root (`crate::{Error, Mix}`) count as imports of the module
//! that defines them. `cargo test -p facegen-core --test it layering -- --nocapture` prints
//! the picture.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The stage order, lowest first: shared pieces, then read -> align -> embed -> map ->
/// decompose -> geometry / head -> the model -> synthesize -> evaluate -> estimate -> train
/// (which runs the stages; estimation does not need it) -> crossval -> rig -> export.
const ORDER: &[&str] = &[
    "par",
    "error",
    "fs",
    "memory",
    "spill",
    "mesh",
    "kernel",
    "config",
    "dataset",
    "read",
    "align",
    "embed",
    "map",
    "decompose",
    "geometry",
    "head",
    "model",
    "synthesize",
    "evaluate",
    "estimate",
    "train",
    "crossval",
    "rig",
    "export",
];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`.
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

/// The top-level module a file belongs to (`read/obj.rs` -> `read`).
fn module_of(path: &Path) -> String {
    let relative = path.strip_prefix(src()).unwrap();
    let first = relative.components().next().unwrap().as_os_str();
    first.to_str().unwrap().trim_end_matches(".rs").to_owned()
}

/// The code of a file without comments and without its `#[cfg(test)]` tail.
fn code(text: &str) -> String {
    let mut out = String::new();
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("#[cfg(test)]") {
            break;
        }
        if !trimmed.starts_with("//") {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// Names the crate root re-exports, and the module each comes from (`Mix` -> `synthesize`).
fn root_names() -> BTreeMap<String, String> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let mut names = BTreeMap::new();
    for statement in lib.split(';') {
        let Some(rest) = statement.trim().strip_prefix("pub use ") else {
            continue;
        };
        let (module, items) = rest.split_once("::").unwrap();
        for item in items.trim_matches(|c| c == '{' || c == '}').split(',') {
            let item = item.trim().rsplit("::").next().unwrap().trim();
            if !item.is_empty() {
                names.insert(item.to_owned(), module.to_owned());
            }
        }
    }
    names
}

/// The modules `code` imports through `crate::`.
fn imports(code: &str, roots: &BTreeMap<String, String>) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        rest = &rest[at + "crate::".len()..];
        let names: Vec<&str> = if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap();
            group[..end].split(',').collect()
        } else {
            vec![rest]
        };
        for name in names {
            let ident: String = name
                .trim()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if let Some(module) = roots.get(&ident) {
                found.insert(module.clone());
            } else if !ident.is_empty() && ident.chars().all(|c| c.is_lowercase() || c == '_') {
                found.insert(ident);
            }
        }
    }
    found
}

#[test]
fn every_module_imports_only_modules_below_it() {
    let roots = root_names();
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let module = module_of(file);
        if module == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(file).unwrap();
        let mut found = imports(&code(&text), &roots);
        found.remove(&module);
        graph.entry(module).or_default().extend(found);
    }
    let rank = |m: &str| ORDER.iter().position(|x| *x == m);
    let mut wrong = Vec::new();
    for (module, uses) in &graph {
        let Some(r) = rank(module) else {
            wrong.push(format!(
                "{module} is not in the stage order (add it to ORDER)"
            ));
            continue;
        };
        println!(
            "{module:>10} -> {}",
            uses.iter().cloned().collect::<Vec<_>>().join(", ")
        );
        for used in uses {
            match rank(used) {
                Some(u) if u < r => {}
                Some(_) => wrong.push(format!("{module} imports {used}, which is not below it")),
                None => wrong.push(format!("{module} imports {used}, which is not a module")),
            }
        }
    }
    assert!(wrong.is_empty(), "import structure:\n{}", wrong.join("\n"));
    assert!(
        graph.len() >= 15,
        "only {} modules found: is the scan broken?",
        graph.len()
    );
}

#[test]
fn the_scan_sees_imports_in_each_form() {
    let roots: BTreeMap<String, String> = [("Mix".to_owned(), "synthesize".to_owned())].into();
    let code = code(
        "use crate::model::Model;\nuse crate::{Error, Mix};\nlet x = crate::geometry::f();\n\
         // crate::train\n#[cfg(test)]\nuse crate::estimate;\n",
    );
    let found = imports(&code, &roots);
    let want: BTreeSet<String> = ["model", "synthesize", "geometry"].map(String::from).into();
    assert_eq!(found, want);
}
