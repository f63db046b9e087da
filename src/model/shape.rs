//! The decoder's shape, defined once: its layers, what each reads, how wide it is and what follows
//! it. Every form of the decoder is built from a [`DecoderShape`]: candle's ([`super::mvae`]), the
//! inference kernels ([`super::fast_decoder`]), the trainer's written-out backward pass and the
//! page's WebGPU passes (`web/gpu.js`, from `Model.decoder_layers()`). A change of the network
//! is a change of [`DecoderShape::of`] and nothing else.

use super::mvae::MvaeConfig;
use serde::Serialize;

/// What a layer's input row is made of; a layer reads its parts concatenated in the order listed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Part {
    /// The latent `z` (Z numbers).
    Latent,
    /// The condition: the previous pose representation (X numbers, [`MvaeConfig::pose_size`]: the
    /// F normalised features, then the motion type's one-hot in a model with types). Data, so no
    /// gradient flows into it.
    Condition,
    /// The output of the layer before in the same stack.
    Previous,
}

/// What follows a layer's matrix product (and, in the experts' stack, the blend).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Activation {
    Elu,
    /// The gate's last layer: the blending coefficients.
    Softmax,
    Linear,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayerShape {
    pub inputs: Vec<Part>,
    pub outputs: usize,
    pub activation: Activation,
}

/// The mixture-of-experts decoder (paper §3, Figure 3): a gate stack whose last layer gives the
/// blending coefficients of the E experts, and an expert stack whose every layer is E layers
/// blended by them. The stacks' weights are named `gate.K` and `experts.K`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DecoderShape {
    pub latent: usize,
    pub condition: usize,
    pub experts: usize,
    pub gate: Vec<LayerShape>,
    pub expert_layers: Vec<LayerShape>,
}

impl DecoderShape {
    /// The paper's decoder for `cfg`: the gate sees `[z, p_{t−1}]`; each expert layer sees `z`
    /// concatenated to its input, which the paper uses against posterior collapse.
    pub fn of(cfg: &MvaeConfig) -> Self {
        use {Activation::*, Part::*};
        let layer = |inputs: &[Part], outputs, activation| LayerShape { inputs: inputs.to_vec(), outputs, activation };
        let (h, g) = (cfg.hidden_size, cfg.gate_hidden_size);
        Self {
            latent: cfg.latent_size,
            condition: cfg.pose_size(),
            experts: cfg.num_experts,
            gate: vec![layer(&[Latent, Condition], g, Elu), layer(&[Previous], g, Elu), layer(&[Previous], cfg.num_experts, Softmax)],
            expert_layers: vec![
                layer(&[Latent, Condition], h, Elu),
                layer(&[Latent, Previous], h, Elu),
                layer(&[Latent, Previous], cfg.pose_size(), Linear),
            ],
        }
    }

    /// The pose representation's width the decoder predicts (X): the last expert layer's outputs.
    pub fn pose_size(&self) -> usize {
        self.expert_layers.last().map_or(0, |l| l.outputs)
    }

    /// Where each part of layer `k` of `stack` sits in its input row: `(part, start, width)`.
    pub fn columns(&self, stack: &[LayerShape], k: usize) -> Vec<(Part, usize, usize)> {
        let mut at = 0;
        stack[k]
            .inputs
            .iter()
            .map(|&p| {
                let w = match p {
                    Part::Latent => self.latent,
                    Part::Condition => self.condition,
                    Part::Previous => stack[k - 1].outputs,
                };
                at += w;
                (p, at - w, w)
            })
            .collect()
    }

    /// Layer `k`'s input width.
    pub fn input_size(&self, stack: &[LayerShape], k: usize) -> usize {
        self.columns(stack, k).iter().map(|c| c.2).sum()
    }

    /// A shape every form can run: non-empty stacks, `Previous` only after a first layer, the gate
    /// ending in a softmax over the experts and nothing else in a softmax.
    pub fn check(&self) -> Result<(), String> {
        for (name, stack) in [("gate", &self.gate), ("experts", &self.expert_layers)] {
            let first = stack.first().ok_or(format!("the {name} stack has no layer"))?;
            if first.inputs.contains(&Part::Previous) {
                return Err(format!("the first {name} layer reads a previous layer"));
            }
            if stack.iter().any(|l| l.inputs.is_empty() || l.outputs == 0) {
                return Err(format!("a {name} layer has no inputs or no outputs"));
            }
            let softmaxes = stack.iter().filter(|l| l.activation == Activation::Softmax).count();
            let wanted = usize::from(name == "gate");
            if softmaxes != wanted
                || (wanted == 1 && stack.last().map(|l| (l.activation, l.outputs)) != Some((Activation::Softmax, self.experts)))
            {
                return Err(format!("only the gate's last layer may be (and must be) a softmax over the {} experts", self.experts));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_decoder_by_hand() {
        let s = DecoderShape::of(&MvaeConfig::paper(10));
        assert_eq!(s.check(), Ok(()));
        assert_eq!(s.columns(&s.gate, 0), vec![(Part::Latent, 0, 32), (Part::Condition, 32, 10)]);
        assert_eq!(s.input_size(&s.gate, 1), 256);
        assert_eq!(s.columns(&s.expert_layers, 2), vec![(Part::Latent, 0, 32), (Part::Previous, 32, 256)]);
        assert_eq!((s.pose_size(), s.gate[2].outputs), (10, 6));
        let mut bad = s.clone();
        bad.gate[2].activation = Activation::Linear;
        assert!(bad.check().is_err());
        bad = s.clone();
        bad.expert_layers[0].inputs = vec![Part::Previous];
        assert!(bad.check().is_err());
    }
}
