//! The rigs a server or a command can retarget to: the built-in ones and custom rigs
//! registered at startup, by name. `database` (or no name) is the database's own skeleton.

use super::builtin::{builtin, BUILTIN_RIGS};
use super::custom;
use super::rig::Rig;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// The name of the database's own skeleton, the default target.
pub const DATABASE_TARGET: &str = "database";

#[derive(Debug, Clone)]
pub struct Rigs {
    rigs: BTreeMap<String, Arc<Rig>>,
}

impl Rigs {
    /// The built-in rigs.
    pub fn builtin() -> Result<Rigs> {
        let mut rigs = BTreeMap::new();
        for name in BUILTIN_RIGS {
            let rig = builtin(name)
                .ok_or_else(|| Error::Internal(format!("no built-in rig {name}")))??;
            rigs.insert(name.to_string(), Arc::new(rig));
        }
        Ok(Rigs { rigs })
    }

    /// Adds the custom rig `name` from `path` (see [`custom`]). A name already taken, or not a
    /// plain word, is refused.
    pub fn register(&mut self, name: &str, path: &Path) -> Result<()> {
        let ok = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !ok {
            return Err(Error::invalid(format!(
                "rig name {name:?}: letters, digits, `_`, `-` and `.` only"
            )));
        }
        if name == DATABASE_TARGET || self.rigs.contains_key(name) {
            return Err(Error::invalid(format!(
                "rig name {name:?} is already taken"
            )));
        }
        let rig = custom::load(name, path)?;
        self.rigs.insert(name.to_string(), Arc::new(rig));
        Ok(())
    }

    /// Registers `NAME=FILE` entries.
    pub fn register_all(&mut self, entries: &[String]) -> Result<()> {
        for entry in entries {
            let (name, file) = entry
                .split_once('=')
                .ok_or_else(|| Error::invalid(format!("--rig {entry:?}: expected NAME=FILE")))?;
            self.register(name.trim(), Path::new(file.trim()))?;
        }
        Ok(())
    }

    /// The rig of a target name; `None` for the database's own skeleton ("" or `database`).
    pub fn get(&self, name: &str) -> Result<Option<Arc<Rig>>> {
        let name = name.trim();
        if name.is_empty() || name == DATABASE_TARGET {
            return Ok(None);
        }
        self.rigs.get(name).cloned().map(Some).ok_or_else(|| {
            Error::NotFound(format!(
                "no target rig {} (there are: {})",
                crate::error::echo(name),
                self.names().join(", ")
            ))
        })
    }

    /// Every target name, `database` first.
    pub fn names(&self) -> Vec<String> {
        std::iter::once(DATABASE_TARGET.to_string())
            .chain(self.rigs.keys().cloned())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_by_name_and_unknown_ones_not_found() {
        let rigs = Rigs::builtin().unwrap();
        assert!(rigs.get("").unwrap().is_none());
        assert!(rigs.get("database").unwrap().is_none());
        assert_eq!(rigs.get("vrm").unwrap().unwrap().name, "vrm");
        let e = rigs.get("maya").unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::NotFound);
        assert!(
            e.to_string().contains("database, mixamo, smplx, ue5, vrm"),
            "{e}"
        );
        let mut rigs = rigs;
        assert!(rigs.register("vrm", Path::new("x.vrm")).is_err());
        assert!(rigs.register("a b", Path::new("x.vrm")).is_err());
        assert!(rigs.register_all(&["nofile".into()]).is_err());
        let e = rigs
            .register("mine", Path::new("/nonexistent/rig.bvh"))
            .unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::NotFound);
    }
}
