//! An MLP with its first layer split off, for the permutation walks: adding a feature to a coalition
//! changes the first layer's pre-activation by one column of its weight matrix, so a walk updates the
//! pre-activation in `hidden` multiply-adds per feature instead of recomputing `hidden * inputs`, and only
//! the later layers run in the batched forward pass (for the pursuit actor, 54 inputs and three hidden
//! layers of 64, that is 29% of the arithmetic saved).

use crate::error::Result;
use crate::policy::{Activation, Mlp};
use candle_core::Tensor;
use std::collections::HashMap;

/// `f(x) = rest(act(W x + c))`.
pub(super) struct SplitMlp {
    /// `W` by columns: `columns[j * hidden..(j + 1) * hidden]` is `W[:, j]`.
    columns: Vec<f32>,
    bias: Vec<f32>,
    hidden: usize,
    act: Activation,
    rest: Mlp,
}

impl SplitMlp {
    /// The split of `mlp`, or `None` for a single-layer network (nothing to split).
    pub(super) fn new(mlp: &Mlp) -> Result<Option<Self>> {
        if mlp.layers.len() < 2 {
            return Ok(None);
        }
        let (w, b) = &mlp.layers[0];
        let (hidden, inputs) = w.as_tensor().dims2()?;
        let wv: Vec<f32> = w.as_tensor().flatten_all()?.to_vec1()?;
        let mut columns = vec![0.0; hidden * inputs];
        for o in 0..hidden {
            for j in 0..inputs {
                columns[j * hidden + o] = wv[o * inputs + j];
            }
        }
        let bias: Vec<f32> = b.as_tensor().to_vec1()?;
        let mut tensors: HashMap<String, Tensor> = HashMap::new();
        for (k, (w, b)) in mlp.layers[1..].iter().enumerate() {
            tensors.insert(format!("{}.weight", 2 * k), w.as_tensor().clone());
            tensors.insert(format!("{}.bias", 2 * k), b.as_tensor().clone());
        }
        let spec = crate::policy::MlpSpec {
            input: hidden,
            hidden: mlp.spec.hidden[1..].to_vec(),
            output: mlp.spec.output,
            hidden_activation: mlp.spec.hidden_activation,
            output_activation: mlp.spec.output_activation,
        };
        let rest = Mlp::from_tensors(&tensors, spec, std::path::Path::new("(split MLP)"))?;
        Ok(Some(SplitMlp {
            columns,
            bias,
            hidden,
            act: mlp.spec.hidden_activation,
            rest,
        }))
    }

    /// Width of the first layer.
    pub(super) fn hidden(&self) -> usize {
        self.hidden
    }

    /// Column `j` of the first layer's weights.
    pub(super) fn column(&self, j: usize) -> &[f32] {
        &self.columns[j * self.hidden..(j + 1) * self.hidden]
    }

    /// The pre-activation `W x + c` of one input row, into `out` (`hidden` values).
    pub(super) fn pre_activation(&self, x: &[f32], out: &mut [f32]) {
        out.copy_from_slice(&self.bias);
        for (j, &v) in x.iter().enumerate() {
            if v != 0.0 {
                for (o, &w) in out.iter_mut().zip(self.column(j)) {
                    *o += w * v;
                }
            }
        }
    }

    /// The outputs of `rows` pre-activations (`rows * hidden` values, overwritten by the activation).
    pub(super) fn forward_pre(&self, pre: &mut [f32], rows: usize) -> Result<Vec<f32>> {
        match self.act {
            Activation::Relu => pre.iter_mut().for_each(|v| *v = v.max(0.0)),
            Activation::LeakyRelu => pre
                .iter_mut()
                .for_each(|v| *v = if *v > 0.0 { *v } else { 0.01 * *v }),
            Activation::Tanh => pre.iter_mut().for_each(|v| *v = v.tanh()),
            Activation::None => {}
        }
        self.rest.forward_rows(pre, rows)
    }
}
