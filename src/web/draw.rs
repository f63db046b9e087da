//! Canvas 2D drawing of the ground, shadows and skeletons.

use crate::render::{bones, Projector};
use crate::skeleton::{Side, Skeleton};
use glam::{Vec2, Vec3};
use web_sys::CanvasRenderingContext2d as Ctx;

/// Character colours: (left side, right side, centre).
pub const PALETTE: [(&str, &str, &str); 8] = [
    ("#1f77b4", "#d62728", "#444"),
    ("#2ca02c", "#ff7f0e", "#555"),
    ("#9467bd", "#8c564b", "#555"),
    ("#17becf", "#e377c2", "#555"),
    ("#3a6fd8", "#e0544b", "#555"),
    ("#4caf50", "#ffb300", "#555"),
    ("#7e57c2", "#a1887f", "#555"),
    ("#26a69a", "#ec407a", "#555"),
];

pub fn clear(ctx: &Ctx, w: f64, h: f64) {
    ctx.set_fill_style_str("#f7f7f4");
    ctx.fill_rect(0.0, 0.0, w, h);
}

/// Ground grid of 1 m cells around `centre`, fading with distance.
pub fn ground(ctx: &Ctx, proj: &Projector, centre: Vec2, half: i32) {
    let c = Vec2::new(centre.x.round(), centre.y.round());
    ctx.set_line_width(1.0);
    for i in -half..=half {
        let alpha = 0.35 * (1.0 - (i.abs() as f64 / half as f64)).max(0.15);
        ctx.set_stroke_style_str(&format!("rgba(0,0,0,{alpha:.3})"));
        let f = i as f32;
        line3(ctx, proj, Vec3::new(c.x + f, 0.0, c.y - half as f32), Vec3::new(c.x + f, 0.0, c.y + half as f32));
        line3(ctx, proj, Vec3::new(c.x - half as f32, 0.0, c.y + f), Vec3::new(c.x + half as f32, 0.0, c.y + f));
    }
}

pub fn line3(ctx: &Ctx, proj: &Projector, a: Vec3, b: Vec3) {
    if let (Some(a), Some(b)) = (proj.project(a), proj.project(b)) {
        ctx.begin_path();
        ctx.move_to(a.x as f64, a.y as f64);
        ctx.line_to(b.x as f64, b.y as f64);
        ctx.stroke();
    }
}

/// A polyline on the ground (trajectories), world (x, z) points.
pub fn ground_path(ctx: &Ctx, proj: &Projector, pts: &[Vec2], colour: &str, width: f64) {
    ctx.set_stroke_style_str(colour);
    ctx.set_line_width(width);
    ctx.begin_path();
    let mut pen = false;
    for p in pts {
        match proj.project(Vec3::new(p.x, 0.002, p.y)) {
            Some(q) if pen => ctx.line_to(q.x as f64, q.y as f64),
            Some(q) => {
                ctx.move_to(q.x as f64, q.y as f64);
                pen = true;
            }
            None => pen = false,
        }
    }
    ctx.stroke();
}

/// Soft elliptical shadow under the character: joints flattened onto the ground.
pub fn shadow(ctx: &Ctx, proj: &Projector, joints: &[Vec3]) {
    let centre = joints.iter().fold(Vec3::ZERO, |a, b| a + *b) / joints.len().max(1) as f32;
    let c = Vec3::new(centre.x, 0.0, centre.z);
    for (r, alpha) in [(0.45f32, 0.06), (0.32, 0.08), (0.2, 0.1)] {
        let pts: Vec<_> = (0..24)
            .filter_map(|k| {
                let a = k as f32 / 24.0 * std::f32::consts::TAU;
                proj.project(c + Vec3::new(r * a.cos(), 0.0, r * a.sin()))
            })
            .collect();
        if pts.len() < 3 {
            continue;
        }
        ctx.set_fill_style_str(&format!("rgba(0,0,0,{alpha})"));
        ctx.begin_path();
        ctx.move_to(pts[0].x as f64, pts[0].y as f64);
        for p in &pts[1..] {
            ctx.line_to(p.x as f64, p.y as f64);
        }
        ctx.close_path();
        ctx.fill();
    }
}

/// Bones in depth order, left and right sides in the palette's colours.
pub fn skeleton(ctx: &Ctx, proj: &Projector, sk: &Skeleton, joints: &[Vec3], colour: usize) {
    let (l, r, c) = PALETTE[colour % PALETTE.len()];
    ctx.set_line_cap("round");
    for b in bones(sk, joints, proj) {
        let width = (24.0 / b.a.depth.max(0.5)).clamp(1.5, 8.0) as f64;
        ctx.set_stroke_style_str(match b.side {
            Side::Left => l,
            Side::Right => r,
            Side::Centre => c,
        });
        ctx.set_line_width(width);
        ctx.begin_path();
        ctx.move_to(b.a.x as f64, b.a.y as f64);
        ctx.line_to(b.b.x as f64, b.b.y as f64);
        ctx.stroke();
    }
}
