//! The inputs and outputs each role must have (docs/FORMATS.md, "Roles and their params"), and
//! the comparison of a card's specs with what an ONNX graph declares.

use super::card::{Card, DType, Dim, TensorSpec};
use super::params::Params;
use crate::{Error, Result};

/// One tensor a role needs: `dims[i]` is `Some(n)` where the contract fixes axis `i` to `n`.
struct Need {
    name: &'static str,
    dtype: DType,
    dims: Vec<Option<u64>>,
    /// Inputs only: may the card leave it out?
    optional: bool,
}

fn need(name: &'static str, dtype: DType, dims: &[Option<u64>]) -> Need {
    Need {
        name,
        dtype,
        dims: dims.to_vec(),
        optional: false,
    }
}

/// The role's inputs and outputs given its params.
fn needs(params: &Params) -> (Vec<Need>, Vec<Need>) {
    use DType::{Float32 as F, Int64 as I};
    let one = Some(1);
    let any = None;
    match params {
        Params::Audio(p) => (
            vec![need("waveform", F, &[one, any])],
            vec![need("tokens", I, &[one, any, Some(p.groups.len() as u64)])],
        ),
        Params::Text(p) => {
            let ids = |n| need(n, I, &[any, any]);
            let mut types = ids("token_type_ids");
            types.optional = true;
            (
                vec![ids("input_ids"), ids("attention_mask"), types],
                vec![need("sentence_embedding", F, &[any, Some(p.dim as u64)])],
            )
        }
        Params::VqvaeEncoder(p) => (
            vec![need("motion", F, &[one, any, Some(p.frame_dim as u64)])],
            vec![need("codes", I, &[one, any])],
        ),
        Params::VqvaeDecoder(p) => (
            vec![need("codes", I, &[one, any])],
            vec![need("motion", F, &[one, any, Some(p.frame_dim as u64)])],
        ),
        Params::Phase(p) => {
            let c = Some(p.channels as u64);
            (
                vec![need(
                    "velocity",
                    F,
                    &[any, Some(p.window as u64), Some(p.input_dim as u64)],
                )],
                vec![
                    need("manifold", F, &[any, Some(2 * p.channels as u64)]),
                    need("amplitude", F, &[any, c]),
                    need("frequency", F, &[any, c]),
                    need("offset", F, &[any, c]),
                    need("shift", F, &[any, c]),
                ],
            )
        }
        Params::MotionEncoder(p) => (
            vec![need(
                "positions",
                F,
                &[any, Some(p.window as u64), Some(p.joints.len() as u64 * 3)],
            )],
            vec![need("latent", F, &[any, Some(p.latent_dim as u64)])],
        ),
    }
}

/// The card's `inputs`/`outputs` give what the role needs: every needed input (and no other, as
/// nothing could feed it), every needed output (others are allowed and ignored), with the
/// contract's dtype, rank and fixed axes. A card may leave a fixed axis dynamic.
pub fn check_card(what: &str, card: &Card, params: &Params) -> Result<()> {
    let (ins, outs) = needs(params);
    let role = card.role;
    for (kind, specs, needed) in [
        ("input", &card.inputs, &ins),
        ("output", &card.outputs, &outs),
    ] {
        for n in needed.iter() {
            let Some(spec) = specs.iter().find(|s| s.name == n.name) else {
                if n.optional {
                    continue;
                }
                return Err(Error::mismatch(
                    what,
                    format!(
                        "the {role} role needs {kind} `{}`; the card's {kind}s are {:?}",
                        n.name,
                        names(specs)
                    ),
                ));
            };
            check_need(what, kind, spec, n)?;
        }
    }
    if let Some(extra) = card
        .inputs
        .iter()
        .find(|s| !ins.iter().any(|n| n.name == s.name))
    {
        return Err(Error::mismatch(
            what,
            format!(
                "input `{}` is not one the {role} role takes ({:?})",
                extra.name,
                ins.iter().map(|n| n.name).collect::<Vec<_>>()
            ),
        ));
    }
    Ok(())
}

fn check_need(what: &str, kind: &str, spec: &TensorSpec, n: &Need) -> Result<()> {
    if spec.dtype != n.dtype {
        return Err(Error::mismatch(
            what,
            format!(
                "{kind} `{}` is {} in the card, the role needs {}",
                spec.name, spec.dtype, n.dtype
            ),
        ));
    }
    if spec.shape.len() != n.dims.len() {
        return Err(Error::mismatch(
            what,
            format!(
                "{kind} `{}` has rank {} in the card, the role needs {}",
                spec.name,
                spec.shape.len(),
                n.dims.len()
            ),
        ));
    }
    for (axis, (dim, want)) in spec.shape.iter().zip(&n.dims).enumerate() {
        if let (Some(have), Some(want)) = (dim.fixed(), want) {
            if have != *want {
                return Err(Error::mismatch(
                    what,
                    format!(
                        "{kind} `{}` axis {axis} is {have} in the card, the role needs {want}",
                        spec.name
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn names(specs: &[TensorSpec]) -> Vec<&str> {
    specs.iter().map(|s| s.name.as_str()).collect()
}

/// What an ONNX graph declares for one input or output: `None` for a dtype other than float32
/// and int64, and `-1` (or any negative) for a dynamic axis.
pub struct Declared {
    pub name: String,
    pub dtype: Option<DType>,
    pub dtype_name: String,
    pub dims: Vec<i64>,
}

/// The graph's declared inputs or outputs equal the card's: the same names (outputs: the card's
/// may be a subset), dtypes and ranks; an axis fixed in both has the same size, and one the card
/// calls dynamic is dynamic in the graph (the same rule as `cards.py`).
pub fn check_graph(what: &str, kind: &str, card: &[TensorSpec], graph: &[Declared]) -> Result<()> {
    for spec in card {
        let Some(g) = graph.iter().find(|g| g.name == spec.name) else {
            return Err(Error::mismatch(
                what,
                format!(
                    "{kind} `{}` is in the card but not in the model (the model's {kind}s are {:?})",
                    spec.name,
                    graph.iter().map(|g| g.name.as_str()).collect::<Vec<_>>()
                ),
            ));
        };
        if g.dtype != Some(spec.dtype) {
            return Err(Error::mismatch(
                what,
                format!(
                    "{kind} `{}` is {} in the model, card says {}",
                    spec.name, g.dtype_name, spec.dtype
                ),
            ));
        }
        if g.dims.len() != spec.shape.len() {
            return Err(Error::mismatch(
                what,
                format!(
                    "{kind} `{}` has rank {} in the model, card says {}",
                    spec.name,
                    g.dims.len(),
                    spec.shape.len()
                ),
            ));
        }
        for (axis, (dim, &have)) in spec.shape.iter().zip(&g.dims).enumerate() {
            let differs = match dim {
                Dim::Fixed(n) => have >= 0 && have as u64 != *n,
                Dim::Dynamic(_) => have >= 0,
            };
            if differs {
                let model = if have < 0 {
                    "dynamic".to_string()
                } else {
                    have.to_string()
                };
                return Err(Error::mismatch(
                    what,
                    format!(
                        "{kind} `{}` axis {axis} is {model} in the model, card says {dim}",
                        spec.name
                    ),
                ));
            }
        }
    }
    if kind == "input" {
        if let Some(extra) = graph
            .iter()
            .find(|g| !card.iter().any(|s| s.name == g.name))
        {
            return Err(Error::mismatch(
                what,
                format!(
                    "the model has input `{}`, which the card does not list",
                    extra.name
                ),
            ));
        }
    }
    Ok(())
}
