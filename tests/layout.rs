//! The source stays in pieces a reader can hold: no `.rs` file under `src/`, `rt-core/src`,
//! `plant-sim/src` or `shm-bridge/src` is over 700 lines, and no function there is over 120
//! lines. Functions in test modules (`#[cfg(test)] mod name { .. }`, and files included with
//! `#[cfg(test)] mod name;`) are not counted.
//!
//! A function's length runs from the line of its `fn` keyword to the line of its closing
//! brace, found by matching braces in the code with comments, string literals (raw strings
//! too) and char literals blanked out, so that a `'{'` or a `"}"` does not move the count.
//! The counter has its own tests on small fixtures at the end of this file.
//!
//! And the `teleop` crate's modules stand in layers, as docs/architecture.md's layout tree
//! draws them: each top-level module of `src/` has an entry there, which ends with the
//! list of modules it imports, `(a, b)` or `(none)`. The code (outside test
//! modules) imports exactly those (`crate::name` and `super::` paths that reach the crate
//! root), and each is listed before it in the tree (the lowest layer comes first), so no
//! two modules depend on each other.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 700;
const MAX_FN_LINES: usize = 120;
const SOURCE_ROOTS: [&str; 4] = ["src", "rt-core/src", "plant-sim/src", "shm-bridge/src"];

/// One function found in a file: where its `fn` keyword stands and how many lines it spans.
#[derive(Debug, PartialEq, Eq)]
struct Function {
    name: String,
    /// 1-based line of the `fn` keyword.
    line: usize,
    /// Lines from the `fn` line to the closing brace, both included.
    lines: usize,
}

/// `src` with every comment, string literal and char literal replaced by spaces. Newlines
/// stay where they are (also inside a blanked string), so line numbers do not change.
fn code_only(src: &str) -> String {
    let chars: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, c: char| out.push(if c == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        let starts_word = i == 0 || !is_ident(chars[i - 1]);
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            // Block comments nest in Rust.
            let mut depth = 0;
            loop {
                if chars[i..].starts_with(&['/', '*']) {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if chars[i..].starts_with(&['*', '/']) {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else if i < chars.len() {
                    blank(&mut out, chars[i]);
                    i += 1;
                } else {
                    break;
                }
            }
        } else if let Some(hashes) = raw_string_start(&chars, i).filter(|_| starts_word) {
            // r"..", r#".."#, br".." and cr"..": no escapes; ends at `"` and as many `#`.
            let open = chars[i..].iter().position(|&ch| ch == '"').unwrap() + 1;
            for _ in 0..open {
                out.push(' ');
            }
            i += open;
            while i < chars.len() {
                if chars[i] == '"'
                    && chars[i + 1..].iter().take_while(|&&h| h == '#').count() >= hashes
                {
                    for _ in 0..=hashes {
                        out.push(' ');
                    }
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                let step = if chars[i] == '\\' { 2 } else { 1 };
                for &ch in chars.iter().skip(i).take(step) {
                    blank(&mut out, ch);
                }
                i += step;
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // A char literal is 'x' or an escape '\..'; anything else ('a, 'static, '_) is a
            // lifetime or a label and stays code.
            let len = if next == Some('\\') {
                // The escaped character at `i + 2` may itself be a quote: '\''.
                chars[i + 3..]
                    .iter()
                    .position(|&ch| ch == '\'')
                    .map(|p| p + 4)
            } else if chars.get(i + 2) == Some(&'\'') {
                Some(3)
            } else {
                None
            };
            match len {
                Some(len) => {
                    for _ in 0..len {
                        out.push(' ');
                    }
                    i += len;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The number of `#` when a raw string literal (`r`, `br` or `cr` prefix) starts at `i`.
fn raw_string_start(chars: &[char], i: usize) -> Option<usize> {
    let mut j = i;
    if matches!(chars.get(j), Some('b' | 'c')) {
        j += 1;
    }
    if chars.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let hashes = chars[j..].iter().take_while(|&&h| h == '#').count();
    (chars.get(j + hashes) == Some(&'"')).then_some(hashes)
}

/// The words and single punctuation characters of blanked code, each with its 1-based line.
fn tokens(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut line = 1;
    let mut word = String::new();
    for c in code.chars() {
        if is_ident(c) {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            out.push((line, std::mem::take(&mut word)));
        }
        if c == '\n' {
            line += 1;
        } else if !c.is_whitespace() {
            out.push((line, c.to_string()));
        }
    }
    if !word.is_empty() {
        out.push((line, word));
    }
    out
}

/// The index of the token that closes the bracket opened at `open`.
fn matching_close(toks: &[(usize, String)], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (k, (_, t)) in toks.iter().enumerate().skip(open) {
        match t.as_str() {
            "{" | "(" | "[" => depth += 1,
            "}" | ")" | "]" => {
                depth -= 1;
                if depth == 0 {
                    return Some(k);
                }
            }
            _ => {}
        }
    }
    None
}

/// The token ranges of the `#[cfg(test)] mod name { .. }` blocks, and the names of the
/// `#[cfg(test)] mod name;` files.
fn test_modules(toks: &[(usize, String)]) -> (Vec<(usize, usize)>, Vec<String>) {
    let text = |k: usize| toks.get(k).map_or("", |(_, t)| t.as_str());
    let (mut blocks, mut files) = (Vec::new(), Vec::new());
    for k in 0..toks.len() {
        let is_cfg_test = ["#", "[", "cfg", "(", "test", ")", "]"]
            .iter()
            .enumerate()
            .all(|(d, want)| text(k + d) == *want);
        if !is_cfg_test {
            continue;
        }
        // Further attributes may stand between `#[cfg(test)]` and `mod`.
        let mut m = k + 7;
        while text(m) == "#" && text(m + 1) == "[" {
            match matching_close(toks, m + 1) {
                Some(close) => m = close + 1,
                None => break,
            }
        }
        if text(m) == "pub" && text(m + 1) == "(" {
            m = matching_close(toks, m + 1).map_or(m, |c| c + 1);
        } else if text(m) == "pub" {
            m += 1;
        }
        if text(m) != "mod" {
            continue;
        }
        match text(m + 2) {
            "{" => {
                if let Some(close) = matching_close(toks, m + 2) {
                    blocks.push((k, close));
                }
            }
            ";" => files.push(text(m + 1).to_string()),
            _ => {}
        }
    }
    (blocks, files)
}

/// Every function with a body in `src`, outside `#[cfg(test)]` module blocks, nested ones too.
fn functions(src: &str) -> Vec<Function> {
    let toks = tokens(&code_only(src));
    let (test_blocks, _) = test_modules(&toks);
    let mut found = Vec::new();
    for k in 0..toks.len() {
        let (line, t) = &toks[k];
        if t != "fn" || test_blocks.iter().any(|&(a, b)| (a..=b).contains(&k)) {
            continue;
        }
        // `fn(f64) -> f64` is a pointer type, not a function.
        let Some((_, name)) = toks.get(k + 1).filter(|(_, n)| n.starts_with(is_ident)) else {
            continue;
        };
        // The body opens at the first `{` outside the signature's brackets; a `;` there
        // first means a declaration without a body (a trait method).
        let mut depth = 0usize;
        let mut body = None;
        for (j, (_, t)) in toks.iter().enumerate().skip(k + 2) {
            match t.as_str() {
                "(" | "[" => depth += 1,
                ")" | "]" => depth = depth.saturating_sub(1),
                "{" if depth == 0 => {
                    body = Some(j);
                    break;
                }
                ";" if depth == 0 => break,
                _ => {}
            }
        }
        if let Some(close) = body.and_then(|open| matching_close(&toks, open)) {
            found.push(Function {
                name: name.clone(),
                line: *line,
                lines: toks[close].0 - line + 1,
            });
        }
    }
    found
}

/// The `.rs` files below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let path = entry.expect("directory entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// The source files, each with its path relative to the workspace root and its text.
fn sources() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files: Vec<_> = SOURCE_ROOTS
        .iter()
        .flat_map(|r| rust_files(&root.join(r)))
        .collect();
    assert!(files.len() > 50, "found only {} source files", files.len());
    files
        .into_iter()
        .map(|p| {
            let text =
                std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let rel = p.strip_prefix(root).expect("below the root");
            (rel.display().to_string(), text)
        })
        .collect()
}

/// The files that `#[cfg(test)] mod name;` lines include (`dir/name.rs` or
/// `dir/name/mod.rs`, `dir` being the including file's module directory).
fn test_module_files(sources: &[(String, String)]) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (path, text) in sources {
        let (_, names) = test_modules(&tokens(&code_only(text)));
        let p = Path::new(path);
        let dir = match p.file_name().and_then(|f| f.to_str()) {
            Some("mod.rs" | "lib.rs" | "main.rs") => p.parent().expect("in a folder").to_path_buf(),
            _ => p.with_extension(""),
        };
        for name in names {
            out.insert(dir.join(format!("{name}.rs")).display().to_string());
            out.insert(dir.join(&name).join("mod.rs").display().to_string());
        }
    }
    out
}

#[test]
fn no_source_file_is_over_700_lines() {
    let offenders: Vec<String> = sources()
        .iter()
        .filter(|(_, text)| text.lines().count() > MAX_FILE_LINES)
        .map(|(path, text)| format!("{path}: {} lines", text.lines().count()))
        .collect();
    assert!(
        offenders.is_empty(),
        "files over {MAX_FILE_LINES} lines:\n{}",
        offenders.join("\n")
    );
}

#[test]
fn no_function_is_over_120_lines() {
    let sources = sources();
    let test_files = test_module_files(&sources);
    let mut offenders: Vec<(usize, String)> = sources
        .iter()
        .filter(|(path, _)| !test_files.contains(path))
        .flat_map(|(path, text)| {
            functions(text)
                .into_iter()
                .filter(|f| f.lines > MAX_FN_LINES)
                .map(move |f| {
                    (
                        f.lines,
                        format!("{path}:{} {} ({} lines)", f.line, f.name, f.lines),
                    )
                })
        })
        .collect();
    offenders.sort_by(|a, b| b.cmp(a));
    let list: Vec<_> = offenders.into_iter().map(|(_, o)| o).collect();
    assert!(
        list.is_empty(),
        "{} functions over {MAX_FN_LINES} lines:\n{}",
        list.len(),
        list.join("\n")
    );
}

/// The layout tree of docs/architecture.md: each module's name, line and imports, in the
/// tree's order. An entry starts with a line `  name.rs` or `  name/` (two spaces in),
/// goes on over the lines indented further, and ends with the parenthesised list; the
/// text after a `;` in it (`; feature zenoh`) is a remark.
fn layout_entries(doc: &str) -> Vec<(String, usize, BTreeSet<String>)> {
    let lines: Vec<&str> = doc.lines().collect();
    let section = lines
        .iter()
        .position(|l| *l == "## Layout")
        .expect("docs/architecture.md has a ## Layout section");
    let open = section
        + lines[section..]
            .iter()
            .position(|l| l.starts_with("```"))
            .expect("the layout tree in a ``` block");
    // Each entry's first line and its whole text (continuation lines joined).
    let mut entries: Vec<(usize, String)> = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(open + 1) {
        if line.starts_with("```") {
            break;
        }
        match line.strip_prefix("  ") {
            Some(rest) if rest.starts_with(is_ident) => entries.push((i + 1, rest.to_string())),
            Some(rest) if rest.starts_with(' ') => {
                if let Some((_, text)) = entries.last_mut() {
                    text.push(' ');
                    text.push_str(rest.trim());
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    for (line, text) in entries {
        let name: String = text.chars().take_while(|&c| is_ident(c)).collect();
        let after = &text[name.len()..];
        assert!(
            after.starts_with(".rs ") || after.starts_with("/ "),
            "architecture.md:{line}: {text:?}: a module is `name.rs` or `name/`"
        );
        let list = text
            .trim_end()
            .strip_suffix(')')
            .and_then(|l| l.rsplit_once('('))
            .map(|(_, list)| list)
            .unwrap_or_else(|| panic!("architecture.md:{line}: {text:?}: no (imports) at its end"));
        let list = list.split(';').next().unwrap_or_default().trim();
        let imports = if list == "none" {
            BTreeSet::new()
        } else {
            list.split(',').map(|m| m.trim().to_string()).collect()
        };
        out.push((name, line, imports));
    }
    out
}

/// The modules `lib.rs` declares.
fn declared_modules(lib: &str) -> BTreeSet<String> {
    let toks = tokens(&code_only(lib));
    toks.windows(3)
        .filter(|w| w[0].1 == "mod" && w[2].1 == ";")
        .map(|w| w[1].1.clone())
        .collect()
}

/// The crate-root items that the code of `src/...` file `path` names, each with its line:
/// `crate::name`, `crate::{a, b::c}`, and `super::` chains that reach the crate root.
/// Test modules are skipped.
fn root_paths(path: &str, src: &str) -> Vec<(usize, String)> {
    let toks = tokens(&code_only(src));
    let (test_blocks, _) = test_modules(&toks);
    let text = |k: usize| toks.get(k).map_or("", |(_, t)| t.as_str());
    // How many `super`s from this file's module reach the crate root.
    let parts: Vec<&str> = path.trim_start_matches("src/").split('/').collect();
    let depth = parts.len() - usize::from(parts.last() == Some(&"mod.rs"));
    let mut out = Vec::new();
    for k in 0..toks.len() {
        // A path is read from its first segment: `a::super` or `a::crate` is not one.
        let mid_path = k > 0 && text(k - 1) == ":";
        if mid_path || test_blocks.iter().any(|&(a, b)| (a..=b).contains(&k)) {
            continue;
        }
        let after_root = match text(k) {
            "crate" if text(k + 1) == ":" && text(k + 2) == ":" => k + 3,
            "super" => {
                let mut j = k;
                let mut n = 0;
                while text(j) == "super" && text(j + 1) == ":" && text(j + 2) == ":" {
                    n += 1;
                    j += 3;
                }
                if n < depth {
                    continue;
                }
                j
            }
            _ => continue,
        };
        let line = toks[k].0;
        if text(after_root) != "{" {
            out.push((line, text(after_root).to_string()));
            continue;
        }
        let close = matching_close(&toks, after_root).expect("a closed use group");
        let mut nesting = 0usize;
        for j in after_root..close {
            match text(j) {
                "{" => nesting += 1,
                "}" => nesting -= 1,
                _ => {}
            }
            if nesting == 1 && matches!(text(j), "{" | ",") && text(j + 1).starts_with(is_ident) {
                out.push((toks[j + 1].0, text(j + 1).to_string()));
            }
        }
    }
    out
}

/// Where the code and the layout tree disagree: `tree` is the tree's entries, `sources`
/// the crate's files (`src/...` paths); lib.rs declares the modules and main.rs is not one.
fn layering_problems(
    tree: &[(String, usize, BTreeSet<String>)],
    sources: &[(String, String)],
) -> Vec<String> {
    let mut problems = Vec::new();
    let mut position = BTreeMap::new();
    for (k, (name, line, _)) in tree.iter().enumerate() {
        if position.insert(name.clone(), k).is_some() {
            problems.push(format!(
                "architecture.md:{line}: `{name}` has a second entry"
            ));
        }
    }
    let lib = sources
        .iter()
        .find(|(p, _)| p == "src/lib.rs")
        .expect("src/lib.rs");
    let declared = declared_modules(&lib.1);
    for name in declared.iter().filter(|m| !position.contains_key(*m)) {
        problems.push(format!(
            "src/lib.rs declares `{name}`, which has no entry in the layout tree"
        ));
    }
    for (name, line, _) in tree.iter().filter(|(m, ..)| !declared.contains(m)) {
        problems.push(format!(
            "architecture.md:{line}: `{name}` is not a module of src/lib.rs"
        ));
    }
    // Macros exported at the crate root belong to the module that defines them.
    let mut owner: BTreeMap<String, String> =
        declared.iter().map(|m| (m.clone(), m.clone())).collect();
    let module_of = |path: &str| -> String {
        let first = path
            .trim_start_matches("src/")
            .split('/')
            .next()
            .unwrap_or_default();
        first.trim_end_matches(".rs").to_string()
    };
    for (path, text) in sources {
        let toks = tokens(&code_only(text));
        for w in toks
            .windows(3)
            .filter(|w| w[0].1 == "macro_rules" && w[1].1 == "!")
        {
            owner.insert(w[2].1.clone(), module_of(path));
        }
    }
    let test_files = test_module_files(sources);
    let mut imports: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (path, text) in sources {
        if matches!(path.as_str(), "src/lib.rs" | "src/main.rs") || test_files.contains(path) {
            continue;
        }
        let module = module_of(path);
        for (line, item) in root_paths(path, text) {
            let Some(target) = owner.get(&item) else {
                problems.push(format!("{path}:{line}: `crate::{item}` is not a module"));
                continue;
            };
            if *target != module {
                imports
                    .entry(module.clone())
                    .or_default()
                    .entry(target.clone())
                    .or_insert(format!("{path}:{line}"));
            }
        }
    }
    for (name, line, listed) in tree {
        let used = imports.remove(name).unwrap_or_default();
        for (target, at) in &used {
            if !listed.contains(target) {
                problems.push(format!(
                    "{at}: `{name}` imports `{target}`, which its entry (architecture.md:{line}) does not list"
                ));
            }
        }
        for target in listed {
            if !used.contains_key(target) {
                problems.push(format!(
                    "architecture.md:{line}: `{name}` lists `{target}`, which it does not import"
                ));
            }
            if position.get(target).is_none_or(|&p| p >= position[name]) {
                problems.push(format!(
                    "architecture.md:{line}: `{name}` lists `{target}`, which is not listed before it"
                ));
            }
        }
    }
    problems
}

#[test]
fn each_module_imports_exactly_what_the_layout_lists_before_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/architecture.md")).expect("architecture.md");
    let tree = layout_entries(&doc);
    assert!(
        tree.len() > 20,
        "the layout tree has only {} entries",
        tree.len()
    );
    let crate_sources: Vec<_> = sources()
        .into_iter()
        .filter(|(p, _)| p.starts_with("src/"))
        .collect();
    let problems = layering_problems(&tree, &crate_sources);
    assert!(
        problems.is_empty(),
        "the layers of docs/architecture.md do not hold:\n{}",
        problems.join("\n")
    );
}

/// The layering check itself, on a three-module fixture.
mod layers {
    use super::*;

    const DOC: &str = "# x\n\n## Layout\n\n```\nrt-core/   not a module\n  a.rs       leaf (none)\n  \
                       b/         uses a, (the a)\n             on two lines      (a; a remark)\n  \
                       c.rs       the top           (a, b)\n```\n";

    fn files(c: &str) -> Vec<(String, String)> {
        [
            ("src/lib.rs", "pub mod a;\n#[cfg(feature = \"f\")]\npub mod b;\nmod c;\n"),
            ("src/a.rs", "#[macro_export]\nmacro_rules! m { () => {} }\n// crate::c in a comment\nconst S: &str = \"crate::c\";\n#[cfg(test)]\nmod tests {\n    use crate::c;\n}\n"),
            ("src/b/mod.rs", "use super::a;\nmod inner;\n"),
            ("src/b/inner.rs", "fn f() { crate::m!(); super::super::a::g(); }\n"),
            ("src/c.rs", c),
        ]
        .map(|(p, t)| (p.to_string(), t.to_string()))
        .into()
    }

    #[test]
    fn the_tree_gives_each_module_its_imports_in_order() {
        let names: Vec<_> = layout_entries(DOC)
            .into_iter()
            .map(|(n, l, i)| format!("{n}:{l}:{i:?}"))
            .collect();
        assert_eq!(names, [r#"a:7:{}"#, r#"b:8:{"a"}"#, r#"c:10:{"a", "b"}"#]);
    }

    #[test]
    fn imports_that_match_the_tree_pass() {
        let tree = layout_entries(DOC);
        assert_eq!(
            layering_problems(&tree, &files("use crate::{a::x, b::{self, y}};\n")),
            Vec::<String>::new()
        );
    }

    #[test]
    fn an_unlisted_a_stale_and_an_upward_import_are_each_named() {
        let tree = layout_entries(DOC);
        // c drops b and imports nothing new: b is listed but not imported.
        let p = layering_problems(&tree, &files("use crate::a;\n"));
        assert_eq!(
            p,
            ["architecture.md:10: `c` lists `b`, which it does not import"]
        );
        // a imports c, which its entry does not list (and which comes after it).
        let mut f = files("use crate::{a, b};\n");
        f[1].1.push_str("fn g() { crate::c::h(); }\n");
        let p = layering_problems(&tree, &f);
        assert_eq!(
            p,
            ["src/a.rs:9: `a` imports `c`, which its entry (architecture.md:7) does not list"]
        );
        let mut upward = tree.clone();
        upward[0].2.insert("c".into());
        let p = layering_problems(&upward, &f);
        assert_eq!(
            p,
            ["architecture.md:7: `a` lists `c`, which is not listed before it"]
        );
    }

    #[test]
    fn a_module_missing_from_the_tree_or_from_lib_rs_is_named() {
        let mut f = files("use crate::{a, b};\n");
        f[0].1.push_str("mod d;\n");
        let mut tree = layout_entries(DOC);
        tree.push(("e".into(), 11, BTreeSet::new()));
        let p = layering_problems(&tree, &f);
        assert_eq!(
            p,
            [
                "src/lib.rs declares `d`, which has no entry in the layout tree",
                "architecture.md:11: `e` is not a module of src/lib.rs",
            ]
        );
    }
}

/// The counter itself, on fixtures whose lengths are known by construction.
mod counter {
    use super::*;

    /// `name:line:lines` of every function in `src`.
    fn lengths(src: &str) -> Vec<String> {
        functions(src)
            .into_iter()
            .map(|f| format!("{}:{}:{}", f.name, f.line, f.lines))
            .collect()
    }

    /// A function whose body has `body` lines, standing after `before` other lines.
    fn fixture(before: usize, body: usize) -> String {
        let mut s = "// a comment line\n".repeat(before);
        s.push_str("pub fn long(x: u32) -> u32 {\n");
        s.push_str(&"    let x = x + 1;\n".repeat(body));
        s.push_str("    x\n}\n");
        s
    }

    #[test]
    fn a_function_spans_its_fn_line_to_its_closing_brace() {
        // `fn` line + body + tail expression + closing brace.
        assert_eq!(lengths(&fixture(0, 5)), ["long:1:8"]);
        assert_eq!(lengths(&fixture(3, 117)), ["long:4:120"]);
        assert_eq!(lengths("fn one() {}\n"), ["one:1:1"]);
    }

    #[test]
    fn nested_and_impl_functions_are_each_counted() {
        let src = "impl A {\n    fn a(&self) {\n        fn inner() {\n        }\n    }\n}\n";
        assert_eq!(lengths(src), ["a:2:4", "inner:3:2"]);
    }

    #[test]
    fn declarations_and_pointer_types_are_not_functions() {
        let src = "trait T {\n    fn decl(&self, x: [u8; 4]);\n}\n\
                   fn takes(f: fn(f64) -> f64, a: [u8; 2]) -> f64 {\n    f(1.0)\n}\n";
        assert_eq!(lengths(src), ["takes:4:3"]);
    }

    #[test]
    fn braces_in_strings_chars_and_comments_do_not_count() {
        let src = r####"fn f() {
    let a = "}}} \" }";
    let b = '}';
    let c = '\'';
    let d = '\u{7d}';
    // }
    /* } /* nested } */ still a comment } */
    let e = r"}\";
    let g = r#"} " }"#;
    let h = br##"}"# }"##;
    let i = b'}';
    let s = "multi
}
line";
}
fn after() {
}
"####;
        assert_eq!(lengths(src), ["f:1:15", "after:16:2"]);
    }

    #[test]
    fn lifetimes_and_labels_are_not_char_literals() {
        // Paired up as quotes, the lifetimes' `'` would hide the braces between them.
        let src = "fn f<'a, 'b>(x: &'a str, y: &'b str) -> &'a str {\n\
                   'outer: loop { break 'outer; }\n    x\n}\nfn g() {\n}\n";
        assert_eq!(lengths(src), ["f:1:4", "g:5:2"]);
        let statics = "fn s() -> &'static str {\n    \"{\"\n}\n";
        assert_eq!(lengths(statics), ["s:1:3"]);
    }

    #[test]
    fn a_cfg_test_module_is_skipped() {
        let src = "fn kept() {\n}\n#[cfg(test)]\n#[allow(dead_code)]\nmod tests {\n    \
                   fn skipped() {\n    }\n    mod deeper {\n        fn also_skipped() {}\n    }\n}\n\
                   fn after_the_module() {\n}\n";
        assert_eq!(lengths(src), ["kept:1:2", "after_the_module:12:2"]);
        // Only a test module is skipped: a plain one and a `cfg(test)` function are counted.
        let plain = "mod m {\n    fn counted() {\n    }\n}\n#[cfg(test)]\nfn helper() {\n}\n";
        assert_eq!(lengths(plain), ["counted:2:2", "helper:6:2"]);
    }

    #[test]
    fn an_out_of_line_test_module_is_found() {
        let src = "mod schema;\n#[cfg(test)]\nmod tests;\n";
        let (blocks, files) = test_modules(&tokens(&code_only(src)));
        assert!(blocks.is_empty());
        assert_eq!(files, ["tests"]);
        let sources = [
            ("src/a/mod.rs".to_string(), src.to_string()),
            ("src/b.rs".to_string(), src.to_string()),
        ];
        let want: BTreeSet<String> = [
            "src/a/tests.rs",
            "src/a/tests/mod.rs",
            "src/b/tests.rs",
            "src/b/tests/mod.rs",
        ]
        .map(String::from)
        .into();
        assert_eq!(test_module_files(&sources), want);
    }

    #[test]
    fn blanking_keeps_every_line_in_place() {
        let src = "let s = \"a\nb\"; /* c\nd */ let r = r#\"e\nf\"#;\n";
        let code = code_only(src);
        assert_eq!(code.lines().count(), src.lines().count());
        assert_eq!(code.chars().count(), src.chars().count());
        assert_eq!(code.replace(' ', ""), "lets=\n;\nletr=\n;\n");
    }
}
