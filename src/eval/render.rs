//! The readable text form of an [`EvalReport`]: each metric with its one-line definition.

use super::jerk::Summary;
use super::report::{EvalReport, SmoothnessSide};
use std::fmt::Write as _;

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.abs() >= 1e5 => format!("{x:.4e}"),
        Some(x) => format!("{x:.4}"),
        None => "n/a".into(),
    }
}

fn summary(s: &Summary) -> String {
    format!("{} ± {}", num(s.mean), num(s.std))
}

fn smooth(s: &SmoothnessSide) -> String {
    let files: Vec<String> = s
        .per_file
        .iter()
        .map(|f| num(f.and_then(|f| f.ratio)))
        .collect();
    format!("{} (per file: {})", num(s.mean_ratio), files.join(", "))
}

fn pct(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{:.0} %", 100.0 * x))
}

/// One row per file: the liveliness measures in the order of their definition.
fn liveliness(s: &mut String, r: &EvalReport) {
    let _ = writeln!(
        s,
        "\nLiveliness: {}",
        r.definitions.get("liveliness").map_or("", |d| d)
    );
    let _ = writeln!(
        s,
        "  {:9} {:>11} {:>9} {:>9} {:>7} {:>7} {:>5} {:>7} {:>6} {:>9} {:>17} {:>9}  file",
        "side",
        "wrist cm/s",
        "idle R",
        "idle L",
        "both",
        "head",
        "cells",
        "repeats",
        "above",
        "jerk",
        "step 1st/p99/max",
        ""
    );
    let l = &r.liveliness;
    for (side, rows, files) in [
        ("natural", &l.natural, &r.natural),
        ("generated", &l.generated, &r.generated),
    ] {
        for (row, file) in rows.iter().zip(files.iter()) {
            let name = file.path.display();
            let Some(v) = row else {
                let _ = writeln!(s, "  {side:9} (under two frames)  {name}");
                continue;
            };
            let _ = writeln!(
                s,
                "  {side:9} {:>5.1} / {:>3.0} {:>9} {:>9} {:>7} {:>7.1} {:>5} {:>7} {:>6.1} {:>9.0} {:>5.1}/{:>4.1}/{:>5.1} {:>9}  {name}",
                v.wrist_speed_mean,
                v.wrist_speed_p95,
                pct(Some(v.idle_right)),
                pct(Some(v.idle_left)),
                pct(v.both_hands),
                v.head_speed_mean,
                v.gesture_space_cells,
                v.repeated_segments,
                v.wrist_above_head_max,
                v.wrist_jerk_mean.unwrap_or(f64::NAN),
                v.first_step,
                v.step_p99,
                v.step_max,
                ""
            );
        }
    }
    let _ = writeln!(
        s,
        "  wrist-speed Hellinger, natural vs generated: {}",
        num(l.wrist_speed_hellinger)
    );
}

pub fn render(r: &EvalReport) -> String {
    let mut s = String::new();
    let def = |k: &str| r.definitions.get(k).cloned().unwrap_or_default();
    let _ = writeln!(
        s,
        "eval: {} natural vs {} generated files at {} fps ({})",
        r.natural.len(),
        r.generated.len(),
        r.fps,
        def("positions")
    );
    for (side, files) in [("natural", &r.natural), ("generated", &r.generated)] {
        for f in files {
            let _ = writeln!(
                s,
                "  {side:9} {} ({:.2} s at {} fps)",
                f.path.display(),
                f.seconds,
                f.source_fps
            );
        }
    }
    let _ = writeln!(
        s,
        "\nHellinger distance, speed histograms: {}",
        def("hellinger")
    );
    let _ = writeln!(s, "  total     {}", num(r.hellinger.total));
    for j in &r.hellinger.per_joint {
        let _ = writeln!(s, "  {:13} {}", j.joint, num(j.distance));
    }
    let _ = writeln!(s, "\nAverage jerk (cm/s³): {}", def("average_jerk"));
    let _ = writeln!(s, "  natural   {}", summary(&r.average_jerk.natural));
    let _ = writeln!(s, "  generated {}", summary(&r.average_jerk.generated));
    let _ = writeln!(
        s,
        "\nAverage acceleration (cm/s²): {}",
        def("average_acceleration")
    );
    let _ = writeln!(
        s,
        "  natural   {}",
        summary(&r.average_acceleration.natural)
    );
    let _ = writeln!(
        s,
        "  generated {}",
        summary(&r.average_acceleration.generated)
    );
    let _ = writeln!(s, "\nFGD raw positions (cm²): {}", def("fgd_raw"));
    match &r.fgd_raw {
        Some(f) => {
            let _ = writeln!(
                s,
                "  {} ({} natural, {} generated frames)",
                num(Some(f.distance)),
                f.natural_samples,
                f.generated_samples
            );
        }
        None => s.push_str("  not computed (see notes)\n"),
    }
    let _ = writeln!(s, "\nFGD feature space: {}", def("fgd_feature"));
    let f = &r.fgd_feature;
    match f.distance {
        Some(d) => {
            let _ = writeln!(
                s,
                "  {} ({} natural, {} generated windows)",
                num(Some(d)),
                f.natural_windows,
                f.generated_windows
            );
        }
        None => {
            let _ = writeln!(
                s,
                "  skipped: {}",
                f.reason.as_deref().unwrap_or("no reason given")
            );
        }
    }
    let _ = writeln!(s, "\nDiversity L1div (cm): {}", def("diversity"));
    let _ = writeln!(s, "  natural   {}", num(r.diversity.natural.pooled));
    let _ = writeln!(s, "  generated {}", num(r.diversity.generated.pooled));
    let _ = writeln!(
        s,
        "\nSmoothness at step joins (ratio): {}",
        def("smoothness")
    );
    let _ = writeln!(s, "  natural   {}", smooth(&r.smoothness.natural));
    let _ = writeln!(s, "  generated {}", smooth(&r.smoothness.generated));
    liveliness(&mut s, r);
    if !r.notes.is_empty() {
        s.push_str("\nnotes:\n");
        for n in &r.notes {
            let _ = writeln!(s, "  {n}");
        }
    }
    s
}
