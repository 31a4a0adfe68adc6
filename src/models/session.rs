//! [`Model`]: a validated card and its ONNX Runtime session.
//!
//! `ort` sessions need `&mut self` to run (some ONNX Runtime internals are not thread safe), so
//! each session sits behind a [`Mutex`]: a `Model` is `Send + Sync` and can be shared through an
//! `Arc`. A model may hold several identical sessions ([`SessionConfig::replicas`]): concurrent
//! callers take a free one, and wait only when all are busy. Replicas give the same results
//! bit for bit (one graph, one intra-op thread each).

use super::card::{DType, Dim, ModelCard, TensorSpec};
use super::contract::{check_graph, Declared};
use super::runtime::{build_session, SessionConfig};
use super::tensor::{Data, Tensor};
use crate::{Error, Result};
use ort::value::{TensorElementType, ValueType};
use std::borrow::Cow;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};

pub struct Model {
    card: ModelCard,
    /// The card's label for error messages, made once rather than on every run.
    what: String,
    sessions: Vec<Mutex<ort::session::Session>>,
    /// Where the next caller starts looking for a free session.
    next: AtomicUsize,
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("card", &self.card.path)
            .field("role", &self.card.role())
            .finish_non_exhaustive()
    }
}

/// The named outputs of one run, in the card's order.
#[derive(Debug, Clone)]
pub struct Outputs(pub Vec<(String, Tensor)>);

impl Outputs {
    /// Take the output `name` out (an internal error if the card has no such output).
    pub fn take(&mut self, name: &str) -> Result<Tensor> {
        let i = self
            .0
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| Error::Internal(format!("no output `{name}` in this run")))?;
        Ok(self.0.swap_remove(i).1)
    }
}

impl Model {
    /// Load and validate the card at `card_path`, build the session and check that the graph
    /// declares the card's inputs and outputs.
    pub fn load(card_path: impl AsRef<Path>, config: &SessionConfig) -> Result<Model> {
        Model::from_card(ModelCard::load(card_path)?, config)
    }

    pub fn from_card(card: ModelCard, config: &SessionConfig) -> Result<Model> {
        let what = card.label();
        let session = build_session(&what, &card.onnx, config)?;
        check_graph(
            &what,
            "input",
            &card.card.inputs,
            &declared(session.inputs()),
        )?;
        check_graph(
            &what,
            "output",
            &card.card.outputs,
            &declared(session.outputs()),
        )?;
        let mut sessions = vec![Mutex::new(session)];
        for _ in 1..config.replicas.max(1) {
            sessions.push(Mutex::new(build_session(&what, &card.onnx, config)?));
        }
        Ok(Model {
            card,
            what,
            sessions,
            next: AtomicUsize::new(0),
        })
    }

    /// A free session, or (all busy) the next one in turn once it is free.
    fn session(&self) -> Result<MutexGuard<'_, ort::session::Session>> {
        let n = self.sessions.len();
        let start = self.next.fetch_add(1, Ordering::Relaxed) % n;
        for i in 0..n {
            match self.sessions[(start + i) % n].try_lock() {
                Ok(guard) => return Ok(guard),
                Err(TryLockError::WouldBlock) => continue,
                Err(TryLockError::Poisoned(_)) => break,
            }
        }
        self.sessions[start]
            .lock()
            .map_err(|_| Error::Internal(format!("{}: session lock poisoned", self.what)))
    }

    pub fn card(&self) -> &ModelCard {
        &self.card
    }

    /// Run the model. Every card input must be given once, with the card's dtype, rank and fixed
    /// axes; the outputs are the card's, checked the same way.
    pub fn run(&self, inputs: Vec<(&str, Tensor)>) -> Result<Outputs> {
        let what = self.what.as_str();
        let card = &self.card.card;
        for spec in &card.inputs {
            let n = inputs.iter().filter(|(name, _)| *name == spec.name).count();
            if n != 1 {
                return Err(Error::invalid(format!(
                    "{what}: input `{}` given {n} times",
                    spec.name
                )));
            }
        }
        let mut feeds: Vec<(Cow<'_, str>, ort::session::SessionInputValue<'_>)> = Vec::new();
        for (name, tensor) in inputs {
            let spec = card.input(name).ok_or_else(|| {
                Error::invalid(format!("{what}: the model has no input `{name}`"))
            })?;
            check_shape(what, "input", spec, tensor.dtype(), &tensor.shape)
                .map_err(|e| Error::invalid(e.to_string()))?;
            let ort_err = |e: ort::Error| Error::Internal(format!("{what}: input `{name}`: {e}"));
            let value: ort::session::SessionInputValue<'_> = match tensor.data {
                Data::F32(v) => ort::value::Tensor::from_array((tensor.shape, v))
                    .map_err(ort_err)?
                    .into(),
                Data::I64(v) => ort::value::Tensor::from_array((tensor.shape, v))
                    .map_err(ort_err)?
                    .into(),
            };
            feeds.push((Cow::Owned(name.to_string()), value));
        }

        let mut session = self.session()?;
        let outputs = session
            .run(feeds)
            .map_err(|e| Error::Internal(format!("{what}: ONNX Runtime run failed: {e}")))?;
        let mut result = Vec::with_capacity(card.outputs.len());
        for spec in &card.outputs {
            let value = outputs.get(&spec.name).ok_or_else(|| {
                Error::mismatch(what, format!("the run gave no output `{}`", spec.name))
            })?;
            let bad = |e: ort::Error| Error::mismatch(what, format!("output `{}`: {e}", spec.name));
            let tensor = match spec.dtype {
                DType::Float32 => {
                    let (shape, data) = value.try_extract_tensor::<f32>().map_err(bad)?;
                    Tensor {
                        shape: dims(shape),
                        data: Data::F32(data.to_vec()),
                    }
                }
                DType::Int64 => {
                    let (shape, data) = value.try_extract_tensor::<i64>().map_err(bad)?;
                    Tensor {
                        shape: dims(shape),
                        data: Data::I64(data.to_vec()),
                    }
                }
            };
            check_shape(what, "output", spec, tensor.dtype(), &tensor.shape)?;
            result.push((spec.name.clone(), tensor));
        }
        Ok(Outputs(result))
    }
}

fn dims(shape: &[i64]) -> Vec<usize> {
    shape.iter().map(|&d| d.max(0) as usize).collect()
}

/// A concrete tensor fits its spec: dtype, rank and the fixed axes.
pub(crate) fn check_shape(
    what: &str,
    kind: &str,
    spec: &TensorSpec,
    dtype: DType,
    shape: &[usize],
) -> Result<()> {
    if dtype != spec.dtype {
        return Err(Error::mismatch(
            what,
            format!(
                "{kind} `{}` is {dtype}, card says {}",
                spec.name, spec.dtype
            ),
        ));
    }
    let fits = shape.len() == spec.shape.len()
        && spec.shape.iter().zip(shape).all(|(d, &n)| match d {
            Dim::Fixed(f) => *f == n as u64,
            Dim::Dynamic(_) => true,
        });
    if !fits {
        let card: Vec<String> = spec.shape.iter().map(Dim::to_string).collect();
        return Err(Error::mismatch(
            what,
            format!(
                "{kind} `{}` has shape {shape:?}, card says [{}]",
                spec.name,
                card.join(", ")
            ),
        ));
    }
    Ok(())
}

fn declared(outlets: &[ort::value::Outlet]) -> Vec<Declared> {
    outlets
        .iter()
        .map(|o| {
            let (dtype, dtype_name, dims) = match o.dtype() {
                ValueType::Tensor { ty, shape, .. } => {
                    let dtype = match ty {
                        TensorElementType::Float32 => Some(DType::Float32),
                        TensorElementType::Int64 => Some(DType::Int64),
                        _ => None,
                    };
                    let name = match dtype {
                        Some(d) => d.to_string(),
                        None => format!("{ty:?}").to_lowercase(),
                    };
                    (dtype, name, shape.to_vec())
                }
                other => (None, other.to_string(), Vec::new()),
            };
            Declared {
                name: o.name().to_string(),
                dtype,
                dtype_name,
                dims,
            }
        })
        .collect()
}
