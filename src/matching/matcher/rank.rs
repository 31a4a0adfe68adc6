//! Ordinal ranks of per-code distances among the allowed codes. Codes without a distance rank
//! after all codes with one; codes not allowed get `u32::MAX`.
//!
//! Equal distances are ordered by a [`TieBreak`]: a permutation of the code ids. With
//! [`TieOrder::LowestId`](super::TieOrder) it is the identity (what `argsort().argsort()` with a
//! stable sort gives); with [`TieOrder::Random`](super::TieOrder) a seeded shuffle drawn afresh
//! for each step. Levenshtein distances between windows of a few tokens take a handful of
//! integer values, so most codes tie with dozens of others: ties by id then lift every low id
//! above the high ids it ties with, by tens of rank points, at every step. The authors' numpy
//! `argsort` (unstable) scatters ties instead; a seeded shuffle does so reproducibly.

use rand::seq::SliceRandom;
use rand::Rng;

/// The order equal distances are ranked in: `order` lists the code ids, first preferred;
/// `key[code]` is the code's place in it.
#[derive(Debug, Clone, Default)]
pub(crate) struct TieBreak {
    order: Vec<u32>,
    key: Vec<u32>,
}

impl TieBreak {
    /// Resizes to `codes` ids; allocates only when the size changes.
    pub(crate) fn fit(&mut self, codes: usize) {
        if self.order.len() != codes {
            self.order = (0..codes as u32).collect();
            self.key = (0..codes as u32).collect();
        }
    }

    pub(crate) fn capacity(&self) -> usize {
        self.order.capacity() + self.key.capacity()
    }

    /// Ties to the lower id.
    pub(crate) fn lowest_id(&mut self) {
        for (i, (o, k)) in self.order.iter_mut().zip(&mut self.key).enumerate() {
            *o = i as u32;
            *k = i as u32;
        }
    }

    /// A uniformly random order of the ids from `rng`.
    pub(crate) fn shuffle(&mut self, rng: &mut impl Rng) {
        self.lowest_id();
        self.order.shuffle(rng);
        for (place, &code) in self.order.iter().enumerate() {
            self.key[code as usize] = place as u32;
        }
    }

    /// The code ids, first preferred.
    pub(crate) fn order(&self) -> &[u32] {
        &self.order
    }

    /// The place of `code` in [`Self::order`]: the smaller wins a tie.
    #[inline]
    pub(crate) fn key(&self, code: usize) -> u32 {
        self.key[code]
    }
}

/// For small integer distances (Levenshtein): a counting sort, no comparison sort. `u32::MAX`
/// marks a code never seen; `buckets` must be longer than the largest other distance + 1. The
/// codes are placed in `ties`' order, so equal distances rank in that order.
pub(crate) fn ranks_u32(
    dist: &[u32],
    allowed: &[bool],
    ties: &TieBreak,
    buckets: &mut [u32],
    ranks: &mut [u32],
) {
    let last = buckets.len() - 1;
    let bucket = |d: u32| (d as usize).min(last);
    buckets.fill(0);
    for (code, &d) in dist.iter().enumerate() {
        if allowed[code] {
            buckets[bucket(d)] += 1;
        }
    }
    let mut start = 0u32;
    for b in buckets.iter_mut() {
        let count = *b;
        *b = start;
        start += count;
    }
    for &code in ties.order() {
        let code = code as usize;
        if allowed[code] {
            let b = &mut buckets[bucket(dist[code])];
            ranks[code] = *b;
            *b += 1;
        } else {
            ranks[code] = u32::MAX;
        }
    }
}

/// For real distances (cosine): `f32::INFINITY` marks a code never seen. `order` is scratch of
/// at least the codebook's capacity. Equal distances rank in `ties`' order.
pub(crate) fn ranks_f32(
    dist: &[f32],
    allowed: &[bool],
    ties: &TieBreak,
    order: &mut Vec<u32>,
    ranks: &mut [u32],
) {
    order.clear();
    order.extend((0..dist.len() as u32).filter(|&c| allowed[c as usize]));
    // Keys are unique (the tie key is a permutation), so the unstable sort is deterministic.
    order.sort_unstable_by(|&a, &b| {
        dist[a as usize]
            .total_cmp(&dist[b as usize])
            .then(ties.key(a as usize).cmp(&ties.key(b as usize)))
    });
    ranks.fill(u32::MAX);
    for (r, &code) in order.iter().enumerate() {
        ranks[code as usize] = r as u32;
    }
}
