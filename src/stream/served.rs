//! A database loaded for serving, with the models it was built with.

use crate::audio_features::AudioFeatureSpec;
use crate::database::Database;
use crate::engine::PlanConfig;
use crate::matching::matcher::MatchData;
use crate::models::ModelSet;
use crate::motion::{JointMap, Pose, Skeleton};
use crate::Result;
use std::path::{Path, PathBuf};

/// One served database. The file stays mapped for the life of the process (a server loads its
/// databases once at start), which lets every stream borrow the matcher's view of it without a
/// lifetime to thread through the front ends.
#[derive(Debug)]
pub struct ServedDatabase {
    pub name: String,
    pub path: PathBuf,
    db: &'static Database,
    data: MatchData<'static>,
    pub models: ModelSet,
    pub plan: PlanConfig,
    /// The continuous audio features' definition, when the database has them.
    pub features: Option<AudioFeatureSpec>,
    pub skeleton: Skeleton,
    pub base: Pose,
    pub map: JointMap,
}

impl ServedDatabase {
    /// Opens `path`, checks it against `models` and the matcher's view, and keeps it mapped.
    pub fn load(name: &str, path: &Path, models: ModelSet) -> Result<ServedDatabase> {
        let db = Database::open(path)?;
        db.check_models(&models)?;
        let db: &'static Database = Box::leak(Box::new(db));
        let data = db.match_data()?;
        let (skeleton, base) = db.skeleton()?;
        let map = JointMap::resolve(&skeleton);
        let features = match db.header().settings.audio_features {
            Some(_) => Some(AudioFeatureSpec::from_settings(&db.header().settings)?),
            None => None,
        };
        let plan = PlanConfig {
            settings: db.header().settings.clone(),
            audio: models.audio.params().clone(),
        };
        Ok(ServedDatabase {
            name: name.to_string(),
            path: path.to_path_buf(),
            db,
            data,
            models,
            plan,
            features,
            skeleton,
            base,
            map,
        })
    }

    pub fn database(&self) -> &'static Database {
        self.db
    }

    pub fn data(&self) -> MatchData<'static> {
        self.data
    }
}
