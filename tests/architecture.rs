//! Rules of the layout that a reader relies on, checked on the source itself.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push((path.display().to_string(), std::fs::read_to_string(&path).unwrap()));
        }
    }
}

fn dynamics_sources() -> Vec<(String, String)> {
    let mut files = Vec::new();
    sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src/dynamics"), &mut files);
    assert!(files.len() >= 10, "found only {} files", files.len());
    files
}

#[test]
fn the_dynamics_core_imports_nothing_from_the_ui_or_gpu_side() {
    for (path, text) in dynamics_sources() {
        for forbidden in [
            "egui",
            "wgpu",
            "winit",
            "eframe",
            "glam",
            "crate::render",
            "crate::ui",
            "crate::app",
            "crate::scene",
        ] {
            let hit = text.lines().any(|l| {
                let code = l.split("//").next().unwrap_or("");
                code.contains(&format!("{forbidden}::")) || code.contains(&format!("use {forbidden}"))
            });
            assert!(!hit, "{path} uses {forbidden}");
        }
    }
}

#[test]
fn the_dynamics_core_uses_libm_for_transcendental_functions() {
    // std's f64 transcendentals call the platform's C library natively and Rust's libm in wasm:
    // they can differ in the last bit, and trajectories must be bit-identical in both.
    let forbidden = [
        ".powf(",
        ".powi(",
        ".exp(",
        ".ln(",
        ".log10(",
        ".log2(",
        ".sin(",
        ".cos(",
        ".tan(",
        ".tanh(",
        ".atan2(",
        ".atan(",
        ".asin(",
        ".acos(",
        ".hypot(",
        ".cbrt(",
        ".sin_cos(",
        ".exp_m1(",
        ".ln_1p(",
    ];
    for (path, text) in dynamics_sources() {
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for f in forbidden {
                assert!(!code.contains(f), "{path}:{}: `{f}` — use the libm crate instead", n + 1);
            }
        }
    }
}

// ---- The module graph, read from the source: which file refers to which. A reference is a
// path in a `use` item (groups like `use crate::{render::X, ui::Y}` expanded) or in code
// (`crate::a::b`, `super::x`, a child module's `child::item`), resolved to the file that
// defines the module it names.

/// The source with comments, string and char literals blanked out (same length, so positions
/// still line up), and `$crate` paths of macro bodies removed: they resolve where the macro is
/// used, not where it is written.
fn code_only(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied().unwrap_or('\0');
        if c == '/' && next == '/' {
            while i < chars.len() && chars[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == '*' {
            let mut depth = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(chars[i]));
                    i += 1;
                }
            }
        } else if c == 'r'
            && (next == '"' || next == '#')
            && !chars.get(i.wrapping_sub(1)).is_some_and(|p| p.is_alphanumeric() || *p == '_')
        {
            // A raw string r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while chars.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if chars.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= chars.len() {
                    break;
                }
                if chars[j] == '"' && (0..hashes).all(|h| chars.get(j + 1 + h) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            out.extend(chars[i..j.min(chars.len())].iter().map(|&c| blank(c)));
            i = j;
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < chars.len() {
                    out.push(blank(chars[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' {
            // A char literal ('a', '\n', '\u{..}') or a lifetime ('a).
            let literal_end = if next == '\\' {
                (i + 3..chars.len().min(i + 12)).find(|&k| chars[k] == '\'')
            } else if chars.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match literal_end {
                Some(end) => {
                    for _ in i..=end {
                        out.push(' ');
                    }
                    i = end + 1;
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
    out.replace("$crate::", "        ")
}

/// A source file of the library with its module path (`["dynamics", "sim"]`).
struct SourceFile {
    path: String,
    module: Vec<String>,
    code: String,
}

fn library_files() -> Vec<SourceFile> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files
        .into_iter()
        .filter_map(|(path, text)| {
            let relative = Path::new(&path).strip_prefix(&root).ok()?.to_string_lossy().replace('\\', "/");
            if relative == "main.rs" {
                // The binary: it reaches the library as `lagrange_lab::`, from outside.
                return None;
            }
            let mut module: Vec<String> =
                relative.trim_end_matches(".rs").split('/').map(str::to_string).collect();
            if module.last().is_some_and(|m| m == "mod" || m == "lib") {
                module.pop();
            }
            Some(SourceFile { path: format!("src/{relative}"), module, code: code_only(&text) })
        })
        .collect()
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Whether the word at `i..` stands alone (not part of a longer identifier or path).
fn word_at(code: &str, i: usize, word: &str) -> bool {
    code[i..].starts_with(word)
        && !code[..i].chars().next_back().is_some_and(|c| is_ident(c) || c == ':')
        && !code[i + word.len()..].chars().next().is_some_and(is_ident)
}

/// The names of inline modules (`mod imp { ... }`) around each position: a list of
/// `(start, end, name)` ranges.
fn inline_modules(code: &str) -> Vec<(usize, usize, String)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    for (i, _) in code.match_indices("mod ") {
        if !word_at(code, i, "mod") {
            continue;
        }
        let rest = &code[i + 4..];
        let name: String = rest.trim_start().chars().take_while(|c| is_ident(*c)).collect();
        let after = rest.trim_start()[name.len()..].trim_start();
        if name.is_empty() || !after.starts_with('{') {
            continue;
        }
        let open = code.len() - after.len();
        let mut depth = 0;
        for (k, &b) in bytes.iter().enumerate().skip(open) {
            match b {
                b'{' => depth += 1,
                b'}' => {
                    depth -= 1;
                    if depth == 0 {
                        out.push((open, k, name.clone()));
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// The child modules a file declares with `mod name;` (in a file of their own).
fn child_modules(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("mod ") {
        if !word_at(code, i, "mod") {
            continue;
        }
        let rest = code[i + 4..].trim_start();
        let name: String = rest.chars().take_while(|c| is_ident(*c)).collect();
        if !name.is_empty() && rest[name.len()..].trim_start().starts_with(';') {
            out.push(name);
        }
    }
    out
}

/// Expands a use tree (`crate::{a::B, c::{d, e}}`) into its paths.
fn expand_use(tree: &str) -> Vec<Vec<String>> {
    fn split_top(s: &str) -> Vec<&str> {
        let (mut depth, mut start, mut parts) = (0, 0, Vec::new());
        for (i, c) in s.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    parts.push(&s[start..i]);
                    start = i + 1;
                }
                _ => {}
            }
        }
        parts.push(&s[start..]);
        parts.into_iter().map(str::trim).filter(|p| !p.is_empty()).collect()
    }
    let tree: String = tree.split_whitespace().collect::<Vec<_>>().join(" ");
    let tree = tree.trim();
    if let Some(open) = tree.find('{') {
        let prefix: Vec<String> =
            tree[..open].split("::").map(str::trim).filter(|s| !s.is_empty()).map(str::to_string).collect();
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut out = Vec::new();
        for part in split_top(inner) {
            for tail in expand_use(part) {
                let mut path = prefix.clone();
                path.extend(tail.into_iter().filter(|s| s != "self"));
                out.push(path);
            }
        }
        out
    } else {
        let path = tree.split(" as ").next().unwrap_or(tree);
        vec![
            path.split("::")
                .map(str::trim)
                .filter(|s| !s.is_empty() && *s != "*")
                .map(str::to_string)
                .collect(),
        ]
    }
}

/// Every module path a file refers to, made absolute (from the crate root).
fn references(file: &SourceFile) -> Vec<Vec<String>> {
    let code = &file.code;
    let inline = inline_modules(code);
    let children = child_modules(code);
    let module_at = |pos: usize| -> Vec<String> {
        let mut m = file.module.clone();
        let mut around: Vec<&(usize, usize, String)> =
            inline.iter().filter(|(s, e, _)| *s <= pos && pos <= *e).collect();
        around.sort_by_key(|(s, _, _)| *s);
        m.extend(around.into_iter().map(|(_, _, n)| n.clone()));
        m
    };
    let absolute = |pos: usize, path: &[String]| -> Option<Vec<String>> {
        let first = path.first()?;
        let mut base = module_at(pos);
        let mut rest = path;
        match first.as_str() {
            "crate" => {
                base.clear();
                rest = &path[1..];
            }
            "self" => rest = &path[1..],
            "super" => {
                while rest.first().is_some_and(|s| s == "super") {
                    base.pop();
                    rest = &rest[1..];
                }
            }
            name if children.iter().any(|c| c == name) && base == file.module => {}
            _ => return None,
        }
        base.extend(rest.iter().cloned());
        Some(base)
    };
    let mut out = Vec::new();
    // `use` items.
    for (i, _) in code.match_indices("use ") {
        if !word_at(code, i, "use") {
            continue;
        }
        let end = code[i..].find(';').map_or(code.len(), |e| i + e);
        for path in expand_use(&code[i + 4..end]) {
            out.extend(absolute(i, &path));
        }
    }
    // Paths in code.
    let mut starts: Vec<&str> = vec!["crate::", "super::"];
    let child_prefixes: Vec<String> = children.iter().map(|c| format!("{c}::")).collect();
    starts.extend(child_prefixes.iter().map(String::as_str));
    for start in starts {
        for (i, _) in code.match_indices(start) {
            if !word_at(code, i, start.trim_end_matches(':')) {
                continue;
            }
            let path: String = code[i..].chars().take_while(|c| is_ident(*c) || *c == ':').collect();
            if path.ends_with("::") {
                // A group or glob (`super::{a, b}`): the `use` reader has it.
                continue;
            }
            let segments: Vec<String> =
                path.split("::").filter(|s| !s.is_empty()).map(str::to_string).collect();
            out.extend(absolute(i, &segments));
        }
    }
    out
}

/// File-to-file references of the library: `(from, to)` paths, self-references left out.
fn module_graph() -> (Vec<SourceFile>, Vec<(usize, usize)>) {
    let files = library_files();
    let find = |module: &[String]| -> Option<usize> {
        (0..=module.len()).rev().find_map(|n| files.iter().position(|f| f.module == module[..n]))
    };
    let mut edges = Vec::new();
    for (i, file) in files.iter().enumerate() {
        for path in references(file) {
            if let Some(j) = find(&path)
                && j != i
                && !edges.contains(&(i, j))
            {
                edges.push((i, j));
            }
        }
    }
    (files, edges)
}

#[test]
fn the_reader_sees_grouped_imports_and_inline_paths() {
    // `use crate::{render::X, ui::Y}` names two modules; a path in code names one too.
    let file = SourceFile {
        path: "src/example.rs".into(),
        module: vec!["scene".into(), "robot".into()],
        code: code_only(
            "use crate::{render::{Scene, Ground}, ui::widgets::label};\nuse super::common::View;\n\
             fn f() { crate::dynamics::sim::step(); let s = \"crate::app::fake\"; } // crate::lab::fake\n",
        ),
    };
    let found: Vec<String> = references(&file).iter().map(|p| p.join("::")).collect();
    for expected in [
        "render::Scene",
        "render::Ground",
        "ui::widgets::label",
        "scene::common::View",
        "dynamics::sim::step",
    ] {
        assert!(found.iter().any(|f| f == expected), "{expected} not in {found:?}");
    }
    let second = |f: &String| f.split("::").next().map(str::to_string);
    assert!(
        !found.iter().any(|f| matches!(second(f).as_deref(), Some("app" | "lab"))),
        "comments and strings: {found:?}"
    );
}

#[test]
fn no_two_source_files_import_each_other_even_through_others() {
    let (files, edges) = module_graph();
    assert!(edges.len() > 50, "only {} references found: the reader is broken", edges.len());
    // Depth-first search for a back edge; report the circle as file names.
    fn visit(
        node: usize,
        edges: &[(usize, usize)],
        state: &mut Vec<u8>,
        stack: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        state[node] = 1;
        stack.push(node);
        for &(_, next) in edges.iter().filter(|(from, _)| *from == node) {
            if state[next] == 1 {
                let at = stack.iter().position(|&n| n == next).unwrap_or(0);
                let mut circle = stack[at..].to_vec();
                circle.push(next);
                return Some(circle);
            }
            if state[next] == 0
                && let Some(circle) = visit(next, edges, state, stack)
            {
                return Some(circle);
            }
        }
        stack.pop();
        state[node] = 2;
        None
    }
    let mut state = vec![0u8; files.len()];
    for start in 0..files.len() {
        if state[start] == 0
            && let Some(circle) = visit(start, &edges, &mut state, &mut Vec::new())
        {
            let names: Vec<&str> = circle.iter().map(|&i| files[i].path.as_str()).collect();
            panic!("import circle: {}", names.join(" -> "));
        }
    }
}

#[test]
fn each_layer_imports_only_the_layers_below_it() {
    // The top-level modules from the bottom up, each with what it may use. `platform` is what
    // differs between page and window, and takes text and images from its callers.
    let allowed: &[(&str, &[&str])] = &[
        ("dynamics", &[]),
        ("render", &[]),
        ("scene", &["dynamics", "render"]),
        ("scenario", &["dynamics", "render"]),
        ("map_job", &["dynamics", "scenario"]),
        ("lab", &["dynamics", "render", "scene", "scenario", "map_job"]),
        ("platform", &[]),
        ("offscreen", &["render"]),
        ("ui", &["dynamics", "render", "scene", "scenario", "lab", "platform"]),
        ("cli", &["dynamics", "render", "scene", "scenario", "lab", "offscreen", "ui"]),
        ("web", &["dynamics", "render", "scenario", "lab", "platform", "ui"]),
    ];
    let (files, edges) = module_graph();
    for (from, to) in edges {
        let (a, b) = (&files[from], &files[to]);
        let (Some(layer), Some(target)) = (a.module.first(), b.module.first()) else { continue };
        if layer == target {
            continue;
        }
        let rule = allowed.iter().find(|(l, _)| l == layer);
        let Some((_, may)) = rule else { panic!("{}: module '{layer}' has no layering rule", a.path) };
        assert!(
            may.contains(&target.as_str()),
            "{} imports {} ('{layer}' may use only {may:?})",
            a.path,
            b.path
        );
    }
}
