//! Rows left out of a recording where nothing changes: of a run of equal rows only the first
//! and the last are sent.
//!
//! Lossless for what the viewer shows and for any latest-at query: a time series is drawn as
//! a polyline through its rows, and between the first and the last row of a run of equal
//! values it is the same horizontal segment whether the rows between are there or not; a
//! transform or a point holds its last logged value until the next one, which is the same
//! value. A reader that wants every control step takes, at each step's time, the latest row
//! at or before it (`tests/common/rrd.rs`, `latest_at`). Equal means bit for bit in `f32`,
//! the type the rows are recorded in.
//!
//! What it saves: on `case2_engine_msr` (25 s, 1 kHz) the contact torques and force outside
//! contact, `contact_active`, the λ of a fixed stack, the desired tool point while it is
//! held — 41 % of the time-series rows (docs/recording.md, "Size").

/// The state of one entity's rows between sends: the last row seen and whether it was left
/// out (then it is kept when the run ends, or at the end of the send, so that every send
/// ends with the entity's latest value). Rows are given by their index in the send.
#[derive(Clone, Debug, Default)]
pub(super) struct ConstantRuns {
    /// Values of the last row seen.
    last: Vec<f32>,
    /// Whether a row was seen.
    started: bool,
    /// Index in the current send of the last row seen, if it was left out.
    held: Option<usize>,
}

impl ConstantRuns {
    /// Takes row `i` of the send, `values`, and appends to `keep` the indices of the rows to
    /// send: none while the row equals the last one; the held last row of the run and this
    /// row when it differs.
    pub fn push(&mut self, i: usize, values: &[f32], keep: &mut Vec<usize>) {
        if self.started && same_bits(&self.last, values) {
            self.held = Some(i);
            return;
        }
        self.flush(keep);
        self.started = true;
        self.last.clear();
        self.last.extend_from_slice(values);
        keep.push(i);
    }

    /// Appends the held last row, if any: at the end of every send.
    pub fn flush(&mut self, keep: &mut Vec<usize>) {
        if let Some(i) = self.held.take() {
            keep.push(i);
        }
    }

    /// The indices of `rows` (one send, in time order) to send, `rows` given as `f32`
    /// values by `values` (appended to its buffer argument).
    pub fn kept<T>(&mut self, rows: &[T], values: impl Fn(&T, &mut Vec<f32>)) -> Vec<usize> {
        let mut keep = Vec::with_capacity(rows.len());
        let mut row = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            row.clear();
            values(r, &mut row);
            self.push(i, &row, &mut keep);
        }
        self.flush(&mut keep);
        keep
    }
}

/// The [`ConstantRuns`] of a `Transform3D` entity, over its whole rows: the viewer resolves a
/// transform from one row, the latest that holds any of its components, and takes what that
/// row lacks as unset (Rerun's `re_tf`: a row with only a rotation has no translation, a row
/// without a `child_frame` belongs to the entity's own frame). So every row sent carries the
/// translation and the rotation; a row is left out only inside a run of rows equal in both
/// (an obstacle at rest). A joint's rows are [`super::joint_pose::JointRows`].
#[derive(Clone, Debug, Default)]
pub(super) struct PoseRuns {
    pub rows: ConstantRuns,
}

impl PoseRuns {
    /// Sends the poses (translation, quaternion `xyzw`) at times `t` to `path`, without the
    /// rows inside runs of equal poses.
    pub fn send(
        &mut self,
        stream: &::rerun::RecordingStream,
        path: &str,
        t: &[f64],
        poses: &[([f32; 3], [f32; 4])],
    ) -> Result<(), super::RecordError> {
        let keep = self.rows.kept(poses, |p, v| {
            v.extend_from_slice(&p.0);
            v.extend_from_slice(&p.1);
        });
        let time = ::rerun::log::TimeColumn::new_duration_secs(
            super::TIMELINE,
            keep.iter().map(|i| t[*i]),
        );
        let transform = ::rerun::Transform3D::update_fields()
            .with_many_translation(keep.iter().map(|i| poses[*i].0))
            .with_many_quaternion(
                keep.iter()
                    .map(|i| ::rerun::Quaternion::from_xyzw(poses[*i].1)),
            );
        stream.send_columns(path, [time], transform.columns_of_unit_batches()?)?;
        Ok(())
    }
}

/// Whether two rows are equal bit for bit (`NaN` equals itself, `-0` differs from `0`).
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `rows` in sends of `send` rows; returns the indices (in all rows) sent.
    fn sent(rows: &[f32], send: usize) -> Vec<usize> {
        let mut r = ConstantRuns::default();
        let mut out = Vec::new();
        for (k, chunk) in rows.chunks(send).enumerate() {
            let keep = r.kept(chunk, |x, v| v.push(*x));
            out.extend(keep.iter().map(|i| k * send + i));
        }
        out
    }

    #[test]
    fn a_run_keeps_its_first_and_last_row() {
        let rows = [0.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0];
        assert_eq!(sent(&rows, 100), [0, 1, 4, 5, 6]);
    }

    #[test]
    fn every_send_ends_with_the_latest_value() {
        let rows = [1.0; 10];
        assert_eq!(sent(&rows, 4), [0, 3, 7, 9]);
    }

    #[test]
    fn latest_at_every_row_gives_the_row() {
        // Any sequence: the value at or before each row among the rows sent is the row's.
        let rows: Vec<f32> = (0..200).map(|i| ((i / 7) % 3) as f32 * 0.5).collect();
        for send in [1, 3, 16, 1000] {
            let kept = sent(&rows, send);
            assert!(kept.windows(2).all(|w| w[0] < w[1]), "rows in order");
            for (i, x) in rows.iter().enumerate() {
                let k = kept.iter().rposition(|j| *j <= i).unwrap();
                assert_eq!(rows[kept[k]], *x, "row {i}, sends of {send}");
            }
            assert!(kept.len() < rows.len() || send == 1);
        }
    }

    #[test]
    fn empty_rows_are_equal() {
        let mut r = ConstantRuns::default();
        assert_eq!(r.kept(&[(); 5], |_, _| {}), [0, 4]);
        assert_eq!(r.kept(&[(); 3], |_, _| {}), [2]);
    }

    #[test]
    fn rows_differ_by_bits() {
        let mut r = ConstantRuns::default();
        let rows = [0.0f32, -0.0, f32::NAN, f32::NAN, 1.0];
        assert_eq!(r.kept(&rows, |x, v| v.extend([*x, 1.0])), [0, 1, 2, 3, 4]);
    }
}
