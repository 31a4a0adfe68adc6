//! `--plots DIR`: the data behind the evaluation's plots, for the plotting script
//! (`qpgesture_models`, matplotlib) to draw; no image is made here.
//!
//! `speed_histograms.csv`: one row per joint (the 15 canonical joints, then `Total`) and bin:
//! `joint,bin_low_cm_s,bin_high_cm_s,natural,generated`, the last two the bin's probability
//! (the overflow bin has `bin_high_cm_s` = `inf`). `speed_histograms.json`: the same as
//! `{"bin_width_cm_s", "max_speed_cm_s", "joints": [{"joint", "natural": [..], "generated":
//! [..]}]}`, with the natural and generated bin probabilities.

use super::hellinger::{Histogram, SpeedHistograms, BINS, BIN_WIDTH, MAX_SPEED};
use crate::motion::CANONICAL_JOINTS;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Writes the two files into `dir` (made if missing).
pub fn write_plot_data(
    dir: &Path,
    natural: &SpeedHistograms,
    generated: &SpeedHistograms,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let rows: Vec<(&str, Histogram, Histogram)> = CANONICAL_JOINTS
        .iter()
        .zip(natural.joints.iter().zip(&generated.joints))
        .map(|(n, (a, b))| (*n, a.clone(), b.clone()))
        .chain([("Total", natural.total(), generated.total())])
        .collect();
    let mut csv = String::from("joint,bin_low_cm_s,bin_high_cm_s,natural,generated\n");
    let mut joints = Vec::new();
    for (name, a, b) in &rows {
        let (p, q) = (a.probabilities(), b.probabilities());
        for i in 0..=BINS {
            let low = i as f64 * BIN_WIDTH;
            let high = if i == BINS {
                "inf".to_string()
            } else {
                format!("{}", low + BIN_WIDTH)
            };
            let _ = writeln!(csv, "{name},{low},{high},{},{}", p[i], q[i]);
        }
        joints.push(serde_json::json!({"joint": name, "natural": p, "generated": q}));
    }
    let json = serde_json::json!({
        "bin_width_cm_s": BIN_WIDTH,
        "max_speed_cm_s": MAX_SPEED,
        "overflow_bin": true,
        "joints": joints,
    });
    let csv_path = dir.join("speed_histograms.csv");
    std::fs::write(&csv_path, csv).map_err(|e| Error::io(&csv_path, e))?;
    let json_path = dir.join("speed_histograms.json");
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::Internal(format!("plot data to JSON: {e}")))?;
    std::fs::write(&json_path, text + "\n").map_err(|e| Error::io(&json_path, e))
}
