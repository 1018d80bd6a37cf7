//! `--expect "FIGURE OP VALUE"`: a run that checks itself. `FIGURE` is one of the summary's
//! named figures ([`super::FIGURES`]), `OP` one of `<`, `<=`, `>`, `>=`, `==`, `!=`, `VALUE`
//! a number (`1e-4`).

use super::figure::{figure, figure_names, figure_names_of, is_figure_name};
use super::SweepError;
use crate::record::Summary;

/// A comparison operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl Op {
    /// Operators by their text, two-character ones first (so `<=` is not read as `<`).
    const ALL: [(&'static str, Op); 6] = [
        ("<=", Op::Le),
        (">=", Op::Ge),
        ("==", Op::Eq),
        ("!=", Op::Ne),
        ("<", Op::Lt),
        (">", Op::Gt),
    ];

    /// Whether `a OP b` holds (false when either is NaN, except for `!=`).
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Op::Lt => a < b,
            Op::Le => a <= b,
            Op::Gt => a > b,
            Op::Ge => a >= b,
            Op::Eq => a == b,
            Op::Ne => a != b,
        }
    }
}

/// One expectation on a run's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Expectation {
    /// The expression as written.
    pub text: String,
    /// The figure's name.
    pub figure: String,
    /// The comparison.
    pub op: Op,
    /// The bound.
    pub value: f64,
}

impl Expectation {
    /// Parses `FIGURE OP VALUE`.
    ///
    /// ```
    /// use nullspace::sweep::Expectation;
    /// let e = Expectation::parse("tool_err_max < 1e-4").unwrap();
    /// assert_eq!(e.figure, "tool_err_max");
    /// assert!(Expectation::parse("tool_error < 1e-4").is_err());
    /// ```
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let err = |message: String| SweepError::Expect {
            expr: text.to_string(),
            message,
        };
        let (at, sym, op) = Op::ALL
            .iter()
            .filter_map(|&(sym, op)| text.find(sym).map(|at| (at, sym, op)))
            .min_by_key(|&(at, sym, _)| (at, usize::MAX - sym.len()))
            .ok_or_else(|| err("expected FIGURE OP VALUE with OP one of < <= > >= == !=".into()))?;
        let name = text[..at].trim();
        let bound = text[at + sym.len()..].trim();
        if !is_figure_name(name) {
            return Err(err(format!(
                "unknown figure '{name}' (figures: {})",
                figure_names()
            )));
        }
        let value = bound
            .parse::<f64>()
            .ok()
            .filter(|v| !v.is_nan())
            .ok_or_else(|| err(format!("'{bound}' is not a number")))?;
        Ok(Self {
            text: text.trim().to_string(),
            figure: name.to_string(),
            op,
            value,
        })
    }

    /// The measured value if the expectation fails on `s`, `None` if it holds; an error if
    /// the run has no such figure (a task number beyond its tasks).
    pub fn check(&self, s: &Summary) -> Result<Option<f64>, SweepError> {
        let measured = figure(s, &self.figure).ok_or_else(|| SweepError::Expect {
            expr: self.text.clone(),
            message: format!(
                "the run has no figure '{}' (its figures: {})",
                self.figure,
                figure_names_of(s)
            ),
        })?;
        Ok((!self.op.holds(measured, self.value)).then_some(measured))
    }
}

/// Parses every `--expect`.
pub fn parse_all(texts: &[String]) -> Result<Vec<Expectation>, SweepError> {
    texts.iter().map(|t| Expectation::parse(t)).collect()
}

/// The failed expectations of run `name`, one line each (`name: expected X, measured V`).
pub fn failures(
    expectations: &[Expectation],
    name: &str,
    s: &Summary,
) -> Result<Vec<String>, SweepError> {
    let mut out = Vec::new();
    for e in expectations {
        if let Some(v) = e.check(s)? {
            out.push(format!(
                "{name}: expected {}, measured {} = {v:e}",
                e.text, e.figure
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> Summary {
        Summary {
            ee_err_max: 5e-5,
            task_err_max: vec![1e-3],
            task_err_rms: vec![1e-4],
            saturated_steps: 0,
            ..Default::default()
        }
    }

    #[test]
    fn expectations_pass_and_fail_as_written() {
        let s = summary();
        let holds = |t: &str| Expectation::parse(t).unwrap().check(&s).unwrap().is_none();
        assert!(holds("tool_err_max < 1e-4"));
        assert!(!holds("tool_err_max > 1e-4"));
        assert!(holds("tool_err_max<=5e-5"));
        assert!(holds("tool_err_max >= 5e-5"));
        assert!(!holds("tool_err_max < 5e-5"));
        assert!(holds("saturated_steps == 0"));
        assert!(holds("task1_err_max != 0"));
        let f = Expectation::parse("task1_err_rms < 1e-5").unwrap();
        assert_eq!(f.check(&s).unwrap(), Some(1e-4));
    }

    #[test]
    fn parse_errors_name_the_expression() {
        for bad in [
            "tool_err_max",
            "tool_error < 1",
            "tool_err_max < x",
            "< 1",
            "tool_err_max < ",
            "task0_err_max < 1",
        ] {
            let e = Expectation::parse(bad).unwrap_err().to_string();
            assert!(e.contains(bad.trim()), "{bad}: {e}");
        }
    }

    #[test]
    fn a_task_beyond_the_runs_tasks_is_an_error_not_a_pass() {
        let e = Expectation::parse("task2_err_max < 1").unwrap();
        assert!(e.check(&summary()).is_err());
    }
}
