//! The policy's networks (`mvae::controller::policy::ActorCritic`: ReLU MLPs) on flat `f32`
//! buffers with the backward pass written out, as `backprop` does for the MVAE: every product one
//! `gemm` call, only parameter gradients (observations are data). Tests compare with candle.

use crate::backprop::ParamEntry;
use anyhow::{bail, Context, Result};
use mvae::matmul::{column_sums, matmul};

#[derive(Clone, Copy, Debug)]
struct Layer {
    w: usize,
    b: usize,
    inp: usize,
    out: usize,
}

/// One MLP's layers in the flat buffer: ReLU after every layer but the last.
#[derive(Clone, Debug)]
pub struct Mlp {
    layers: Vec<Layer>,
}

/// Activations of one batch: each layer's output (after its ReLU), kept for the backward pass.
#[derive(Default)]
pub struct Activations {
    pub layers: Vec<Vec<f32>>,
    dy: Vec<f32>,
    dx: Vec<f32>,
}

impl Activations {
    /// The last layer's output, `[rows, out]`.
    pub fn output(&self) -> &[f32] {
        self.layers.last().map_or(&[], |v| v.as_slice())
    }
}

impl Mlp {
    /// Locate `{prefix}.{i}.weight` `[in, out]` and `.bias` for each `(in, out)` of `sizes`.
    pub fn new(entries: &[ParamEntry], prefix: &str, sizes: &[(usize, usize)]) -> Result<Self> {
        let find = |name: String, shape: &[usize]| -> Result<usize> {
            let p = entries.iter().find(|p| p.name == name).with_context(|| format!("no parameter {name}"))?;
            if p.shape != shape {
                bail!("parameter {name} has shape {:?}, expected {shape:?}", p.shape);
            }
            Ok(p.offset)
        };
        let layers = sizes
            .iter()
            .enumerate()
            .map(|(i, &(inp, out))| {
                Ok(Layer {
                    w: find(format!("{prefix}.{i}.weight"), &[inp, out])?,
                    b: find(format!("{prefix}.{i}.bias"), &[out])?,
                    inp,
                    out,
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self { layers })
    }

    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out)
    }

    /// Each layer's `(weight offset, in, out, bias offset)`, for initialisation.
    pub fn layer_offsets(&self) -> Vec<(usize, usize, usize, usize)> {
        self.layers.iter().map(|l| (l.w, l.inp, l.out, l.b)).collect()
    }

    /// Forward `rows` inputs `x` (`[rows, in]`), keeping every layer's output in `a`.
    pub fn forward(&self, p: &[f32], x: &[f32], rows: usize, a: &mut Activations) {
        a.layers.resize_with(self.layers.len(), Vec::new);
        for (i, l) in self.layers.iter().enumerate() {
            let (before, rest) = a.layers.split_at_mut(i);
            let input = if i == 0 { x } else { &before[i - 1] };
            let y = &mut rest[0];
            y.resize(rows * l.out, 0.0);
            matmul(rows, l.out, l.inp, y, l.out, false, input, l.inp, false, &p[l.w..l.w + l.inp * l.out], l.out, false);
            let b = &p[l.b..l.b + l.out];
            let relu = i + 1 < self.layers.len();
            for row in y.chunks_exact_mut(l.out) {
                row.iter_mut().zip(b).for_each(|(y, b)| *y = if relu { (*y + b).max(0.0) } else { *y + b });
            }
        }
    }

    /// Parameter gradients into `grad` (overwritten) from the gradient `dout` (`[rows, out]`) of
    /// the loss with respect to the last layer's output, after [`Mlp::forward`] on the same `x`.
    pub fn backward(&self, p: &[f32], grad: &mut [f32], x: &[f32], rows: usize, a: &mut Activations, dout: &[f32]) {
        a.dy.clear();
        a.dy.extend_from_slice(dout);
        for i in (0..self.layers.len()).rev() {
            let l = self.layers[i];
            let input = if i == 0 { x } else { &a.layers[i - 1] };
            matmul(l.inp, l.out, rows, &mut grad[l.w..l.w + l.inp * l.out], l.out, false, input, l.inp, true, &a.dy, l.out, false);
            column_sums(&mut grad[l.b..l.b + l.out], &a.dy, l.out);
            if i == 0 {
                break;
            }
            a.dx.resize(rows * l.inp, 0.0);
            matmul(rows, l.inp, l.out, &mut a.dx, l.inp, false, &a.dy, l.out, false, &p[l.w..l.w + l.inp * l.out], l.out, true);
            // Through the previous layer's ReLU: its output is 0 where it was cut.
            a.dx.iter_mut().zip(&a.layers[i - 1]).for_each(|(d, y)| {
                if *y <= 0.0 {
                    *d = 0.0
                }
            });
            std::mem::swap(&mut a.dy, &mut a.dx);
        }
    }
}
