//! Transcript readers on files: the real BEAT TextGrid, UTF-16 TextGrids as Praat writes them,
//! GENEA TSV and JSON.

mod skip;
use qpgesture::corpus::words::{read_words, Word};
use std::path::Path;

mod real_data;
use real_data::shared_data;

const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n3\n<exists>\n2\n\"IntervalTier\"\n\"phones\"\n0\n3\n1\n0\n3\n\"AA\"\n\"IntervalTier\"\n\"WORDS\"\n0\n3\n4\n0\n0.5\n\"sil\"\n0.5\n1.25\n\"naïve\"\n1.25\n2\n\"\"\n2\n3\n\"café\"\n";

fn texts(words: &[Word]) -> Vec<&str> {
    words.iter().map(|w| w.text.as_str()).collect()
}

#[test]
#[ignore = "needs the licensed takes in ../shared/data"]
fn beat_textgrid_words_tier() {
    let Some(data) = shared_data() else { return };
    let words = read_words(&data.join("beat/2_scott_0_1_1.TextGrid")).unwrap();
    // 220 intervals in the "words" tier, 21 of them empty (silence).
    assert_eq!(words.len(), 199);
    assert_eq!(
        words[0],
        Word {
            text: "the".into(),
            start: 1.42,
            end: 1.52
        }
    );
    let last = words.last().unwrap();
    assert_eq!((last.text.as_str(), last.end), ("better", 62.42));
    assert!(words.windows(2).all(|w| w[0].start <= w[1].start));
}

#[test]
fn textgrid_in_utf8_and_utf16_with_bom() {
    let dir = tempfile::tempdir().unwrap();
    let mut encodings: Vec<(&str, Vec<u8>)> = vec![
        ("plain", SHORT.as_bytes().to_vec()),
        ("bom8", [&[0xEF, 0xBB, 0xBF][..], SHORT.as_bytes()].concat()),
    ];
    let le: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(SHORT.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let be: Vec<u8> = [0xFE, 0xFF]
        .into_iter()
        .chain(SHORT.encode_utf16().flat_map(u16::to_be_bytes))
        .collect();
    encodings.push(("le", le));
    encodings.push(("be", be));
    for (name, bytes) in encodings {
        let path = dir.path().join(format!("{name}.TextGrid"));
        std::fs::write(&path, bytes).unwrap();
        let words = read_words(&path).unwrap();
        assert_eq!(texts(&words), ["naïve", "café"], "{name}");
        assert_eq!((words[1].start, words[1].end), (2.0, 3.0));
    }
}

#[test]
fn tsv_and_json_files() {
    let dir = tempfile::tempdir().unwrap();
    let tsv = dir.path().join("w.tsv");
    std::fs::write(
        &tsv,
        "start\tend\tword\n1.0\t1.5\tsecond\n0.2\t0.8\tfirst\n0.8\t1.0\tsp\n",
    )
    .unwrap();
    assert_eq!(texts(&read_words(&tsv).unwrap()), ["first", "second"]);

    let json = dir.path().join("w.json");
    std::fs::write(
        &json,
        r#"{"words": [{"text": "b", "start": 1, "end": 2}, {"word": "a", "start": 0, "end": 1}]}"#,
    )
    .unwrap();
    assert_eq!(texts(&read_words(&json).unwrap()), ["a", "b"]);
}

#[test]
fn malformed_transcripts_report_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("a.tsv", "0\t1\tok\n2\t1\tbackwards\n", 2),
        ("b.json", "[\n{\"word\": \"ok\", \"start\": 0, \"end\": 1},\n{\"word\": \"neg\", \"start\": -1, \"end\": 1}\n]", 3),
        ("c.TextGrid", &SHORT.replace("1.25\n2\n", "1.25\nx\n"), 28),
    ];
    for (name, text, line) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let err = read_words(&path).unwrap_err().to_string();
        let prefix = format!("{}:{line}:", path.display());
        assert!(err.starts_with(&prefix), "{err} (expected {prefix})");
    }
    assert!(read_words(Path::new("/no/such/file.tsv")).is_err());
}
