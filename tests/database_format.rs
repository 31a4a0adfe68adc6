//! The database file: round trip through write and the memory-mapped load, and refusal (errors,
//! never panics) of damaged, truncated, foreign and wrong-version files.

use qpgesture::database::format::{FORMAT_VERSION, PREFIX};
use qpgesture::database::{write, Contents, Counts, Database, Header, ModelHash, Settings};
use qpgesture::matching::matcher::{pose_order_table, MatchParts, NO_SENTENCE};
use qpgesture::ErrorKind;

const C: usize = 4;
const P: usize = 6;
const W: usize = 3;
const T: usize = 5;
const V: usize = 7;
const D: usize = 3;
const J: usize = 2;

fn contents(with_velocity: bool) -> Contents {
    let signatures: Vec<f32> = (0..C * D).map(|i| (i * i) as f32 * 0.1).collect();
    let pose_order = pose_order_table(&signatures, D).expect("pose order");
    let velocity = |k: f32| (0..P * V).map(|i| i as f32 * k).collect::<Vec<f32>>();
    Contents {
        header: Header {
            format: qpgesture::database::header::FORMAT_NAME.into(),
            fps: 60.0,
            skeleton_bvh: String::new(),
            mean: vec![0.0; 135],
            std: vec![1.0; 135],
            settings: Settings {
                audio_window_samples: W,
                audio_samples_per_code: 1,
                ..Settings::default()
            },
            models: vec![ModelHash {
                role: "vqvae_encoder".into(),
                name: "test".into(),
                version: "0".into(),
                sha256: "ab".repeat(32),
            }],
            takes: Vec::new(),
            counts: Counts {
                positions: P,
                frames: 8 * P,
                clips: 2,
                codebook_size: C,
                sentences: 2,
                window: W,
                text_dim: T,
                velocity_dim: if with_velocity { V } else { 0 },
                signature_dim: D,
                audio_feature_dim: 0,
                joints: J,
            },
            joints: vec!["A".into(), "B".into()],
            sections: Vec::new(),
        },
        codes: vec![0, 1, 2, 3, 1, 2],
        clips: vec![0, 0, 0, 0, 0, 1],
        has_step: vec![1, 1, 0, 0, 0, 0],
        audio_windows: (0..(P * W) as u32).map(|i| i * 70_001).collect(),
        audio_features: None,
        sentences: vec![0, 0, 1, NO_SENTENCE, 1, NO_SENTENCE],
        sentence_embeddings: (0..2 * T).map(|i| i as f32 - 3.5).collect(),
        first_frames: (0..P as u32).map(|p| 8 * p).collect(),
        phase: (0..8 * P * 16).map(|i| (i as f32).sin()).collect(),
        velocity_first: with_velocity.then(|| velocity(0.5)),
        velocity_last: with_velocity.then(|| velocity(-0.25)),
        signatures,
        pose_order,
        frequency: vec![1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0],
        joint_heights: vec![1.0, 1.5, 0.9, 1.4, 1.1, 1.6, 1.0, 1.2],
    }
}

fn same(a: &MatchParts<'_>, b: &MatchParts<'_>) {
    assert_eq!(a.codebook_size, b.codebook_size);
    assert_eq!(a.window, b.window);
    assert_eq!(a.codes, b.codes);
    assert_eq!(a.clips, b.clips);
    assert_eq!(a.has_step, b.has_step);
    assert_eq!(a.audio_windows, b.audio_windows);
    assert_eq!(a.audio_features, b.audio_features);
    assert_eq!(a.sentences, b.sentences);
    assert_eq!(a.sentence_embeddings, b.sentence_embeddings);
    assert_eq!(a.text_dim, b.text_dim);
    assert_eq!(a.first_frames, b.first_frames);
    assert_eq!(a.phase, b.phase);
    assert_eq!(a.velocity_first, b.velocity_first);
    assert_eq!(a.velocity_last, b.velocity_last);
    assert_eq!(a.velocity_dim, b.velocity_dim);
    assert_eq!(a.signatures, b.signatures);
    assert_eq!(a.pose_order, b.pose_order);
    assert_eq!(a.frequency, b.frequency);
    assert_eq!(a.joint_heights, b.joint_heights);
    assert_eq!(a.joints, b.joints);
}

fn written(with_velocity: bool) -> (tempfile::TempDir, std::path::PathBuf, Contents) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("test.qpdb");
    let c = contents(with_velocity);
    write(&c, &path).expect("write");
    (dir, path, c)
}

#[test]
fn round_trip_gives_the_same_parts_borrowed_in_place() {
    for with_velocity in [true, false] {
        let (_dir, path, c) = written(with_velocity);
        let db = Database::open(&path).expect("open");
        same(&db.parts(), &c.parts());
        let data = db.match_data().expect("match data");
        assert_eq!(data.positions(), P);
        assert_eq!(data.sentence_count(), 2);
        assert_eq!(db.header().counts, c.header.counts);
        assert_eq!(db.header().models, c.header.models);
        assert_eq!(
            db.header().sections.len(),
            if with_velocity { 14 } else { 12 }
        );
        // Sections are 64-byte aligned in the file (and so in the page-aligned map).
        assert!(db.header().sections.iter().all(|s| s.offset % 64 == 0));
        assert_eq!(db.parts().phase.as_ptr() as usize % 64, 0);
        assert_eq!(
            db.file_size() as u64,
            std::fs::metadata(&path).expect("meta").len()
        );
    }
}

#[test]
fn bytes_in_memory_load_like_the_file() {
    let (_dir, path, c) = written(true);
    let bytes = std::fs::read(&path).expect("read");
    // Deliberately misaligned source bytes: the loader copies them into aligned memory.
    let mut shifted = vec![0u8; 1];
    shifted.extend_from_slice(&bytes);
    let db = Database::from_bytes("embedded", &shifted[1..]).expect("from bytes");
    same(&db.parts(), &c.parts());
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 4;
    assert!(Database::from_bytes("embedded", &bad).is_err());
    assert!(Database::from_bytes("embedded", &bytes[..bytes.len() - 1]).is_err());
}

fn refused(bytes: &[u8]) -> qpgesture::Error {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bad.qpdb");
    std::fs::write(&path, bytes).expect("write");
    match Database::open(&path) {
        Ok(_) => panic!("a damaged database was accepted"),
        Err(e) => e,
    }
}

#[test]
fn any_flipped_byte_is_refused() {
    let (_dir, path, _) = written(true);
    let bytes = std::fs::read(&path).expect("read");
    // A byte in the header, in a section, in the padding and in the checksum itself.
    let sections_start = bytes.len() / 2;
    for at in [
        PREFIX + 3,
        sections_start,
        bytes.len() - 70,
        bytes.len() - 1,
    ] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x20;
        let e = refused(&bad);
        assert_eq!(e.kind(), ErrorKind::Mismatch, "byte {at}: {e}");
        assert!(e.to_string().contains("checksum"), "byte {at}: {e}");
    }
}

#[test]
fn another_format_version_is_refused_by_name() {
    let (_dir, path, _) = written(false);
    let mut bytes = std::fs::read(&path).expect("read");
    bytes[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let e = refused(&bytes);
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("version"), "{e}");
}

#[test]
fn truncated_empty_and_foreign_files_are_refused() {
    let (_dir, path, _) = written(true);
    let bytes = std::fs::read(&path).expect("read");
    for len in [0, 3, PREFIX, PREFIX + 10, bytes.len() / 2, bytes.len() - 1] {
        let e = refused(&bytes[..len]);
        assert_eq!(e.kind(), ErrorKind::Mismatch, "length {len}: {e}");
    }
    let e = refused(b"HIERARCHY\nROOT Hips\n{\n}\nMOTION\n and then some more bytes");
    assert!(e.to_string().contains("magic"), "{e}");
}

#[test]
fn a_missing_file_is_not_found() {
    let dir = tempfile::tempdir().expect("tempdir");
    let e = Database::open(dir.path().join("none.qpdb")).expect_err("refused");
    assert_eq!(e.kind(), ErrorKind::NotFound);
}

#[test]
fn inconsistent_contents_are_not_written() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("x.qpdb");
    let mut c = contents(true);
    c.codes[2] = C as u32; // outside the codebook
    assert!(write(&c, &path).is_err());
    assert!(!path.exists());
}

/// A consistent checksum over inconsistent contents: the structural checks refuse it.
#[test]
fn a_well_checksummed_but_inconsistent_file_is_refused() {
    let e = refused(&rechecksummed("codebook_size", b'4', b'5'));
    assert_eq!(e.kind(), ErrorKind::Mismatch, "{e}");
    assert!(
        !e.to_string().contains("checksum") && !e.to_string().contains("JSON"),
        "{e}"
    );
}

/// Header counts that disagree with the sections are refused: not written, and not loaded even
/// under a valid checksum.
#[test]
fn header_counts_must_match_the_sections() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("counts.qpdb");
    let mut c = contents(true);
    c.header.counts.frames += 8;
    assert!(write(&c, &path).is_err());
    assert!(!path.exists());

    let e = refused(&rechecksummed("frames", b'4', b'5'));
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("header counts"), "{e}");
}

/// Settings that give another audio window than the counts say are refused on load.
#[test]
fn the_settings_window_must_match_the_counts() {
    let e = refused(&rechecksummed("audio_window_samples", b'3', b'4'));
    assert_eq!(e.kind(), ErrorKind::Mismatch);
    assert!(e.to_string().contains("audio windows of 4 samples"), "{e}");
}

/// A written file whose header field `"name":` starts with the digit `from`, that digit set to
/// `to`, under a checksum recomputed so that only the structural checks can refuse it.
fn rechecksummed(name: &str, from: u8, to: u8) -> Vec<u8> {
    let (_dir, path, _) = written(true);
    let mut bytes = std::fs::read(&path).expect("read");
    let key = format!("\"{name}\":");
    let mut pattern = key.clone().into_bytes();
    pattern.push(from);
    let at = find(&bytes, &pattern).expect("field in header");
    bytes[at + key.len()] = to;
    let body = bytes.len() - 4;
    let crc = crc32(&bytes[..body]);
    bytes[body..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

fn find(bytes: &[u8], what: &[u8]) -> Option<usize> {
    bytes.windows(what.len()).position(|w| w == what)
}

fn crc32(bytes: &[u8]) -> u32 {
    qpgesture::database::format::checksum(bytes)
}
