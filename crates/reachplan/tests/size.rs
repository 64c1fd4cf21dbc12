//! No file a reader must page through, no function a reader must scroll: every `.rs` file of
//! the workspace (library, CLI, Python bindings, tests, benches, fuzz targets) holds at most
//! [`MAX_FILE_LINES`] lines, and every function of the library, the CLI and the bindings at most
//! [`MAX_FN_LINES`] (from its `fn` line to its closing brace; tests may hold longer tables).
//!
//! Functions are found in the text with comments, strings and char literals blanked (newlines
//! kept, so line numbers hold): a `fn name` whose signature ends in a body, the body's end by
//! brace matching.

use std::path::{Path, PathBuf};

/// The most lines a `.rs` file may hold.
const MAX_FILE_LINES: usize = 1000;
/// The most lines a library, CLI or bindings function may span.
const MAX_FN_LINES: usize = 150;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join("..")
}

/// Every `.rs` file under `dir`, build outputs left out.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() {
            if !matches!(name.as_str(), "target" | ".git" | "corpus" | "artifacts") {
                rust_files(&p, out);
            }
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// The text with comments, strings and char literals turned to spaces, newlines kept.
fn blanked(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, ch: char| out.push(if ch == '\n' { '\n' } else { ' ' });
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < c.len() {
        let rest = |k: usize, s: &str| s.chars().enumerate().all(|(j, x)| c.get(k + j) == Some(&x));
        if rest(i, "//") {
            while i < c.len() && c[i] != '\n' {
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if rest(i, "/*") {
            let mut depth = 0;
            while i < c.len() {
                if rest(i, "/*") {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if rest(i, "*/") {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, c[i]);
                    i += 1;
                }
            }
        } else if c[i] == 'r' && (i == 0 || !ident(c[i - 1])) && (rest(i, "r\"") || rest(i, "r#")) {
            let hashes = c[i + 1..].iter().take_while(|&&x| x == '#').count();
            if c.get(i + 1 + hashes) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let close: String = std::iter::once('"').chain(std::iter::repeat_n('#', hashes)).collect();
            let mut j = i + 2 + hashes;
            while j < c.len() && !rest(j, &close) {
                j += 1;
            }
            j = (j + close.len()).min(c.len());
            for &ch in &c[i..j] {
                blank(&mut out, ch);
            }
            i = j;
        } else if c[i] == '"' {
            blank(&mut out, c[i]);
            i += 1;
            while i < c.len() && c[i] != '"' {
                let step = if c[i] == '\\' { 2 } else { 1 };
                for &ch in &c[i..(i + step).min(c.len())] {
                    blank(&mut out, ch);
                }
                i += step;
            }
            if i < c.len() {
                blank(&mut out, c[i]);
                i += 1;
            }
        } else if c[i] == '\'' && (c.get(i + 1) == Some(&'\\') || c.get(i + 2) == Some(&'\'')) {
            // A char literal ('x', '\n', '\u{7f}'); a lifetime ('a) has no closing quote.
            let mut j = i + 2;
            while j < c.len() && c[j] != '\'' {
                j += 1;
            }
            for &ch in &c[i..(j + 1).min(c.len())] {
                blank(&mut out, ch);
            }
            i = j + 1;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Each function of `text` with a body: its name, first line and number of lines.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let code = blanked(text);
    let b = code.as_bytes();
    let ident = |x: u8| x.is_ascii_alphanumeric() || x == b'_';
    let line_of = |k: usize| 1 + b[..k].iter().filter(|&&x| x == b'\n').count();
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = code[from..].find("fn").map(|k| k + from) {
        from = k + 2;
        if (k > 0 && ident(b[k - 1])) || !b.get(k + 2).is_some_and(|x| x.is_ascii_whitespace()) {
            continue;
        }
        let start = k + 2 + b[k + 2..].iter().take_while(|x| x.is_ascii_whitespace()).count();
        let len = b[start..].iter().take_while(|&&x| ident(x)).count();
        if len == 0 {
            continue;
        }
        let name = code[start..start + len].to_string();
        // The body's opening brace, unless the signature ends first (a trait's declaration).
        let Some(open) = b[start..].iter().position(|&x| x == b'{' || x == b';').map(|p| p + start) else {
            break;
        };
        if b[open] == b';' {
            continue;
        }
        let mut depth = 0usize;
        let mut close = open;
        for (p, &x) in b.iter().enumerate().skip(open) {
            match x {
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        close = p;
                        break;
                    }
                }
                _ => {}
            }
        }
        out.push((name, line_of(k), line_of(close) - line_of(k) + 1));
    }
    out
}

/// The files over [`MAX_FILE_LINES`] and the functions over [`MAX_FN_LINES`] under `root`
/// (functions only in the folders `fn_roots`, relative to `root`).
fn oversize(root: &Path, fn_roots: &[&str]) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(root, &mut files);
    let mut found = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let rel = f.strip_prefix(root).unwrap_or(f).display().to_string();
        let lines = text.lines().count();
        if lines > MAX_FILE_LINES {
            found.push(format!("{rel}: {lines} lines (at most {MAX_FILE_LINES})"));
        }
        if fn_roots.iter().any(|r| f.starts_with(root.join(r))) {
            for (name, line, n) in functions(&text) {
                if n > MAX_FN_LINES {
                    found.push(format!("{rel}:{line}: fn {name} spans {n} lines (at most {MAX_FN_LINES})"));
                }
            }
        }
    }
    found
}

#[test]
fn no_file_over_a_thousand_lines_and_no_library_or_cli_function_over_150() {
    let root = workspace();
    let found = oversize(&root, &["crates/reachplan/src", "crates/reachplan-cli/src", "python/src"]);
    assert!(found.is_empty(), "too long:\n{}", found.join("\n"));
}

#[test]
fn the_size_check_finds_a_long_file_and_a_long_function_and_reads_past_strings() {
    // A negative control on a tree written here.
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("size-fixture");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src")).unwrap();
    let body = |n: usize| "    let x = 1;\n".repeat(n);
    // 151 lines from `fn` to `}`; braces and `fn` in strings, comments and chars do not count.
    let long = format!(
        "/// fn documented() {{\nfn long_one() {{\n    let s = \"}} fn fake() {{\";\n    let c = '}}';\n{}}}\n",
        body(147)
    );
    let short = format!(
        "fn short_one<'a>(x: &'a str) -> &'a str {{\n    let r = r#\"{{ fn x() {{\"#;\n{}    x\n}}\n",
        body(100)
    );
    let decl = "trait T {\n    fn declared(&self);\n}\n";
    std::fs::write(dir.join("src/a.rs"), format!("{long}{short}{decl}")).unwrap();
    std::fs::write(dir.join("src/big.rs"), "// filler\n".repeat(1001)).unwrap();
    std::fs::write(dir.join("src/ok.rs"), "// filler\n".repeat(1000)).unwrap();
    let found = oversize(&dir, &["src"]);
    assert_eq!(found.len(), 2, "{found:#?}");
    assert!(found[0].starts_with("src/a.rs:2: fn long_one spans 151 lines"), "{found:?}");
    assert!(found[1].starts_with("src/big.rs: 1001 lines"), "{found:?}");
    let fns = functions(&std::fs::read_to_string(dir.join("src/a.rs")).unwrap());
    let names: Vec<&str> = fns.iter().map(|(n, _, _)| n.as_str()).collect();
    assert_eq!(names, ["long_one", "short_one"]);
    assert_eq!(fns[1].2, 104);
}
