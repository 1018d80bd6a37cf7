//! Reading a scene file: TOML text, `--set key=value` overrides, and deserialisation that
//! names the offending field.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use toml::Value;

/// Why a scene file cannot be used. Every message is one line naming the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file cannot be read. The cause is the error's `source` only (not repeated in this
    /// message): `anyhow`'s `{:#}` and [`error_chain`](fn@crate::error_chain) append it once.
    #[error("{}: cannot read scene", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: malformed TOML: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: {field}: {message}")]
    Field {
        file: String,
        field: String,
        message: String,
    },
    #[error("--set {arg}: {message}")]
    Override { arg: String, message: String },
}

impl SceneError {
    /// An invalid value of `field` in `file`.
    pub fn field(file: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Field {
            file: file.to_string(),
            field: field.into(),
            message: message.into(),
        }
    }
}

impl SceneError {
    /// The error, saying which `--set` override set its field when one did (the field
    /// `tasks[0].kp` by `tasks.0.kp=…`, or a field under the override's key, or the table
    /// holding it: an unknown key `tasks.0.kdd` is an error of `tasks[0]`).
    pub fn from_overrides(self, overrides: &[String]) -> Self {
        let Self::Field {
            file,
            field,
            message,
        } = self
        else {
            return self;
        };
        let path = field.replace('[', ".").replace(']', "");
        let set = overrides.iter().find(|o| {
            let key = o.split_once('=').map_or(o.as_str(), |(k, _)| k.trim());
            let under = |a: &str, b: &str| a.strip_prefix(b).is_some_and(|r| r.starts_with('.'));
            key == path || under(&path, key) || under(key, &path)
        });
        match set {
            Some(o) => Self::Field {
                file,
                field,
                message: format!("{message} (from --set {o})"),
            },
            None => Self::Field {
                file,
                field,
                message,
            },
        }
    }
}

/// Reads and parses a TOML file into a value tree.
pub fn read_toml(path: &Path) -> Result<(String, Value), SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let value = parse_toml(&text, &path.display().to_string())?;
    Ok((text, value))
}

/// Parses TOML text; `file` names it in errors.
pub fn parse_toml(text: &str, file: &str) -> Result<Value, SceneError> {
    text.parse::<toml::Table>()
        .map(Value::Table)
        .map_err(|e| SceneError::Parse {
            file: file.to_string(),
            message: one_line(&e.to_string()),
        })
}

/// Folds a multi-line message (TOML errors quote the source) into one line.
fn one_line(message: &str) -> String {
    let mut lines = message.lines().map(str::trim).filter(|l| !l.is_empty());
    let head = lines.next().unwrap_or("").trim_end_matches(':').to_string();
    // toml's messages end with the actual reason after the quoted source lines.
    let reason = message
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('|') && !l.contains(" | "))
        .unwrap_or("");
    if reason.is_empty() || reason == head {
        head
    } else {
        format!("{head}: {reason}")
    }
}

/// Applies one `key=value` override, `key` a dotted path (`controller.kind`,
/// `tasks.2.kp`: array elements by 0-based index), `value` TOML (`2.5`, `[1, 2]`,
/// `"dls"`); a value that does not parse as TOML is taken as a string.
pub fn apply_override(root: &mut Value, arg: &str) -> Result<(), SceneError> {
    let err = |message: String| SceneError::Override {
        arg: arg.to_string(),
        message,
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| err("expected key=value".into()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(err("empty key".into()));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(raw.to_string())),
        Err(_) => Value::String(raw.trim().to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut node = root;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        node = match node {
            Value::Table(t) => {
                if last {
                    t.insert(part.to_string(), value);
                    return Ok(());
                }
                t.entry(part.to_string())
                    .or_insert_with(|| Value::Table(toml::Table::new()))
            }
            Value::Array(a) => {
                let idx: usize = part
                    .parse()
                    .map_err(|_| err(format!("'{part}' must be an index into an array")))?;
                let len = a.len();
                let slot = a
                    .get_mut(idx)
                    .ok_or_else(|| err(format!("index {idx} out of range (length {len})")))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(err(format!("'{}' is not a table", parts[..i].join(".")))),
        };
    }
    Ok(())
}

/// Deserialises a value tree, naming the field at fault (`tasks[1].kp`) in the error.
pub fn deserialize<T: DeserializeOwned>(value: Value, file: &str) -> Result<T, SceneError> {
    let copy = value.clone();
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." {
            "(top level)".to_string()
        } else {
            path
        };
        // The message alone: the field path is named already (toml's display would add
        // its own ``in `key` ``).
        let message = one_line(e.into_inner().message());
        let field = refine_path(&copy, &field, &message).unwrap_or(field);
        SceneError::field(file, field, message)
    })
}

/// The field under `path` a value error is about, when serde lost it: inside a flattened,
/// internally tagged table (a task's `kind` fields) the path stops at the table
/// (`tasks[0]`). A message `…, got X` names the value: the one key of that table whose value
/// is `X` (or holds it, an array) is the field (`tasks[0].kp`).
fn refine_path(root: &Value, path: &str, message: &str) -> Option<String> {
    let got = message.rsplit_once(", got ")?.1.trim();
    let mut node = root;
    for part in path.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        node = node.get(name)?;
        if let Some(i) = index {
            node = node.get(i)?;
        }
    }
    let holds = |v: &Value| match v {
        Value::Array(a) => a.iter().any(|x| x.to_string() == got),
        v => v.to_string() == got,
    };
    let keys: Vec<&String> = node
        .as_table()?
        .iter()
        .filter(|(_, v)| holds(v))
        .map(|(k, _)| k)
        .collect();
    match keys[..] {
        [k] => Some(format!("{path}.{k}")),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_reach_nested_tables_and_arrays() {
        let mut v = parse_toml(
            "a = 1\n[b]\nc = \"x\"\n[[t]]\nk = 1.0\n[[t]]\nk = 2.0\n",
            "f",
        )
        .unwrap();
        apply_override(&mut v, "a=3").unwrap();
        apply_override(&mut v, "b.c=dls").unwrap();
        apply_override(&mut v, "t.1.k=[1, 2]").unwrap();
        apply_override(&mut v, "new.deep=true").unwrap();
        assert_eq!(v["a"].as_integer(), Some(3));
        assert_eq!(v["b"]["c"].as_str(), Some("dls"));
        assert_eq!(v["t"][1]["k"].as_array().unwrap().len(), 2);
        assert_eq!(v["new"]["deep"].as_bool(), Some(true));
        assert!(apply_override(&mut v, "t.5.k=1").is_err());
        assert!(apply_override(&mut v, "a.b=1").is_err());
        assert!(apply_override(&mut v, "novalue").is_err());
    }

    #[test]
    fn parse_errors_are_one_line() {
        let e = parse_toml("a = [1, 2\nb = 3\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml: malformed TOML"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
}
