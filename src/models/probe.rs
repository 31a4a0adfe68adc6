//! Re-running a card's probe: the stored input through the model, the output compared with the
//! one stored at export (integers exactly, floats within `atol + rtol·|expected|`).

use super::card::{DType, ProbeArray};
use super::session::Model;
use super::tensor::{Data, Tensor};
use crate::{Error, Result};

/// How one output compared.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputCheck {
    pub name: String,
    pub ok: bool,
    /// Largest `|got − expected|` (0 for integers that all match).
    pub max_abs_error: f64,
    /// Why it failed, when it did.
    pub problem: Option<String>,
}

/// The probe's outcome, one entry per stored output.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeReport {
    pub outputs: Vec<OutputCheck>,
}

impl ProbeReport {
    pub fn ok(&self) -> bool {
        self.outputs.iter().all(|o| o.ok)
    }

    pub fn max_abs_error(&self) -> f64 {
        self.outputs
            .iter()
            .map(|o| o.max_abs_error)
            .fold(0.0, f64::max)
    }
}

/// A stored probe array as a tensor; `what` and `name` label errors.
pub fn to_tensor(what: &str, name: &str, a: &ProbeArray) -> Result<Tensor> {
    let bad = |i: usize| {
        Error::mismatch(
            what,
            format!("probe `{name}` value {i} is not a {}", a.dtype),
        )
    };
    let t = match a.dtype {
        DType::Float32 => Tensor::f32(
            a.shape.clone(),
            a.data
                .iter()
                .enumerate()
                .map(|(i, n)| n.as_f64().map(|v| v as f32).ok_or_else(|| bad(i)))
                .collect::<Result<_>>()?,
        ),
        DType::Int64 => Tensor::i64(
            a.shape.clone(),
            a.data
                .iter()
                .enumerate()
                .map(|(i, n)| n.as_i64().ok_or_else(|| bad(i)))
                .collect::<Result<_>>()?,
        ),
    };
    t.map_err(|e| Error::mismatch(what, format!("probe `{name}`: {e}")))
}

/// Run the probe stored in the model's card. An `Err` means the probe could not be run (its
/// inputs do not fit the card); a probe that runs but differs is a report with `ok() == false`.
pub fn run_probe(model: &Model) -> Result<ProbeReport> {
    let card = &model.card().card;
    let what = model.card().label();
    let mut inputs = Vec::new();
    for spec in &card.inputs {
        let a =
            card.probe.inputs.get(&spec.name).ok_or_else(|| {
                Error::mismatch(&what, format!("probe has no input `{}`", spec.name))
            })?;
        inputs.push((spec.name.as_str(), to_tensor(&what, &spec.name, a)?));
    }
    if let Some(extra) = card.probe.inputs.keys().find(|k| card.input(k).is_none()) {
        return Err(Error::mismatch(
            &what,
            format!("probe input `{extra}` is not an input of the card"),
        ));
    }
    let mut got = model.run(inputs)?;
    let (atol, rtol) = (card.probe.atol, card.probe.rtol);
    let mut outputs = Vec::new();
    for (name, a) in &card.probe.outputs {
        let want = to_tensor(&what, name, a)?;
        if card.output(name).is_none() {
            return Err(Error::mismatch(
                &what,
                format!("probe output `{name}` is not an output of the card"),
            ));
        }
        outputs.push(compare(name, &got.take(name)?, &want, atol, rtol));
    }
    Ok(ProbeReport { outputs })
}

/// Compare by the card rule; pure, for tests and the check.
pub fn compare(name: &str, got: &Tensor, want: &Tensor, atol: f64, rtol: f64) -> OutputCheck {
    let fail = |max_abs_error: f64, problem: String| OutputCheck {
        name: name.to_string(),
        ok: false,
        max_abs_error,
        problem: Some(problem),
    };
    if got.shape != want.shape {
        return fail(
            f64::INFINITY,
            format!("shape {:?}, the probe has {:?}", got.shape, want.shape),
        );
    }
    match (&got.data, &want.data) {
        (Data::I64(g), Data::I64(w)) => {
            let bad: Vec<usize> = (0..g.len()).filter(|&i| g[i] != w[i]).collect();
            match bad.first() {
                None => OutputCheck {
                    name: name.to_string(),
                    ok: true,
                    max_abs_error: 0.0,
                    problem: None,
                },
                Some(&i) => {
                    let max = bad
                        .iter()
                        .map(|&j| (g[j] as f64 - w[j] as f64).abs())
                        .fold(0.0, f64::max);
                    fail(
                        max,
                        format!(
                            "{} of {} integers differ (first at {i}: {} vs {})",
                            bad.len(),
                            g.len(),
                            g[i],
                            w[i]
                        ),
                    )
                }
            }
        }
        (Data::F32(g), Data::F32(w)) => {
            let mut max_abs = 0f64;
            let mut worst: Option<(usize, f64)> = None;
            for (i, (&g, &w)) in g.iter().zip(w).enumerate() {
                let (g, w) = (f64::from(g), f64::from(w));
                let err = (g - w).abs();
                let excess = if err.is_finite() {
                    err - (atol + rtol * w.abs())
                } else {
                    f64::INFINITY
                };
                max_abs = max_abs.max(err);
                if excess > 0.0 && worst.is_none_or(|(_, e)| excess > e) {
                    worst = Some((i, excess));
                }
            }
            match worst {
                None => OutputCheck {
                    name: name.to_string(),
                    ok: true,
                    max_abs_error: max_abs,
                    problem: None,
                },
                Some((i, excess)) => fail(
                    max_abs,
                    format!(
                        "max excess {excess:.3e} at {i} ({} vs {}, atol {atol}, rtol {rtol})",
                        g[i], w[i]
                    ),
                ),
            }
        }
        _ => fail(
            f64::INFINITY,
            format!("dtype {}, the probe has {}", got.dtype(), want.dtype()),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_pass_within_tolerance_and_fail_beyond() {
        let want = Tensor::f32(vec![3], vec![1.0, -2.0, 100.0]).unwrap();
        let close = Tensor::f32(vec![3], vec![1.00005, -2.0, 100.05]).unwrap();
        let c = compare("y", &close, &want, 1e-4, 1e-3);
        assert!(c.ok, "{c:?}");
        assert!((c.max_abs_error - 0.05).abs() < 1e-4);
        let far = Tensor::f32(vec![3], vec![1.0, -2.01, 100.0]).unwrap();
        let c = compare("y", &far, &want, 1e-4, 1e-3);
        assert!(!c.ok);
        assert!(c.problem.unwrap().contains("at 1"));
        let nan = Tensor::f32(vec![3], vec![f32::NAN, -2.0, 100.0]).unwrap();
        assert!(!compare("y", &nan, &want, 1e-4, 1e-3).ok);
    }

    #[test]
    fn integers_must_match_exactly() {
        let want = Tensor::i64(vec![1, 3], vec![1, 2, 3]).unwrap();
        assert!(compare("t", &want, &want, 0.0, 0.0).ok);
        let off = Tensor::i64(vec![1, 3], vec![1, 2, 4]).unwrap();
        let c = compare("t", &off, &want, 1.0, 1.0);
        assert!(!c.ok);
        assert!(c.problem.unwrap().contains("1 of 3 integers differ"));
        let shape = Tensor::i64(vec![3, 1], vec![1, 2, 3]).unwrap();
        assert!(!compare("t", &shape, &want, 0.0, 0.0).ok);
    }
}
