use super::*;

fn bit_parallel(a: &[u32], b: &[u32]) -> u32 {
    QueryMasks::from_query(a)
        .map(|m| m.distance(b))
        .unwrap_or(u32::MAX)
}

/// Symbols from a string's bytes, for readable cases.
fn s(text: &str) -> Vec<u32> {
    text.bytes().map(u32::from).collect()
}

#[test]
fn known_pairs() {
    let cases: &[(&str, &str, u32)] = &[
        ("", "", 0),
        ("", "abc", 3),
        ("abc", "", 3),
        ("abc", "abc", 0),
        ("abc", "xyz", 3),
        ("abcd", "xy", 4),
        ("kitten", "sitting", 3),
        ("flaw", "lawn", 2),
        ("intention", "execution", 5),
        ("aaaa", "aa", 2),
        ("ab", "ba", 2),
        ("a", "b", 1),
    ];
    for &(a, b, want) in cases {
        let (a, b) = (s(a), s(b));
        assert_eq!(levenshtein_dp(&a, &b), want, "dp {a:?} {b:?}");
        assert_eq!(levenshtein_dp(&b, &a), want, "dp {b:?} {a:?}");
        assert_eq!(bit_parallel(&a, &b), want, "bit-parallel {a:?} {b:?}");
        assert_eq!(bit_parallel(&b, &a), want, "bit-parallel {b:?} {a:?}");
    }
}

#[test]
fn large_symbols_and_full_width() {
    let a: Vec<u32> = (0..64).map(|i| u32::MAX - i).collect();
    let mut b = a.clone();
    assert_eq!(bit_parallel(&a, &b), 0);
    b[0] = 7;
    b[63] = 102_399;
    assert_eq!(bit_parallel(&a, &b), 2);
    let c: Vec<u32> = (0..64).map(|i| 1_000_000 + i).collect();
    assert_eq!(bit_parallel(&a, &c), 64);
    assert_eq!(bit_parallel(&a, &c[..10]), 64);
    // Texts longer than the 64-symbol word are fine.
    let long: Vec<u32> = a.iter().chain(&a).copied().collect();
    assert_eq!(bit_parallel(&a, &long), 64);
}

#[test]
fn too_long_query_is_refused_and_keeps_the_old_one() {
    let mut masks = QueryMasks::from_query(&s("abc")).unwrap();
    let long = vec![1u32; MAX_QUERY_LEN + 1];
    let err = masks.set_query(&long).unwrap_err();
    assert_eq!(err.kind(), crate::ErrorKind::InvalidInput);
    assert_eq!(masks.query_len(), 3);
    assert_eq!(masks.distance(&s("abd")), 1);
}

#[test]
fn masks_of_repeated_and_absent_symbols() {
    let masks = QueryMasks::from_query(&[5, 9, 5, 5, 102_399]).unwrap();
    assert_eq!(masks.mask(5), 0b01101);
    assert_eq!(masks.mask(9), 0b00010);
    assert_eq!(masks.mask(102_399), 0b10000);
    assert_eq!(masks.mask(6), 0);
    assert_eq!(masks.mask(0), 0);
    assert!(masks.shares_symbol(&[1, 2, 102_399]));
    assert!(!masks.shares_symbol(&[1, 2, 3]));
    assert!(!masks.shares_symbol(&[]));
}

/// Symbols that all share one home slot exercise long probe runs into the overflow area.
#[test]
fn colliding_symbols() {
    let mut masks = QueryMasks::new();
    masks.build(&[0; 40], MULTIPLIERS[0]);
    let top = (1usize << (32 - masks.shift)) - 1;
    let colliding: Vec<u32> = (0..u32::MAX)
        .filter(|&x| masks.home(x) == top)
        .take(41)
        .collect();
    assert_eq!(colliding.len(), 41);
    let query = &colliding[..40];
    // With the first multiplier every symbol shares one home slot.
    masks.build(query, MULTIPLIERS[0]);
    assert_eq!(masks.probes, 39);
    for (i, &x) in query.iter().enumerate() {
        assert_eq!(masks.mask(x), 1u64 << i);
    }
    assert_eq!(masks.mask(colliding[40]), 0);
    let mut text = query.to_vec();
    text.swap(3, 4);
    text[20] = colliding[40];
    assert_eq!(masks.distance(&text), levenshtein_dp(query, &text));
    assert_eq!(masks.distance(&text), 3);
    // set_query picks a multiplier with shorter runs and gives the same answers.
    masks.set_query(query).unwrap();
    assert!(masks.probes < 39);
    assert_eq!(masks.mask(query[7]), 1 << 7);
    assert_eq!(masks.distance(&text), 3);
}

#[test]
fn reuse_clears_the_previous_query() {
    let mut masks = QueryMasks::new();
    assert_eq!(masks.distance(&s("ab")), 2);
    let long: Vec<u32> = (200..264).collect();
    masks.set_query(&long).unwrap();
    masks.set_query(&s("xy")).unwrap();
    for symbol in 200..264 {
        assert_eq!(masks.mask(symbol), 0);
    }
    assert_eq!(masks.distance(&s("xy")), 0);
    assert_eq!(masks.distance(&[200, 201]), 2);
}

#[test]
fn min_per_code_keeps_the_first_smallest_and_skips_ineligible() {
    let masks = QueryMasks::from_query(&[1, 2, 3]).unwrap();
    #[rustfmt::skip]
    let windows = [
        1, 2, 9, // p0, code 0: 1
        7, 8, 9, // p1, code 1: 3
        1, 2, 3, // p2, code 0: 0, ineligible
        1, 9, 3, // p3, code 0: 1, ties with p0
        1, 2, 3, // p4, code 2: 0
        4, 2, 3, // p5, code 2: 1
    ];
    let codes = [0, 1, 0, 0, 2, 2];
    let mut dist = [0u32; 4];
    let mut pos = [0u32; 4];
    min_per_code(&masks, &windows, 3, &codes, |p| p != 2, &mut dist, &mut pos).unwrap();
    assert_eq!(dist, [1, 3, 0, u32::MAX]);
    assert_eq!(pos, [0, 1, 4, NO_POSITION]);
}

/// A window sharing a symbol waits for a batch, one sharing none is settled at once: ties must
/// still keep the first position.
#[test]
fn min_per_code_ties_across_the_fast_path() {
    let query: Vec<u32> = (1..=9).collect();
    let masks = QueryMasks::from_query(&query).unwrap();
    let shares = [9, 0, 0, 0, 0, 0, 0, 0, 0];
    let disjoint = [0; 9];
    assert_eq!(levenshtein_dp(&query, &shares), 9);
    let windows: Vec<u32> = shares.iter().chain(&disjoint).copied().collect();
    let mut dist = [0u32; 1];
    let mut pos = [0u32; 1];
    min_per_code(&masks, &windows, 9, &[0, 0], |_| true, &mut dist, &mut pos).unwrap();
    assert_eq!((dist[0], pos[0]), (9, 0));
}

#[test]
fn min_per_code_refuses_bad_shapes() {
    let masks = QueryMasks::from_query(&[1, 2]).unwrap();
    let mut dist = [0u32; 2];
    let mut pos = [0u32; 2];
    let all = |_| true;
    let bad_len = min_per_code(&masks, &[1, 2, 3], 2, &[0, 1], all, &mut dist, &mut pos);
    assert!(bad_len.is_err());
    let bad_code = min_per_code(&masks, &[1, 2, 3, 4], 2, &[0, 2], all, &mut dist, &mut pos);
    assert!(bad_code.is_err());
    let mut short_pos = [0u32; 1];
    let bad_out = min_per_code(&masks, &[1, 2], 2, &[0], all, &mut dist, &mut short_pos);
    assert!(bad_out.is_err());
}
