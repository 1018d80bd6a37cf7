//! The layout of `src/`, measured: import cycles between files (from their `use crate::…` and
//! `use super::…` lines, re-exports of a `mod.rs` followed to the file that defines the
//! item), functions over 60 lines and structs over 20 fields. `cargo test --release --test
//! layout -- --nocapture` prints all three; the test fails on a cycle, a long function or a
//! wide struct anywhere in `src/` that is not in the lists of what is left below.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `src/`, relative to the repository (`src/sim/world.rs`).
fn sources() -> Vec<String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    walk(&root.join("src"), &mut files);
    let mut names: Vec<String> = files
        .iter()
        .map(|p| p.strip_prefix(root).unwrap().display().to_string())
        .collect();
    names.sort();
    names
}

fn read(file: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap()
}

/// The module path of `file`: `src/sim/world.rs` → `["sim", "world"]`, `src/sim/mod.rs` →
/// `["sim"]`, `src/lib.rs` → `[]`.
fn module_of(file: &str) -> Vec<String> {
    let rel = file.trim_start_matches("src/").trim_end_matches(".rs");
    let mut parts: Vec<String> = rel.split('/').map(str::to_string).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts
}

/// The top-level `use` statements of `text` (outside `mod tests`), each on one line.
fn use_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if line.starts_with("#[cfg(test)]") {
            break;
        }
        if let Some(c) = current.as_mut() {
            c.push_str(line.trim());
            if line.contains(';') {
                out.push(current.take().unwrap());
            }
            continue;
        }
        let t = line.trim_end();
        let stripped = t
            .strip_prefix("pub(crate) ")
            .or_else(|| t.strip_prefix("pub(super) "))
            .or_else(|| t.strip_prefix("pub "))
            .unwrap_or(t);
        if let Some(rest) = stripped.strip_prefix("use ") {
            if rest.contains(';') {
                out.push(rest.to_string());
            } else {
                current = Some(rest.to_string());
            }
        }
    }
    out
}

/// The leaf paths of a use tree: `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand(tree: &str) -> Vec<String> {
    let tree = tree.trim().trim_end_matches(';').trim();
    let Some(open) = tree.find('{') else {
        let leaf = tree.split(" as ").next().unwrap_or(tree).trim();
        return vec![leaf.to_string()];
    };
    let prefix = &tree[..open];
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, ch) in inner.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(|p| expand(p.trim()))
        .map(|p| match p.as_str() {
            "self" => prefix.trim_end_matches("::").to_string(),
            _ => format!("{prefix}{p}"),
        })
        .collect()
}

/// The file of module `path`, if it is one of `files`.
fn file_of(path: &[String], files: &BTreeSet<String>) -> Option<String> {
    if path.is_empty() {
        return Some("src/lib.rs".into());
    }
    let base = format!("src/{}", path.join("/"));
    [format!("{base}.rs"), format!("{base}/mod.rs")]
        .into_iter()
        .find(|f| files.contains(f))
}

/// The file that defines what `path` (absolute, from the crate root) names: the deepest
/// module file on the path, and through the `pub use` lines of a `mod.rs` to the file the
/// item comes from.
fn resolve(path: &[String], files: &BTreeSet<String>, depth: usize) -> Option<String> {
    let mut k = path.len();
    while k > 0 && file_of(&path[..k], files).is_none() {
        k -= 1;
    }
    let file = file_of(&path[..k], files)?;
    let Some(item) = path.get(k) else {
        return Some(file);
    };
    if depth > 4 || !(file.ends_with("mod.rs") || file.ends_with("lib.rs")) {
        return Some(file);
    }
    // An item of a `mod.rs`: follow its re-export, if it has one.
    let module = module_of(&file);
    for line in use_lines(&read(&file)) {
        for leaf in expand(&line) {
            let name = leaf.rsplit("::").next().unwrap_or("");
            if name != item {
                continue;
            }
            if let Some(target) = absolute(&module, &leaf, true) {
                return resolve(&target, files, depth + 1).or(Some(file));
            }
        }
    }
    Some(file)
}

/// `leaf` (a path of a `use` line in module `module`) from the crate root; `None` for
/// another crate's. `in_mod`: the line is in the module's own `mod.rs` (`self`-relative
/// paths name its children).
fn absolute(module: &[String], leaf: &str, in_mod: bool) -> Option<Vec<String>> {
    let segs: Vec<&str> = leaf.split("::").collect();
    let mut base: Vec<String> = match segs[0] {
        "crate" => Vec::new(),
        "super" => {
            let mut m = module.to_vec();
            m.pop();
            m
        }
        "self" => module.to_vec(),
        first
            if in_mod
                && !first.is_empty()
                && first.chars().all(|c| c.is_lowercase() || c == '_') =>
        {
            // `pub use child::Item;` in a mod.rs.
            let mut m = module.to_vec();
            m.push(first.to_string());
            m.extend(segs[1..].iter().map(|s| s.to_string()));
            return Some(m);
        }
        _ => return None,
    };
    let mut rest = &segs[1..];
    while rest.first() == Some(&"super") {
        base.pop();
        rest = &rest[1..];
    }
    base.extend(rest.iter().map(|s| s.to_string()));
    Some(base)
}

/// The import graph: each file and the files its `use` lines name (mod.rs and lib.rs left
/// out: they declare their children, and every re-export is followed through them).
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let files: BTreeSet<String> = sources().into_iter().collect();
    let mut g = BTreeMap::new();
    for f in &files {
        if f.ends_with("mod.rs") || f.ends_with("lib.rs") || f.starts_with("src/bin/") {
            continue;
        }
        let module = module_of(f);
        let mut to = BTreeSet::new();
        let text = read(f);
        let leaves: Vec<String> = use_lines(&text)
            .iter()
            .flat_map(|l| expand(l))
            .chain(inline_paths(&text))
            .collect();
        {
            for leaf in leaves {
                let Some(path) = absolute(&module, &leaf, false) else {
                    continue;
                };
                if let Some(target) = resolve(&path, &files, 0) {
                    if &target != f && !target.ends_with("mod.rs") && !target.ends_with("lib.rs") {
                        to.insert(target);
                    }
                }
            }
        }
        g.insert(f.clone(), to);
    }
    g
}

/// The `crate::…` and `super::…` paths written in the code of `text` (outside `use` lines,
/// comments and `mod tests`): `crate::dynamics::forward_kinematics(…)`.
fn inline_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in code_only(text) {
        if line.starts_with("#[cfg(test)]") {
            break;
        }
        let t = line.trim_start();
        if t.starts_with("use ") || t.starts_with("pub use ") || t.starts_with("pub(crate) use ") {
            continue;
        }
        for start in ["crate::", "super::"] {
            let mut from = 0;
            while let Some(i) = line[from..].find(start) {
                let at = from + i;
                let before = line[..at].chars().next_back();
                from = at + start.len();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                    continue;
                }
                let path: String = line[at..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                    .collect();
                out.push(path.trim_end_matches(':').to_string());
            }
        }
    }
    out
}

/// The strongly connected components of more than one file (Tarjan).
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on.insert(v);
        let g = s.g;
        for w in g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !g.contains_key(w) {
                continue;
            }
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut c = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                c.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if c.len() > 1 {
                c.sort();
                s.out.push(c);
            }
        }
    }
    let mut s = State {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out.sort();
    s.out
}

/// `text` with string and char literals and `//` comments blanked, so that braces count.
fn code_only(text: &str) -> Vec<String> {
    text.lines()
        .map(|line| {
            let mut out = String::new();
            let mut chars = line.chars().peekable();
            let mut in_str = false;
            while let Some(c) = chars.next() {
                if in_str {
                    match c {
                        '\\' => {
                            chars.next();
                        }
                        '"' => in_str = false,
                        _ => {}
                    }
                    continue;
                }
                match c {
                    '"' => in_str = true,
                    '/' if chars.peek() == Some(&'/') => break,
                    '\'' => {
                        // A char literal ('{', '\n') or a lifetime ('a).
                        let rest: String = chars.clone().take(3).collect();
                        if rest.starts_with('\\') || rest.chars().nth(1) == Some('\'') {
                            for d in chars.by_ref() {
                                if d == '\'' {
                                    break;
                                }
                            }
                        }
                    }
                    _ => out.push(c),
                }
            }
            out
        })
        .collect()
}

/// Items of `file` whose body spans more than `limit` lines (from the line of the
/// keyword to the closing brace): `(file:line name, lines)`. `keyword` is `fn` or `struct`;
/// for a struct the figure is its number of fields.
fn long_items(file: &str, keyword: &str, limit: usize) -> Vec<(String, usize)> {
    let lines = code_only(&read(file));
    let mut out = Vec::new();
    let token = format!("{keyword} ");
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let t = [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "const ",
            "unsafe ",
            "async ",
        ]
        .iter()
        .fold(t, |t, p| t.strip_prefix(p).unwrap_or(t));
        let Some(rest) = t.strip_prefix(&token) else {
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // Find the body's braces.
        let (mut depth, mut opened, mut size) = (0i64, false, 0usize);
        let mut end = i;
        'scan: for (j, l) in lines.iter().enumerate().skip(i) {
            for c in l.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    ';' if !opened => break 'scan,
                    _ => {}
                }
            }
            if keyword == "struct" && opened && depth == 1 && j > i {
                let f = l.trim();
                if f.ends_with(',') && f.contains(':') && !f.starts_with('#') {
                    size += 1;
                }
            }
            if opened && depth == 0 {
                end = j;
                break;
            }
        }
        if keyword == "fn" {
            size = end + 1 - i;
        }
        if opened && size > limit {
            out.push((format!("{file}:{} {name}", i + 1), size));
        }
    }
    out
}

#[test]
fn import_cycles_between_files() {
    let g = graph();
    let found = cycles(&g);
    for c in &found {
        println!("cycle: {}", c.join(" "));
        for f in c {
            let to: Vec<&String> = g[f].iter().filter(|t| c.contains(t)).collect();
            println!("    {f} → {to:?}");
        }
    }
    assert!(found.is_empty(), "import cycles: {found:?}");
}

#[test]
fn long_functions_and_wide_structs() {
    let mut long = Vec::new();
    let mut wide = Vec::new();
    for f in sources() {
        long.extend(long_items(&f, "fn", 60));
        wide.extend(long_items(&f, "struct", 20));
    }
    for (item, n) in &long {
        println!("fn over 60 lines: {item} ({n})");
    }
    for (item, n) in &wide {
        println!("struct over 20 fields: {item} ({n})");
    }
    let unlisted = |found: &[(String, usize)], left: &[&str]| -> Vec<String> {
        found
            .iter()
            .map(|(item, _)| item.clone())
            .filter(|item| {
                !left.iter().any(|l| {
                    item.starts_with(l.split(' ').next().unwrap())
                        && item.ends_with(l.split(' ').nth(1).unwrap())
                })
            })
            .collect()
    };
    let long_new = unlisted(&long, LONG_LEFT);
    let wide_new = unlisted(&wide, WIDE_LEFT);
    assert!(long_new.is_empty(), "functions over 60 lines: {long_new:?}");
    assert!(wide_new.is_empty(), "structs over 20 fields: {wide_new:?}");
}

/// What is left over the limits, each with why (none now: the dynamics workspace `Data`
/// groups its model constants and intermediates in `KernelConstants` and `Workspace`, the
/// recording's `start` and `RobotFrames::new` are split into their stages, and control/'s
/// long functions and wide structs are split or grouped).
const LONG_LEFT: &[&str] = &[];
const WIDE_LEFT: &[&str] = &[];

/// The run loop's stepper and the engine's world stay short: each file at most 400 lines.
#[test]
fn runner_and_sim_world_are_short() {
    for f in ["src/scene/runner/mod.rs", "src/sim/world.rs"] {
        let lines = read(f).lines().count();
        assert!(lines <= 400, "{f}: {lines} lines");
    }
}

/// One name per concept: no `x.rs` beside a folder `x/` (a module is a file or a folder
/// with its `mod.rs`, a binary of several files `src/bin/x/main.rs`).
#[test]
fn no_file_beside_a_folder_of_its_name() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = sources();
    let beside: Vec<&String> = files
        .iter()
        .filter(|f| root.join(f.trim_end_matches(".rs")).is_dir())
        .collect();
    assert!(
        beside.is_empty(),
        "files beside a folder of their name: {beside:?}"
    );
}

/// The script itself on small inputs.
#[test]
fn the_measures_work_on_known_inputs() {
    assert_eq!(
        expand("crate::sim::{EngineConfig, contact::{A, B as C}, self};"),
        [
            "crate::sim::EngineConfig",
            "crate::sim::contact::A",
            "crate::sim::contact::B",
            "crate::sim"
        ]
    );
    let mut g = BTreeMap::new();
    let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
    g.insert("a".to_string(), set(&["b"]));
    g.insert("b".to_string(), set(&["c"]));
    g.insert("c".to_string(), set(&["a"]));
    g.insert("d".to_string(), set(&["a"]));
    assert_eq!(cycles(&g), vec![vec!["a", "b", "c"]]);
    assert_eq!(
        code_only("let s = \"{\"; let c = '{'; // {"),
        ["let s = ; let c = ; "]
    );
}
