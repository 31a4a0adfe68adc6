//! One evaluation: natural BVH files against generated ones, every motion metric, one report.
//!
//! The distribution metrics (Hellinger distance of speed histograms, both FGDs) pool all the
//! natural files against all the generated ones; the per-take metrics (jerk, acceleration,
//! L1div, join smoothness) are reported per file with their mean (L1div: BEAT's pooled form).

use super::diversity::{self, DiversityReport};
use super::feature::{self, FeatureFgd, FeatureParams};
use super::frechet::{self, FrechetReport};
use super::hellinger::{self, HellingerReport, SpeedHistograms};
use super::jerk::{average_acceleration, average_jerk, Summary};
use super::liveliness::{self, LivelinessReport};
use super::positions::{in_file, positions, read_bvh, EvalMotion};
use super::smoothness::{join_smoothness, time_grid, JoinSmoothness};
use crate::models::{MotionEncoder, SessionConfig};
use crate::motion::Motion;
use crate::{Error, ErrorKind, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// The evaluation rate (frames per second) for every metric but FGD-feature.
    pub fps: f64,
    /// The motion encoder's card or model (`X.json` or `X.onnx` with `X.json` beside it).
    /// `None` or a missing file: FGD-feature is skipped.
    pub encoder: Option<PathBuf>,
    /// Step length of the join-smoothness grid.
    pub step_seconds: f64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            fps: 60.0,
            encoder: None,
            step_seconds: super::smoothness::STEP_SECONDS,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileInfo {
    pub path: PathBuf,
    pub source_fps: f64,
    pub frames: usize,
    pub seconds: f64,
}

/// A metric for the natural and the generated files.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sides<T> {
    pub natural: T,
    pub generated: T,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmoothnessSide {
    pub per_file: Vec<Option<JoinSmoothness>>,
    /// Mean of the per-file ratios that are defined.
    pub mean_ratio: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmoothnessReport {
    pub step_seconds: f64,
    pub grid: String,
    pub natural: SmoothnessSide,
    pub generated: SmoothnessSide,
}

/// Everything `qpgesture eval` reports. Field names are stable (the JSON of `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    pub fps: f64,
    pub units: String,
    pub joints: Vec<String>,
    pub natural: Vec<FileInfo>,
    pub generated: Vec<FileInfo>,
    /// One line per metric: what it is and its parameters.
    pub definitions: BTreeMap<String, String>,
    pub hellinger: HellingerReport,
    pub average_jerk: Sides<Summary>,
    pub average_acceleration: Sides<Summary>,
    /// FGD on the raw 45-d per-frame positions; `None` when a side has under 2 frames.
    pub fgd_raw: Option<FrechetReport>,
    pub fgd_feature: FeatureFgd,
    pub diversity: Sides<DiversityReport>,
    pub smoothness: SmoothnessReport,
    /// How lively each file moves, at [`liveliness::FPS`].
    pub liveliness: LivelinessReport,
    /// The speech-dependent metrics (`src/eval/speech`), filled in by the caller that has the
    /// audio; `None` (left out of the JSON) without.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speech: Option<serde_json::Value>,
    pub notes: Vec<String>,
    /// The pooled speed histograms behind `hellinger` (for `--plots`).
    #[serde(skip)]
    pub speed_histograms: Sides<SpeedHistograms>,
    /// Every file's eval positions, in argument order (for the speech metrics'
    /// `gesture_speed`).
    #[serde(skip)]
    pub motions: Sides<Vec<EvalMotion>>,
}

/// The takes read once: motion at the source rate and eval positions at the eval rate.
struct Take {
    info: FileInfo,
    motion: Motion,
    eval: EvalMotion,
}

fn read_take(path: &Path, fps: f64) -> Result<Take> {
    let motion = read_bvh(path)?;
    let eval = positions(&motion, fps).map_err(|e| in_file(e, path))?;
    tracing::info!(
        "{}: {} frames at {} fps → {} at {fps}",
        path.display(),
        motion.frames.len(),
        motion.fps,
        eval.len()
    );
    Ok(Take {
        info: FileInfo {
            path: path.to_path_buf(),
            source_fps: motion.fps,
            frames: motion.frames.len(),
            seconds: motion.duration(),
        },
        motion,
        eval,
    })
}

/// Runs every motion metric (see the module documentation). Fails with a not-found, invalid or
/// mismatch error (exit 2) for a missing or unreadable file, an empty side or a rig without
/// the arm joints.
pub fn evaluate(
    natural: &[PathBuf],
    generated: &[PathBuf],
    options: &EvalOptions,
) -> Result<EvalReport> {
    if natural.is_empty() || generated.is_empty() {
        return Err(Error::invalid(
            "eval needs at least one --natural and one --generated BVH file",
        ));
    }
    if !(options.fps.is_finite() && options.fps > 0.0) {
        return Err(Error::invalid(format!(
            "--fps {} is not a positive number",
            options.fps
        )));
    }
    if !(options.step_seconds.is_finite() && options.step_seconds > 0.0) {
        return Err(Error::invalid(format!(
            "--step-seconds {} is not a positive number",
            options.step_seconds
        )));
    }
    let fps = options.fps;
    let nat: Vec<Take> = natural
        .iter()
        .map(|p| read_take(p, fps))
        .collect::<Result<_>>()?;
    let gen: Vec<Take> = generated
        .iter()
        .map(|p| read_take(p, fps))
        .collect::<Result<_>>()?;
    let mut notes = Vec::new();
    for t in nat.iter().chain(&gen) {
        if t.info.source_fps < fps {
            notes.push(format!(
                "{}: upsampled from {} to {fps} fps; interpolated frames bend only at source \
                 frames, which biases jerk, acceleration and join smoothness",
                t.info.path.display(),
                t.info.source_fps
            ));
        }
    }
    let nat_eval: Vec<EvalMotion> = nat.iter().map(|t| t.eval.clone()).collect();
    let gen_eval: Vec<EvalMotion> = gen.iter().map(|t| t.eval.clone()).collect();

    let speed_histograms = Sides {
        natural: SpeedHistograms::of(&nat_eval),
        generated: SpeedHistograms::of(&gen_eval),
    };
    let hellinger = hellinger::report(&speed_histograms.natural, &speed_histograms.generated);
    let summary = |takes: &[EvalMotion], f: fn(&EvalMotion) -> Option<f64>| {
        Summary::of(takes.iter().map(f).collect())
    };
    let average_jerk = Sides {
        natural: summary(&nat_eval, average_jerk),
        generated: summary(&gen_eval, average_jerk),
    };
    let average_acceleration = Sides {
        natural: summary(&nat_eval, average_acceleration),
        generated: summary(&gen_eval, average_acceleration),
    };
    let frames = |takes: &[EvalMotion]| -> Vec<[f64; 45]> {
        takes
            .iter()
            .flat_map(|m| (0..m.len()).map(move |t| m.flat(t)))
            .collect()
    };
    let fgd_raw = match frechet::compare(&frames(&nat_eval), &frames(&gen_eval)) {
        Ok(r) => Some(r),
        Err(e) => {
            notes.push(format!("FGD on raw positions not computed: {e}"));
            None
        }
    };
    let fgd_feature = feature_fgd(&nat, &gen, options, &mut notes)?;
    let diversity = Sides {
        natural: diversity::report(&nat_eval),
        generated: diversity::report(&gen_eval),
    };
    let smooth = |takes: &[EvalMotion]| {
        let per_file: Vec<Option<JoinSmoothness>> = takes
            .iter()
            .map(|m| join_smoothness(m, &time_grid(m.len(), m.fps, options.step_seconds)))
            .collect();
        let ratios: Vec<f64> = per_file.iter().flatten().filter_map(|s| s.ratio).collect();
        let mean_ratio =
            (!ratios.is_empty()).then(|| ratios.iter().sum::<f64>() / ratios.len() as f64);
        SmoothnessSide {
            per_file,
            mean_ratio,
        }
    };
    let smoothness = SmoothnessReport {
        step_seconds: options.step_seconds,
        grid: "time: steps from frame 0".into(),
        natural: smooth(&nat_eval),
        generated: smooth(&gen_eval),
    };
    let at_liveliness_rates = |takes: &[Take]| -> Result<Vec<liveliness::Rates>> {
        let at =
            |t: &Take, fps: f64| positions(&t.motion, fps).map_err(|e| in_file(e, &t.info.path));
        takes
            .iter()
            .map(|t| {
                Ok(liveliness::Rates {
                    at_fps: at(t, liveliness::FPS)?,
                    at_source: at(t, t.motion.fps)?,
                })
            })
            .collect()
    };
    let liveliness = liveliness::report(&at_liveliness_rates(&nat)?, &at_liveliness_rates(&gen)?);
    let definitions = definitions(options, &hellinger, &fgd_feature);
    Ok(EvalReport {
        fps,
        units: "cm".into(),
        joints: crate::motion::CANONICAL_JOINTS
            .iter()
            .map(|s| s.to_string())
            .collect(),
        natural: nat.into_iter().map(|t| t.info).collect(),
        generated: gen.into_iter().map(|t| t.info).collect(),
        definitions,
        hellinger,
        average_jerk,
        average_acceleration,
        fgd_raw,
        fgd_feature,
        diversity,
        smoothness,
        liveliness,
        speech: None,
        notes,
        speed_histograms,
        motions: Sides {
            natural: nat_eval,
            generated: gen_eval,
        },
    })
}

/// The card path of `--encoder`: `X.json` as given, or `X.json` beside `X.onnx`.
fn card_path(path: &Path) -> PathBuf {
    if path.extension().is_some_and(|e| e == "json") {
        path.to_path_buf()
    } else {
        path.with_extension("json")
    }
}

fn feature_fgd(
    nat: &[Take],
    gen: &[Take],
    options: &EvalOptions,
    notes: &mut Vec<String>,
) -> Result<FeatureFgd> {
    let Some(path) = &options.encoder else {
        return Ok(FeatureFgd::skipped("no motion encoder given", None));
    };
    let card = card_path(path);
    if !card.is_file() {
        return Ok(FeatureFgd::skipped(
            format!(
                "no motion encoder card {} (the motion autoencoder of `qpgesture-models` \
                 makes it)",
                card.display()
            ),
            None,
        ));
    }
    let encoder = match MotionEncoder::load(&card, &SessionConfig::default()) {
        Ok(e) => e,
        Err(e) if e.kind() == ErrorKind::Unavailable => {
            return Ok(FeatureFgd::skipped(e.to_string(), None))
        }
        Err(e) => return Err(e),
    };
    let p = encoder.params();
    let params = FeatureParams {
        encoder: card.display().to_string(),
        window: p.window,
        fps: p.fps,
        stride: p.stride,
        latent_dim: p.latent_dim,
    };
    let mut at_rate = |takes: &[Take]| -> Result<Vec<EvalMotion>> {
        let mut out = Vec::new();
        for t in takes {
            let m = positions(&t.motion, f64::from(p.fps))?;
            if m.len() < p.window {
                notes.push(format!(
                    "{}: {} frames at {} fps, shorter than the encoder's {}-frame window: no \
                     FGD-feature samples",
                    t.info.path.display(),
                    m.len(),
                    p.fps,
                    p.window
                ));
            }
            out.push(m);
        }
        Ok(out)
    };
    let (n, g) = (at_rate(nat)?, at_rate(gen)?);
    let ln = feature::latents(&encoder, &n)?;
    let lg = feature::latents(&encoder, &g)?;
    Ok(feature::fgd(&ln, &lg, params))
}

fn definitions(
    options: &EvalOptions,
    h: &HellingerReport,
    f: &FeatureFgd,
) -> BTreeMap<String, String> {
    let fps = options.fps;
    let mut d = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        d.insert(k.to_string(), v);
    };
    put(
        "positions",
        format!(
            "15 canonical joints, cm, relative to the root joint and with its heading (yaw about \
             +Y) removed, resampled to {fps} fps"
        ),
    );
    put(
        "hellinger",
        format!(
            "Hellinger distance sqrt(1 − Σ sqrt(p·q)) of joint-speed histograms (|Δp|·fps), \
             {} cm/s bins from 0 to {} cm/s plus an overflow bin; total: all joints pooled \
             (GENEA)",
            h.bin_width_cm_s, h.max_speed_cm_s
        ),
    );
    put(
        "average_jerk",
        "mean over joints and frames of |Δ³p|·fps³ (cm/s³) per file; mean and std over files \
         (GENEA)"
            .into(),
    );
    put(
        "average_acceleration",
        "mean over joints and frames of |Δ²p|·fps² (cm/s²) per file; mean and std over files \
         (GENEA)"
            .into(),
    );
    put(
        "fgd_raw",
        "Fréchet distance ||μ1−μ2||² + Tr(Σ1+Σ2−2(Σ1Σ2)^½) of Gaussians fitted to the per-frame \
         45-d positions, natural files pooled vs generated files pooled"
            .into(),
    );
    put(
        "fgd_feature",
        match &f.params {
            Some(p) => format!(
                "Fréchet distance of motion-encoder latents ({}-d) of {}-frame windows at {} fps, \
                 stride {}",
                p.latent_dim, p.window, p.fps, p.stride
            ),
            None => "Fréchet distance of motion-encoder latents of position windows".into(),
        },
    );
    put(
        "diversity",
        "BEAT's L1div: mean over frames of the L1 distance (all 45 coordinates, cm) from the \
         take's mean pose; pooled: all files' sums over all their frames"
            .into(),
    );
    put(
        "smoothness",
        format!(
            "mean acceleration (mean over joints of |Δ²p|·fps²) at the two frames straddling \
             each step join over the mean within steps; steps of {:.4} s from frame 0 (natural: \
             the same grid, a reference near 1)",
            options.step_seconds
        ),
    );
    put(
        "liveliness",
        format!(
            "at {} fps, wrists = RightHand/LeftHand, speeds |Δp|·fps: wrist speed mean and p95 \
             (both wrists pooled, cm/s); idle = share of frames a wrist moves under {} cm/s; \
             both_hands = share of the frames in which either wrist moves that both do; head \
             speed mean (cm/s); gesture_space_cells = {} cm cubes either wrist visits in the \
             first {} s; repeated_segments = moving {} s windows with another window at least \
             as far away whose every frame has both wrists within {} cm; wrist_above_head_max \
             (cm above the Head joint); frame step = the largest joint displacement between \
             consecutive frames at the file's own rate (cm): first, p99, max; \
             wrist_jerk_mean = mean |Δ³p|·fps³ of the wrists (cm/s³); wrist_speed_hellinger: {} cm/s bins to {} cm/s plus overflow, \
             natural pooled vs generated pooled",
            liveliness::FPS,
            liveliness::IDLE_CM_S,
            liveliness::CELL_CM,
            liveliness::SPACE_SECONDS,
            liveliness::SEGMENT_SECONDS,
            liveliness::REPEAT_CM,
            liveliness::SPEED_BIN_CM_S,
            liveliness::SPEED_MAX_CM_S
        ),
    );
    d
}
