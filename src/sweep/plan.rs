//! The runs of a sweep: every combination of the axes (`--grid`) or the axes side by side
//! (`--zip`), numbered from 0 in a fixed order, so that shards and merges agree.

use super::{Axis, SweepError};

/// How the axes of a sweep combine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Combine {
    /// Every combination (the Cartesian product); the last axis varies fastest.
    #[default]
    Grid,
    /// Value `i` of every axis together; all axes have the same length.
    Zip,
}

/// One run of a sweep: its number and the value index on each axis.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Point {
    /// Run number, from 0, in the plan's order.
    pub run: usize,
    /// Per axis, the index of its value.
    pub at: Vec<usize>,
}

/// The axes of a sweep and its runs in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    /// The varied fields.
    pub axes: Vec<Axis>,
    /// Every run, numbered 0, 1, ….
    pub points: Vec<Point>,
}

impl Plan {
    /// The runs of `axes` combined as `combine` says.
    ///
    /// ```
    /// use nullspace::sweep::{Axis, Combine, Plan};
    /// let axes = vec![Axis::parse("a=1,2").unwrap(), Axis::parse("b=3,4,5").unwrap()];
    /// assert_eq!(Plan::new(axes.clone(), Combine::Grid).unwrap().points.len(), 6);
    /// assert!(Plan::new(axes, Combine::Zip).is_err()); // 2 and 3 values
    /// ```
    pub fn new(axes: Vec<Axis>, combine: Combine) -> Result<Self, SweepError> {
        if axes.is_empty() {
            return Err(SweepError::Plan(
                "nothing to vary: give --vary KEY=VALUES".into(),
            ));
        }
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.key == a.key) {
                return Err(SweepError::Plan(format!("--vary {} given twice", a.key)));
            }
        }
        let points = match combine {
            Combine::Grid => grid(&axes),
            Combine::Zip => zip(&axes)?,
        };
        Ok(Self { axes, points })
    }

    /// The `--set` overrides of `point`: `KEY=VALUE` per axis.
    pub fn sets(&self, point: &Point) -> Vec<String> {
        self.axes
            .iter()
            .zip(&point.at)
            .map(|(a, &i)| a.set(i))
            .collect()
    }

    /// Checks every varied value against `scene` before anything runs: the scene loads
    /// with the fixed overrides `sets` and that value alone, or, when it does not (a value
    /// valid only with another, `--zip --vary tasks.2.joints=[3],[3,4] --vary
    /// tasks.2.reference.q=[0.4],[0.4,0.1]`), with the values of some run of the plan that
    /// has it. A value with which no run loads (an unknown key, a value of the wrong type)
    /// is the error, naming the `--vary` argument and the scene's field; a combination that
    /// does not load while its values do elsewhere is a failed run, a row with its error.
    pub fn check(&self, scene: &std::path::Path, sets: &[String]) -> Result<(), SweepError> {
        let loads = |extra: &[String]| {
            let with: Vec<String> = sets.iter().chain(extra).cloned().collect();
            crate::scene::Scene::load(scene, &with).map(|_| ())
        };
        for (k, a) in self.axes.iter().enumerate() {
            for i in 0..a.values.len() {
                let Err(e) = loads(&[a.set(i)]) else {
                    continue;
                };
                let mut runs = self.points.iter().filter(|p| p.at[k] == i);
                if runs.any(|p| loads(&self.sets(p)).is_ok()) {
                    continue;
                }
                // The argument is named first: not again as an override.
                let e = e
                    .to_string()
                    .replace(&format!(" (from --set {})", a.set(i)), "");
                return Err(SweepError::Vary {
                    arg: a.set(i),
                    message: e,
                });
            }
        }
        Ok(())
    }

    /// The values of `point`, one per axis (TOML text).
    pub fn values(&self, point: &Point) -> Vec<String> {
        self.axes
            .iter()
            .zip(&point.at)
            .map(|(a, &i)| a.values[i].clone())
            .collect()
    }
}

/// The Cartesian product, last axis fastest.
fn grid(axes: &[Axis]) -> Vec<Point> {
    let total: usize = axes.iter().map(|a| a.values.len()).product();
    (0..total)
        .map(|run| {
            let mut rest = run;
            let mut at = vec![0; axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                at[k] = rest % a.values.len();
                rest /= a.values.len();
            }
            Point { run, at }
        })
        .collect()
}

/// Value `i` of every axis for run `i`.
fn zip(axes: &[Axis]) -> Result<Vec<Point>, SweepError> {
    let n = axes[0].values.len();
    if let Some(a) = axes.iter().find(|a| a.values.len() != n) {
        return Err(SweepError::Plan(format!(
            "--zip needs axes of one length: {} has {n} values, {} has {}",
            axes[0].key,
            a.key,
            a.values.len()
        )));
    }
    Ok((0..n)
        .map(|run| Point {
            run,
            at: vec![run; axes.len()],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes() -> Vec<Axis> {
        vec![
            Axis::parse("a=1,2").unwrap(),
            Axis::parse("b=x,y,z").unwrap(),
        ]
    }

    #[test]
    fn grid_runs_every_combination_last_axis_fastest() {
        let p = Plan::new(axes(), Combine::Grid).unwrap();
        let v: Vec<Vec<String>> = p.points.iter().map(|q| p.values(q)).collect();
        assert_eq!(v[0], ["1", "x"]);
        assert_eq!(v[1], ["1", "y"]);
        assert_eq!(v[3], ["2", "x"]);
        assert_eq!(v.len(), 6);
        assert_eq!(p.sets(&p.points[5]), ["a=2", "b=z"]);
    }

    #[test]
    fn zip_pairs_values_and_wants_equal_lengths() {
        let mut a = axes();
        a[1] = Axis::parse("b=x,y").unwrap();
        let p = Plan::new(a, Combine::Zip).unwrap();
        assert_eq!(p.points.len(), 2);
        assert_eq!(p.values(&p.points[1]), ["2", "y"]);
        assert!(Plan::new(axes(), Combine::Zip).is_err());
    }

    #[test]
    fn a_key_varied_twice_is_an_error() {
        let a = vec![Axis::parse("a=1").unwrap(), Axis::parse("a=2").unwrap()];
        assert!(Plan::new(a, Combine::Grid).is_err());
    }
}
