//! The module layers of CONTRIBUTING.md, checked: no module of `src/` names one above it, and
//! the modules' graph has no cycle. A new top-level module must be given its layer here. And
//! the build's: the chores (`cargo xtask`) reuse the tests' build of every crate they share.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each top-level module of the library and its layer (0: the crates under `crates/`); `cli`
/// is the binary's.
const LAYERS: &[(&str, u32)] = &[
    ("serve", 0),
    ("double_double", 1),
    ("mesh", 1),
    ("shader", 1),
    ("weave", 1),
    ("phase", 1),
    ("points", 1),
    ("scene", 1),
    ("scene_file", 1),
    ("gpu", 1),
    ("source", 2),
    ("measure", 2),
    ("check", 2),
    ("robustness", 2),
    ("turntable", 2),
    ("bake", 2),
    ("github", 2),
    ("app", 3),
    ("web", 3),
    ("bench", 3),
    ("cli", 3),
];

fn layer(module: &str) -> u32 {
    LAYERS
        .iter()
        .find(|(name, _)| *name == module)
        .unwrap_or_else(|| panic!("module `{module}` has no layer in tests/suite/layers.rs"))
        .1
}

/// The top-level modules a source text names through `crate::`, in paths and in grouped
/// imports (`use crate::{a::X, b}`); comment lines do not count.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let code: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
            .collect()
    };
    let mut refs = BTreeSet::new();
    for (at, _) in code.match_indices("crate::") {
        let rest = &code[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            refs.extend(group.split(',').map(|p| ident(p.trim())));
        } else {
            refs.insert(ident(rest));
        }
    }
    refs.remove("");
    refs
}

/// Top-level module -> the modules it names, over every file of `src/` but the roots.
fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    fn walk(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, files);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let top = top.trim_end_matches(".rs").to_string();
        if top == "lib" || top == "main" {
            continue;
        }
        let refs = crate_refs(&std::fs::read_to_string(&file).unwrap());
        let entry = graph.entry(top.clone()).or_default();
        entry.extend(refs.into_iter().filter(|r| *r != top));
    }
    graph
}

#[test]
fn the_reader_finds_paths_and_grouped_imports_but_not_comments() {
    let text = "use crate::gpu::Renderer;\nuse crate::{scene::Scene, shader};\n// crate::app\nlet x = crate::measure::median(&v);";
    let refs: Vec<String> = crate_refs(text).into_iter().collect();
    assert_eq!(refs, ["gpu", "measure", "scene", "shader"]);
}

#[test]
fn no_module_names_one_above_it() {
    let graph = module_graph();
    assert!(graph.len() >= 15, "read only {:?}", graph.keys());
    let mut upward = Vec::new();
    for (module, refs) in &graph {
        for r in refs {
            if layer(r) > layer(module) {
                upward.push(format!(
                    "{module} (layer {}) uses {r} (layer {})",
                    layer(module),
                    layer(r)
                ));
            }
        }
    }
    assert!(upward.is_empty(), "{upward:#?}");
}

#[test]
fn the_modules_form_no_cycle() {
    let mut graph = module_graph();
    // Kahn's algorithm: take modules that name nothing left, until none can be taken.
    loop {
        let leaves: Vec<String> = graph
            .iter()
            .filter(|(_, refs)| refs.iter().all(|r| !graph.contains_key(r)))
            .map(|(m, _)| m.clone())
            .collect();
        if leaves.is_empty() {
            break;
        }
        for leaf in leaves {
            graph.remove(&leaf);
        }
    }
    assert!(
        graph.is_empty(),
        "modules in a cycle, or naming one: {graph:#?}"
    );
}

/// Each crate `cargo tree` finds for `packages` over the dependency kinds `edges`, with its
/// features, as `name vX.Y.Z|feature,...`: a line for each set a crate is compiled with (for
/// the target and for the build's macros).
fn compiled_with(packages: &str, edges: &str) -> BTreeSet<String> {
    let o = std::process::Command::new(env!("CARGO"))
        .arg("tree")
        .args([
            packages,
            "-e",
            edges,
            "--no-dedupe",
            "--prefix",
            "none",
            "--offline",
        ])
        .args(["--format", "{p}|{f}"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| l.replace(" (*)", ""))
        .collect()
}

/// Cargo picks features per command, so `cargo xtask` (xtask's graph alone) and `cargo test
/// --workspace` (every member, with the tests' dependencies) would compile a crate twice
/// wherever the app turns on a feature the chores do not: each crate of the chores must be
/// compiled with a feature set the tests' build has too (xtask/Cargo.toml lists the features
/// that make it so).
#[test]
fn the_chores_reuse_the_tests_build_of_every_crate() {
    let chores = compiled_with("--package=xtask", "normal,build");
    let tests = compiled_with("--workspace", "normal,build,dev");
    let apart: Vec<&String> = chores.difference(&tests).collect();
    assert!(
        apart.is_empty(),
        "compiled for the chores with other features than for the tests (add the tests' \
         features to xtask/Cargo.toml):\n{}",
        apart
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );
}
