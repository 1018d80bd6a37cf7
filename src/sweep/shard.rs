//! `--shard I/N`: the I-th of N disjoint slices of a sweep's runs, for batch schedulers
//! (one array task per slice), and the merge of their `summary.csv` files.

use super::table::{SummaryTable, RUN};
use super::{Point, SweepError};

/// Slice `index` (1-based) of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, 1 ≤ index ≤ count.
    pub index: usize,
    /// How many slices.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` with 1 ≤ I ≤ N.
    ///
    /// ```
    /// use nullspace::sweep::Shard;
    /// assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
    /// assert!(Shard::parse("0/3").is_err());
    /// ```
    pub fn parse(arg: &str) -> Result<Self, SweepError> {
        let err = || SweepError::Shard(arg.to_string());
        let (i, n) = arg.split_once('/').ok_or_else(err)?;
        let index: usize = i.trim().parse().map_err(|_| err())?;
        let count: usize = n.trim().parse().map_err(|_| err())?;
        if index == 0 || index > count {
            return Err(err());
        }
        Ok(Self { index, count })
    }

    /// The runs of this slice: a contiguous block, the blocks of `1/N … N/N` covering
    /// `points` exactly once.
    pub fn select<'a>(&self, points: &'a [Point]) -> &'a [Point] {
        let len = points.len();
        let a = (self.index - 1) * len / self.count;
        let b = self.index * len / self.count;
        &points[a..b]
    }
}

/// Joins the tables of the shards of one sweep: the union of their columns, rows in run
/// order; a run in two tables is an error.
pub fn merge(tables: &[SummaryTable]) -> Result<SummaryTable, SweepError> {
    let mut out = SummaryTable::default();
    let mut rows = Vec::new();
    for t in tables {
        for r in &t.rows {
            let run: usize = r[0]
                .parse()
                .map_err(|_| SweepError::Merge(format!("'{}' is not a run number", r[0])))?;
            rows.push((
                run,
                t.header.iter().cloned().zip(r.iter().cloned()).collect(),
            ));
        }
    }
    rows.sort_by_key(|(run, _)| *run);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(SweepError::Merge(format!(
            "run {} is in two tables",
            w[0].0
        )));
    }
    out.header.push(RUN.to_string());
    for t in tables {
        for h in &t.header {
            if !out.header.contains(h) {
                out.header.push(h.clone());
            }
        }
    }
    for (_, cells) in rows {
        out.push(cells);
    }
    Ok(out)
}

/// Run numbers below the largest one that no table has (a shard that did not finish).
pub fn missing_runs(t: &SummaryTable) -> Vec<usize> {
    let have: Vec<usize> = t.rows.iter().filter_map(|r| r[0].parse().ok()).collect();
    let max = have.iter().copied().max().unwrap_or(0);
    (0..max).filter(|r| !have.contains(r)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_run_once() {
        let points: Vec<Point> = (0..10).map(|run| Point { run, at: vec![run] }).collect();
        let mut seen = Vec::new();
        for i in 1..=3 {
            seen.extend(
                Shard { index: i, count: 3 }
                    .select(&points)
                    .iter()
                    .map(|p| p.run),
            );
        }
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        let more: usize = (1..=12)
            .map(|i| {
                Shard {
                    index: i,
                    count: 12,
                }
                .select(&points)
                .len()
            })
            .sum();
        assert_eq!(more, 10);
    }

    #[test]
    fn bad_shards_are_errors() {
        for bad in ["3", "4/3", "a/3", "1/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn merge_orders_rows_and_rejects_duplicates() {
        let t = |runs: &[&str]| SummaryTable {
            header: vec!["run".into(), "k".into()],
            rows: runs
                .iter()
                .map(|r| vec![r.to_string(), "v".into()])
                .collect(),
        };
        let m = merge(&[t(&["2", "3"]), t(&["0", "1"])]).unwrap();
        assert_eq!(
            m.rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
            ["0", "1", "2", "3"]
        );
        assert!(missing_runs(&m).is_empty());
        assert!(merge(&[t(&["1"]), t(&["1"])]).is_err());
        assert_eq!(missing_runs(&t(&["0", "3"])), [1, 2]);
    }
}
