//! Maze runner cell (paper §6.4, Figure 10): the hierarchical policy explores the maze, seeing
//! only its 16 rays; the visitor watches from above or follows in 3D, and can drop the character
//! anywhere. Touching a wall ends the episode and the character starts again somewhere else.

use super::policy_run::{policy_cell_methods, PolicyRun};
use crate::character::Root;
use crate::controller::hierarchy::LowLevel;
use crate::task::maze::{RAYS, SECTORS, START_CLEARANCE};
use crate::task::{Maze, Task, FPS};
use crate::web::view::{cell_view_methods, View};
use crate::web::{draw, js_err, model_and_clips, Clips, Model, PolicyFile};
use glam::{Vec2, Vec3};
use rand::rngs::SmallRng;
use rand::SeedableRng;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Height of the drawn walls (m).
const WALL_HEIGHT: f32 = 1.0;
/// The view from above: the camera's distance (m), seeing the whole 49 m maze, walls square to
/// the canvas.
const ABOVE_DISTANCE: f32 = 66.0;

#[wasm_bindgen]
pub struct MazeCell {
    /// The view from above or behind the character, and whether the next click drops it there.
    view: View,
    above: bool,
    dropping: bool,
    run: PolicyRun<Maze>,
    rng: SmallRng,
    /// Frames of the current episode; finished episodes' sectors and whether a wall ended them.
    frames: usize,
    episodes: Vec<(usize, bool)>,
    steps: u64,
}

#[wasm_bindgen]
impl MazeCell {
    /// `policy`: the Maze policy; `low_level`: the Target policy it was trained on.
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, clips: &Clips, policy: &PolicyFile, low_level: &PolicyFile, seed: u32) -> Result<MazeCell, JsError> {
        let (model, _) = model_and_clips(model, clips)?;
        let low = LowLevel::new((*low_level.0).clone(), &model).map_err(|e| js_err(format!("the Maze's low-level policy: {e}")))?;
        let run = PolicyRun::new(model, clips.clone(), policy, Maze::default(), Some(low), 1, seed as u64)?;
        let mut c = MazeCell {
            run,
            rng: SmallRng::seed_from_u64(seed as u64),
            above: false,
            dropping: false,
            frames: 0,
            episodes: Vec::new(),
            view: View::default(),
            steps: 0,
        };
        c.set_view_from_above(true);
        c.reset();
        Ok(c)
    }

    /// A new episode somewhere in the maze, as training starts them.
    pub fn reset(&mut self) {
        let root = self.run.envs.tasks[0].start(&mut self.rng);
        self.place(root);
        self.episodes.clear();
        self.steps = 0;
    }

    fn place(&mut self, root: Root) {
        self.run.place(&[root]);
        self.frames = 0;
    }

    /// The whole maze from above, or a 3D view that follows the character.
    pub fn set_view_from_above(&mut self, on: bool) {
        self.above = on;
        self.view.follow = !on;
        let c = &mut self.view.camera;
        if on {
            (c.yaw, c.pitch, c.distance, c.target) = (0.0, 1.5, ABOVE_DISTANCE, Vec3::ZERO);
        } else {
            (c.pitch, c.distance) = (0.5, 9.0);
        }
    }

    /// The next click on the ground puts the character there.
    pub fn drop_next_click(&mut self) {
        self.dropping = true;
    }

    pub fn dropping(&self) -> bool {
        self.dropping
    }

    /// Drop the character at the ground point under canvas pixel `(x, y)`, facing as it did: there
    /// if it is as clear of the walls as a new episode's start, else at the nearest such point (a
    /// click on a wall). A click outside the maze drops nothing and keeps asking.
    pub fn click(&mut self, x: f32, y: f32) -> bool {
        let walls = self.run.envs.tasks[0].walls.clone();
        let inside = |p: Vec2| p.abs().max_element() < walls.half_extent;
        match self.view.ground_at(x, y).filter(|&p| self.dropping && inside(p)).and_then(|p| walls.nearest_clear(p, START_CLEARANCE)) {
            Some(p) => {
                self.dropping = false;
                let heading = self.run.root(0).heading;
                self.place(Root::new(p, heading));
                true
            }
            None => false,
        }
    }

    pub fn step(&mut self) -> Result<(), JsError> {
        let visits = self.run.envs.tasks[0].visits();
        let s = self.run.step()?;
        self.frames += 1;
        if s.terminal[0] || self.frames >= Maze::EPISODE_FRAMES {
            self.episodes.push((visits, !s.diverged[0] && s.terminal[0]));
            if !s.terminal[0] {
                // Out of time: a new episode, as in training.
                let root = self.run.envs.tasks[0].start(&mut self.rng);
                self.place(root);
            }
            self.frames = 0;
        }
        self.steps += 1;
        Ok(())
    }

    /// This episode's sectors and seconds, and the finished episodes: their mean sectors and how
    /// many a wall ended (JSON).
    /// Sectors entered and seconds run in this episode.
    pub fn sectors(&self) -> usize {
        self.run.envs.tasks[0].visits()
    }

    pub fn seconds(&self) -> f32 {
        self.frames as f32 / FPS
    }

    /// Episodes ended before this one, how many of them by a wall, and their mean sectors.
    pub fn episodes(&self) -> usize {
        self.episodes.len()
    }

    pub fn ended_by_wall(&self) -> usize {
        self.episodes.iter().filter(|e| e.1).count()
    }

    pub fn mean_sectors(&self) -> Option<f64> {
        let n = self.episodes.len();
        (n > 0).then(|| self.episodes.iter().map(|e| e.0).sum::<usize>() as f64 / n as f64)
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f32, height: f32) {
        let root = self.run.root(0);
        let proj = self.view.begin(ctx, width, height, root.position);
        let maze = &self.run.envs.tasks[0];
        let walls = &maze.walls;
        // Visited sectors.
        let side = 2.0 * walls.half_extent / SECTORS as f32;
        let corner = |k: usize| Vec2::new((k % SECTORS) as f32, (k / SECTORS) as f32) * side - Vec2::splat(walls.half_extent);
        let cells = maze.visited.iter().enumerate().filter(|(_, v)| **v).map(|(k, _)| {
            let c = corner(k);
            [c, c + Vec2::new(side, 0.0), c + Vec2::splat(side), c + Vec2::new(0.0, side)].map(|p| Vec3::new(p.x, 0.001, p.y))
        });
        draw::polygons(ctx, &proj, cells, "rgba(44,160,44,0.22)");
        // The vision: each ray to its reading.
        let mut rays = [0.0; RAYS];
        maze.observe(&root, &mut rays);
        let fan: Vec<[Vec2; 2]> = rays
            .iter()
            .enumerate()
            .map(|(k, d)| [root.position, root.position + root.local_to_world_2d(Maze::ray_direction(k)) * *d])
            .collect();
        draw::ground_paths(ctx, &proj, fan.iter().map(|r| &r[..]), "rgba(255,127,14,0.7)", 1.0);
        // Walls as low translucent fences.
        let faces = walls.segments.iter().map(|[a, b]| {
            [Vec3::new(a.x, 0.0, a.y), Vec3::new(b.x, 0.0, b.y), Vec3::new(b.x, WALL_HEIGHT, b.y), Vec3::new(a.x, WALL_HEIGHT, a.y)]
        });
        draw::polygons(ctx, &proj, faces, "rgba(90,90,90,0.35)");
        draw::ground_paths(ctx, &proj, walls.segments.iter().map(|s| &s[..]), "#555", 2.0);
        self.run.draw(ctx, &proj, 0);
    }
}

cell_view_methods!(MazeCell);
policy_cell_methods!(MazeCell);
