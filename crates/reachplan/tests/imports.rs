//! The imports point one way: no module of the library or the CLI imports a module that
//! (transitively) imports it back.
//!
//! Read from the sources: every `crate::…`, `super::…` and `self::…` path outside comments and
//! strings (grouped `use` items included) is an edge from the file's module to the longest known
//! module that the path names. Two graphs must be acyclic:
//! - the top-level modules of each crate (the library's stages, the CLI's `cmd`), with the crate
//!   root left out (it only declares modules and re-exports);
//! - for every module, its child modules (edges between two children, either end possibly inside
//!   a child's own sub-tree), so that siblings such as `cmd::plan` and `cmd::compare` never
//!   import each other in a circle. A parent and its own children are one unit: `super::`
//!   helpers used by a child are not a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`["plan", "config"]`) of a source file under `src`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_string());
    }
    parts
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The text with comments, string and char literals blanked out.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'r' && (b[i..].starts_with(b"r\"") || b[i..].starts_with(b"r#")) {
            let hashes = b[i + 1..].iter().take_while(|&&c| c == b'#').count();
            let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
            i += 2 + hashes;
            while i < b.len() && !b[i..].starts_with(&close) {
                i += 1;
            }
            i += close.len();
            out.push_str("\"\"");
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

fn ident_at(s: &[u8], mut i: usize) -> (String, usize) {
    let start = i;
    while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_') {
        i += 1;
    }
    (String::from_utf8_lossy(&s[start..i]).into_owned(), i)
}

fn skip_ws(s: &[u8], mut i: usize) -> usize {
    while i < s.len() && s[i].is_ascii_whitespace() {
        i += 1;
    }
    i
}

/// The paths a `::`-path starting at `i` names (a `{…}` group gives one path per item), each as
/// its segments; appended to `prefix`.
fn paths_at(s: &[u8], i: usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
    let i = skip_ws(s, i);
    if i < s.len() && s[i] == b'{' {
        // Items at depth one.
        let mut j = i + 1;
        loop {
            j = skip_ws(s, j);
            if j >= s.len() || s[j] == b'}' {
                return;
            }
            let start = j;
            let mut depth = 0;
            while j < s.len() && !(depth == 0 && (s[j] == b',' || s[j] == b'}')) {
                match s[j] {
                    b'{' => depth += 1,
                    b'}' => depth -= 1,
                    _ => {}
                }
                j += 1;
            }
            paths_at(s, start, prefix.clone(), out);
            if j < s.len() && s[j] == b',' {
                j += 1;
            }
        }
    }
    let (id, j) = ident_at(s, i);
    if id.is_empty() {
        out.push(prefix);
        return;
    }
    let mut p = prefix;
    if id != "self" {
        p.push(id);
    }
    if s[j..].starts_with(b"::") {
        paths_at(s, j + 2, p, out);
    } else {
        out.push(p);
    }
}

/// Every module path the file's code names, resolved against its own module.
fn referenced(code: &str, here: &[String]) -> Vec<Vec<String>> {
    let s = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let boundary = i == 0 || !(s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_' || s[i - 1] == b':');
        let dollar = i > 0 && s[i - 1] == b'$';
        if boundary || dollar {
            for (kw, base) in
                [("crate::", Some(Vec::new())), ("super::", None), ("self::", Some(here.to_vec()))]
            {
                if s[i..].starts_with(kw.as_bytes()) {
                    let mut j = i + kw.len();
                    let base = base.unwrap_or_else(|| {
                        let mut up = here.to_vec();
                        up.pop();
                        while s[j..].starts_with(b"super::") {
                            up.pop();
                            j += "super::".len();
                        }
                        up
                    });
                    paths_at(s, j, base, &mut out);
                    i = j;
                    break;
                }
            }
        }
        i += 1;
    }
    out
}

/// A module's path, `["plan", "config"]` (the crate root is empty).
type Module = Vec<String>;

/// The items a module re-exports (`pub use child::Item;`): `(module, item)` → the module that
/// defines it.
fn re_exports(
    code: &str,
    here: &[String],
    modules: &BTreeSet<Module>,
    out: &mut BTreeMap<(Module, String), Module>,
) {
    let s = code.as_bytes();
    let mut from = 0;
    while let Some(k) = code[from..].find("pub use ") {
        let at = from + k + "pub use ".len();
        from = at;
        let mut paths = Vec::new();
        if code[at..].starts_with("crate::") {
            paths_at(s, at + "crate::".len(), Vec::new(), &mut paths);
        } else {
            paths_at(s, at, here.to_vec(), &mut paths);
        }
        for path in paths {
            let Some(item) = path.last() else { continue };
            if let Some(m) = (0..path.len()).rev().map(|k| path[..k].to_vec()).find(|p| modules.contains(p))
                && m != here
            {
                out.insert((here.to_vec(), item.clone()), m);
            }
        }
    }
}

/// The module graph of a crate: its modules, and edges between them. A path to an item that a
/// module re-exports is an edge to the module that defines it (`super::RobotGeometry` from
/// `robot::presets` is an edge to `robot::geometry`).
fn graph(src: &Path) -> (BTreeSet<Module>, BTreeSet<(Module, Module)>) {
    let mut files = Vec::new();
    sources(src, &mut files);
    let modules: BTreeSet<Module> = files.iter().map(|f| module_of(src, f)).collect();
    let codes: Vec<(Module, String)> =
        files.iter().map(|f| (module_of(src, f), code_only(&std::fs::read_to_string(f).unwrap()))).collect();
    let mut exported = BTreeMap::new();
    for (here, code) in &codes {
        re_exports(code, here, &modules, &mut exported);
    }
    let mut edges = BTreeSet::new();
    for (here, code) in &codes {
        for path in referenced(code, here) {
            // The longest prefix that is a module, or the module an item of it comes from.
            let Some(k) = (0..=path.len()).rev().find(|&k| modules.contains(&path[..k])) else { continue };
            let mut target = path[..k].to_vec();
            if let Some(item) = path.get(k)
                && let Some(m) = exported.get(&(target.clone(), item.clone()))
            {
                target = m.clone();
            }
            if target != *here {
                edges.insert((here.clone(), target));
            }
        }
    }
    (modules, edges)
}

/// A cycle of the directed graph, if any (as the list of its nodes).
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|x| x == m).unwrap();
                    let mut c = stack[at..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, edges, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0
            && let Some(c) = visit(n, edges, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

/// The cycles of a crate: among its top-level modules, and among the children of each module.
fn cycles(src: &Path) -> Vec<String> {
    let (modules, edges) = graph(src);
    let mut found = Vec::new();
    let parents: BTreeSet<Module> =
        modules.iter().filter(|m| !m.is_empty()).map(|m| m[..m.len() - 1].to_vec()).collect();
    for parent in parents {
        let d = parent.len();
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in &edges {
            // Both ends strictly inside `parent`, in two different children.
            if a.len() > d && b.len() > d && a[..d] == parent[..] && b[..d] == parent[..] && a[d] != b[d] {
                g.entry(a[d].clone()).or_default().insert(b[d].clone());
            }
        }
        if let Some(c) = find_cycle(&g) {
            let name = if parent.is_empty() { "the crate root".to_string() } else { parent.join("::") };
            found.push(format!("among the children of {name}: {}", c.join(" → ")));
        }
    }
    found
}

fn crate_src(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(name).join("src")
}

#[test]
fn no_library_module_imports_one_that_imports_it_back() {
    let c = cycles(&crate_src("reachplan"));
    assert!(c.is_empty(), "import cycles in the library: {c:#?}");
}

#[test]
fn no_cli_module_imports_one_that_imports_it_back() {
    let c = cycles(&crate_src("reachplan-cli"));
    assert!(c.is_empty(), "import cycles in the CLI: {c:#?}");
}

#[test]
fn the_import_check_finds_a_cycle_and_reads_grouped_and_relative_paths() {
    // A negative control on a tree written here: a → b → c → a through the three path forms.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("import-cycle-fixture");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("b")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod a;\npub mod b;\npub mod c;\n").unwrap();
    std::fs::write(
        dir.join("a.rs"),
        "use crate::{b::inner::Thing, c};\n// use crate::c; (a comment is no import)\n",
    )
    .unwrap();
    std::fs::write(dir.join("b/mod.rs"), "pub mod inner;\n").unwrap();
    std::fs::write(dir.join("b/inner.rs"), "use super::super::c::f;\nconst S: &str = \"crate::a\";\n")
        .unwrap();
    std::fs::write(dir.join("c.rs"), "pub fn f() { crate::a::g() }\n").unwrap();
    let c = cycles(&dir);
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(c[0].contains("a → b → c → a"), "{c:?}");
    // A path through a parent's re-export is an edge to the module that defines the item.
    std::fs::write(dir.join("c.rs"), "pub fn f() {}\n").unwrap();
    std::fs::write(dir.join("b/mod.rs"), "pub mod inner;\npub mod other;\npub use other::Thing;\n").unwrap();
    std::fs::write(dir.join("b/other.rs"), "pub struct Thing;\nuse super::inner::helper;\n").unwrap();
    std::fs::write(dir.join("b/inner.rs"), "pub fn helper(_: super::Thing) {}\n").unwrap();
    let c = cycles(&dir);
    assert!(c.len() == 1 && c[0].contains("children of b: inner → other → inner"), "{c:?}");
    // Without the edge back, none.
    std::fs::write(dir.join("b/other.rs"), "pub struct Thing;\n").unwrap();
    assert!(cycles(&dir).is_empty());
}

/// The top-level modules each top-level module of the library imports (the ones every module
/// may use, `error`, `io` and `choice`, left out).
fn top_level_imports(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let (modules, edges) = graph(src);
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for m in modules.iter().filter(|m| m.len() == 1) {
        out.entry(m[0].clone()).or_default();
    }
    for (a, b) in &edges {
        if let (Some(a), Some(b)) = (a.first(), b.first())
            && a != b
            && !matches!(b.as_str(), "error" | "io" | "choice")
        {
            out.entry(a.clone()).or_default().insert(b.clone());
        }
    }
    out
}

/// DESIGN.md's module map: each row's module and the modules its last column names
/// (`everything above`: every module of the rows before it).
fn module_map(design: &str) -> BTreeMap<String, BTreeSet<String>> {
    let start = design.find("## Module map").expect("DESIGN.md has a module map");
    let mut out = BTreeMap::new();
    let mut above: Vec<String> = Vec::new();
    for line in
        design[start..].lines().skip_while(|l| !l.starts_with("| `")).take_while(|l| l.starts_with('|'))
    {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (module, imports) = (cells[1].trim_matches('`').to_string(), cells[cells.len() - 2]);
        let names: BTreeSet<String> = if imports == "everything above" {
            above.iter().filter(|m| !matches!(m.as_str(), "error" | "io" | "choice")).cloned().collect()
        } else {
            imports
                .split(',')
                .map(|s| s.trim().trim_matches('`').to_string())
                .filter(|s| !s.is_empty() && s != "—" && !matches!(s.as_str(), "error" | "io" | "choice"))
                .collect()
        };
        above.push(module.clone());
        out.insert(module, names);
    }
    out
}

/// The modules of DESIGN.md's module map in the table's order.
fn module_order(design: &str) -> Vec<String> {
    let start = design.find("## Module map").expect("DESIGN.md has a module map");
    design[start..]
        .lines()
        .skip_while(|l| !l.starts_with("| `"))
        .take_while(|l| l.starts_with('|'))
        .map(|l| l.split('|').nth(1).unwrap().trim().trim_matches('`').to_string())
        .collect()
}

#[test]
fn the_design_module_map_lists_what_each_module_imports() {
    let design =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../DESIGN.md")).unwrap();
    let map = module_map(&design);
    let actual = top_level_imports(&crate_src("reachplan"));
    let mut wrong = Vec::new();
    for (module, imports) in &actual {
        match map.get(module) {
            None => wrong.push(format!("`{module}` is not in the module map")),
            Some(listed) if listed != imports => {
                wrong.push(format!("`{module}` imports {imports:?}; the map says {listed:?}"))
            }
            Some(_) => {}
        }
    }
    // Imports point up the table: each module's imports are listed before it.
    let order = module_order(&design);
    for (k, module) in order.iter().enumerate() {
        for import in map[module].iter().filter(|i| !order[..k].contains(i)) {
            wrong.push(format!("`{module}` imports `{import}`, which the map lists after it"));
        }
    }
    for module in map.keys().filter(|m| !actual.contains_key(*m)) {
        wrong.push(format!("the map lists `{module}`, which is no module of the library"));
    }
    assert!(wrong.is_empty(), "DESIGN.md's module map is out of date:\n{}", wrong.join("\n"));
}
