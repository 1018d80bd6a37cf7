//! Reading a Rerun recording (`.rrd`) back in Rust, with Rerun's own decoder
//! (`re_log_encoding`, re-exported by the `rerun` crate): no Python, no network.
//!
//! [`read_rrd`] summarises a file as the JSON object `tests/read_rrd.py` prints (the Python
//! reader is kept as a cross-check in `.ci/run`), so both readers can be compared key by key:
//!
//! ```text
//! {"recordings": N, "blueprints": N, "timelines": [...],
//!  "entities": {path: {"rows": temporal rows, "static_rows": static rows,
//!                      "components": [component identifiers], "t_min": s, "t_max": s}}}
//! ```
//!
//! Rows are summed over every chunk of the entity, only the recording stores count (the
//! blueprint's entities are under `"blueprint_entities"`). [`scalar_series`] returns the
//! values of one `Scalars` entity in time order, to check recorded values against the run.

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::Path;

use rerun::external::arrow::datatypes::DataType;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use serde_json::{json, Value};

/// The name of the simulated-time timeline the recorder writes.
const SIM_TIME: &str = "sim_time";

/// Every message of a recording, decoded, in file order.
pub fn messages(file: &Path) -> Vec<LogMsg> {
    let f = std::fs::File::open(file)
        .unwrap_or_else(|e| panic!("{}: cannot open the recording: {e}", file.display()));
    DecoderApp::decode_eager(BufReader::new(f))
        .unwrap_or_else(|e| panic!("{}: not a Rerun recording: {e}", file.display()))
        .map(|m| m.unwrap_or_else(|e| panic!("{}: decoding failed: {e}", file.display())))
        .collect()
}

/// The chunk a message carries, with whether its store is a blueprint.
fn chunk_of(file: &Path, msg: &LogMsg) -> Option<(bool, Chunk)> {
    let LogMsg::ArrowMsg(store, arrow) = msg else {
        return None;
    };
    let chunk = Chunk::from_arrow_msg(arrow)
        .unwrap_or_else(|e| panic!("{}: bad chunk: {e}", file.display()));
    Some((store.is_blueprint(), chunk))
}

/// Every chunk of a recording, decoded, with whether its store is a blueprint.
pub fn chunks(file: &Path) -> Vec<(bool, Chunk)> {
    messages(file)
        .iter()
        .filter_map(|m| chunk_of(file, m))
        .collect()
}

#[derive(Default)]
struct EntitySummary {
    rows: u64,
    static_rows: u64,
    components: BTreeSet<String>,
    t_min: Option<f64>,
    t_max: Option<f64>,
}

impl EntitySummary {
    fn add(&mut self, chunk: &Chunk, timelines: &mut BTreeSet<String>) {
        let n = chunk.num_rows() as u64;
        if chunk.is_static() {
            self.static_rows += n;
        } else {
            self.rows += n;
        }
        for c in chunk.components_identifiers() {
            self.components.insert(c.as_str().to_string());
        }
        for (name, col) in chunk.timelines() {
            timelines.insert(name.as_str().to_string());
            if name.as_str() != SIM_TIME || n == 0 {
                continue;
            }
            let times = col.times_raw();
            let lo = times.iter().copied().min().unwrap_or(0) as f64 / 1e9;
            let hi = times.iter().copied().max().unwrap_or(0) as f64 / 1e9;
            self.t_min = Some(self.t_min.map_or(lo, |t| t.min(lo)));
            self.t_max = Some(self.t_max.map_or(hi, |t| t.max(hi)));
        }
    }

    fn to_json(&self) -> Value {
        json!({
            "rows": self.rows,
            "static_rows": self.static_rows,
            "components": self.components.iter().collect::<Vec<_>>(),
            "t_min": self.t_min,
            "t_max": self.t_max,
        })
    }
}

/// The summary of a recording (see the module documentation for its shape).
pub fn read_rrd(file: &Path) -> Value {
    let messages = messages(file);
    // The store ids, each counted once.
    let (mut recordings, mut blueprints) = (BTreeSet::new(), BTreeSet::new());
    for m in &messages {
        let id = m.store_id();
        let key = format!("{id:?}");
        if id.is_blueprint() {
            blueprints.insert(key);
        } else {
            recordings.insert(key);
        }
    }
    let mut entities: BTreeMap<String, EntitySummary> = BTreeMap::new();
    let mut bp_entities: BTreeMap<String, EntitySummary> = BTreeMap::new();
    let mut timelines = BTreeSet::new();
    let mut bp_timelines = BTreeSet::new();
    for (blueprint, chunk) in messages.iter().filter_map(|m| chunk_of(file, m)) {
        let path = chunk.entity_path().to_string();
        if blueprint {
            bp_entities
                .entry(path)
                .or_default()
                .add(&chunk, &mut bp_timelines);
        } else {
            entities
                .entry(path)
                .or_default()
                .add(&chunk, &mut timelines);
        }
    }
    let map = |m: &BTreeMap<String, EntitySummary>| -> serde_json::Map<String, Value> {
        m.iter().map(|(k, v)| (k.clone(), v.to_json())).collect()
    };
    json!({
        "recordings": recordings.len(),
        "blueprints": blueprints.len(),
        "timelines": timelines.iter().collect::<Vec<_>>(),
        "entities": map(&entities),
        "blueprint_entities": map(&bp_entities),
    })
}

/// The values of the `Scalars` entity `path` (e.g. `/plots/q`), as `(sim_time s, values)`
/// rows in time order, gathered over every chunk of the recording (`f32` or `f64` values,
/// widened to `f64`).
pub fn scalar_series(file: &Path, path: &str) -> Vec<(f64, Vec<f64>)> {
    let mut rows = Vec::new();
    for (blueprint, chunk) in chunks(file) {
        if blueprint || chunk.entity_path().to_string() != path || chunk.is_static() {
            continue;
        }
        let Some(times) = chunk
            .timelines()
            .iter()
            .find(|(name, _)| name.as_str() == SIM_TIME)
            .map(|(_, col)| col.times_raw().to_vec())
        else {
            continue;
        };
        let component = "Scalars:scalars".into();
        let f32s = chunk
            .raw_component_array(component)
            .is_some_and(|a| *a.data_type() == DataType::Float32);
        // The recorder writes f32 (`record::rerun::scalars_descriptor`); Rerun's own `Scalars`
        // are f64.
        let values: Vec<Vec<f64>> = if f32s {
            chunk
                .iter_slices::<f32>(component)
                .map(|v| v.iter().map(|x| f64::from(*x)).collect())
                .collect()
        } else {
            chunk
                .iter_slices::<f64>(component)
                .map(|v| v.to_vec())
                .collect()
        };
        for (t, v) in times.iter().zip(values) {
            rows.push((*t as f64 / 1e9, v));
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    rows
}

/// The row of `rows` (from [`scalar_series`]) a latest-at query at time `t` returns: the last
/// at or before `t` (the recorder leaves out the rows inside runs of equal rows, so this is
/// every step's value).
#[allow(dead_code)] // not every test binary that includes this module reads series
pub fn latest_at(rows: &[(f64, Vec<f64>)], t: f64) -> Option<&[f64]> {
    let k = rows.partition_point(|r| r.0 <= t + 1e-12);
    k.checked_sub(1).map(|k| rows[k].1.as_slice())
}

/// The strings of `component` in every row of a chunk, flattened.
pub fn chunk_strings(chunk: &Chunk, component: &str) -> Vec<String> {
    chunk
        .iter_slices::<String>(component.to_string().try_into().expect("component name"))
        .flat_map(|row| row.into_iter().map(|s| s.to_string()))
        .collect()
}

/// The names of entity `path`'s series (`SeriesLines:names`), in its chunks' order.
pub fn series_names(chunks: &[(bool, Chunk)], path: &str) -> Vec<String> {
    chunks
        .iter()
        .filter(|(bp, c)| !bp && c.entity_path().to_string() == path)
        .flat_map(|(_, c)| chunk_strings(c, "SeriesLines:names"))
        .collect()
}

/// The value of the static `u32` component (e.g. a colour, `Points3D:colors`) of entity
/// `path` among `chunks` (of [`chunks`]) that a viewer shows: the last static write of it.
pub fn static_u32(chunks: &[(bool, Chunk)], path: &str, component: &str) -> Option<Vec<u32>> {
    let id = || component.to_string().try_into().expect("component name");
    let rows = static_chunks(chunks, path).filter_map(|c| c.iter_slices::<u32>(id()).last());
    rows.last().map(|v| v.to_vec())
}

/// The value of the static `u8` component (e.g. `SeriesLines:aggregation_policy`) of entity
/// `path` among `chunks`, as [`static_u32`].
pub fn static_u8(chunks: &[(bool, Chunk)], path: &str, component: &str) -> Option<Vec<u8>> {
    let id = || component.to_string().try_into().expect("component name");
    let rows = static_chunks(chunks, path).filter_map(|c| c.iter_slices::<u8>(id()).last());
    rows.last().map(|v| v.to_vec())
}

/// The static recording chunks of entity `path`, in file order.
fn static_chunks<'c>(
    chunks: &'c [(bool, Chunk)],
    path: &'c str,
) -> impl Iterator<Item = &'c Chunk> {
    chunks
        .iter()
        .filter(move |(bp, c)| !bp && c.is_static() && c.entity_path().to_string() == path)
        .map(|(_, c)| c)
}

/// The views of a recording's blueprint: `(display name, contents queries)`, in no
/// particular order.
pub fn blueprint_views(file: &Path) -> Vec<(String, Vec<String>)> {
    let all = chunks(file);
    let bp: Vec<&Chunk> = all.iter().filter(|(b, _)| *b).map(|(_, c)| c).collect();
    let mut views = Vec::new();
    for c in &bp {
        let path = c.entity_path().to_string();
        let names = chunk_strings(c, "ViewBlueprint:display_name");
        let Some(name) = names.last() else {
            continue;
        };
        let contents = format!("{path}/ViewContents");
        let queries = bp
            .iter()
            .filter(|q| q.entity_path().to_string() == contents)
            .flat_map(|q| chunk_strings(q, "ViewContents:query"))
            .flat_map(|q| q.lines().map(str::to_string).collect::<Vec<_>>())
            .collect();
        views.push((name.clone(), queries));
    }
    views
}

/// The series picks of a recording's blueprint: `(view display name, entity path, visible
/// series)` for every visualizer override that sets `SeriesLines:visible_series` (a view
/// showing one series of a wide entity), in no particular order.
pub fn blueprint_series_picks(file: &Path) -> Vec<(String, String, Vec<bool>)> {
    let all = chunks(file);
    let bp: Vec<&Chunk> = all.iter().filter(|(b, _)| *b).map(|(_, c)| c).collect();
    let component = "SeriesLines:visible_series".into();
    let mut picks = Vec::new();
    for c in &bp {
        let path = c.entity_path().to_string();
        let Some(name) = chunk_strings(c, "ViewBlueprint:display_name").pop() else {
            continue;
        };
        let overrides = format!("{path}/ViewContents/overrides/");
        for o in &bp {
            let p = o.entity_path().to_string();
            let Some(entity) = p
                .strip_prefix(&overrides)
                .and_then(|rest| rest.rsplit_once("/visualizers/"))
                .map(|(e, _)| format!("/{e}"))
            else {
                continue;
            };
            if let Some(mask) = o.iter_slices::<bool>(component).last() {
                picks.push((name.clone(), entity, mask.iter().collect()));
            }
        }
    }
    picks
}
