//! `corpus_sha256`: SHA-256 over the input files' bytes, take by take in name order, each take's
//! files in the order BVH, WAV, transcript.

use crate::corpus::discover::TakeFiles;
use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::io::BufReader;

pub fn corpus_sha256(takes: &[TakeFiles]) -> Result<String> {
    let mut hasher = Sha256::new();
    for take in takes {
        for path in take.files() {
            let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            std::io::copy(&mut BufReader::with_capacity(1 << 16, file), &mut hasher)
                .map_err(|e| Error::io(path, e))?;
        }
    }
    Ok(hex::encode(hasher.finalize()))
}
