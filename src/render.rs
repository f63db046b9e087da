//! Perspective camera and the draw list of a skeleton: pure math, drawn by the page's canvas layer.

use crate::skeleton::{Side, Skeleton};
use glam::{Mat4, Vec2, Vec3, Vec4};

/// Height the camera looks at above the followed root: about the pelvis, so the body is centred.
pub const LOOK_AT_HEIGHT: f32 = 0.9;
/// Radians of orbit per pixel dragged.
const ORBIT_PER_PIXEL: f32 = 0.008;
/// Pitch limits: just above the ground to nearly straight down (π/2 would flip the view).
const PITCH_RANGE: (f32, f32) = (0.03, 1.5);
/// Distance factor per wheel step, and the distances (m) zoom stays between.
const ZOOM_PER_STEP: f32 = 1.1;
const DISTANCE_RANGE: (f32, f32) = (1.0, 200.0);

/// Orbit camera around a target point (world Y up).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub target: Vec3,
    /// Angle around Y (radians) and elevation above the ground (radians).
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
    pub fov_y: f32,
}

impl Default for Camera {
    fn default() -> Self {
        // A three-quarter view from slightly above, a body height and a half away.
        Self { target: Vec3::new(0.0, LOOK_AT_HEIGHT, 0.0), yaw: 0.6, pitch: 0.3, distance: 4.5, fov_y: 0.8 }
    }
}

/// A projected point: canvas pixels and view depth (larger is farther).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    pub x: f32,
    pub y: f32,
    pub depth: f32,
}

impl Camera {
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy)
    }

    pub fn view_projection(&self, width: f32, height: f32) -> Mat4 {
        let view = Mat4::look_at_rh(self.eye(), self.target, Vec3::Y);
        let proj = Mat4::perspective_rh_gl(self.fov_y, (width / height).max(1e-3), 0.05, 500.0);
        proj * view
    }

    /// The world heading (facing `(sin, cos)` in world x, z) of a direction given relative to the
    /// view, `stick` = (right, forward) as on a game controller: forward is away from the eye.
    pub fn heading_of(&self, stick: Vec2) -> f32 {
        crate::pose::wrap_angle(self.yaw + std::f32::consts::PI - stick.x.atan2(stick.y))
    }

    /// Drag to orbit: pixels → angles. Pitch stays between ground level and straight down.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * ORBIT_PER_PIXEL;
        self.pitch = (self.pitch + dy * ORBIT_PER_PIXEL).clamp(PITCH_RANGE.0, PITCH_RANGE.1);
    }

    /// Wheel to zoom, multiplicatively.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * ZOOM_PER_STEP.powf(steps)).clamp(DISTANCE_RANGE.0, DISTANCE_RANGE.1);
    }
}

/// Projects world points with one camera and canvas size.
pub struct Projector {
    m: Mat4,
    width: f32,
    height: f32,
    /// Canvas pixels per metre at view depth 1.
    focal: f32,
}

impl Projector {
    pub fn new(camera: &Camera, width: f32, height: f32) -> Self {
        let focal = height / (2.0 * (camera.fov_y / 2.0).tan());
        Self { m: camera.view_projection(width, height), width, height, focal }
    }

    /// Canvas pixels a length of `metres` spans at view `depth` (for limb thickness).
    pub fn pixels(&self, metres: f32, depth: f32) -> f32 {
        metres * self.focal / depth.max(1e-3)
    }

    /// `None` behind the camera.
    pub fn project(&self, p: Vec3) -> Option<Projected> {
        let c: Vec4 = self.m * p.extend(1.0);
        if c.w <= 1e-4 {
            return None;
        }
        let n = c.truncate() / c.w;
        Some(Projected { x: (n.x * 0.5 + 0.5) * self.width, y: (0.5 - n.y * 0.5) * self.height, depth: c.w })
    }

    /// Ground point under the canvas pixel `(x, y)` (world x, z), for clicks on the ground.
    pub fn unproject_to_ground(&self, x: f32, y: f32) -> Option<Vec2> {
        let inv = self.m.inverse();
        let ndc = Vec2::new(x / self.width * 2.0 - 1.0, 1.0 - y / self.height * 2.0);
        let near = inv.project_point3(ndc.extend(-1.0));
        let far = inv.project_point3(ndc.extend(1.0));
        let d = far - near;
        if d.y.abs() < 1e-6 {
            return None;
        }
        let t = -near.y / d.y;
        (t > 0.0).then(|| {
            let g = near + d * t;
            Vec2::new(g.x, g.z)
        })
    }
}

/// One bone to draw.
#[derive(Clone, Copy, Debug)]
pub struct Bone {
    pub a: Projected,
    pub b: Projected,
    pub side: Side,
    /// The joint at the bone's far end (`b`).
    pub joint: usize,
}

/// Bones of one character, projected and sorted far to near (painter's order).
pub fn bones(skeleton: &Skeleton, joints: &[Vec3], proj: &Projector) -> Vec<Bone> {
    let mut out: Vec<Bone> = skeleton
        .parents
        .iter()
        .enumerate()
        .filter(|(_, p)| **p >= 0)
        .filter_map(|(j, &p)| {
            let a = proj.project(joints[p as usize])?;
            let b = proj.project(joints[j])?;
            Some(Bone { a, b, side: skeleton.side(j), joint: j })
        })
        .collect();
    out.sort_by(|x, y| (y.a.depth + y.b.depth).total_cmp(&(x.a.depth + x.b.depth)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_centre_and_ground_click_round_trips() {
        let cam = Camera::default();
        let p = Projector::new(&cam, 800.0, 600.0);
        let c = p.project(cam.target).unwrap();
        assert!((c.x - 400.0).abs() < 1e-3 && (c.y - 300.0).abs() < 1e-3);
        let g = Vec3::new(1.5, 0.0, -2.0);
        let q = p.project(g).unwrap();
        let back = p.unproject_to_ground(q.x, q.y).unwrap();
        assert!((back - Vec2::new(g.x, g.z)).length() < 1e-3, "{back:?}");
        // A metre across the view at the target's depth spans `pixels(1, depth)`.
        let right = Vec3::new(cam.yaw.cos(), 0.0, -cam.yaw.sin());
        let r = p.project(cam.target + right).unwrap();
        assert!(((r.x - c.x).abs() - p.pixels(1.0, c.depth)).abs() < 0.5, "{} vs {}", r.x - c.x, p.pixels(1.0, c.depth));
    }

    #[test]
    fn stick_directions_are_relative_to_the_view() {
        let cam = Camera { yaw: 0.4, ..Camera::default() };
        let p = Projector::new(&cam, 800.0, 600.0);
        let centre = p.project(Vec3::new(0.0, 0.0, 0.0) + cam.target.with_y(0.0)).unwrap();
        // Walking 1 m along the heading of each stick direction moves on screen that way.
        for (stick, dx, dy) in [(Vec2::Y, 0.0, -1.0), (Vec2::X, 1.0, 0.0), (-Vec2::X, -1.0, 0.0), (-Vec2::Y, 0.0, 1.0)] {
            let h = cam.heading_of(stick);
            let q = p.project(cam.target.with_y(0.0) + Vec3::new(h.sin(), 0.0, h.cos())).unwrap();
            let (mx, my) = (q.x - centre.x, q.y - centre.y);
            assert!(mx * dx + my * dy > 0.9 * mx.hypot(my), "{stick:?}: moved ({mx}, {my})");
        }
    }

    #[test]
    fn bones_are_sorted_far_to_near() {
        let sk = Skeleton {
            names: vec!["Hips".into(), "Leg_L".into(), "Leg_R".into()],
            parents: vec![-1, 0, 0],
            bone_lengths: vec![0.0, 1.0, 1.0],
            rig: None,
        };
        let cam = Camera { yaw: 0.0, pitch: 0.0, ..Camera::default() }; // looking along -Z
        let joints = [Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.3, 0.0, 2.0), Vec3::new(-0.3, 0.0, -2.0)];
        let b = bones(&sk, &joints, &Projector::new(&cam, 100.0, 100.0));
        assert_eq!(b.len(), 2);
        assert_eq!(b[0].side, Side::Right, "the leg at -Z is farther from an eye at +Z");
    }
}
