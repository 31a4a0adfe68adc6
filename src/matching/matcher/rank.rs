//! Ordinal ranks of per-code distances among the allowed codes, ties to the lower code id (what
//! `argsort().argsort()` with a stable sort gives). Codes without a distance rank after all codes
//! with one; codes not allowed get `u32::MAX`.

/// For small integer distances (Levenshtein): a counting sort, no comparison sort. `u32::MAX`
/// marks a code never seen; `buckets` must be longer than the largest other distance + 1.
pub(crate) fn ranks_u32(dist: &[u32], allowed: &[bool], buckets: &mut [u32], ranks: &mut [u32]) {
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
    for (code, &d) in dist.iter().enumerate() {
        if allowed[code] {
            let b = &mut buckets[bucket(d)];
            ranks[code] = *b;
            *b += 1;
        } else {
            ranks[code] = u32::MAX;
        }
    }
}

/// For real distances (cosine): `f32::INFINITY` marks a code never seen. `order` is scratch of
/// at least the codebook's capacity.
pub(crate) fn ranks_f32(dist: &[f32], allowed: &[bool], order: &mut Vec<u32>, ranks: &mut [u32]) {
    order.clear();
    order.extend((0..dist.len() as u32).filter(|&c| allowed[c as usize]));
    // Keys are unique (the id breaks ties), so the unstable sort is deterministic.
    order.sort_unstable_by(|&a, &b| {
        dist[a as usize]
            .total_cmp(&dist[b as usize])
            .then(a.cmp(&b))
    });
    ranks.fill(u32::MAX);
    for (r, &code) in order.iter().enumerate() {
        ranks[code as usize] = r as u32;
    }
}
