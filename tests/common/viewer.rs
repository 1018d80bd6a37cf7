//! What the viewer's 3-D view draws: the pose of a transform frame at a time, resolved from a
//! recording by Rerun's own transform code (`re_tf`, the crate the viewer resolves its
//! transforms with), not by reading components one by one.
//!
//! The two differ: the viewer resolves a `Transform3D` from one row, the latest that holds any
//! of its components (translation, rotation, scale, matrix, parent frame), and takes the other
//! components as unset — a row with only a rotation has no translation, and a row without a
//! `child_frame` belongs to the entity's own frame, not to the named frame an earlier row set.
//! A reader taking each component's latest value on its own ([`super::rrd::latest_at`]) does
//! not see that.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use re_tf::{TransformForest, TransformFrameIdHash, TransformResolutionCache};
use rerun::external::re_entity_db::{EntityDb, TimeInt};
use rerun::log::LogMsg;
use rerun::{EntityPath, TimelineName};

/// The transform frames of one recording, as the viewer resolves them.
pub struct ViewerPoses {
    db: EntityDb,
    cache: TransformResolutionCache,
}

/// A frame's pose in its tree's root (the entity hierarchy's root `/` for the world of a run).
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    pub translation: Vector3<f64>,
    /// The 3×3 part (a rotation when the frames are rigid).
    pub matrix: Matrix3<f64>,
}

impl Pose {
    /// As an isometry, the 3×3 part taken as the rotation nearest to it.
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.translation),
            UnitQuaternion::from_matrix(&self.matrix),
        )
    }
}

impl ViewerPoses {
    /// Loads the first recording store of `file` (not its blueprint) into the viewer's store.
    pub fn open(file: &Path) -> Self {
        let mut db: Option<EntityDb> = None;
        for msg in super::rrd::messages(file) {
            let LogMsg::ArrowMsg(store, _) = &msg else {
                continue;
            };
            if store.is_blueprint() {
                continue;
            }
            let db = db.get_or_insert_with(|| EntityDb::new(store.clone()));
            if db.store_id() == store {
                db.add_log_msg(&msg)
                    .unwrap_or_else(|e| panic!("{}: the store refuses it: {e}", file.display()));
            }
        }
        let db = db.unwrap_or_else(|| panic!("{}: no recording store", file.display()));
        let mut cache = TransformResolutionCache::new(&db);
        cache.ensure_timeline_is_initialized(db.storage_engine().store(), timeline());
        Self { db, cache }
    }

    /// The pose of a named frame (a URDF link, `link_4`) at `t` seconds of `sim_time`.
    pub fn frame(&self, name: &str, t: f64) -> Option<Pose> {
        self.pose(TransformFrameIdHash::from_str(name), t)
    }

    /// The pose of an entity's own frame (`world/obstacles/arm`) at `t` seconds.
    pub fn entity(&self, path: &str, t: f64) -> Option<Pose> {
        self.pose(
            TransformFrameIdHash::from_entity_path(&EntityPath::from(path)),
            t,
        )
    }

    fn pose(&self, frame: TransformFrameIdHash, t: f64) -> Option<Pose> {
        let ns = (t * 1e9).round() as i64;
        let query = re_chunk_store_query(ns);
        let forest = TransformForest::new(&self.db, &self.cache, &query);
        let root_from = forest.root_from_frame(frame)?;
        let a = root_from.target_from_source;
        let c = a.matrix3.to_cols_array();
        Some(Pose {
            translation: Vector3::new(a.translation.x, a.translation.y, a.translation.z),
            matrix: Matrix3::from_column_slice(&c),
        })
    }
}

fn timeline() -> TimelineName {
    TimelineName::from_static_str("sim_time")
}

fn re_chunk_store_query(ns: i64) -> rerun::external::re_chunk_store::LatestAtQuery {
    rerun::external::re_chunk_store::LatestAtQuery::new(timeline(), TimeInt::new_temporal(ns))
}
