//! API keys for both front ends: who a request is ([`Keys::authenticate`]), whether it may use a
//! database ([`Access::check_database`]) and its share of streams ([`Access::admit`]). The
//! gRPC interceptor ([`grpc`]) and the HTTP middleware ([`http`]) put an [`Access`] in each
//! request's extensions; the handlers use it. The stream core knows nothing of keys.
//!
//! Without a key file every request gets [`Access::Open`]. A key never appears in a log line or
//! an error message: only its name does.

pub mod grpc;
pub mod http;
pub mod keys;

use super::driver::Inbound;
use crate::{Error, Result};
use futures::Stream;
use keys::{Databases, KeyTable};
use std::collections::HashMap;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::task::{Context, Poll};

/// The scheme of the `authorization` header and metadata.
pub const BEARER: &str = "Bearer ";
/// A WebSocket client that cannot set headers (a browser) offers its key as the subprotocol
/// `bearer.KEY`, beside [`WS_PROTOCOL`], which the server answers with.
pub const WS_KEY_PROTOCOL_PREFIX: &str = "bearer.";
pub const WS_PROTOCOL: &str = "qpgesture.v1";

/// The server's keys, reloaded from their file on SIGHUP; `None`: no keys, everything open.
#[derive(Debug, Default)]
pub struct Keys {
    file: Option<PathBuf>,
    table: RwLock<Arc<KeyTable>>,
    /// Streams open per key name; kept across reloads, so that a reload does not reset them.
    open: Mutex<HashMap<String, Arc<AtomicUsize>>>,
}

impl Keys {
    /// No keys: every request is [`Access::Open`].
    pub fn open() -> Keys {
        Keys::default()
    }

    /// The keys of `file`; an empty file is refused (it would lock every client out).
    pub fn load(file: PathBuf) -> Result<Keys> {
        let table = read_table(&file)?;
        Ok(Keys {
            file: Some(file),
            table: RwLock::new(Arc::new(table)),
            open: Mutex::new(HashMap::new()),
        })
    }

    pub fn enabled(&self) -> bool {
        self.file.is_some()
    }

    /// Reads the key file again; on an error the keys in use stay. Gives the number of keys.
    pub fn reload(&self) -> Result<usize> {
        let Some(file) = &self.file else {
            return Ok(0);
        };
        let table = read_table(file)?;
        let n = table.len();
        *self.table.write().unwrap_or_else(|p| p.into_inner()) = Arc::new(table);
        Ok(n)
    }

    /// Who presents `key` (`None`: no key was sent).
    pub fn authenticate(&self, key: Option<&str>) -> Result<Access> {
        if !self.enabled() {
            return Ok(Access::Open);
        }
        let Some(key) = key.filter(|k| !k.is_empty()) else {
            return Err(Error::Unauthenticated(
                "an API key is needed: send `authorization: Bearer KEY`".into(),
            ));
        };
        let table = self.table.read().unwrap_or_else(|p| p.into_inner()).clone();
        let Some(entry) = table.find(key) else {
            return Err(Error::Unauthenticated("the API key is not valid".into()));
        };
        let open = self
            .open
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .entry(entry.name.clone())
            .or_default()
            .clone();
        Ok(Access::Key(Arc::new(Grant {
            name: entry.name.clone(),
            max_streams: entry.max_streams,
            databases: entry.databases.clone(),
            open,
        })))
    }
}

fn read_table(file: &std::path::Path) -> Result<KeyTable> {
    let table = KeyTable::read(file)?;
    if table.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no keys (add one with `qpgesture keys add`)",
            file.display()
        )));
    }
    Ok(table)
}

/// What a request may do.
#[derive(Debug, Clone)]
pub enum Access {
    /// The server has no keys.
    Open,
    Key(Arc<Grant>),
}

/// A known key's name and limits.
#[derive(Debug)]
pub struct Grant {
    pub name: String,
    max_streams: Option<usize>,
    databases: Databases,
    open: Arc<AtomicUsize>,
}

impl Access {
    /// The key's name, for logs (`None` when open).
    pub fn name(&self) -> Option<&str> {
        match self {
            Access::Open => None,
            Access::Key(g) => Some(&g.name),
        }
    }

    /// One more stream of this key, refused at once past its quota.
    pub fn admit(&self) -> Result<KeyPermit> {
        let Access::Key(grant) = self else {
            return Ok(KeyPermit { open: None });
        };
        let max = grant.max_streams.unwrap_or(usize::MAX);
        let taken = grant
            .open
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
                (n < max).then_some(n + 1)
            });
        if taken.is_err() {
            return Err(Error::QuotaExceeded(format!(
                "the API key {:?} has its {max} concurrent stream(s) open",
                grant.name
            )));
        }
        Ok(KeyPermit {
            open: Some(grant.open.clone()),
        })
    }

    /// Whether the key may use the database `requested` (`""`: `default`, the server's
    /// default database).
    pub fn check_database(&self, requested: &str, default: &str) -> Result<()> {
        let Access::Key(grant) = self else {
            return Ok(());
        };
        let name = if requested.is_empty() {
            default
        } else {
            requested
        };
        if grant.databases.allows(name) {
            return Ok(());
        }
        Err(Error::PermissionDenied(format!(
            "the API key {:?} may not use database {}",
            grant.name,
            quoted_name(name)
        )))
    }
}

/// A database name as an error quotes it: at most 64 characters, the client chose it.
fn quoted_name(name: &str) -> String {
    let cut: String = name.chars().take(64).collect();
    if cut.len() < name.len() {
        format!("{cut:?}…")
    } else {
        format!("{cut:?}")
    }
}

/// One open stream of a key; dropping it frees its place in the key's quota.
#[derive(Debug)]
pub struct KeyPermit {
    open: Option<Arc<AtomicUsize>>,
}

impl Drop for KeyPermit {
    fn drop(&mut self) {
        if let Some(open) = &self.open {
            open.fetch_sub(1, Ordering::AcqRel);
        }
    }
}

/// A stream's messages with its key's rules applied: a config naming a database the key may not
/// use becomes a `PermissionDenied` error (which ends the stream); the key's permit lives as
/// long as the stream does.
pub struct Guarded<S> {
    inner: S,
    access: Access,
    default_database: String,
    _permit: KeyPermit,
}

impl<S> Guarded<S> {
    pub fn new(inner: S, access: Access, permit: KeyPermit, default_database: String) -> Self {
        Guarded {
            inner,
            access,
            default_database,
            _permit: permit,
        }
    }
}

impl<S> Stream for Guarded<S>
where
    S: Stream<Item = Result<Inbound>> + Unpin,
{
    type Item = Result<Inbound>;

    fn poll_next(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Option<Self::Item>> {
        let this = &mut *self;
        match Pin::new(&mut this.inner).poll_next(cx) {
            Poll::Ready(Some(Ok(Inbound::Config(request)))) => Poll::Ready(Some(
                this.access
                    .check_database(&request.database, &this.default_database)
                    .map(|()| Inbound::Config(request)),
            )),
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::keys::{format_entry, hash_key, KeyEntry};
    use super::*;
    use crate::ErrorKind;

    fn keys_with(entries: &[KeyEntry]) -> (tempfile::TempDir, Keys) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("keys");
        let text: Vec<String> = entries.iter().map(format_entry).collect();
        std::fs::write(&path, text.join("\n")).unwrap();
        let keys = Keys::load(path).unwrap();
        (dir, keys)
    }

    #[test]
    fn a_key_gets_its_quota_and_databases_and_a_wrong_one_nothing() {
        let (_dir, keys) = keys_with(&[KeyEntry {
            hash: hash_key("secret-a"),
            name: "a".into(),
            max_streams: Some(1),
            databases: Databases::Only(["default".to_string()].into()),
        }]);
        for wrong in [None, Some(""), Some("secret-b")] {
            let e = keys.authenticate(wrong).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::Unauthenticated);
            assert!(!e.to_string().contains("secret"), "{e}");
        }
        let access = keys.authenticate(Some("secret-a")).unwrap();
        assert_eq!(access.name(), Some("a"));
        access.check_database("", "default").unwrap();
        let e = access.check_database("other", "default").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::PermissionDenied);
        let first = access.admit().unwrap();
        // Another request with the same key shares its quota.
        let again = keys.authenticate(Some("secret-a")).unwrap();
        assert_eq!(again.admit().unwrap_err().kind(), ErrorKind::QuotaExceeded);
        drop(first);
        let _second = again.admit().unwrap();
    }

    #[test]
    fn a_reload_keeps_the_open_counts_and_a_bad_file_keeps_the_old_keys() {
        let entry = KeyEntry {
            hash: hash_key("k"),
            name: "k".into(),
            max_streams: Some(1),
            databases: Databases::All,
        };
        let (dir, keys) = keys_with(std::slice::from_ref(&entry));
        let _open = keys.authenticate(Some("k")).unwrap().admit().unwrap();
        std::fs::write(dir.path().join("keys"), "not a key line").unwrap();
        assert!(keys.reload().is_err());
        let access = keys.authenticate(Some("k")).unwrap();
        assert_eq!(access.admit().unwrap_err().kind(), ErrorKind::QuotaExceeded);
        std::fs::write(dir.path().join("keys"), format_entry(&entry)).unwrap();
        assert_eq!(keys.reload().unwrap(), 1);
        let access = keys.authenticate(Some("k")).unwrap();
        assert_eq!(access.admit().unwrap_err().kind(), ErrorKind::QuotaExceeded);
    }

    #[test]
    fn without_a_key_file_everything_is_open() {
        let keys = Keys::open();
        let access = keys.authenticate(None).unwrap();
        assert!(access.name().is_none());
        access.check_database("any", "default").unwrap();
        let _a = access.admit().unwrap();
        let _b = access.admit().unwrap();
    }
}
