//! The API key file: one key a line, as the SHA-256 of the key (never the key itself), a name,
//! the key's concurrent streams and the databases it may use.
//!
//! ```text
//! # sha256 of the key (hex)                                         name   streams  databases
//! 5c3f0a…(64 hex digits)…                                           alice  4        *
//! 9d1e77…                                                           kiosk  1        default,my
//! 0b4a2c…                                                           ops    -        *
//! ```
//!
//! `streams` is a number of streams (and `Generate` requests) the key may have open at once, or
//! `-` for no limit of its own (the server's `--max-streams` still holds); `databases` is `*` or
//! a comma-separated list of database names. `#` starts a comment. Keys are random (see
//! [`generate_key`]), so an unsalted hash is enough: nobody can guess a 256-bit key from it.

use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::Path;
use subtle::ConstantTimeEq;

/// The prefix of the keys [`generate_key`] makes, so that a key is recognisable in a secret
/// scanner; any string of visible ASCII without spaces is a valid key.
pub const KEY_PREFIX: &str = "qpg_";

/// Which databases a key may use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Databases {
    All,
    Only(BTreeSet<String>),
}

impl Databases {
    pub fn allows(&self, name: &str) -> bool {
        match self {
            Databases::All => true,
            Databases::Only(names) => names.contains(name),
        }
    }
}

/// One line of the key file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyEntry {
    pub hash: [u8; 32],
    pub name: String,
    /// Streams open at once; `None`: only the server's limit.
    pub max_streams: Option<usize>,
    pub databases: Databases,
}

/// The SHA-256 of a key, as the key file holds it.
pub fn hash_key(key: &str) -> [u8; 32] {
    Sha256::digest(key.as_bytes()).into()
}

/// A new random key: [`KEY_PREFIX`] and 32 bytes from the operating system's generator in hex.
pub fn generate_key() -> Result<String> {
    use rand::TryRngCore;
    let mut bytes = [0u8; 32];
    rand::rngs::OsRng
        .try_fill_bytes(&mut bytes)
        .map_err(|e| Error::Internal(format!("the system's random generator: {e}")))?;
    Ok(format!("{KEY_PREFIX}{}", hex::encode(bytes)))
}

/// A key file's line for `entry`.
pub fn format_entry(entry: &KeyEntry) -> String {
    let streams = entry
        .max_streams
        .map_or_else(|| "-".to_string(), |n| n.to_string());
    let databases = match &entry.databases {
        Databases::All => "*".to_string(),
        Databases::Only(names) => names.iter().cloned().collect::<Vec<_>>().join(","),
    };
    format!(
        "{} {} {streams} {databases}",
        hex::encode(entry.hash),
        entry.name
    )
}

/// The keys of a file, checked: well-formed lines, no name or hash given twice.
#[derive(Debug, Clone, Default)]
pub struct KeyTable {
    entries: Vec<KeyEntry>,
}

impl KeyTable {
    pub fn read(path: &Path) -> Result<KeyTable> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        KeyTable::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<KeyTable> {
        let mut entries: Vec<KeyEntry> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let entry = parse_line(line).map_err(|m| Error::parse(path, i + 1, m))?;
            if entries.iter().any(|e| e.name == entry.name) {
                return Err(Error::parse(
                    path,
                    i + 1,
                    format!("the name {:?} is given twice", entry.name),
                ));
            }
            if entries.iter().any(|e| e.hash == entry.hash) {
                return Err(Error::parse(path, i + 1, "the same key is given twice"));
            }
            entries.push(entry);
        }
        Ok(KeyTable { entries })
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|e| e.name.as_str())
    }

    /// The entry of `key`, if any. The key's hash is compared with every entry's in constant
    /// time, all of them whatever matches, so the time taken says nothing of how close a wrong
    /// key came.
    pub fn find(&self, key: &str) -> Option<&KeyEntry> {
        let hash = hash_key(key);
        let mut found = None;
        for entry in &self.entries {
            let same: bool = entry.hash.ct_eq(&hash).into();
            if same {
                found = Some(entry);
            }
        }
        found
    }
}

fn parse_line(line: &str) -> std::result::Result<KeyEntry, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [hash, name, streams, databases] = fields[..] else {
        return Err(format!(
            "expected 4 fields (SHA256_HEX NAME STREAMS DATABASES), found {}",
            fields.len()
        ));
    };
    let mut bytes = [0u8; 32];
    hex::decode_to_slice(hash, &mut bytes).map_err(|_| {
        "the first field must be the key's SHA-256 as 64 hex digits (`qpgesture keys hash`)"
            .to_string()
    })?;
    let max_streams = match streams {
        "-" => None,
        n => match n.parse::<usize>() {
            Ok(n) if n > 0 => Some(n),
            _ => {
                return Err(format!(
                    "streams {n:?}: a number above 0, or - for no limit"
                ))
            }
        },
    };
    let databases = if databases == "*" {
        Databases::All
    } else {
        let names: BTreeSet<String> = databases
            .split(',')
            .map(str::trim)
            .filter(|n| !n.is_empty())
            .map(String::from)
            .collect();
        if names.is_empty() {
            return Err("databases: * or a comma-separated list of names".into());
        }
        Databases::Only(names)
    };
    Ok(KeyEntry {
        hash: bytes,
        name: name.to_string(),
        max_streams,
        databases,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_round_trips_and_finds_its_key_only() {
        let key = generate_key().unwrap();
        assert!(key.starts_with(KEY_PREFIX) && key.len() == KEY_PREFIX.len() + 64);
        let entry = KeyEntry {
            hash: hash_key(&key),
            name: "alice".into(),
            max_streams: Some(2),
            databases: Databases::Only(["default".to_string()].into()),
        };
        let text = format!("# comment\n\n{}  # trailing\n", format_entry(&entry));
        let table = KeyTable::parse(Path::new("keys"), &text).unwrap();
        assert_eq!(table.len(), 1);
        assert_eq!(table.find(&key), Some(&entry));
        assert_eq!(table.find(&format!("{key}x")), None);
        assert_eq!(table.find(""), None);
    }

    #[test]
    fn bad_lines_name_their_line() {
        let h = hex::encode(hash_key("k"));
        let h2 = hex::encode(hash_key("k2"));
        for (text, want) in [
            ("abc alice 1 *".to_string(), "64 hex digits"),
            (format!("{h} alice 0 *"), "a number above 0"),
            (format!("{h} alice 1"), "expected 4 fields"),
            (format!("{h} alice 1 ,"), "comma-separated"),
            (format!("{h} a 1 *\n{h2} a 1 *"), "given twice"),
            (format!("{h} a 1 *\n{h} b 1 *"), "same key"),
        ] {
            let e = KeyTable::parse(Path::new("keys"), &text).unwrap_err();
            assert!(e.to_string().contains(want), "{text}: {e}");
            assert!(e.to_string().starts_with("keys:"), "{e}");
        }
    }
}
