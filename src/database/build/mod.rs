//! `build-db`: a corpus folder and a model set to database [`Contents`].
//!
//! - Takes are read one at a time (their mirror image added when asked), resampled to 60 fps.
//! - Frames are standardised with the VQ-VAE's own mean and std (its card's), the space its
//!   codes and the signatures live in.
//! - Clips: the take split where word gaps exceed 0.5 s ([`clip_ranges`], the export's rule),
//!   each cut to a multiple of 8 frames (the tail dropped; a clip under 8 frames is dropped).
//!   A mirrored take keeps its original's words, audio and clips.
//! - Per frame the phase manifold of the 240-frame window of raw rotational velocity centred on
//!   it, edges replicated at the take's ends ([`sampling::phase_window`]).
//! - Per code position: the code (the encoder over the clip's frames), the audio window
//!   ([`sampling::token_at`]: clamped near the take's edges), the text context (identical
//!   sentences stored once), `has_step`, its first frame, the velocity of its first and last
//!   frame (all 135 numbers).
//! - Per code position, when `settings.audio_features` asks: the continuous audio feature
//!   vector ([`audio_features`]), standardised with the corpus's log-mel statistics.
//! - Per code: signature, pose order, frequency, joint heights ([`codes`]).
//!
//! The database's frames are the clips' (cut) frames concatenated, so position `p`'s first frame
//! is `8·p`.

mod audio_features;
mod codes;
mod mean;
mod parallel;
mod take;

use super::header::{ClipEntry, Counts, Header, ModelHash, Settings, TakeEntry, FORMAT_NAME};
use super::write::Contents;
use crate::corpus::export::clip_ranges;
use crate::corpus::usable::discover_usable;
use crate::matching::matcher::{pose_order_table, CODE_FRAMES, NO_SENTENCE, STEP_CODES};
use crate::models::{ModelCard, ModelSet, Velocity};
use crate::motion::{bvh, JointMap, Motion, Standardizer, CANONICAL_JOINTS, FRAME_DIM};
use crate::sampling;
use crate::{Error, Result};
use indicatif::ProgressBar;
use std::collections::HashMap;
use std::path::Path;

/// Phase windows per encoder call.
const PHASE_BATCH: usize = 64;
/// Sentences per text-encoder call.
const TEXT_BATCH: usize = 32;

#[derive(Debug, Clone, Default)]
pub struct BuildOptions {
    /// Sampling settings; `settings.mirror` adds every take's mirror image, and
    /// `settings.audio_features` (its statistics filled in by the build) the audio features.
    pub settings: Settings,
    /// Phase-encoder calls run side by side on this many threads (0 or 1: one at a time), each
    /// on its own session of the model set (`SessionConfig::replicas` should be at least this).
    /// The database is the same, bit for bit, for any value.
    pub jobs: usize,
}

/// What a build produced, for the command line.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BuildSummary {
    /// Original takes (mirrored copies not counted).
    pub takes: usize,
    pub mirrored: bool,
    pub clips: usize,
    pub positions: usize,
    pub sentences: usize,
    /// Seconds of motion covered by positions (mirrored copies included).
    pub seconds: f64,
    /// Codes that occur at least once.
    pub codes_used: usize,
}

impl BuildSummary {
    pub fn of(c: &Contents) -> BuildSummary {
        let h = &c.header;
        BuildSummary {
            takes: h.takes.iter().filter(|t| !t.mirrored).count(),
            mirrored: h.settings.mirror,
            clips: h.counts.clips,
            positions: h.counts.positions,
            sentences: h.counts.sentences,
            seconds: h.counts.frames as f64 / h.fps,
            codes_used: c.frequency.iter().filter(|&&f| f > 0.0).count(),
        }
    }
}

/// The arrays being filled, position by position.
#[derive(Default)]
struct Builder {
    codes: Vec<u32>,
    clips: Vec<u32>,
    has_step: Vec<u8>,
    audio_windows: Vec<u32>,
    sentences: Vec<u32>,
    sentence_index: HashMap<String, u32>,
    sentence_text: Vec<String>,
    first_frames: Vec<u32>,
    phase: Vec<f32>,
    velocity_first: Vec<f32>,
    velocity_last: Vec<f32>,
    audio_features: Option<audio_features::FeatureRows>,
    clip_count: usize,
    /// Time spent in the phase encoder, for the debug log.
    phase_seconds: f64,
}

fn to_u32(n: usize, what: &str) -> Result<u32> {
    u32::try_from(n).map_err(|_| Error::invalid(format!("database too large: {n} {what}")))
}

/// Builds the database of the corpus in `dir` with `models`, ticking `progress` once per take.
pub fn build(
    dir: &Path,
    models: &ModelSet,
    options: &BuildOptions,
    progress: &ProgressBar,
) -> Result<Contents> {
    let settings = &options.settings;
    settings.check()?;
    let takes_found = discover_usable(dir)?;
    let vq = models.vqvae_encoder.params();
    if vq.downsample != CODE_FRAMES {
        return Err(Error::mismatch(
            "vqvae_encoder",
            format!(
                "downsample {}, the database needs {CODE_FRAMES}",
                vq.downsample
            ),
        ));
    }
    let standardizer = vq.standardizer();
    progress.set_length(takes_found.len() as u64);

    let mut b = Builder {
        audio_features: audio_features::FeatureRows::new(settings)?,
        ..Builder::default()
    };
    let mel = settings.audio_features.as_ref().map(|f| &f.mel);
    let mut takes = Vec::new();
    let mut skeleton = None;
    let mut mean = mean::MeanPose::default();
    for files in &takes_found {
        progress.set_message(files.name.clone());
        let take = take::read(dir, files, &models.audio, mel, settings.mirror)?;
        if let (Some(rows), Some(mel)) = (&mut b.audio_features, &take.mel) {
            rows.add_take(mel);
        }
        for v in &take.variants {
            match &skeleton {
                None => skeleton = Some(v.motion.skeleton.clone()),
                Some(s) if take::same_skeleton(s, &v.motion.skeleton) => {}
                Some(_) => {
                    return Err(Error::mismatch(
                        format!("take {}", take.name),
                        "its skeleton differs from the first take's (one database, one skeleton)",
                    ))
                }
            }
            mean.add(&v.motion.frames);
            let clips = add_variant(&mut b, models, options, &standardizer, &take, v)?;
            takes.push(TakeEntry {
                name: take.name.clone(),
                mirrored: v.mirrored,
                frames: v.features.len(),
                duration: v.features.len() as f64 / 60.0,
                clips,
            });
        }
        progress.inc(1);
    }
    tracing::debug!("phase manifold: {:.1} s", b.phase_seconds);
    progress.set_message("codes");
    let skeleton = skeleton.ok_or_else(|| Error::invalid("no motion in the corpus"))?;
    let base = mean
        .finish()
        .ok_or_else(|| Error::invalid("no motion frames in the corpus"))?;
    if b.codes.is_empty() {
        return Err(Error::invalid(format!(
            "{}: no clip of at least {CODE_FRAMES} frames",
            dir.display()
        )));
    }
    finish(b, models, options, &standardizer, skeleton, base, takes)
}

/// Adds one variant's clips; returns them for the take list.
fn add_variant(
    b: &mut Builder,
    models: &ModelSet,
    options: &BuildOptions,
    standardizer: &Standardizer,
    take: &take::Take,
    v: &take::Variant,
) -> Result<Vec<ClipEntry>> {
    let settings = &options.settings;
    let n = v.features.len();
    let audio = models.audio.params();
    let radius = settings.text_radius_seconds();
    let mut entries = Vec::new();
    for (a, end) in clip_ranges(&take.words, n, 60.0) {
        let len = (end - a) / CODE_FRAMES * CODE_FRAMES;
        if len == 0 {
            continue;
        }
        let mut frames = v.features[a..a + len].to_vec();
        standardizer.apply_all(&mut frames)?;
        let codes = models.vqvae_encoder.encode(&frames)?;
        let clip = to_u32(b.clip_count, "clips")?;
        entries.push(ClipEntry {
            first_frame: a,
            end_frame: a + len,
            first_position: b.codes.len(),
            positions: codes.len(),
        });
        b.clip_count += 1;
        for (i, &code) in codes.iter().enumerate() {
            let f = a + CODE_FRAMES * i;
            b.first_frames
                .push(to_u32(b.phase.len() / 16 + CODE_FRAMES * i, "frames")?);
            b.codes.push(code);
            b.clips.push(clip);
            b.has_step.push(u8::from(i + STEP_CODES <= codes.len()));
            b.velocity_first.extend_from_slice(&v.velocity[f]);
            b.velocity_last
                .extend_from_slice(&v.velocity[f + CODE_FRAMES - 1]);
            let centre = sampling::code_centre(f);
            for t in sampling::window_times(centre, settings.audio_window_offsets()) {
                b.audio_windows
                    .push(take.symbols[sampling::token_at(t, audio, take.symbols.len())]);
            }
            if let (Some(rows), Some(mel)) = (&mut b.audio_features, &take.mel) {
                rows.add_position(mel, centre)?;
            }
            let sentence = match sampling::context(&take.words, centre, radius) {
                None => NO_SENTENCE,
                Some(text) => {
                    let next = to_u32(b.sentence_text.len(), "sentences")?;
                    *b.sentence_index.entry(text.clone()).or_insert_with(|| {
                        b.sentence_text.push(text);
                        next
                    })
                }
            };
            b.sentences.push(sentence);
        }
        add_phase(b, models, &v.velocity, a..a + len, options.jobs)?;
    }
    Ok(entries)
}

/// The phase manifold of `frames` of a take with velocity `velocity`, in batches of
/// [`PHASE_BATCH`] frames run on up to `jobs` threads (the same batches for any `jobs`).
fn add_phase(
    b: &mut Builder,
    models: &ModelSet,
    velocity: &[Velocity],
    frames: std::ops::Range<usize>,
    jobs: usize,
) -> Result<()> {
    let started = std::time::Instant::now();
    let frames: Vec<usize> = frames.collect();
    let batches: Vec<&[usize]> = frames.chunks(PHASE_BATCH).collect();
    let manifolds = parallel::map_in_order(&batches, jobs, |batch| {
        let windows: Vec<Vec<Velocity>> = batch
            .iter()
            .map(|&f| {
                sampling::phase_window(f, velocity.len())
                    .map(|i| velocity[i])
                    .collect()
            })
            .collect();
        let refs: Vec<&[Velocity]> = windows.iter().map(Vec::as_slice).collect();
        models.phase.manifold(&refs)
    })?;
    for m in manifolds.iter().flatten() {
        b.phase.extend_from_slice(m);
    }
    b.phase_seconds += started.elapsed().as_secs_f64();
    Ok(())
}

/// Embeds the sentences, computes the per-code tables and assembles the header.
fn finish(
    b: Builder,
    models: &ModelSet,
    options: &BuildOptions,
    standardizer: &Standardizer,
    skeleton: crate::motion::Skeleton,
    base: crate::motion::Pose,
    takes: Vec<TakeEntry>,
) -> Result<Contents> {
    let settings = &options.settings;
    let started = std::time::Instant::now();
    let text_dim = models.text.dim();
    let mut sentence_embeddings = Vec::with_capacity(b.sentence_text.len() * text_dim);
    let batches: Vec<&[String]> = b.sentence_text.chunks(TEXT_BATCH).collect();
    let embedded = parallel::map_in_order(&batches, options.jobs, |batch| {
        let refs: Vec<&str> = batch.iter().map(String::as_str).collect();
        models.text.embed(&refs)
    })?;
    for rows in embedded {
        for e in rows {
            let norm = e.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
            let k = if norm > 0.0 { 1.0 / norm } else { 0.0 };
            sentence_embeddings.extend(e.iter().map(|x| (f64::from(*x) * k) as f32));
        }
    }
    tracing::debug!(
        "{} sentences embedded: {:.1} s",
        b.sentence_text.len(),
        started.elapsed().as_secs_f64()
    );
    let started = std::time::Instant::now();
    let codebook = models.vqvae_decoder.params().codebook_size as usize;
    let signatures = codes::signatures(&models.vqvae_decoder, codebook, settings.signature_run)?;
    let pose_order = pose_order_table(&signatures, FRAME_DIM)?;
    let frequency = codes::frequency(&b.codes, codebook);
    tracing::debug!(
        "signatures and pose order: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let mut settings = settings.clone();
    let (audio_feature_dim, audio_features) = match b.audio_features {
        None => (0, None),
        Some(rows) => {
            let dim = rows.spec().dim();
            let (features, rows) = rows.finish(&settings)?;
            settings.audio_features = Some(features);
            (dim, Some(rows))
        }
    };
    let map = JointMap::resolve(&skeleton);
    let joint_heights = codes::joint_heights(&signatures, standardizer, &skeleton, &map, &base)?;
    let skeleton_bvh = bvh::to_string(&Motion {
        skeleton,
        fps: 60.0,
        frames: vec![base],
    });
    let counts = Counts {
        positions: b.codes.len(),
        frames: b.phase.len() / 16,
        clips: b.clip_count,
        codebook_size: codebook,
        sentences: b.sentence_text.len(),
        window: settings.window(),
        text_dim,
        velocity_dim: FRAME_DIM,
        signature_dim: FRAME_DIM,
        audio_feature_dim,
        joints: CANONICAL_JOINTS.len(),
    };
    let header = Header {
        format: FORMAT_NAME.into(),
        fps: 60.0,
        skeleton_bvh,
        mean: standardizer.mean.clone(),
        std: standardizer.std.clone(),
        settings,
        models: model_hashes(models),
        takes,
        counts,
        joints: CANONICAL_JOINTS.iter().map(|s| s.to_string()).collect(),
        sections: Vec::new(),
    };
    Ok(Contents {
        header,
        codes: b.codes,
        clips: b.clips,
        has_step: b.has_step,
        audio_windows: b.audio_windows,
        audio_features,
        sentences: b.sentences,
        sentence_embeddings,
        first_frames: b.first_frames,
        phase: b.phase,
        velocity_first: Some(b.velocity_first),
        velocity_last: Some(b.velocity_last),
        signatures,
        pose_order,
        frequency,
        joint_heights,
    })
}

/// The cards' hashes of every model the build used.
pub fn model_hashes(models: &ModelSet) -> Vec<ModelHash> {
    let hash = |card: &ModelCard| ModelHash {
        role: card.role().as_str().to_string(),
        name: card.card.name.clone(),
        version: card.card.version.clone(),
        sha256: card.card.sha256.to_ascii_lowercase(),
    };
    vec![
        hash(models.audio.model().card()),
        hash(models.text.model().card()),
        hash(models.vqvae_encoder.model().card()),
        hash(models.vqvae_decoder.model().card()),
        hash(models.phase.model().card()),
    ]
}
