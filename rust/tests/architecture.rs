//! The crate's layering, checked on its source: every import between the crate's top-level
//! modules points down (the graph has no cycle), the agents never import the env (they act
//! on a `Situation`, which the env builds), and no Rust source file grows past ~700 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("rust")
}

/// The source without its unit-test module and comments (tests may reach anywhere).
fn code_of(source: &str) -> String {
    let source = match source.find("#[cfg(test)]\nmod tests") {
        Some(i) => &source[..i],
        None => source,
    };
    source.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The top-level crate modules each top-level module names through `crate::`.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel.iter().next().unwrap().to_string_lossy().trim_end_matches(".rs").to_string();
        if top == "lib" || top == "python" || file.ends_with("tests.rs") {
            continue; // the crate root and the bindings sit above everything; unit tests
                      // (a `tests.rs` module) may reach anywhere
        }
        let code = code_of(&fs::read_to_string(&file).unwrap());
        let targets = graph.entry(top.clone()).or_default();
        for (i, _) in code.match_indices("crate::") {
            let rest = &code[i + "crate::".len()..];
            if let Some(braces) = rest.strip_prefix('{') {
                let inner = &braces[..braces.find('}').unwrap_or(braces.len())];
                for name in inner.split(',') {
                    let name = name.trim().split("::").next().unwrap_or("").trim();
                    if !name.is_empty()
                        && name != top
                        && name.chars().all(|c| c.is_ascii_lowercase() || c == '_')
                    {
                        targets.insert(name.to_string());
                    }
                }
            } else {
                let name: String =
                    rest.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
                if !name.is_empty() && name != top {
                    targets.insert(name);
                }
            }
        }
    }
    graph
}

#[test]
fn the_module_import_graph_has_no_cycle() {
    let graph = imports();
    assert!(graph.len() > 10, "found only {graph:?}");
    // Depth-first search; a back edge is a cycle.
    fn visit<'g>(
        node: &'g str,
        graph: &'g BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<&'g str, bool>,
        stack: &mut Vec<&'g str>,
    ) {
        match state.get(node) {
            Some(true) => {
                let from = stack.iter().position(|n| *n == node).unwrap();
                panic!("import cycle: {} -> {node}", stack[from..].join(" -> "));
            }
            Some(false) => return,
            None => {}
        }
        state.insert(node, true);
        stack.push(node);
        for next in graph.get(node).into_iter().flatten() {
            visit(next, graph, state, stack);
        }
        stack.pop();
        state.insert(node, false);
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        visit(node, &graph, &mut state, &mut Vec::new());
    }
}

#[test]
fn the_agents_import_no_env_school_or_scenario() {
    let graph = imports();
    let agents = &graph["agents"];
    for above in ["env", "school", "scenario", "vec_env", "rollout", "imitation"] {
        assert!(!agents.contains(above), "agents/ imports crate::{above}: {agents:?}");
    }
    // The generic schema machinery sits at the bottom: nothing but the error type.
    assert!(graph["schema"].iter().all(|m| m == "error"), "schema imports {:?}", graph["schema"]);
}

#[test]
fn no_rust_source_file_is_over_700_lines() {
    let mut files = Vec::new();
    rust_files(&root(), &mut files);
    rust_files(&root().join("../examples"), &mut files);
    let long: Vec<String> = files
        .iter()
        .map(|f| (f, fs::read_to_string(f).unwrap().lines().count()))
        .filter(|(_, n)| *n > 700)
        .map(|(f, n)| format!("{} ({n} lines)", f.display()))
        .collect();
    assert!(long.is_empty(), "split by concern: {long:?}");
}
