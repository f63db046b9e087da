//! Characters driven by a learned policy on a task (paper §5), as the policy cells show them:
//! trails, and the energy E and foot skate of the last seconds (paper Table 1, Figure 7).

use crate::character::Root;
use crate::controller::hierarchy::LowLevel;
use crate::controller::policy::Policy;
use crate::env::{Envs, Step};
use crate::foot_skate::{Feet, SKATE_HEIGHT};
use crate::model::MotionModel;
use crate::recording::Recording;
use crate::render::Projector;
use crate::task::{energy, Task};
use crate::web::meter::{Rolling, StepRate};
use crate::web::{draw, js_err, new_take, now_ms, policy_for, start_pose, take_bvh, Clips, PolicyFile};
use glam::{Vec2, Vec3};
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::JsError;
use web_sys::CanvasRenderingContext2d;

/// Root positions kept in a trail (20 s).
pub const TRAIL: usize = 600;
/// Frames the live readouts average over (5 s): energy and skate here, the Path's distance.
pub const METER_FRAMES: usize = 150;

pub struct PolicyRun<T: Task> {
    pub model: Rc<MotionModel>,
    pub clips: Clips,
    pub envs: Envs<T>,
    policy: Rc<Policy>,
    feet: Rc<Feet>,
    joints: Vec<Vec<Vec3>>,
    trails: Vec<VecDeque<Vec2>>,
    energy: Vec<Rolling>,
    skate: Vec<Rolling>,
    /// Probability of a random action per character and step (the paper's variations).
    pub p_random: f32,
    pub rate: StepRate,
    /// Character 0's last seconds, for BVH download; an episode's end starts a new take.
    take: Recording,
}

impl<T: Task> PolicyRun<T> {
    /// `n` characters doing copies of `task` with `policy` (through `low_level` if there is one),
    /// which must be one for `T` on `model`.
    pub fn new(
        model: Rc<MotionModel>,
        clips: Clips,
        policy: &PolicyFile,
        task: T,
        low_level: Option<LowLevel>,
        n: usize,
        seed: u64,
    ) -> Result<Self, JsError> {
        let policy = policy_for::<T>(policy, &model, low_level.as_ref())?;
        let envs = Envs::new(&model, &clips.data, task, low_level, n, seed);
        let mut r = Self {
            feet: clips.feet.clone(),
            model,
            envs,
            policy,
            joints: Vec::new(),
            trails: Vec::new(),
            energy: Vec::new(),
            skate: Vec::new(),
            p_random: 0.0,
            rate: StepRate::default(),
            take: new_take(&clips.data),
            clips,
        };
        r.restart_meters();
        Ok(r)
    }

    /// How many characters run.
    pub fn characters(&self) -> usize {
        self.envs.len()
    }

    /// Every character in the start pose ([`start_pose`]) at its root in `roots`, each task starting afresh.
    pub fn place(&mut self, roots: &[Root]) {
        let pose = start_pose(&self.clips.data);
        for (i, r) in roots.iter().enumerate() {
            self.envs.place(&self.model, i, pose, *r);
        }
        self.restart_meters();
    }

    fn restart_meters(&mut self) {
        let n = self.characters();
        self.joints = (0..n).map(|i| self.world_joints(i)).collect();
        self.trails = (0..n).map(|i| VecDeque::from([self.envs.chars.roots[i].position])).collect();
        self.energy = vec![Rolling::new(METER_FRAMES); n];
        self.skate = vec![Rolling::new(METER_FRAMES); n];
        self.take.clear();
        self.take.push(self.envs.chars.roots[0], self.envs.chars.pose(0));
    }

    fn world_joints(&self, i: usize) -> Vec<Vec3> {
        self.envs.chars.roots[i].world_joints(&self.model.info.layout, self.envs.chars.pose(i))
    }

    /// One control step of every character (one whose episode ended starts a new one, as in
    /// training).
    pub fn step(&mut self) -> Result<Step, JsError> {
        let s = self.envs.step_policy(&self.model, &self.clips.data, &self.policy, self.p_random).map_err(js_err)?;
        for i in 0..self.characters() {
            let joints = self.world_joints(i);
            let trail = &mut self.trails[i];
            if s.terminal[i] {
                trail.clear();
            } else {
                let steps: Vec<f32> = self.feet.steps(&self.joints[i], &joints).map(|f| 100.0 * f.skate(SKATE_HEIGHT)).collect();
                self.skate[i].push(steps.iter().sum::<f32>() / steps.len().max(1) as f32);
                self.energy[i].push(energy(self.envs.chars.pose(i), &self.model.info.layout));
            }
            if i == 0 {
                if s.terminal[0] {
                    self.take.clear();
                }
                self.take.push(self.envs.chars.roots[0], self.envs.chars.pose(0));
            }
            trail.push_back(self.envs.chars.roots[i].position);
            if trail.len() > TRAIL {
                trail.pop_front();
            }
            self.joints[i] = joints;
        }
        self.rate.record(now_ms());
        Ok(s)
    }

    /// Mean energy E (paper §6.1, feet per frame) of character `i` over the last seconds.
    pub fn energy(&self, i: usize) -> Option<f32> {
        self.energy[i].mean()
    }

    /// Foot skate of character `i` over the last seconds, as a multiple of the mocap's.
    pub fn skate_over_mocap(&self, i: usize) -> Option<f32> {
        self.skate[i].mean().map(|s| s / self.feet.mocap_skate_cm as f32)
    }

    pub fn root(&self, i: usize) -> Root {
        self.envs.chars.roots[i]
    }

    /// Character 0's last `seconds` as a BVH file.
    pub fn bvh(&self, seconds: f32) -> Result<String, JsError> {
        take_bvh(&self.take, &self.model, &self.clips.data, seconds)
    }

    /// Shadows, then trails and characters in palette colours from `colour`.
    pub fn draw(&self, ctx: &CanvasRenderingContext2d, proj: &Projector, colour: usize) {
        for j in &self.joints {
            draw::shadow(ctx, proj, j);
        }
        for (i, j) in self.joints.iter().enumerate() {
            let trail: Vec<Vec2> = self.trails[i].iter().copied().collect();
            let c = draw::PALETTE[(colour + i) % draw::PALETTE.len()].0;
            draw::ground_path(ctx, proj, &trail, &draw::css(c, 1.0), 1.0);
            draw::skeleton(ctx, proj, &self.model.info.skeleton, j, colour + i);
        }
    }
}

/// What a cell that runs one policy's character (`run: PolicyRun`) exports beside its view.
macro_rules! policy_cell_methods {
    ($cell:ty) => {
        #[wasm_bindgen::prelude::wasm_bindgen]
        impl $cell {
            /// Control steps per second, measured over the last second.
            pub fn steps_per_second(&self) -> f64 {
                self.run.rate.per_second()
            }

            /// Characters reset after a diverged pose.
            pub fn diverged(&self) -> usize {
                self.run.envs.diverged
            }

            /// Character 0's last `seconds` as a BVH file.
            pub fn bvh(&self, seconds: f32) -> Result<String, wasm_bindgen::JsError> {
                self.run.bvh(seconds)
            }

            /// Character 0's ground position (x, z).
            pub fn position(&self) -> Vec<f32> {
                self.run.root(0).position.to_array().to_vec()
            }
        }
    };
}
pub(crate) use policy_cell_methods;
