//! Learned control (paper §5): a policy network maps the observation (pose + task features,
//! [`crate::env`]) to an action `a = tanh(MLP(obs)) ∈ [−1, 1]^Z`, the latent `z = 4a`; a critic of
//! the same shape estimates the return. Training samples around the mean with a learned,
//! state-independent standard deviation; the page and the evaluation act with the mean.
//!
//! This is the definition of names and shapes; the trainer's written-out backward pass
//! (`trainer/src/mlp.rs`) is tested against it.

use crate::model::fast_decoder::{F32Layer, Layer};
use crate::model::motion_model::tensors_with_prefix;
use crate::model::mvae::{Dense, RawLayer};
use crate::model::MotionModel;
use crate::tensor_file::{FileError, Result, TensorFile, TensorFileWriter};
use candle_core::{DType, Device, Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

pub const FORMAT: &str = "mvae-policy/1";
/// The most hidden layers a policy file may ask for, and the widest layer (the paper: 256; a 4,096²
/// layer is 64 MB, with Adam's moments 192 MB in training).
pub const MAX_HIDDEN_LAYERS: usize = 16;
pub const MAX_WIDTH: usize = 4_096;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// Observation width: the pose, then the task's features.
    pub observation: usize,
    /// Action width: the MVAE's latent size.
    pub action: usize,
    /// Hidden layer widths (ReLU), the same for the actor and the critic.
    pub hidden: Vec<usize>,
}

impl PolicyConfig {
    /// The paper's networks: two hidden layers of 256 ReLU units (the authors' code has three).
    pub fn paper(observation: usize, action: usize) -> Self {
        Self { observation, action, hidden: vec![256, 256] }
    }

    /// Widths a net can be built from: none zero, none beyond [`MAX_WIDTH`], at most
    /// [`MAX_HIDDEN_LAYERS`] hidden layers (a file asking for more is corrupt or not a policy).
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.hidden.len() > MAX_HIDDEN_LAYERS {
            return Err(format!("{} hidden layers, more than {MAX_HIDDEN_LAYERS}", self.hidden.len()));
        }
        let widths =
            [("observation", self.observation), ("action", self.action)].into_iter().chain(self.hidden.iter().map(|&h| ("hidden", h)));
        for (name, w) in widths {
            if w == 0 || w > MAX_WIDTH {
                return Err(format!("{name} width {w} is not within 1..={MAX_WIDTH}"));
            }
        }
        Ok(())
    }

    /// Input and output width of each layer of a net with `out` outputs.
    pub fn layer_sizes(&self, out: usize) -> Vec<(usize, usize)> {
        let widths: Vec<usize> = std::iter::once(self.observation).chain(self.hidden.iter().copied()).chain([out]).collect();
        widths.windows(2).map(|w| (w[0], w[1])).collect()
    }
}

/// Actor and critic (separate trunks) and the log standard deviation of the actions.
#[derive(Clone)]
pub struct ActorCritic {
    actor: Vec<Dense>,
    critic: Vec<Dense>,
    pub log_std: Tensor,
}

fn mlp(sizes: &[(usize, usize)], vb: VarBuilder) -> candle_core::Result<Vec<Dense>> {
    sizes.iter().enumerate().map(|(i, &(a, b))| Dense::new(a, b, vb.pp(i.to_string()))).collect()
}

/// ReLU between layers, none after the last.
fn run(layers: &[Dense], x: &Tensor) -> candle_core::Result<Tensor> {
    let mut h = x.clone();
    for (i, l) in layers.iter().enumerate() {
        h = l.forward(&h)?;
        if i + 1 < layers.len() {
            h = h.relu()?;
        }
    }
    Ok(h)
}

impl ActorCritic {
    /// Parameters `actor.{i}.{weight,bias}`, `critic.{i}.…` and `log_std`.
    pub fn new(cfg: &PolicyConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            actor: mlp(&cfg.layer_sizes(cfg.action), vb.pp("actor"))?,
            critic: mlp(&cfg.layer_sizes(1), vb.pp("critic"))?,
            log_std: vb.get(cfg.action, "log_std")?,
        })
    }

    /// The mean action `[B, A]` for observations `[B, O]`.
    pub fn action_mean(&self, obs: &Tensor) -> candle_core::Result<Tensor> {
        run(&self.actor, obs)?.tanh()
    }

    /// The critic's value `[B]`.
    pub fn value(&self, obs: &Tensor) -> candle_core::Result<Tensor> {
        run(&self.critic, obs)?.squeeze(1)
    }
}

/// What a policy was trained for: checked against the task and decoder it is used with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyInfo {
    pub config: PolicyConfig,
    /// The task's name (`crate::task::Task::NAME`).
    pub task: String,
    /// The pose width at the front of the observation; the task's features follow.
    pub pose: usize,
    /// [`MotionModel::file_hash`] of the decoder it was trained with.
    pub decoder: String,
}

impl PolicyInfo {
    pub fn write(&self, w: &mut TensorFileWriter) {
        w.meta("format", FORMAT).meta_json("policy", self);
    }

    pub fn read(f: &TensorFile) -> Result<Self> {
        let got = f.meta("format")?;
        if got != FORMAT {
            return Err(FileError::BadMeta { key: "format".into(), msg: format!("`{got}`, expected `{FORMAT}` (a policy file)") });
        }
        let info: Self = f.meta_json("policy")?;
        info.config.check().map_err(|msg| FileError::BadMeta { key: "policy".into(), msg })?;
        Ok(info)
    }

    /// An error unless this policy was trained for `task` (whose observation adds `features` to the
    /// pose) on `model`, with `action` outputs (the latent, or a hierarchical task's targets).
    pub fn check(&self, task: &str, features: usize, action: usize, model: &MotionModel) -> Result<()> {
        if self.task != task {
            return Err(FileError::Invalid(format!("the policy was trained for the {} task, not {task}", self.task)));
        }
        if self.decoder != model.file_hash {
            return Err(FileError::Invalid(format!(
                "the policy was trained with decoder {}, this model is {}",
                self.decoder, model.file_hash
            )));
        }
        if self.pose != model.frame_size() || self.config.action != action {
            return Err(FileError::Invalid("the policy's pose or action size does not match the model".into()));
        }
        if self.config.observation != self.pose + features {
            return Err(FileError::Invalid(format!(
                "the policy observes {} numbers; the {task} task gives {} (the pose's {} and {features} of its own)",
                self.config.observation,
                self.pose + features,
                self.pose
            )));
        }
        Ok(())
    }
}

/// A trained policy file (docs/formats.md).
#[derive(Clone)]
pub struct Policy {
    pub info: PolicyInfo,
    pub net: ActorCritic,
    /// How it was trained (the trainer's record, JSON), when the file says.
    pub training: Option<serde_json::Value>,
}

impl Policy {
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let f = TensorFile::from_bytes(bytes)?;
        let info = PolicyInfo::read(&f)?;
        let device = Device::Cpu;
        let vb = VarBuilder::from_tensors(tensors_with_prefix(&f, "", &device)?, DType::F32, &device);
        let net = ActorCritic::new(&info.config, vb).map_err(|e| FileError::Invalid(format!("policy weights: {e}")))?;
        let training = f.meta("training").ok().and_then(|t| serde_json::from_str(t).ok());
        Ok(Self { info, net, training })
    }

    fn tensor(&self, obs: &[f32], batch: usize) -> candle_core::Result<Tensor> {
        Tensor::from_slice(obs, (batch, self.info.config.observation), &Device::Cpu)
    }

    /// Mean actions `B × A` for observations `B × O` (row major).
    pub fn act(&self, obs: &[f32], batch: usize) -> candle_core::Result<Vec<f32>> {
        self.net.action_mean(&self.tensor(obs, batch)?)?.flatten_all()?.to_vec1()
    }

    /// The critic's values for observations `B × O`.
    pub fn value(&self, obs: &[f32], batch: usize) -> candle_core::Result<Vec<f32>> {
        self.net.value(&self.tensor(obs, batch)?)?.to_vec1()
    }
}

/// The critic for one pose and many task feature vectors (the value map over target positions,
/// paper Figure 6), on the decoder's f32 layers ([`F32Layer`]): the pose's part of the first layer is
/// computed once and each row adds only its features' part, as the MPC's shared condition does.
pub struct ValueMap {
    first: F32Layer,
    /// The first layer's rows for the task features, without bias.
    features: F32Layer,
    rest: Vec<F32Layer>,
    pose: usize,
}

impl ValueMap {
    pub fn new(policy: &Policy) -> candle_core::Result<Self> {
        let layers: Vec<RawLayer> = policy.net.critic.iter().map(Dense::raw).collect::<candle_core::Result<_>>()?;
        let first = &layers[0];
        let (pose, cols) = (policy.info.pose, first.bias.len());
        let features = RawLayer { weight: first.weight[pose * cols..].to_vec(), bias: vec![0.0; cols], in_dim: first.in_dim - pose };
        Ok(Self {
            first: F32Layer::new(first),
            features: F32Layer::new(&features),
            rest: layers[1..].iter().map(F32Layer::new).collect(),
            pose,
        })
    }

    /// The values of `pose` (feature units) with each row of `features`.
    pub fn values(&self, pose: &[f32], features: &[f32]) -> Vec<f32> {
        let k = self.features.inn();
        let rows = features.len() / k;
        let (mut base, mut h, mut y) = (Vec::new(), Vec::new(), Vec::new());
        let mut x = pose[..self.pose].to_vec();
        x.resize(self.pose + k, 0.0);
        self.first.forward(&x, x.len(), 1, &mut base);
        self.features.forward_partial(features, k, rows, k, &base, &mut h);
        let mut width = self.first.width();
        for l in &self.rest {
            h.iter_mut().for_each(|v| *v = v.max(0.0));
            l.forward(&h, width, rows, &mut y);
            std::mem::swap(&mut h, &mut y);
            width = l.width();
        }
        h.chunks_exact(width).map(|r| r[0]).collect()
    }
}
