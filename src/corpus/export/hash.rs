//! `corpus_sha256`: SHA-256 over the input files' bytes, take by take in name order, each take's
//! files in the order BVH, WAV, transcript.

use crate::corpus::discover::TakeFiles;
use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::io::Read;

pub fn corpus_sha256(takes: &[TakeFiles]) -> Result<String> {
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    for take in takes {
        for path in take.files() {
            let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            loop {
                let n = file.read(&mut buf).map_err(|e| Error::io(path, e))?;
                if n == 0 {
                    break;
                }
                hasher.update(&buf[..n]);
            }
        }
    }
    Ok(hex::encode(hasher.finalize()))
}
