//! `qpgesture db info`: what a database holds, in words.

use super::header::WindowAnchor;
use super::load::Database;
use std::fmt::{self, Write as _};

/// Renders the summary of an open database: takes, clips, durations, code usage, settings,
/// model hashes and section sizes.
pub fn describe(db: &Database) -> String {
    let mut out = String::new();
    let _ = write_info(&mut out, db);
    out
}

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

fn write_info(o: &mut String, db: &Database) -> fmt::Result {
    let h = db.header();
    let c = &h.counts;
    let originals = h.takes.iter().filter(|t| !t.mirrored).count();
    let mirrored = h.takes.len() - originals;
    let take_seconds: f64 = h.takes.iter().map(|t| t.duration).sum();
    writeln!(o, "database  {}", db.path().display())?;
    writeln!(
        o,
        "file      {:.2} MB, format {} version {}",
        mb(db.file_size() as u64),
        h.format,
        super::format::FORMAT_VERSION
    )?;
    writeln!(
        o,
        "takes     {originals} original, {mirrored} mirrored; {:.1} s of motion ({:.1} min), {:.1} s in clips",
        take_seconds,
        take_seconds / 60.0,
        c.frames as f64 / h.fps
    )?;
    writeln!(
        o,
        "clips     {}; positions {}; frames {} at {} fps",
        c.clips, c.positions, c.frames, h.fps
    )?;
    writeln!(
        o,
        "text      {} distinct sentences of {} numbers",
        c.sentences, c.text_dim
    )?;
    let parts = db.parts();
    let mut by_use: Vec<(usize, f32)> = parts.frequency.iter().copied().enumerate().collect();
    let used = by_use.iter().filter(|(_, f)| *f > 0.0).count();
    by_use.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let top: Vec<String> = by_use
        .iter()
        .take(5)
        .map(|(code, f)| format!("{code} ({:.1}%)", 100.0 * f))
        .collect();
    writeln!(
        o,
        "codes     {used} of {} used; most frequent: {}",
        c.codebook_size,
        top.join(", ")
    )?;
    let s = &h.settings;
    writeln!(
        o,
        "settings  audio window {} tokens, {} per code, centred on the code{}; text ±{} codes ({:.2} s); signature run {}; clip gap {} s; mirror {}",
        c.window,
        s.audio_samples_per_code,
        match s.audio_window_anchor {
            WindowAnchor::CodeCentre => " centre",
            WindowAnchor::FirstFrame => "'s first frame",
        },
        s.text_radius_codes,
        s.text_radius_seconds(),
        s.signature_run,
        s.clip_gap,
        s.mirror
    )?;
    match &s.audio_features {
        None => writeln!(
            o,
            "audio     no continuous features (build-db --audio-features adds them)"
        )?,
        Some(f) => writeln!(
            o,
            "audio     continuous features: {} numbers per position ({} log-mel bands × {} window times, ±{} frames averaged, standardised per band), {:.2} MB",
            c.audio_feature_dim,
            f.mel.bands,
            c.window,
            f.span_frames,
            mb((c.positions * c.audio_feature_dim * 4) as u64)
        )?,
    }
    writeln!(o, "models")?;
    for m in &h.models {
        writeln!(
            o,
            "  {:<16} {} {}  sha256 {}",
            m.role, m.name, m.version, m.sha256
        )?;
    }
    writeln!(o, "sections")?;
    for sec in &h.sections {
        writeln!(
            o,
            "  {:<20} {:>10} × {:<3}  {:>9.2} MB",
            sec.name,
            sec.len,
            sec.dtype.name(),
            mb(sec.bytes())
        )?;
    }
    Ok(())
}
