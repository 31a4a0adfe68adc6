//! Pose ranks (`rank_pose`): from the precomputed pose-distance order, and the frequency ranks.

use crate::{Error, Result};

/// The pose-distance order for every previous code: row `prev` lists all codes by Euclidean
/// distance between signatures, ties to the lower id, with `prev` itself moved last (the motion
/// must move on). For the database builder; `signatures` is C × `dim`.
pub fn pose_order_table(signatures: &[f32], dim: usize) -> Result<Vec<u16>> {
    if dim == 0 || !signatures.len().is_multiple_of(dim) {
        return Err(Error::invalid(format!(
            "{} signature numbers in rows of {dim}",
            signatures.len()
        )));
    }
    let c = signatures.len() / dim;
    if c > usize::from(u16::MAX) + 1 {
        return Err(Error::invalid(format!("{c} codes: at most 65,536")));
    }
    let sig = |i: usize| &signatures[i * dim..(i + 1) * dim];
    let mut table = Vec::with_capacity(c * c);
    let mut dist = vec![0f64; c];
    let mut row: Vec<u16> = Vec::with_capacity(c);
    for prev in 0..c {
        for (code, d) in dist.iter_mut().enumerate() {
            *d = if code == prev {
                f64::INFINITY
            } else {
                sig(prev)
                    .iter()
                    .zip(sig(code))
                    .map(|(a, b)| f64::from(a - b).powi(2))
                    .sum::<f64>()
            };
        }
        row.clear();
        // c ≤ 65,536, checked above.
        row.extend((0..c).map(|i| i as u16));
        row.sort_by(|&a, &b| {
            let (a, b) = (usize::from(a), usize::from(b));
            // The previous code goes last even when another signature is infinitely far.
            (a == prev)
                .cmp(&(b == prev))
                .then(dist[a].total_cmp(&dist[b]))
                .then(a.cmp(&b))
        });
        table.extend_from_slice(&row);
    }
    Ok(table)
}

/// Ordinal ranks among the codes `allowed` holds, in the order `order` lists them; codes not
/// allowed get `u32::MAX`.
pub(crate) fn ranks_from_order(order: &[u16], allowed: &[bool], ranks: &mut [u32]) {
    ranks.fill(u32::MAX);
    let mut next = 0u32;
    for &code in order {
        let code = usize::from(code);
        if allowed[code] {
            ranks[code] = next;
            next += 1;
        }
    }
}

/// Codes by descending frequency, ties to the lower id: the ascending order of (1 − frequency).
pub(crate) fn frequency_order(frequency: &[f32], order: &mut Vec<u16>) {
    order.clear();
    // At most 65,536 codes (checked by MatchData::new).
    order.extend((0..frequency.len()).map(|i| i as u16));
    order.sort_unstable_by(|&a, &b| {
        let (a, b) = (usize::from(a), usize::from(b));
        (1.0 - frequency[a])
            .total_cmp(&(1.0 - frequency[b]))
            .then(a.cmp(&b))
    });
}
