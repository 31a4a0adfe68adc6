//! The database loader on corrupted files: the input is a whole database file whose trailing
//! CRC-32 the target recomputes, so that mutations of the header and the sections get past the
//! checksum to the checks behind it. Loading gives an error or a database that the matcher can
//! step through without a panic, as `Database::open` promises.
#![no_main]

use libfuzzer_sys::fuzz_target;
use qpgesture::database::format::{checksum, TRAILER};
use qpgesture::database::{info, Database};
use qpgesture::matching::matcher::{Controls, Matcher, State, StepInput};

/// Steps the matcher takes over a database that loaded.
const STEPS: usize = 3;

fuzz_target!(|data: &[u8]| {
    let mut file = data.to_vec();
    if file.len() >= TRAILER {
        let body = file.len() - TRAILER;
        let crc = checksum(&file[..body]);
        file[body..].copy_from_slice(&crc.to_le_bytes());
    }
    let Ok(db) = Database::from_bytes("fuzz.qpgdb", &file) else {
        return;
    };
    let _ = info::describe(&db);
    let _ = db.skeleton();
    let Ok(data) = db.match_data() else {
        panic!("a database that opened has no matcher view");
    };
    let controls = Controls::default();
    let Ok(mut state) = State::initial(&data, &controls) else {
        return;
    };
    let mut matcher = Matcher::new(&data);
    let window = vec![0u32; data.window()];
    let text = vec![0.1f32; data.parts().text_dim];
    for _ in 0..STEPS {
        let input = StepInput {
            audio_window: &window,
            audio_features: None,
            text: Some(&text),
            state: &state,
        };
        let Ok(choice) = matcher.step(&data, &input, &controls) else {
            return;
        };
        match state.advance(&data, &choice) {
            Ok(next) => state = next,
            Err(_) => return,
        }
    }
});
