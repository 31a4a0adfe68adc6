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
    if !r.notes.is_empty() {
        s.push_str("\nnotes:\n");
        for n in &r.notes {
            let _ = writeln!(s, "  {n}");
        }
    }
    s
}
