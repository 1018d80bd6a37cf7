//! One line for an error and every cause below it, the way the binaries print them.

use std::error::Error;

/// `error`'s message followed by each of its [`Error::source`]s, joined by `": "`: the one
/// line a user sees (what `anyhow`'s `{:#}` prints). Only the first line of each message is
/// kept, and a cause whose text its wrapper already ends with (a wrapper that prints its
/// inner error) is said once.
///
/// # Examples
/// ```
/// use nullspace::error_chain;
/// #[derive(Debug, thiserror::Error)]
/// #[error("scene.toml: obstacle 'arm'")]
/// struct Outer(#[source] std::num::ParseFloatError);
///
/// let e = Outer("x".parse::<f64>().unwrap_err());
/// assert_eq!(error_chain(&e), "scene.toml: obstacle 'arm': invalid float literal");
/// ```
pub fn error_chain(error: &(dyn Error + 'static)) -> String {
    let mut line = first_line(&error.to_string()).to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let text = cause.to_string();
        let first = first_line(&text);
        if !line.ends_with(first) {
            line.push_str(": ");
            line.push_str(first);
        }
        source = cause.source();
    }
    line
}

fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("wrapper: {0}")]
    struct Repeats(#[source] std::fmt::Error);

    #[derive(Debug, thiserror::Error)]
    #[error("top")]
    struct Top(#[source] Repeats);

    #[test]
    fn a_cause_its_wrapper_already_prints_is_said_once() {
        let e = Top(Repeats(std::fmt::Error));
        assert_eq!(
            error_chain(&e),
            "top: wrapper: an error occurred when formatting an argument"
        );
    }
}
