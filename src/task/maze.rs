//! Maze runner (paper §6.4): explore an enclosed maze, rewarded for each newly entered sector of
//! a 32 × 32 grid, seeing only 16 rays; the episode ends on touching a wall or after 1500 frames.
//!
//! The paper's 160 × 160 ft arena and 50 ft rays, with the authors' wall layout (drawn for their
//! 200 ft arena) scaled to it. Sectors are real 2-D cells, 5 ft square (the code's index makes
//! diagonal strips); the reward per sector is the code's 0.5. A wall is touched when any joint's
//! ground position, rotated with the facing (the code leaves the rotation out), comes within the
//! wall's half thickness (0.5 ft, plus the code's 1 cm) of it, its ends included. The policy acts
//! through the frozen Target policy, which the paper found the task needs: the hierarchy's low
//! level, which the environment (`env.rs`) wraps around this task.

use super::{segment_distance, Task, FOOT};
use crate::character::Root;
use crate::pose::PoseLayout;
use glam::Vec2;
use rand::rngs::SmallRng;
use rand::Rng;
use std::sync::Arc;

/// Sectors along each side.
pub const SECTORS: usize = 32;
/// Rays of the vision, spread evenly over ±[`FOV`] about the facing.
pub const RAYS: usize = 16;
pub const FOV: f32 = std::f32::consts::FRAC_PI_3;
/// The vision's range: a ray that meets no wall reads this.
pub const RAY_LENGTH: f32 = 50.0 * FOOT;
/// How close a joint may come to a wall's centre line.
pub const HALF_THICKNESS: f32 = 0.5 * FOOT + 0.01;
/// Starting places keep the root this far from every wall: one sector, the middle half of the
/// 20 ft corridors. Nearer, a start facing a wall hits it before any policy can turn (at 2 ft the
/// random walk hit within 2 s in a third of episodes).
pub const START_CLEARANCE: f32 = 5.0 * FOOT;
/// And facing at least this much open floor along the facing: three sectors, a second at a run.
/// Facing a wall closer than that, a tenth of the first shipped policy's episodes ended within 2 s.
pub const START_RUNWAY: f32 = 15.0 * FOOT;

/// Wall segments on the ground (world x, z), metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Walls {
    pub segments: Vec<[Vec2; 2]>,
    /// The square arena's half side.
    pub half_extent: f32,
}

impl Walls {
    /// The authors' maze, scaled to the paper's 160 ft square.
    pub fn paper() -> Self {
        #[rustfmt::skip]
        let code_ft: [[f32; 4]; 16] = [
            [-100.0, 100.0, 100.0, 100.0], [100.0, 100.0, 100.0, -100.0], [100.0, -100.0, -100.0, -100.0], [-100.0, -100.0, -100.0, 100.0],
            [-100.0, -75.0, 75.0, -75.0], [-75.0, -50.0, 100.0, -50.0], [-75.0, -50.0, -75.0, 75.0], [-50.0, -25.0, -50.0, 75.0],
            [75.0, -25.0, 75.0, 75.0], [75.0, -25.0, 25.0, -25.0], [0.0, -25.0, -50.0, -25.0], [75.0, 75.0, -50.0, 75.0],
            [50.0, 0.0, 50.0, 50.0], [25.0, 0.0, 25.0, 50.0], [0.0, 0.0, 0.0, 50.0], [-25.0, 0.0, -25.0, 50.0],
        ];
        let s = 0.8 * FOOT;
        Self {
            segments: code_ft.iter().map(|w| [Vec2::new(w[0], w[1]) * s, Vec2::new(w[2], w[3]) * s]).collect(),
            half_extent: 80.0 * FOOT,
        }
    }

    /// Distance from `p` to the nearest wall (segments with their ends).
    pub fn distance(&self, p: Vec2) -> f32 {
        self.segments.iter().map(|&[a, b]| segment_distance(p, a, b)).fold(f32::INFINITY, f32::min)
    }

    /// The point nearest `p` (to about 5 cm) that is inside the arena and at least `clearance` from
    /// every wall, searched out to `clearance` + 3 m; `p` itself when it is one. (The page drops the
    /// character there when a click lands on a wall.)
    pub fn nearest_clear(&self, p: Vec2, clearance: f32) -> Option<Vec2> {
        const STEP: f32 = 0.05;
        const DIRECTIONS: usize = 72;
        let clear = |q: Vec2| q.abs().max_element() < self.half_extent - clearance && self.distance(q) >= clearance;
        let rings = ((clearance + 3.0) / STEP) as usize;
        (0..=rings).find_map(|k| {
            let r = k as f32 * STEP;
            let around = (0..if k == 0 { 1 } else { DIRECTIONS })
                .map(|d| p + r * Vec2::from_angle(std::f32::consts::TAU * d as f32 / DIRECTIONS as f32));
            around.filter(|&q| clear(q)).min_by(|a, b| self.distance(*b).total_cmp(&self.distance(*a)))
        })
    }

    /// Distance along the unit direction `dir` from `origin` to the first wall, at most `max`.
    pub fn ray(&self, origin: Vec2, dir: Vec2, max: f32) -> f32 {
        let mut best = max;
        for &[a, b] in &self.segments {
            let e = b - a;
            let (denom, ao) = (dir.perp_dot(e), a - origin);
            if denom.abs() < 1e-9 {
                // Parallel: a hit only along the wall's own line, at its nearer end ahead.
                if ao.perp_dot(e).abs() <= 1e-6 * e.length() {
                    let (ta, tb) = (ao.dot(dir), (b - origin).dot(dir));
                    if ta.max(tb) >= 0.0 {
                        best = best.min(ta.min(tb).max(0.0));
                    }
                }
                continue;
            }
            let (t, u) = (ao.perp_dot(e) / denom, ao.perp_dot(dir) / denom);
            if t >= 0.0 && (0.0..=1.0).contains(&u) {
                best = best.min(t);
            }
        }
        best
    }

    /// The sector (row-major index over world z, then x) holding `p`, clamped to the arena.
    pub fn sector(&self, p: Vec2) -> usize {
        let cell =
            |v: f32| (((v + self.half_extent) / (2.0 * self.half_extent) * SECTORS as f32).floor().max(0.0) as usize).min(SECTORS - 1);
        cell(p.y) * SECTORS + cell(p.x)
    }
}

#[derive(Clone)]
pub struct Maze {
    pub walls: Arc<Walls>,
    /// Paid for each sector entered for the first time in an episode (the authors' code: 0.5).
    pub sector_bonus: f32,
    /// Paid (negative) on the step that touches a wall. The paper only ends the episode there;
    /// losing the sectors to come alone left a third of the episodes ending on a wall.
    pub wall_penalty: f32,
    /// Sectors entered this episode, the start's included ([`Maze::visits`] counts them).
    pub visited: Vec<bool>,
    /// The last step touched a wall.
    pub hit: bool,
}

impl Default for Maze {
    fn default() -> Self {
        Self {
            walls: Arc::new(Walls::paper()),
            sector_bonus: 0.5,
            wall_penalty: Self::WALL_PENALTY,
            visited: vec![false; SECTORS * SECTORS],
            hit: false,
        }
    }
}

impl Maze {
    /// What touching a wall costs by default (neither the paper nor the authors' code has one; docs/policies.md).
    pub const WALL_PENALTY: f32 = 10.0;

    /// The direction of ray `k` in the character's root space (x left, y forward).
    pub fn ray_direction(k: usize) -> Vec2 {
        let a = -FOV + 2.0 * FOV * k as f32 / (RAYS - 1) as f32;
        Vec2::new(a.sin(), a.cos())
    }

    /// Whether any of the world `joints` (x, z on the ground) touches a wall.
    pub fn touches(&self, joints: impl IntoIterator<Item = Vec2>) -> bool {
        joints.into_iter().any(|j| self.walls.distance(j) < HALF_THICKNESS)
    }

    fn visit(&mut self, p: Vec2) -> bool {
        let s = self.walls.sector(p);
        let new = !self.visited[s];
        self.visited[s] = true;
        new
    }

    /// Sectors entered this episode, the start's included.
    pub fn visits(&self) -> usize {
        self.visited.iter().filter(|&&v| v).count()
    }
}

impl Task for Maze {
    const NAME: &'static str = "maze";
    const FEATURES: usize = RAYS;
    const EPISODE_FRAMES: usize = 1500;

    /// Anywhere in the maze clear of the walls (inside 90 % of the arena, as the authors' code),
    /// facing any way with open floor ahead.
    fn start(&mut self, rng: &mut SmallRng) -> Root {
        let h = 0.9 * self.walls.half_extent;
        loop {
            let p = Vec2::new(rng.random_range(-h..h), rng.random_range(-h..h));
            let root = Root::new(p, rng.random_range(-std::f32::consts::PI..std::f32::consts::PI));
            let ahead = root.local_to_world_2d(Vec2::Y);
            if self.walls.distance(p) >= START_CLEARANCE && self.walls.ray(p, ahead, START_RUNWAY) >= START_RUNWAY {
                return root;
            }
        }
    }

    fn reset(&mut self, root: &Root, _rng: &mut SmallRng) {
        self.visited.iter_mut().for_each(|v| *v = false);
        self.hit = false;
        self.visit(root.position);
    }

    fn observe(&self, root: &Root, out: &mut [f32]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self.walls.ray(root.position, root.local_to_world_2d(Self::ray_direction(k)), RAY_LENGTH);
        }
    }

    fn step(&mut self, _before: &Root, after: &Root, pose: &[f32], layout: &PoseLayout, _rng: &mut SmallRng) -> f32 {
        self.hit = self.touches(after.world_joints(layout, pose).iter().map(|j| Vec2::new(j.x, j.z)));
        let new = self.visit(after.position);
        if self.hit {
            -self.wall_penalty
        } else if new {
            self.sector_bonus
        } else {
            0.0
        }
    }

    fn successes(&self) -> usize {
        self.visits()
    }

    fn ended(&self) -> bool {
        self.hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A 10 m square room with one wall from (0, −5) to (0, 2).
    fn room() -> Walls {
        let c = [Vec2::new(-5.0, -5.0), Vec2::new(5.0, -5.0), Vec2::new(5.0, 5.0), Vec2::new(-5.0, 5.0)];
        let mut segments: Vec<[Vec2; 2]> = (0..4).map(|i| [c[i], c[(i + 1) % 4]]).collect();
        segments.push([Vec2::new(0.0, -5.0), Vec2::new(0.0, 2.0)]);
        Walls { segments, half_extent: 5.0 }
    }

    #[test]
    fn rays_by_hand() {
        let w = room();
        let o = Vec2::new(-2.0, 0.0);
        assert!((w.ray(o, Vec2::X, 50.0) - 2.0).abs() < 1e-5); // the inner wall
        assert!((w.ray(o, -Vec2::X, 50.0) - 3.0).abs() < 1e-5);
        assert!((w.ray(o, Vec2::Y, 50.0) - 5.0).abs() < 1e-5);
        // Over the inner wall's end (it stops at z = 2): through the gap to the outer wall.
        assert!((w.ray(Vec2::new(-2.0, 3.0), Vec2::X, 50.0) - 7.0).abs() < 1e-5);
        // Capped at the range; a ray beside a wall, parallel to it, passes.
        assert_eq!(w.ray(o, Vec2::X, 1.5), 1.5);
        assert!((w.ray(Vec2::new(0.5, 0.0), -Vec2::Y, 50.0) - 5.0).abs() < 1e-5);
        assert!((w.ray(Vec2::new(0.0, 3.0), -Vec2::Y, 50.0) - 1.0).abs() < 1e-5, "the wall's end, head on");
        let diag = Vec2::new(1.0, 1.0).normalize();
        assert!((w.ray(Vec2::new(1.0, 1.0), diag, 50.0) - 4.0 * 2f32.sqrt()).abs() < 1e-4);
    }

    #[test]
    fn vision_turns_with_the_character() {
        let m = Maze { walls: Arc::new(room()), ..Maze::default() };
        // Facing +x (heading π/2) from (−2, 0): the middle rays see the inner wall 2 m ahead.
        let root = Root::new(Vec2::new(-2.0, 0.0), std::f32::consts::FRAC_PI_2);
        let mut obs = [0.0; RAYS];
        m.observe(&root, &mut obs);
        let mid = (obs[7] + obs[8]) / 2.0;
        assert!((mid - 2.0 / (FOV / 15.0).cos()).abs() < 1e-3, "{obs:?}");
        // Ray 0 points 60° to the right of the facing.
        let right = Maze::ray_direction(0);
        assert!((right.x + FOV.sin()).abs() < 1e-6 && (right.y - FOV.cos()).abs() < 1e-6);
        assert!((obs[0] - w_ray(&m, &root, 0)).abs() < 1e-6 && obs.iter().all(|&d| d > 0.0 && d <= RAY_LENGTH));
    }

    fn w_ray(m: &Maze, root: &Root, k: usize) -> f32 {
        m.walls.ray(root.position, root.local_to_world_2d(Maze::ray_direction(k)), RAY_LENGTH)
    }

    #[test]
    fn collision_and_sectors() {
        let m = Maze { walls: Arc::new(room()), ..Maze::default() };
        assert!(m.touches([Vec2::new(0.1, 0.0)]), "0.1 m from the inner wall");
        assert!(m.touches([Vec2::new(3.0, 3.0), Vec2::new(0.0, 2.1)]), "past its end, within reach of it");
        assert!(!m.touches([Vec2::new(0.2, 0.0), Vec2::new(0.0, 2.2), Vec2::new(4.7, 0.0)]));
        // Sectors: 32 × 32 over the 10 m room, row-major in z then x, clamped at the edges.
        let w = &m.walls;
        assert_eq!(w.sector(Vec2::new(-5.0, -5.0)), 0);
        assert_eq!(w.sector(Vec2::new(-4.8, -5.0)), 0);
        assert_eq!(w.sector(Vec2::new(-4.6, -5.0)), 1);
        assert_eq!(w.sector(Vec2::new(-5.0, -4.6)), SECTORS);
        assert_eq!(w.sector(Vec2::new(0.01, 0.01)), 16 * SECTORS + 16);
        assert_eq!(w.sector(Vec2::new(9.0, 9.0)), SECTORS * SECTORS - 1);
    }

    #[test]
    fn reward_each_new_sector_once_and_end_on_contact() {
        let layout = PoseLayout::new(1);
        let mut rng = SmallRng::seed_from_u64(2);
        let mut m = Maze { walls: Arc::new(room()), ..Maze::default() };
        let pose = vec![0.0; layout.dim()]; // the one joint at the root
        let a = Root::new(Vec2::new(-2.0, 0.0), 0.0);
        m.reset(&a, &mut rng);
        assert_eq!(m.visits(), 1);
        assert_eq!(m.step(&a, &a, &pose, &layout, &mut rng), 0.0, "the start's sector is not new");
        let b = Root::new(Vec2::new(-2.0, 0.5), 0.0);
        assert_eq!(m.step(&a, &b, &pose, &layout, &mut rng), 0.5);
        assert_eq!(m.step(&b, &a, &pose, &layout, &mut rng), 0.0, "back into a visited one");
        assert!(!m.ended());
        let c = Root::new(Vec2::new(-0.1, 0.0), 0.0);
        assert_eq!(m.step(&a, &c, &pose, &layout, &mut rng), -m.wall_penalty, "touching costs, even in a new sector");
        assert!(m.ended());
        assert_eq!(m.successes(), 3, "its sector still counts as visited");
    }

    #[test]
    fn a_point_on_a_wall_moves_to_the_nearest_clear_one() {
        let w = Walls::paper();
        // The maze's centre is on a wall, as is every segment's midpoint.
        for &[a, b] in &w.segments[4..] {
            let p = (a + b) / 2.0;
            let q = w.nearest_clear(p, START_CLEARANCE).expect("a clear spot near every wall");
            assert!(w.distance(q) >= START_CLEARANCE && q.abs().max_element() < w.half_extent, "{q}");
            assert!(q.distance(p) <= START_CLEARANCE + 0.1, "{p} → {q}: not the nearest");
        }
        let open = Vec2::new(5.0, 5.0);
        if w.distance(open) >= START_CLEARANCE {
            assert_eq!(w.nearest_clear(open, START_CLEARANCE), Some(open));
        }
        assert_eq!(w.nearest_clear(Vec2::splat(100.0), START_CLEARANCE), None, "far outside the maze");
    }

    #[test]
    fn paper_maze_starts_clear_of_walls() {
        let mut m = Maze::default();
        let w = Walls::paper();
        assert_eq!(w.segments.len(), 16);
        assert!((w.half_extent - 80.0 * FOOT).abs() < 1e-6 && (w.segments[0][0].x + 80.0 * FOOT).abs() < 1e-5);
        let mut rng = SmallRng::seed_from_u64(5);
        for _ in 0..200 {
            let r = m.start(&mut rng);
            assert!(w.distance(r.position) >= START_CLEARANCE && r.position.abs().max_element() < 0.9 * w.half_extent);
            assert!(w.ray(r.position, r.local_to_world_2d(Vec2::Y), RAY_LENGTH) >= START_RUNWAY, "open floor ahead");
        }
    }
}
