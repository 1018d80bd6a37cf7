//! `--vary KEY=VALUES`: one axis of a sweep, the values a scene field takes.
//!
//! `VALUES` is either a list of TOML values separated by the commas outside brackets,
//! braces and quotes (`tasks.0.kp=[100,100,100],[50,50,50]` is two values), a linear range
//! `start:stop:count`, or a logarithmic range `log:start:stop:count` (both ends included).
//! The key is a dotted path as for `--set` ([`crate::scene::apply_override`]).

use super::SweepError;

/// One varied scene field and its values, each a TOML value as `--set KEY=VALUE` takes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Axis {
    /// Dotted key (`controller.kind`, `tasks.1.bd`).
    pub key: String,
    /// The values, as TOML text, in the order given.
    pub values: Vec<String>,
}

impl Axis {
    /// Parses `KEY=V1,V2,...`, `KEY=start:stop:count` or `KEY=log:start:stop:count`.
    ///
    /// ```
    /// use nullspace::sweep::Axis;
    /// let a = Axis::parse("tasks.0.kp=[100,100,100],[50,50,50]").unwrap();
    /// assert_eq!(a.values, ["[100,100,100]", "[50,50,50]"]);
    /// let r = Axis::parse("tasks.1.bd=2:8:4").unwrap();
    /// assert_eq!(r.values, ["2.0", "4.0", "6.0", "8.0"]);
    /// let l = Axis::parse("tau_msr.observer_gain=log:10:1000:3").unwrap();
    /// assert_eq!(l.values, ["10.0", "100.0", "1000.0"]);
    /// ```
    pub fn parse(arg: &str) -> Result<Self, SweepError> {
        let err = |message: &str| SweepError::Vary {
            arg: arg.to_string(),
            message: message.to_string(),
        };
        let (key, raw) = arg
            .split_once('=')
            .ok_or_else(|| err("expected KEY=V1,V2,... or KEY=start:stop:count"))?;
        let key = key.trim();
        if key.is_empty() {
            return Err(err("empty key"));
        }
        let values = match range(raw.trim()) {
            Some(r) => r.map_err(|m| err(&m))?,
            None => split_values(raw).map_err(|m| err(&m))?,
        };
        if values.is_empty() || values.iter().any(|v| v.is_empty()) {
            return Err(err("empty value"));
        }
        Ok(Self {
            key: key.to_string(),
            values,
        })
    }

    /// `KEY=VALUE` of value `i`, as `--set` takes it.
    pub fn set(&self, i: usize) -> String {
        format!("{}={}", self.key, self.values[i])
    }
}

/// Splits `raw` at the commas outside `[]`, `{}` and quotes; trims each value.
pub fn split_values(raw: &str) -> Result<Vec<String>, String> {
    let mut values = Vec::new();
    let (mut depth, mut quote, mut cur) = (0i32, None::<char>, String::new());
    for c in raw.chars() {
        match (quote, c) {
            (Some(q), _) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                values.push(std::mem::take(&mut cur).trim().to_string());
                continue;
            }
            _ => {}
        }
        if depth < 0 {
            return Err("unbalanced brackets".into());
        }
        cur.push(c);
    }
    if depth != 0 || quote.is_some() {
        return Err("unbalanced brackets or quotes".into());
    }
    values.push(cur.trim().to_string());
    Ok(values)
}

/// A range `start:stop:count` or `log:start:stop:count`, if `raw` has that shape (`None`: a
/// list of values); its values, or why the range is invalid.
fn range(raw: &str) -> Option<Result<Vec<String>, String>> {
    let parts: Vec<&str> = raw.split(':').collect();
    let (log, nums) = match parts.as_slice() {
        ["log", rest @ ..] if rest.len() == 3 => (true, rest),
        rest if rest.len() == 3 => (false, rest),
        _ => return None,
    };
    let start = nums[0].trim().parse::<f64>().ok()?;
    let stop = nums[1].trim().parse::<f64>().ok()?;
    let Ok(count) = nums[2].trim().parse::<usize>() else {
        return Some(Err(format!("count '{}' must be a whole number", nums[2])));
    };
    Some(range_values(log, start, stop, count))
}

/// `count` values from `start` to `stop` (both included), evenly spaced or evenly spaced in
/// `log10`; each formatted as a TOML float.
fn range_values(log: bool, start: f64, stop: f64, count: usize) -> Result<Vec<String>, String> {
    if count == 0 {
        return Err("count must be at least 1".into());
    }
    if !(start.is_finite() && stop.is_finite()) {
        return Err("start and stop must be finite".into());
    }
    if log && !(start > 0.0 && stop > 0.0) {
        return Err("a log range needs start > 0 and stop > 0".into());
    }
    let (a, b) = if log {
        (start.log10(), stop.log10())
    } else {
        (start, stop)
    };
    let value = |i: usize| {
        if i == 0 {
            return start;
        }
        if i + 1 == count {
            return stop;
        }
        let x = a + (b - a) * i as f64 / (count - 1) as f64;
        if log {
            10f64.powf(x)
        } else {
            x
        }
    };
    Ok((0..count).map(|i| format!("{:?}", value(i))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commas_inside_brackets_and_quotes_do_not_split() {
        let a = Axis::parse(r#"k=[1,2],{ a = 1, b = 2 },"x,y",3"#).unwrap();
        assert_eq!(a.values, ["[1,2]", "{ a = 1, b = 2 }", r#""x,y""#, "3"]);
    }

    #[test]
    fn ranges_include_both_ends() {
        assert_eq!(
            Axis::parse("k=0:1:3").unwrap().values,
            ["0.0", "0.5", "1.0"]
        );
        assert_eq!(Axis::parse("k=5:5:1").unwrap().values, ["5.0"]);
        let l = Axis::parse("k=log:1:100:5").unwrap().values;
        assert_eq!(l.len(), 5);
        assert_eq!(l[2], "10.0");
        assert!((l[1].parse::<f64>().unwrap() - 10f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_string_with_colons_is_a_value() {
        assert_eq!(Axis::parse("k=a:b:c").unwrap().values, ["a:b:c"]);
    }

    #[test]
    fn bad_axes_name_the_argument() {
        for bad in [
            "k",
            "=1",
            "k=",
            "k=[1,2",
            "k=1,,2",
            "k=1:2:0",
            "k=log:0:1:3",
            "k=1:2:x",
        ] {
            let e = Axis::parse(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }
}
