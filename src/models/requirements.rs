//! What a caller needs of a model beyond its role's contract: the role itself, and the sizes
//! that must agree with other parts (a database built on 512 codes, 2 × 320 audio groups, …).
//!
//! ```no_run
//! # use qpgesture::models::{ModelCard, Requirements, Role};
//! # fn f(card: &ModelCard) -> qpgesture::Result<()> {
//! Requirements::role(Role::VqvaeDecoder).frame_dim(135).codebook_size(512).check(card)?;
//! # Ok(()) }
//! ```

use super::card::{ModelCard, Role};
use super::params::Params;
use crate::{Error, Result};

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Requirements {
    role: Option<Role>,
    frame_dim: Option<usize>,
    codebook_size: Option<u32>,
    groups: Option<Vec<u32>>,
    hop: Option<usize>,
    embedding_dim: Option<usize>,
}

impl Requirements {
    /// Require the card's role to be `role`.
    pub fn role(role: Role) -> Self {
        Requirements {
            role: Some(role),
            ..Requirements::default()
        }
    }

    /// Motion frame width (VQ-VAE `frame_dim`, phase `input_dim`).
    pub fn frame_dim(mut self, n: usize) -> Self {
        self.frame_dim = Some(n);
        self
    }

    /// VQ-VAE codebook size.
    pub fn codebook_size(mut self, n: u32) -> Self {
        self.codebook_size = Some(n);
        self
    }

    /// Audio quantizer group sizes.
    pub fn groups(mut self, groups: &[u32]) -> Self {
        self.groups = Some(groups.to_vec());
        self
    }

    /// Audio quantizer samples per token.
    pub fn hop(mut self, hop: usize) -> Self {
        self.hop = Some(hop);
        self
    }

    /// Text embedding width.
    pub fn embedding_dim(mut self, n: usize) -> Self {
        self.embedding_dim = Some(n);
        self
    }

    /// `Ok` when `card` meets every requirement; otherwise a [`Error::Mismatch`] naming the
    /// first difference. A size that the card's role does not have fails too.
    pub fn check(&self, card: &ModelCard) -> Result<()> {
        let what = card.label();
        if let Some(role) = self.role {
            if card.role() != role {
                return Err(Error::mismatch(
                    what,
                    format!("role is `{}`, expected `{role}`", card.role()),
                ));
            }
        }
        let p = &card.params;
        let frame_dim = match p {
            Params::VqvaeEncoder(v) | Params::VqvaeDecoder(v) => Some(v.frame_dim),
            Params::Phase(v) => Some(v.input_dim),
            _ => None,
        };
        let codebook = match p {
            Params::VqvaeEncoder(v) | Params::VqvaeDecoder(v) => Some(v.codebook_size),
            _ => None,
        };
        let (groups, hop) = match p {
            Params::Audio(a) => (Some(a.groups.clone()), Some(a.hop)),
            _ => (None, None),
        };
        let dim = match p {
            Params::Text(t) => Some(t.dim),
            _ => None,
        };
        compare(&what, "frame_dim", self.frame_dim, frame_dim)?;
        compare(&what, "codebook_size", self.codebook_size, codebook)?;
        compare(&what, "groups", self.groups.clone(), groups)?;
        compare(&what, "hop", self.hop, hop)?;
        compare(&what, "dim", self.embedding_dim, dim)
    }
}

fn compare<T: PartialEq + std::fmt::Debug>(
    what: &str,
    key: &str,
    want: Option<T>,
    have: Option<T>,
) -> Result<()> {
    match (want, have) {
        (None, _) => Ok(()),
        (Some(w), Some(h)) if w == h => Ok(()),
        (Some(w), Some(h)) => Err(Error::mismatch(
            what,
            format!("params.{key} is {h:?}, expected {w:?}"),
        )),
        (Some(w), None) => Err(Error::mismatch(
            what,
            format!("expected params.{key} = {w:?}, which this role does not have"),
        )),
    }
}
