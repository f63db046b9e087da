//! The browser layer: wasm-bindgen exports used by `web/app.js`. Thin by design; the math is in
//! the core modules.

mod bench;
pub mod cells;
mod draw;
pub mod meter;
mod view;

pub use cells::joystick::JoystickCell;
pub use cells::maze::MazeCell;
pub use cells::mocap_player::ClipPlayer;
pub use cells::mpc_target::{mpc_decoder_inputs, mpc_rollouts, mpc_score_rollouts, MpcTargetCell};
pub use cells::path_follower::PathFollowerCell;
pub use cells::random_walk::RandomWalkCell;
pub use cells::target_policy::TargetPolicyCell;
pub use cells::value_function::ValueFunctionCell;
pub use cells::variations::VariationsCell;

use crate::controller::hierarchy::LowLevel;
use crate::controller::policy::Policy;
use crate::dataset::Dataset;
use crate::env::action_size;
use crate::foot_skate::Feet;
use crate::model::MotionModel;
use crate::recording::Recording;
use crate::task::Task;
use std::rc::Rc;
use wasm_bindgen::prelude::*;

#[wasm_bindgen]
extern "C" {
    /// Defined by `web/app.js`: shows an error in the page.
    #[wasm_bindgen(js_namespace = window, js_name = mvaeReportError)]
    fn report_error(msg: &str);
}

/// Panics go to the console and into the page, never to a blank canvas.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        console_error_panic_hook::hook(info);
        report_error(&format!("internal error: {info}"));
    }));
}

/// This instance's linear memory in bytes (it only grows): the soak test watches it.
#[wasm_bindgen]
pub fn wasm_memory_bytes() -> f64 {
    (core::arch::wasm32::memory_size(0) * 65536) as f64
}

pub(crate) fn js_err(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// A file the page fetched, parsed once and shared by the cells: `new(bytes)` parses it, and a
/// corrupt or mismatched file is a readable error that says which file it was.
macro_rules! shared_file {
    ($(#[$doc:meta])* $name:ident($parsed:ty), $what:literal) => {
        $(#[$doc])*
        #[wasm_bindgen]
        #[derive(Clone)]
        pub struct $name(Rc<$parsed>);

        #[wasm_bindgen]
        impl $name {
            #[wasm_bindgen(constructor)]
            pub fn new(bytes: &[u8]) -> Result<$name, JsError> {
                <$parsed>::from_bytes(bytes).map(|p| $name(Rc::new(p))).map_err(|e| js_err(format!("{}: {e}", $what)))
            }
        }
    };
}

shared_file!(
    /// The loaded model (`mvae.safetensors`), shared by every cell.
    Model(MotionModel),
    "model file"
);
shared_file!(
    /// A trained policy (`assets/<task>.safetensors`), shared by the cells that run it; whether it
    /// suits the model and the task is checked by each cell that runs it ([`policy_for`]).
    PolicyFile(Policy),
    "policy file"
);

#[wasm_bindgen]
impl Model {
    /// A one-line description for the page.
    pub fn describe(&self) -> String {
        let c = &self.0.info.config;
        let shape = format!(
            "latent {}, {} experts, hidden {}, {} joints, F = {}",
            c.latent_size, c.num_experts, c.hidden_size, self.0.info.layout.joints, c.frame_size
        );
        match self.0.training_summary() {
            t if t.is_empty() => shape,
            t => format!("{shape}; {t}"),
        }
    }

    /// The decoder for WebGPU (web/gpu.js): its sizes `{latent, frame, experts, rootVelocity}`
    /// (the root-velocity features lead the pose) and its layers
    /// in order (the gate's, then the experts'), each `{stack, parts, activation, weight, bias,
    /// inputs}` as its [`crate::model::DecoderShape`] says: `stack` "gate" or "experts", `parts`
    /// the names of what its input row holds in order ("Latent", "Condition", "Previous"),
    /// `weight` row major `[inputs, outputs]` (an expert layer's outputs are its experts' side by
    /// side).
    pub fn decoder_layers(&self) -> Result<js_sys::Object, JsError> {
        use js_sys::{Float32Array, Object, Reflect};
        let set = |o: &Object, k: &str, v: JsValue| {
            Reflect::set(o, &k.into(), &v).map(|_| ()).map_err(|_| JsError::new("decoder_layers: cannot build the object"))
        };
        let d = &self.0.decoder;
        let (gate, experts) = d.raw_layers().map_err(js_err)?;
        let layers = js_sys::Array::new();
        let stacks = [("gate", &d.shape.gate, &gate), ("experts", &d.shape.expert_layers, &experts)];
        for (stack, shapes, raw) in stacks {
            for (shape, l) in shapes.iter().zip(raw.iter()) {
                let o = Object::new();
                set(&o, "stack", stack.into())?;
                let parts = js_sys::Array::new();
                for p in &shape.inputs {
                    parts.push(&format!("{p:?}").into());
                }
                set(&o, "parts", parts.into())?;
                set(&o, "activation", format!("{:?}", shape.activation).into())?;
                set(&o, "weight", Float32Array::from(&l.weight[..]).into())?;
                set(&o, "bias", Float32Array::from(&l.bias[..]).into())?;
                set(&o, "inputs", l.in_dim.into())?;
                layers.push(&o);
            }
        }
        let out = Object::new();
        let sizes = [
            ("latent", d.shape.latent),
            ("frame", d.shape.pose_size()),
            ("experts", d.shape.experts),
            ("rootVelocity", crate::pose::PoseLayout::ROOT_VELOCITY.len()),
        ];
        for (k, v) in sizes {
            set(&out, k, v.into())?;
        }
        set(&out, "layers", layers.into())?;
        Ok(out)
    }
}

/// The exported mocap clips: start poses and reference trajectories, and their feet, which the
/// live foot-skate readouts compare with.
#[wasm_bindgen]
#[derive(Clone)]
pub struct Clips {
    data: Rc<Dataset>,
    feet: Rc<Feet>,
}

#[wasm_bindgen]
impl Clips {
    #[wasm_bindgen(constructor)]
    pub fn new(bytes: &[u8]) -> Result<Clips, JsError> {
        let d = Dataset::from_bytes(bytes).map_err(|e| js_err(format!("clips file: {e}")))?;
        if d.clips.is_empty() {
            return Err(JsError::new("the clips file holds no clips"));
        }
        Ok(Clips { feet: Rc::new(Feet::of(&d)), data: Rc::new(d) })
    }

    pub fn names(&self) -> Vec<String> {
        self.data.clips.iter().map(|c| c.name.clone()).collect()
    }
}

#[wasm_bindgen]
impl PolicyFile {
    /// A one-line description for the page: networks and training budget.
    pub fn describe(&self) -> String {
        let hidden: Vec<String> = self.0.info.config.hidden.iter().map(|h| h.to_string()).collect();
        let mut s = format!("{} policy, hidden {}", self.0.info.task, hidden.join("×"));
        if let Some(t) = &self.0.training {
            s += &format!(", {:.1} M frames of PPO", t["frames"].as_f64().unwrap_or(0.0) / 1e6);
            if let Some(w) = t["energy_weight"].as_f64() {
                s += &format!(", energy weight {w}");
            }
        }
        s
    }
}

/// The policy, checked to be one for task `T` on `model` (through `low_level` if there is one).
pub(crate) fn policy_for<T: Task>(policy: &PolicyFile, model: &MotionModel, low_level: Option<&LowLevel>) -> Result<Rc<Policy>, JsError> {
    policy.0.info.check(T::NAME, T::FEATURES, action_size(model, low_level), model).map_err(|e| js_err(format!("policy file: {e}")))?;
    Ok(policy.0.clone())
}

/// A cell's shared model and clips, which must describe poses the same way.
pub(crate) fn model_and_clips(model: &Model, clips: &Clips) -> Result<(Rc<MotionModel>, Rc<Dataset>), JsError> {
    if model.0.info.layout != clips.data.layout {
        return Err(JsError::new("the clips and the model have different pose layouts"));
    }
    Ok((model.0.clone(), clips.data.clone()))
}

/// The pose the controlled characters start from: a third into the first clip, mid-motion.
pub(crate) fn start_pose(clips: &Dataset) -> &[f32] {
    clips.frame(clips.clips[0].mid_motion())
}

/// Seconds of motion a cell keeps for its "download BVH" button (the page offers 10 to 60).
pub(crate) const TAKE_SECONDS: f32 = 60.0;

/// An empty take for a character's "download BVH" button (about 1.9 MB with 21 joints, allocated
/// here: one per cell's character, not per character of a crowd).
pub(crate) fn new_take(clips: &Dataset) -> Recording {
    Recording::new((TAKE_SECONDS * clips.fps).round() as usize, clips.layout.dim())
}

/// The last `seconds` of `take` as a BVH file in the rig the clips were imported with.
pub(crate) fn take_bvh(take: &Recording, model: &MotionModel, clips: &Dataset, seconds: f32) -> Result<String, JsError> {
    let rig = clips.skeleton.rig.as_ref().ok_or_else(|| JsError::new("the clips file has no BVH rig (it predates BVH export)"))?;
    let frames = (seconds.clamp(0.0, TAKE_SECONDS) * clips.fps).round() as usize;
    take.to_bvh_text(&model.info.layout, rig, clips.fps, frames).map_err(js_err)
}

/// Milliseconds from the page's clock.
pub(crate) fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}
