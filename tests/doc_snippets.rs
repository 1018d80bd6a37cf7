//! Every ```toml block of README.md and docs/*.md loads: a whole scene (one with a
//! `description` and a `[robot]`) through the path of `scene check` ([`Scene::load`], then
//! [`nullspace::scene::check`]), a fragment merged into a base scene first, so that a wrong
//! field, a misplaced one or a wrong value in the documentation fails here.
//!
//! A fragment is merged into `scenes/case2_engine_msr.toml` at its root. An HTML comment on
//! the line before the block can say otherwise:
//! `<!-- snippet base=scenes/case1_dls.toml at=tasks.1 -->` (another base scene; merge at a
//! dotted path, array entries by 0-based index) or `<!-- snippet skip: why -->`. Merging:
//! tables merge key by key, except that a table with a `kind` (one variant of a tagged
//! enum) replaces the base's whole; any other value, arrays included, replaces the base's.
//! Relative paths (`robot.urdf`, `plant_urdf`, `package_dirs`) are read from `scenes/`, as in
//! a scene file there.

mod common;

use std::path::Path;

use nullspace::scene::Scene;
use toml::Value;

/// Blocks known not to load, by file and a line of their text, each with why; the test fails
/// when one of them loads, so that it leaves this list once fixed.
const KNOWN: &[(&str, &str, &str)] = &[];

/// One ```toml block: where it is, its directives and its text.
struct Snippet {
    file: String,
    line: usize,
    directive: String,
    text: String,
}

/// The ```toml blocks of `file` (relative to the repository).
fn snippets(file: &str) -> Vec<Snippet> {
    let text = std::fs::read_to_string(common::repo(file)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim_start().starts_with("```toml") {
            let directive = (i > 0)
                .then(|| lines[i - 1].trim())
                .filter(|l| l.starts_with("<!-- snippet"))
                .map(|l| {
                    l.trim_start_matches("<!-- snippet")
                        .trim_end_matches("-->")
                        .trim()
                        .to_string()
                })
                .unwrap_or_default();
            let start = i + 1;
            let mut end = start;
            while end < lines.len() && !lines[end].trim_start().starts_with("```") {
                end += 1;
            }
            out.push(Snippet {
                file: file.to_string(),
                line: i + 1,
                directive,
                text: lines[start..end].join("\n"),
            });
            i = end;
        }
        i += 1;
    }
    out
}

/// `frag` merged into `base` (see the module doc).
fn merge(base: &mut Value, frag: Value) {
    match (base, frag) {
        (Value::Table(b), Value::Table(f)) => {
            for (k, v) in f {
                match b.get_mut(&k) {
                    Some(old @ Value::Table(_))
                        if v.as_table().is_some_and(|t| !t.contains_key("kind")) =>
                    {
                        merge(old, v)
                    }
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, f) => *b = f,
    }
}

/// The value at dotted `path` of `root` (array entries by index).
fn at<'a>(root: &'a mut Value, path: &str) -> &'a mut Value {
    path.split('.')
        .fold(root, |v, key| match key.parse::<usize>() {
            Ok(i) => &mut v.as_array_mut().expect("an array")[i],
            Err(_) => v
                .get_mut(key)
                .unwrap_or_else(|| panic!("no key {key} in {path}")),
        })
}

/// Relative paths of `[robot]` made absolute, from `scenes/`.
fn absolute_paths(scene: &mut Value) {
    let dir = common::repo("scenes");
    let abs = |v: &mut Value| {
        if let Some(s) = v.as_str() {
            if Path::new(s).is_relative() {
                *v = Value::String(dir.join(s).display().to_string());
            }
        }
    };
    let Some(robot) = scene.get_mut("robot") else {
        return;
    };
    for key in ["urdf", "plant_urdf"] {
        if let Some(v) = robot.get_mut(key) {
            abs(v);
        }
    }
    if let Some(Value::Array(dirs)) = robot.get_mut("package_dirs") {
        dirs.iter_mut().for_each(abs);
    }
}

/// Loads `s` as `scene check` would: `Err` with the one-line error when it does not.
fn load(s: &Snippet, k: usize) -> Result<(), String> {
    let fragment: Value = toml::from_str(&s.text).map_err(|e| format!("not TOML: {e}"))?;
    let mut base = String::from("scenes/case2_engine_msr.toml");
    let mut path = None;
    for word in s.directive.split_whitespace() {
        if let Some(b) = word.strip_prefix("base=") {
            base = b.to_string();
        } else if let Some(p) = word.strip_prefix("at=") {
            path = Some(p.to_string());
        }
    }
    let whole = fragment.get("description").is_some() && fragment.get("robot").is_some();
    let mut scene = if whole {
        fragment
    } else {
        let text = std::fs::read_to_string(common::repo(&base)).unwrap();
        let mut scene: Value = toml::from_str(&text).unwrap();
        match &path {
            Some(p) => merge(at(&mut scene, p), fragment),
            None => merge(&mut scene, fragment),
        }
        scene
    };
    absolute_paths(&mut scene);
    let name = format!("{}_{}_{k}.toml", s.file.replace(['/', '.'], "_"), s.line);
    let file = common::scratch("doc_snippets").join(name);
    std::fs::write(&file, toml::to_string(&scene).unwrap()).unwrap();
    let scene = Scene::load(&file, &[]).map_err(|e| nullspace::error_chain(&e))?;
    nullspace::scene::check(&scene, None).map_err(|e| nullspace::error_chain(&e))?;
    Ok(())
}

/// README.md and every docs/*.md.
fn documents() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(common::repo("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .map(|p| format!("docs/{}", p.file_name().unwrap().to_string_lossy()))
        .collect();
    files.sort();
    files.insert(0, "README.md".into());
    files
}

#[test]
fn every_toml_block_of_the_documentation_loads() {
    let mut failures = Vec::new();
    let mut loaded = 0;
    for (k, s) in documents().iter().flat_map(|f| snippets(f)).enumerate() {
        if s.directive.starts_with("skip") {
            continue;
        }
        let known = KNOWN
            .iter()
            .find(|(f, line, _)| *f == s.file && s.text.contains(line));
        match (load(&s, k), known) {
            (Ok(()), None) => loaded += 1,
            (Err(e), None) => failures.push(format!("{}:{}: {e}", s.file, s.line)),
            (Err(_), Some(_)) => {}
            (Ok(()), Some((_, _, why))) => failures.push(format!(
                "{}:{}: loads now: remove it from KNOWN ({why})",
                s.file, s.line
            )),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(loaded >= 10, "only {loaded} blocks found");
}

/// The test fails on a wrong field: `clearance` under `[sensing]` (where the README of
/// 65c892c listed it) instead of `[recording]`.
#[test]
fn a_misplaced_field_fails() {
    let s = |text: &str| Snippet {
        file: "inline".into(),
        line: 1,
        directive: String::new(),
        text: text.into(),
    };
    let e = load(&s("[sensing]\nseed = 0\nclearance = 0.05"), 1).unwrap_err();
    assert!(e.contains("sensing") && e.contains("clearance"), "{e}");
    load(&s("[recording]\nclearance = 0.05"), 2).unwrap();
}
