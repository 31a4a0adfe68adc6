use super::pose::{frequency_order, pose_order_table, ranks_from_order};
use super::rank::{ranks_f32, ranks_u32, TieBreak};
use super::{phase_distance, velocity_distance, N_PHASE, N_STRIDE, PHASE_DIM};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn pose_order_moves_the_previous_code_last_and_breaks_ties_by_id() {
    // Codes 0 and 2 share a signature; code 1 is farther from 0 than code 3.
    let sig = [0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let table = pose_order_table(&sig, 2).unwrap();
    assert_eq!(&table[0..4], &[2, 3, 1, 0]);
    assert_eq!(&table[4..8], &[3, 0, 2, 1]);
    assert_eq!(&table[8..12], &[0, 3, 1, 2]);
    assert!(pose_order_table(&sig[..3], 2).is_err());
}

#[test]
fn ranks_among_allowed_codes_follow_the_order() {
    let order = [3u16, 0, 2, 1];
    let mut ranks = [0u32; 4];
    ranks_from_order(&order, &[true, false, true, true], &mut ranks);
    assert_eq!(ranks, [1, u32::MAX, 2, 0]);
}

#[test]
fn frequency_order_is_descending_with_ties_to_the_lower_id() {
    let mut order = Vec::new();
    frequency_order(&[0.1, 0.4, 0.1, 0.4], &mut order);
    assert_eq!(order, [1, 3, 0, 2]);
}

#[test]
fn integer_ranks_put_unseen_codes_last_and_ties_by_id() {
    let dist = [u32::MAX, 2, 0, 2, u32::MAX, 1];
    let mut buckets = [0; 6];
    let mut ranks = [0; 6];
    let ties = by_id(6);
    ranks_u32(&dist, &[true; 6], &ties, &mut buckets, &mut ranks);
    assert_eq!(ranks, [4, 2, 0, 3, 5, 1]);
    let allowed = [true, true, false, true, true, true];
    ranks_u32(&dist, &allowed, &ties, &mut buckets, &mut ranks);
    assert_eq!(ranks, [3, 1, u32::MAX, 2, 4, 0]);
}

#[test]
fn real_ranks_match_integer_ranks() {
    let dist = [u32::MAX, 2, 0, 2, u32::MAX, 1];
    let real: Vec<f32> = dist
        .iter()
        .map(|&d| {
            if d == u32::MAX {
                f32::INFINITY
            } else {
                d as f32
            }
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for shuffled in [false, true] {
        let mut ties = by_id(6);
        if shuffled {
            ties.shuffle(&mut rng);
        }
        let (mut a, mut b) = ([0; 6], [0; 6]);
        ranks_u32(&dist, &[true; 6], &ties, &mut [0; 6], &mut a);
        ranks_f32(&real, &[true; 6], &ties, &mut Vec::new(), &mut b);
        assert_eq!(a, b);
    }
}

fn by_id(codes: usize) -> TieBreak {
    let mut ties = TieBreak::default();
    ties.fit(codes);
    ties
}

#[test]
fn random_ties_reorder_only_equal_distances_and_favour_no_id() {
    // Codes 0..4 tie at 1, code 4 is best, code 5 worst, code 6 unseen.
    let dist = [1, 1, 1, 1, 0, 2, u32::MAX];
    let mut ties = by_id(7);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut first = [0usize; 4];
    let (mut buckets, mut ranks) = ([0; 4], [0; 7]);
    for _ in 0..4000 {
        ties.shuffle(&mut rng);
        ranks_u32(&dist, &[true; 7], &ties, &mut buckets, &mut ranks);
        assert_eq!((ranks[4], ranks[5], ranks[6]), (0, 5, 6));
        let mut tied: Vec<u32> = ranks[..4].to_vec();
        tied.sort_unstable();
        assert_eq!(tied, [1, 2, 3, 4]);
        first[ranks[..4].iter().position(|&r| r == 1).unwrap()] += 1;
    }
    // Each of the four tied codes ranks first about a quarter of the time (1000 ± 4.4 σ).
    for n in first {
        assert!((880..=1120).contains(&n), "{first:?}");
    }
    // Back to ties by id.
    ties.lowest_id();
    ranks_u32(&dist, &[true; 7], &ties, &mut buckets, &mut ranks);
    assert_eq!(ranks, [1, 2, 3, 4, 0, 5, 6]);
}

fn frame(x: f32, y: f32) -> [f32; PHASE_DIM] {
    let mut f = [0.0; PHASE_DIM];
    f[0] = x;
    f[1] = y;
    f
}

/// The two vectors written out as the authors' code builds them.
fn reference(prev: &[[f32; PHASE_DIM]; N_PHASE], cand: &[[f32; PHASE_DIM]]) -> f32 {
    let a: Vec<f32> = prev[N_STRIDE..]
        .iter()
        .chain(&cand[..N_STRIDE])
        .flatten()
        .copied()
        .collect();
    let b: Vec<f32> = prev[N_PHASE - N_STRIDE..]
        .iter()
        .chain(&cand[..N_PHASE - N_STRIDE])
        .flatten()
        .copied()
        .collect();
    let dot: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    1.0 - dot / (na * nb)
}

#[test]
fn phase_distance_is_the_cosine_of_the_two_shifted_windows() {
    let prev: [[f32; PHASE_DIM]; N_PHASE] =
        std::array::from_fn(|i| frame((0.3 * i as f32).sin(), (0.3 * i as f32).cos()));
    let smooth: Vec<[f32; PHASE_DIM]> = (8..40)
        .map(|i| frame((0.3 * i as f32).sin(), (0.3 * i as f32).cos()))
        .collect();
    let jump: Vec<[f32; PHASE_DIM]> = (8..40)
        .map(|i| frame(-(0.3 * i as f32).sin(), -(0.3 * i as f32).cos()))
        .collect();
    let d_smooth = phase_distance(&prev, |i| &smooth[i]);
    let d_jump = phase_distance(&prev, |i| &jump[i]);
    assert!((d_smooth - reference(&prev, &smooth)).abs() < 1e-5);
    assert!((d_jump - reference(&prev, &jump)).abs() < 1e-5);
    assert!(d_smooth < d_jump, "{d_smooth} {d_jump}");
    // Only the candidate's first N_phase − N_stride frames count.
    let mut late = smooth.clone();
    late[N_PHASE - N_STRIDE] = frame(9.0, 9.0);
    assert_eq!(phase_distance(&prev, |i| &late[i]), d_smooth);
    let zero = [[0.0; PHASE_DIM]; N_PHASE];
    assert_eq!(phase_distance(&zero, |i| &zero[i]), 1.0);
}

#[test]
fn velocity_distance_is_euclidean() {
    assert_eq!(velocity_distance(&[1.0, 2.0], &[4.0, 6.0]), 5.0);
}
