//! Policies: multilayer perceptrons on candle (the paper's actors and critics).
//!
//! Tensor names follow PyTorch `nn.Sequential`: the Linear layers sit at the even indices (`0.weight`,
//! `0.bias`, `2.weight`, …) with the activations between them, so a policy trained in PyTorch and saved as
//! safetensors loads unchanged. Weights are `[out, in]` as in PyTorch. Initialisation is PyTorch's default
//! (`U(-1/sqrt(fan_in), 1/sqrt(fan_in))` for weights and biases), drawn from a seeded stream so that a
//! training run is reproducible bit for bit.

pub mod model;

use crate::error::{Error, Result};
use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// An activation function.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// max(0, x).
    Relu,
    /// x for x > 0, 0.01 x otherwise (PyTorch's default slope).
    LeakyRelu,
    /// tanh(x).
    Tanh,
    /// The identity.
    None,
}

impl std::str::FromStr for Activation {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "relu" => Ok(Activation::Relu),
            "leaky_relu" => Ok(Activation::LeakyRelu),
            "tanh" => Ok(Activation::Tanh),
            "none" => Ok(Activation::None),
            o => Err(Error::input(
                "activation",
                "command line",
                "activation",
                format!("unknown activation {o:?} (relu, leaky_relu, tanh, none)"),
            )),
        }
    }
}

impl Activation {
    fn apply(self, x: &Tensor) -> candle_core::Result<Tensor> {
        match self {
            Activation::Relu => x.relu(),
            Activation::LeakyRelu => {
                let neg = (x.minimum(0.0)? * 0.01)?;
                x.relu()? + neg
            }
            Activation::Tanh => x.tanh(),
            Activation::None => Ok(x.clone()),
        }
    }
}

/// The shape of an MLP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpSpec {
    /// Inputs.
    pub input: usize,
    /// Hidden layer widths.
    pub hidden: Vec<usize>,
    /// Outputs.
    pub output: usize,
    /// Activation after every hidden layer.
    pub hidden_activation: Activation,
    /// Activation on the output.
    pub output_activation: Activation,
}

impl MlpSpec {
    /// Layer sizes from input to output.
    pub fn sizes(&self) -> Vec<usize> {
        let mut v = vec![self.input];
        v.extend(&self.hidden);
        v.push(self.output);
        v
    }
    /// Number of parameters.
    pub fn parameters(&self) -> usize {
        self.sizes().windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
}

/// A multilayer perceptron whose parameters are candle [`Var`]s (trainable).
#[derive(Debug, Clone)]
pub struct Mlp {
    /// Its shape.
    pub spec: MlpSpec,
    /// `(weight [out, in], bias [out])` per Linear layer.
    pub layers: Vec<(Var, Var)>,
}

fn ce(e: candle_core::Error) -> Error {
    Error::Invalid(format!("tensor error: {e}"))
}

impl Mlp {
    /// A freshly initialised MLP (PyTorch's default initialisation from `rng`).
    pub fn new(spec: MlpSpec, rng: &mut impl Rng) -> Result<Self> {
        let mut layers = Vec::new();
        for w in spec.sizes().windows(2) {
            let (i, o) = (w[0], w[1]);
            let bound = 1.0 / (i as f64).sqrt();
            let wv: Vec<f32> = (0..i * o)
                .map(|_| rng.random_range(-bound..bound) as f32)
                .collect();
            let bv: Vec<f32> = (0..o)
                .map(|_| rng.random_range(-bound..bound) as f32)
                .collect();
            let wt = Tensor::from_vec(wv, (o, i), &Device::Cpu).map_err(ce)?;
            let bt = Tensor::from_vec(bv, o, &Device::Cpu).map_err(ce)?;
            layers.push((
                Var::from_tensor(&wt).map_err(ce)?,
                Var::from_tensor(&bt).map_err(ce)?,
            ));
        }
        Ok(Mlp { spec, layers })
    }

    /// Forward pass on a batch `[n, input]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_t(x).map_err(ce)
    }

    /// Forward pass, candle's error type (for use inside training code).
    pub fn forward_t(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let last = self.layers.len() - 1;
        let mut h = x.clone();
        for (k, (w, b)) in self.layers.iter().enumerate() {
            h = h
                .matmul(&w.as_tensor().t()?)?
                .broadcast_add(b.as_tensor())?;
            h = if k == last {
                self.spec.output_activation.apply(&h)?
            } else {
                self.spec.hidden_activation.apply(&h)?
            };
        }
        Ok(h)
    }

    /// Forward pass on rows of plain floats (`rows * input` values); `rows * output` values back.
    pub fn forward_rows(&self, x: &[f32], rows: usize) -> Result<Vec<f32>> {
        if x.len() != rows * self.spec.input {
            return Err(Error::Invalid(format!(
                "{} values for {rows} rows of {} inputs",
                x.len(),
                self.spec.input
            )));
        }
        if rows == 0 {
            return Ok(Vec::new());
        }
        // large batches go through in blocks: candle's threaded matmul is several times slower per row on
        // tens of thousands of rows than on blocks of about a thousand (measured on the ARM grids)
        const BLOCK: usize = 1024;
        if rows > BLOCK {
            let mut out = Vec::with_capacity(rows * self.spec.output);
            for (k, chunk) in x.chunks(BLOCK * self.spec.input).enumerate() {
                let n = chunk.len() / self.spec.input;
                out.extend(
                    self.forward_rows(chunk, n)
                        .map_err(|e| Error::Invalid(format!("block {k}: {e}")))?,
                );
            }
            return Ok(out);
        }
        let t = Tensor::from_slice(x, (rows, self.spec.input), &Device::Cpu).map_err(ce)?;
        self.forward(&t)?
            .flatten_all()
            .map_err(ce)?
            .to_vec1::<f32>()
            .map_err(ce)
    }

    /// All parameters in a fixed order (weight, bias of layer 0, then layer 1, …).
    pub fn vars(&self) -> Vec<&Var> {
        self.layers.iter().flat_map(|(w, b)| [w, b]).collect()
    }

    /// The parameters by PyTorch `nn.Sequential` name (`0.weight`, `0.bias`, `2.weight`, …).
    pub fn named_tensors(&self) -> Vec<(String, Tensor)> {
        self.layers
            .iter()
            .enumerate()
            .flat_map(|(k, (w, b))| {
                [
                    (format!("{}.weight", 2 * k), w.as_tensor().clone()),
                    (format!("{}.bias", 2 * k), b.as_tensor().clone()),
                ]
            })
            .collect()
    }

    /// Copy every parameter of `other` (same shape) into this one.
    pub fn copy_from(&self, other: &Mlp) -> Result<()> {
        for (a, b) in self.vars().into_iter().zip(other.vars()) {
            a.set(b.as_tensor()).map_err(ce)?;
        }
        Ok(())
    }

    /// A deep copy with its own parameters.
    pub fn deep_clone(&self) -> Result<Mlp> {
        let layers = self
            .layers
            .iter()
            .map(|(w, b)| {
                Ok((
                    Var::from_tensor(&w.as_tensor().copy().map_err(ce)?).map_err(ce)?,
                    Var::from_tensor(&b.as_tensor().copy().map_err(ce)?).map_err(ce)?,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Mlp {
            spec: self.spec.clone(),
            layers,
        })
    }

    /// Save as safetensors (PyTorch names), atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        save_tensors(path, &self.named_tensors())
    }

    /// Load from safetensors written by this crate or by PyTorch (`nn.Sequential` names, `[out, in]`
    /// weights), checking every tensor against `spec`; an error names the file and the tensor.
    pub fn load(path: impl AsRef<Path>, spec: MlpSpec) -> Result<Mlp> {
        let path = path.as_ref();
        let tensors = candle_core::safetensors::load(path, &Device::Cpu)
            .map_err(|e| Error::input(path, "safetensors", "file", e.to_string()))?;
        Self::from_tensors(&tensors, spec, path)
    }

    /// Build from named tensors (see [`Self::load`]); `file` names the source in errors.
    pub fn from_tensors(
        tensors: &HashMap<String, Tensor>,
        spec: MlpSpec,
        file: &Path,
    ) -> Result<Mlp> {
        let sizes = spec.sizes();
        let mut layers = Vec::new();
        for (k, w) in sizes.windows(2).enumerate() {
            let (i, o) = (w[0], w[1]);
            let get = |name: String, shape: &[usize]| -> Result<Var> {
                let t = tensors.get(&name).ok_or_else(|| {
                    Error::input(
                        file,
                        "safetensors",
                        &name,
                        format!("missing (expected shape {shape:?})"),
                    )
                })?;
                if t.dims() != shape {
                    return Err(Error::input(
                        file,
                        "safetensors",
                        &name,
                        format!("shape {:?}, expected {shape:?}", t.dims()),
                    ));
                }
                let t = t.to_dtype(DType::F32).map_err(ce)?;
                let v: Vec<f32> = t.flatten_all().map_err(ce)?.to_vec1().map_err(ce)?;
                if let Some(bad) = v.iter().position(|x| !x.is_finite()) {
                    return Err(Error::input(
                        file,
                        "safetensors",
                        &name,
                        format!("value {bad} is not finite"),
                    ));
                }
                Var::from_tensor(&t).map_err(ce)
            };
            layers.push((
                get(format!("{}.weight", 2 * k), &[o, i])?,
                get(format!("{}.bias", 2 * k), &[o])?,
            ));
        }
        let expected: std::collections::BTreeSet<String> = (0..sizes.len() - 1)
            .flat_map(|k| [format!("{}.weight", 2 * k), format!("{}.bias", 2 * k)])
            .collect();
        if let Some(extra) = tensors.keys().find(|k| !expected.contains(*k)) {
            return Err(Error::input(
                file,
                "safetensors",
                extra,
                format!(
                    "unexpected tensor: the network has {} Linear layers",
                    sizes.len() - 1
                ),
            ));
        }
        Ok(Mlp { spec, layers })
    }

    /// Infer the spec of a PyTorch `nn.Sequential` of Linear layers from its tensors (activations given).
    pub fn spec_from_file(
        path: impl AsRef<Path>,
        hidden_activation: Activation,
        output_activation: Activation,
    ) -> Result<MlpSpec> {
        let path = path.as_ref();
        let tensors = candle_core::safetensors::load(path, &Device::Cpu)
            .map_err(|e| Error::input(path, "safetensors", "file", e.to_string()))?;
        let mut k = 0;
        let mut sizes = Vec::new();
        while let Some(w) = tensors.get(&format!("{}.weight", 2 * k)) {
            let d = w.dims();
            if d.len() != 2 {
                return Err(Error::input(
                    path,
                    "safetensors",
                    format!("{}.weight", 2 * k),
                    format!("expected a matrix, got shape {d:?}"),
                ));
            }
            if sizes.is_empty() {
                sizes.push(d[1]);
            } else if *sizes.last().unwrap_or(&0) != d[1] {
                return Err(Error::input(
                    path,
                    "safetensors",
                    format!("{}.weight", 2 * k),
                    format!(
                        "takes {} inputs but the previous layer gives {}",
                        d[1],
                        sizes.last().unwrap_or(&0)
                    ),
                ));
            }
            sizes.push(d[0]);
            k += 1;
        }
        if sizes.len() < 2 {
            return Err(Error::input(
                path,
                "safetensors",
                "0.weight",
                "missing: not an nn.Sequential of Linear layers",
            ));
        }
        Ok(MlpSpec {
            input: sizes[0],
            hidden: sizes[1..sizes.len() - 1].to_vec(),
            output: sizes[sizes.len() - 1],
            hidden_activation,
            output_activation,
        })
    }
}

/// Save named tensors as safetensors, atomically (temporary file, then rename).
pub fn save_tensors(path: impl AsRef<Path>, tensors: &[(String, Tensor)]) -> Result<()> {
    let path = path.as_ref();
    let map: HashMap<String, Tensor> = tensors.iter().cloned().collect();
    let tmp = path.with_file_name(format!(
        ".{}.{}.tmp",
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        std::process::id()
    ));
    candle_core::safetensors::save(&map, &tmp).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}
