//! Levenshtein distance between a query window of audio symbols and many database windows.
//!
//! A symbol is a folded token pair `g0·|G1| + g1`, so the alphabet is large (320·320 = 102,400 in
//! the paper) and any `u32` is accepted. The fast path is the bit-vector algorithm of Myers (1999)
//! in Hyyrö's (2003) formulation for the distance between two whole strings: one `u64` word
//! holds a column of the dynamic programme, so the query may be at most [`MAX_QUERY_LEN`] = 64
//! symbols long (the default window is 9). Longer queries are refused by
//! [`QueryMasks::set_query`]; [`levenshtein_dp`] computes any length. Database windows (the
//! "text") may have any length.
//!
//! The query's match masks are built once per step by [`QueryMasks::set_query`] and reused for
//! every database window. They live in a fixed open-addressed table inside [`QueryMasks`], so
//! neither a comparison nor a new query allocates. A lookup reads a fixed number of slots and
//! selects without branching: almost every database symbol is absent from the query, and a
//! mispredicted probe loop per symbol would cost more than the bit-vector step itself.

use crate::{Error, Result};

/// The longest query [`QueryMasks`] accepts: one bit per query symbol in a `u64`.
pub const MAX_QUERY_LEN: usize = 64;

/// The hashed part of the table has eight slots per query symbol (at most 256), so that probe
/// runs stay short. Probes run on past its end into an overflow area of [`MAX_QUERY_LEN`] slots
/// instead of wrapping around.
const MAX_TABLE_BITS: u32 = 8;
const MIN_TABLE_BITS: u32 = 4;
const TABLE_SLOTS: usize = (1 << MAX_TABLE_BITS) + MAX_QUERY_LEN;
const HOME_MASK: usize = (1 << MAX_TABLE_BITS) - 1;

/// Odd multipliers for Fibonacci hashing, tried in turn until one places every query symbol in
/// its home slot (for a 9-symbol query, the first one mostly does): then a lookup reads one slot.
const MULTIPLIERS: [u32; 8] = [
    0x9E37_79B9,
    0x85EB_CA6B,
    0xC2B2_AE35,
    0x27D4_EB2F,
    0x1656_67B1,
    0xD3A2_646D,
    0xFD70_46C5,
    0xB55A_4F09,
];

/// One entry of the mask table. An empty slot has `mask == 0`: a symbol of the query always has
/// at least one bit set, so no separate flag is needed.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(16))]
struct Slot {
    mask: u64,
    key: u32,
}

/// The match masks (Myers' `Peq`) of one query: for each distinct query symbol, the bit set of
/// the positions where it occurs. Symbols absent from the query have mask 0.
///
/// Reuse one value across steps: [`set_query`](Self::set_query) overwrites it in place.
#[derive(Debug, Clone)]
pub struct QueryMasks {
    /// Open-addressed table (linear probing, Fibonacci hashing, no wrap-around): a symbol's
    /// entry lies within `probes` slots after its home slot. Slots outside `..dirty` are empty.
    slots: [Slot; TABLE_SLOTS],
    /// The hash: `symbol * multiplier >> shift`.
    multiplier: u32,
    shift: u32,
    /// The longest distance from a query symbol's home slot to its entry.
    probes: usize,
    /// One past the last slot written for the current query.
    dirty: usize,
    /// The query length m.
    len: usize,
}

impl Default for QueryMasks {
    fn default() -> Self {
        Self::new()
    }
}

impl QueryMasks {
    /// Masks of the empty query.
    pub fn new() -> Self {
        QueryMasks {
            slots: [Slot::default(); TABLE_SLOTS],
            multiplier: MULTIPLIERS[0],
            shift: 32 - MIN_TABLE_BITS,
            probes: 0,
            dirty: 0,
            len: 0,
        }
    }

    /// Masks for `query`, built from `query`.
    pub fn from_query(query: &[u32]) -> Result<Self> {
        let mut masks = Self::new();
        masks.set_query(query)?;
        Ok(masks)
    }

    /// The length of the current query.
    pub fn query_len(&self) -> usize {
        self.len
    }

    /// Replaces the query. Fails, leaving the previous query in place, when it is longer than
    /// [`MAX_QUERY_LEN`].
    pub fn set_query(&mut self, query: &[u32]) -> Result<()> {
        if query.len() > MAX_QUERY_LEN {
            return Err(Error::invalid(format!(
                "audio window of {} symbols: the bit-parallel Levenshtein distance takes at most {}",
                query.len(),
                MAX_QUERY_LEN
            )));
        }
        let mut best = (usize::MAX, MULTIPLIERS[0]);
        for multiplier in MULTIPLIERS {
            self.build(query, multiplier);
            if self.probes == 0 {
                return Ok(());
            }
            best = best.min((self.probes, multiplier));
        }
        self.build(query, best.1);
        Ok(())
    }

    /// Fills the table for `query` (at most [`MAX_QUERY_LEN`] symbols) with one hash multiplier.
    fn build(&mut self, query: &[u32], multiplier: u32) {
        self.slots[..self.dirty].fill(Slot::default());
        let bits = (8 * query.len())
            .next_power_of_two()
            .trailing_zeros()
            .clamp(MIN_TABLE_BITS, MAX_TABLE_BITS);
        self.multiplier = multiplier;
        self.shift = 32 - bits;
        self.len = query.len();
        self.probes = 0;
        self.dirty = 0;
        for (i, &symbol) in query.iter().enumerate() {
            let home = self.home(symbol);
            // A run holds at most the query's 64 distinct symbols, so it ends before
            // home + 64 <= TABLE_SLOTS.
            let mut slot = home;
            while self.slots[slot].mask != 0 && self.slots[slot].key != symbol {
                slot += 1;
            }
            let entry = &mut self.slots[slot];
            entry.key = symbol;
            entry.mask |= 1u64 << i;
            self.probes = self.probes.max(slot - home);
            self.dirty = self.dirty.max(slot + 1);
        }
    }

    /// The home slot of `symbol` (Fibonacci hashing: the top bits of a multiplicative hash).
    #[inline]
    fn home(&self, symbol: u32) -> usize {
        // The mask changes nothing (shift >= 32 - MAX_TABLE_BITS) but spares bounds checks.
        ((symbol.wrapping_mul(self.multiplier) >> self.shift) as usize) & HOME_MASK
    }

    /// The positions of `symbol` in the query, as a bit set (bit i: query position i).
    #[inline]
    pub fn mask(&self, symbol: u32) -> u64 {
        let home = self.home(symbol);
        let select = |entry: &Slot| entry.mask & 0u64.wrapping_sub(u64::from(entry.key == symbol));
        if self.probes == 0 {
            return select(&self.slots[home]);
        }
        let mut mask = 0;
        // Always the same number of slots, and a select instead of a branch. Empty slots have
        // mask 0, so a match on their key adds nothing.
        for entry in &self.slots[home..=home + self.probes] {
            mask |= select(entry);
        }
        mask
    }

    /// Whether `text` holds a symbol of the query. When it does not, the distance is exactly
    /// max(m, n): every symbol of the longer string must be substituted or inserted.
    #[inline]
    pub fn shares_symbol(&self, text: &[u32]) -> bool {
        // One pass without early exit: no branch to mispredict per symbol.
        text.iter().fold(0, |any, &symbol| any | self.mask(symbol)) != 0
    }

    /// The Levenshtein distance (unit cost insertions, deletions, substitutions) between the
    /// query and `text`. Saturates at `u32::MAX` for texts longer than that.
    pub fn distance(&self, text: &[u32]) -> u32 {
        let m = self.len;
        if m == 0 {
            return saturate(text.len());
        }
        if !self.shares_symbol(text) {
            return saturate(m.max(text.len()));
        }
        let mut column = Column::new(m);
        let last = Column::last_row(m);
        for &symbol in text {
            column.advance(self.mask(symbol), last);
        }
        saturate(column.score)
    }
}

/// One column of the dynamic programme in Hyyrö's bit-vector form, for a query of m symbols.
///
/// `pv`/`mv`: the positive/negative vertical deltas D[i][j] − D[i−1][j], bit i−1 for row i.
/// Bits above m−1 hold garbage, which only ever flows upwards (carries, left shifts), so it
/// never reaches the last row. `score` is D[m][j].
#[derive(Debug, Clone, Copy)]
struct Column {
    pv: u64,
    mv: u64,
    score: usize,
}

impl Column {
    /// Column 0: D[i][0] = i.
    #[inline(always)]
    fn new(m: usize) -> Self {
        Column {
            pv: u64::MAX,
            mv: 0,
            score: m,
        }
    }

    /// The bit of row m, the last row, for m >= 1.
    #[inline(always)]
    fn last_row(m: usize) -> u64 {
        1u64 << (m - 1)
    }

    /// Column j+1 from column j, given the match mask of text symbol j+1 and
    /// [`last_row`](Self::last_row).
    #[inline(always)]
    fn advance(&mut self, eq: u64, last: u64) {
        let (pv, mv) = (self.pv, self.mv);
        let xv = eq | mv;
        let xh = ((eq & pv).wrapping_add(pv) ^ pv) | eq;
        let ph = mv | !(xh | pv);
        let mh = pv & xh;
        // The horizontal delta in the last row moves the score D[m][j].
        self.score += usize::from(ph & last != 0);
        self.score -= usize::from(mh & last != 0);
        // Row 0 is D[0][j] = j: its horizontal delta is +1, shifted in at the bottom.
        let ph = (ph << 1) | 1;
        let mh = mh << 1;
        self.pv = mh | !(xv | ph);
        self.mv = ph & xv;
    }
}

fn saturate(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The textbook dynamic programme for the Levenshtein distance, one row at a time: the reference
/// the bit-parallel distance is tested against. Allocates one row; any lengths.
pub fn levenshtein_dp(a: &[u32], b: &[u32]) -> u32 {
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, &ca) in a.iter().enumerate() {
        // `diag` is D[i][j], row[j] becomes D[i+1][j].
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitute = diag + usize::from(ca != cb);
            let delete = row[j + 1] + 1;
            let insert = row[j] + 1;
            diag = row[j + 1];
            row[j + 1] = substitute.min(delete).min(insert);
        }
    }
    saturate(row[b.len()])
}

mod batch;

pub use batch::{min_per_code, NO_POSITION};

#[cfg(test)]
mod tests;
