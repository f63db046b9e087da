//! Canvas 2D drawing of the ground, shadows and skeletons.

use crate::render::{bones, Projector};
use crate::skeleton::{Side, Skeleton};
use glam::{Vec2, Vec3};
use web_sys::CanvasRenderingContext2d as Ctx;

/// Character colours, RGB: (left side, right side, centre).
pub const PALETTE: [([u8; 3], [u8; 3], [u8; 3]); 8] = [
    ([0x1f, 0x77, 0xb4], [0xd6, 0x27, 0x28], [0x55, 0x55, 0x55]),
    ([0x2c, 0xa0, 0x2c], [0xff, 0x7f, 0x0e], [0x5a, 0x5a, 0x5a]),
    ([0x94, 0x67, 0xbd], [0x8c, 0x56, 0x4b], [0x5a, 0x5a, 0x5a]),
    ([0x17, 0xbe, 0xcf], [0xe3, 0x77, 0xc2], [0x5a, 0x5a, 0x5a]),
    ([0x3a, 0x6f, 0xd8], [0xe0, 0x54, 0x4b], [0x5a, 0x5a, 0x5a]),
    ([0x4c, 0xaf, 0x50], [0xff, 0xb3, 0x00], [0x5a, 0x5a, 0x5a]),
    ([0x7e, 0x57, 0xc2], [0xa1, 0x88, 0x7f], [0x5a, 0x5a, 0x5a]),
    ([0x26, 0xa6, 0x9a], [0xec, 0x40, 0x7a], [0x5a, 0x5a, 0x5a]),
];

/// A palette colour as CSS, scaled by `shade` (1: as is, less: darker).
pub fn css(rgb: [u8; 3], shade: f32) -> String {
    let [r, g, b] = rgb.map(|c| (c as f32 * shade).round().clamp(0.0, 255.0) as u8);
    format!("rgb({r},{g},{b})")
}

/// The character's volume (m): capsule radii of limbs and of the trunk, and the head's.
const LIMB_RADIUS: f32 = 0.05;
const TRUNK_RADIUS: f32 = 0.1;
const HEAD_RADIUS: f32 = 0.11;
/// How much darker the farthest bone is than the nearest (depth cue).
const DEPTH_SHADE: f32 = 0.35;

pub fn clear(ctx: &Ctx, w: f64, h: f64) {
    ctx.set_fill_style_str("#f7f7f4");
    ctx.fill_rect(0.0, 0.0, w, h);
}

/// Ground grid of 1 m cells around `centre`, fading with distance. Lines of equal fade share one
/// stroke: the canvas rasterises in software without a GPU, where each stroke has a fixed cost.
pub fn ground(ctx: &Ctx, proj: &Projector, centre: Vec2, half: i32) {
    let c = Vec2::new(centre.x.round(), centre.y.round());
    let h = half as f32;
    ctx.set_line_width(1.0);
    for i in 0..=half {
        let alpha = 0.35 * (1.0 - (i as f64 / half as f64)).max(0.15);
        ctx.set_stroke_style_str(&format!("rgba(0,0,0,{alpha:.3})"));
        ctx.begin_path();
        let offsets = [i as f32, -(i as f32)];
        for &f in &offsets[..if i == 0 { 1 } else { 2 }] {
            path_segment(ctx, proj, Vec3::new(c.x + f, 0.0, c.y - h), Vec3::new(c.x + f, 0.0, c.y + h));
            path_segment(ctx, proj, Vec3::new(c.x - h, 0.0, c.y + f), Vec3::new(c.x + h, 0.0, c.y + f));
        }
        ctx.stroke();
    }
}

fn path_segment(ctx: &Ctx, proj: &Projector, a: Vec3, b: Vec3) {
    if let (Some(a), Some(b)) = (proj.project(a), proj.project(b)) {
        ctx.move_to(a.x as f64, a.y as f64);
        ctx.line_to(b.x as f64, b.y as f64);
    }
}

/// A polyline on the ground (trajectories), world (x, z) points.
pub fn ground_path(ctx: &Ctx, proj: &Projector, pts: &[Vec2], colour: &str, width: f64) {
    ground_paths(ctx, proj, [pts], colour, width);
}

/// Several ground polylines in one stroke (e.g. the MPC's sampled rollouts).
pub fn ground_paths<'a>(ctx: &Ctx, proj: &Projector, paths: impl IntoIterator<Item = &'a [Vec2]>, colour: &str, width: f64) {
    ctx.set_stroke_style_str(colour);
    ctx.set_line_width(width);
    ctx.begin_path();
    for pts in paths {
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
    }
    ctx.stroke();
}

/// Dots of `radius` px on the ground points `pts` (world x, z).
pub fn ground_dots(ctx: &Ctx, proj: &Projector, pts: impl IntoIterator<Item = Vec2>, colour: &str, radius: f64) {
    ctx.set_fill_style_str(colour);
    ctx.begin_path();
    for p in pts {
        if let Some(q) = proj.project(Vec3::new(p.x, 0.002, p.y)) {
            ctx.move_to(q.x as f64 + radius, q.y as f64);
            let _ = ctx.arc(q.x as f64, q.y as f64, radius, 0.0, std::f64::consts::TAU);
        }
    }
    ctx.fill();
}

/// An arrow on the ground from `from` to `to` (world x, z), 2 px wide with a head.
pub fn ground_arrow(ctx: &Ctx, proj: &Projector, from: Vec2, to: Vec2, colour: &str) {
    let d = to - from;
    let side = Vec2::new(-d.y, d.x) * 0.15;
    let base = to - d * 0.25;
    ground_path(ctx, proj, &[from, to], colour, 2.0);
    let head: Vec<_> = [to, base + side, base - side].iter().filter_map(|p| proj.project(Vec3::new(p.x, 0.004, p.y))).collect();
    if head.len() == 3 {
        ctx.set_fill_style_str(colour);
        polyline(ctx, head.iter().map(|p| (p.x as f64, p.y as f64)));
        ctx.close_path();
        ctx.fill();
    }
}

/// Soft shadow under the character: stacked translucent discs below the joints' centre.
pub fn shadow(ctx: &Ctx, proj: &Projector, joints: &[Vec3]) {
    let centre = joints.iter().fold(Vec3::ZERO, |a, b| a + *b) / joints.len().max(1) as f32;
    for (r, alpha) in [(0.45f32, 0.06), (0.32, 0.08), (0.2, 0.1)] {
        ground_marker(ctx, proj, Vec2::new(centre.x, centre.z), r, &format!("rgba(0,0,0,{alpha})"));
    }
}

/// Start a path through canvas points (the caller strokes or fills it), skipping points within
/// 1.5 px of the last one kept (the last point is always kept): zoomed-out trajectories have many
/// sub-pixel segments, and the software rasteriser's cost for a stroke grows with their count.
fn polyline(ctx: &Ctx, pts: impl IntoIterator<Item = (f64, f64)>) {
    ctx.begin_path();
    let mut kept: Option<(f64, f64)> = None;
    let mut skipped = None;
    for (x, y) in pts {
        match kept {
            None => ctx.move_to(x, y),
            Some((kx, ky)) if (x - kx).powi(2) + (y - ky).powi(2) < 1.5 * 1.5 => {
                skipped = Some((x, y));
                continue;
            }
            Some(_) => ctx.line_to(x, y),
        }
        kept = Some((x, y));
        skipped = None;
    }
    if let Some((x, y)) = skipped {
        ctx.line_to(x, y);
    }
}

/// The character as capsules in depth order (limbs in the palette's side colours, a thicker trunk)
/// and a head, nearer parts brighter.
pub fn skeleton(ctx: &Ctx, proj: &Projector, sk: &Skeleton, joints: &[Vec3], colour: usize) {
    let (l, r, c) = PALETTE[colour % PALETTE.len()];
    let bones = bones(sk, joints, proj);
    let depth = |b: &crate::render::Bone| 0.5 * (b.a.depth + b.b.depth);
    let (near, far) = bones.iter().fold((f32::MAX, f32::MIN), |(n, f), b| (n.min(depth(b)), f.max(depth(b))));
    let shade = |d: f32| 1.0 - DEPTH_SHADE * ((d - near) / (far - near).max(0.05)).clamp(0.0, 1.0);
    let head = (0..sk.len()).find(|&j| sk.names[j].to_lowercase().contains("head"));
    let is_neck_or_head = |j: usize| Some(j) == head || sk.names[j].to_lowercase().contains("neck");
    ctx.set_line_cap("round");
    for b in &bones {
        let (rgb, radius) = match b.side {
            Side::Left => (l, LIMB_RADIUS),
            Side::Right => (r, LIMB_RADIUS),
            Side::Centre if is_neck_or_head(b.joint) => (c, LIMB_RADIUS),
            Side::Centre => (c, TRUNK_RADIUS),
        };
        ctx.set_stroke_style_str(&css(rgb, shade(depth(b))));
        ctx.set_line_width((2.0 * proj.pixels(radius, depth(b))).max(1.5) as f64);
        ctx.begin_path();
        ctx.move_to(b.a.x as f64, b.a.y as f64);
        ctx.line_to(b.b.x as f64, b.b.y as f64);
        ctx.stroke();
    }
    // The head joint is at the base of the skull: the head's centre is a radius above it.
    if let Some(p) = head.and_then(|h| proj.project(joints[h] + Vec3::Y * HEAD_RADIUS)) {
        ctx.set_fill_style_str(&css(c, shade(p.depth)));
        ctx.begin_path();
        let _ = ctx.arc(p.x as f64, p.y as f64, proj.pixels(HEAD_RADIUS, p.depth).max(2.0) as f64, 0.0, std::f64::consts::TAU);
        ctx.fill();
    }
}

/// A filled disc on the ground (targets, shadows).
pub fn ground_marker(ctx: &Ctx, proj: &Projector, at: Vec2, radius: f32, colour: &str) {
    let pts: Vec<_> = (0..32)
        .filter_map(|k| {
            let a = k as f32 / 32.0 * std::f32::consts::TAU;
            proj.project(Vec3::new(at.x + radius * a.cos(), 0.003, at.y + radius * a.sin()))
        })
        .collect();
    if pts.len() < 3 {
        return;
    }
    ctx.set_fill_style_str(colour);
    polyline(ctx, pts.iter().map(|p| (p.x as f64, p.y as f64)));
    ctx.close_path();
    ctx.fill();
}

/// World polygons filled in one colour with one fill (visited sectors, wall faces); a polygon
/// with a corner behind the camera is left out.
pub fn polygons<P: IntoIterator<Item = Vec3>>(ctx: &Ctx, proj: &Projector, polys: impl IntoIterator<Item = P>, colour: &str) {
    ctx.set_fill_style_str(colour);
    ctx.begin_path();
    for poly in polys {
        let pts: Option<Vec<_>> = poly.into_iter().map(|p| proj.project(p)).collect();
        let Some(pts) = pts else { continue };
        for (k, q) in pts.iter().enumerate() {
            if k == 0 {
                ctx.move_to(q.x as f64, q.y as f64);
            } else {
                ctx.line_to(q.x as f64, q.y as f64);
            }
        }
        ctx.close_path();
    }
    ctx.fill();
}

/// Top-down plot of ground paths (world x, z), scaled to fit; `series` are (points, colour), drawn
/// in order. Plot lines are 1 px wide: without a GPU the canvas draws those as hairlines, which cost
/// a fraction of wider strokes on the cores the MPC workers plan on.
pub fn top_down(ctx: &Ctx, w: f64, h: f64, series: &[(&[Vec2], &str)]) {
    ctx.set_fill_style_str("#fff");
    ctx.fill_rect(0.0, 0.0, w, h);
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for (pts, _) in series {
        for p in pts.iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    if lo.x > hi.x {
        return;
    }
    let span = (hi - lo).max_element().max(2.0);
    let centre = (lo + hi) * 0.5;
    let scale = (w.min(h) * 0.9) / span as f64;
    // World x to the right, z upwards on the plot.
    let map = |p: Vec2| (w / 2.0 + (p.x - centre.x) as f64 * scale, h / 2.0 - (p.y - centre.y) as f64 * scale);
    // Grid every 1 m (10 m for large plots) over the visible range, in one stroke.
    ctx.set_stroke_style_str("rgba(0,0,0,0.07)");
    ctx.set_line_width(1.0);
    let step = if span > 40.0 { 10.0 } else { 1.0 };
    let (hw, hh) = ((w / 2.0 / scale) as f32, (h / 2.0 / scale) as f32);
    ctx.begin_path();
    let mut gx = ((centre.x - hw) / step).floor() * step;
    while gx <= centre.x + hw {
        let (x, _) = map(Vec2::new(gx, centre.y));
        ctx.move_to(x, 0.0);
        ctx.line_to(x, h);
        gx += step;
    }
    let mut gz = ((centre.y - hh) / step).floor() * step;
    while gz <= centre.y + hh {
        let (_, y) = map(Vec2::new(centre.x, gz));
        ctx.move_to(0.0, y);
        ctx.line_to(w, y);
        gz += step;
    }
    ctx.stroke();
    for (pts, colour) in series {
        ctx.set_stroke_style_str(colour);
        polyline(ctx, pts.iter().filter(|p| p.is_finite()).map(|p| map(*p)));
        ctx.stroke();
    }
    ctx.set_fill_style_str("#666");
    ctx.set_font("12px sans-serif");
    let _ = ctx.fill_text(&format!("{span:.0} m across"), 8.0, h - 8.0);
}

/// Time series plot: `series[k]` is one line (values in 0..1), newest last; 1 px lines as in
/// [`top_down`].
pub fn time_series(ctx: &Ctx, w: f64, h: f64, series: &[Vec<f32>], colours: &[&str], names: &[String], label: &str) {
    ctx.set_fill_style_str("#fff");
    ctx.fill_rect(0.0, 0.0, w, h);
    ctx.set_stroke_style_str("rgba(0,0,0,0.1)");
    ctx.set_line_width(1.0);
    ctx.begin_path();
    for k in 0..=4 {
        let y = h - 20.0 - (h - 30.0) * k as f64 / 4.0;
        ctx.move_to(30.0, y);
        ctx.line_to(w, y);
    }
    ctx.stroke();
    let n = series.iter().map(|s| s.len()).max().unwrap_or(0).max(2);
    for (s, colour) in series.iter().zip(colours.iter().cycle()) {
        ctx.set_stroke_style_str(colour);
        polyline(
            ctx,
            s.iter()
                .enumerate()
                .map(|(i, v)| (30.0 + (w - 30.0) * i as f64 / (n - 1) as f64, h - 20.0 - (h - 30.0) * v.clamp(0.0, 1.0) as f64)),
        );
        ctx.stroke();
    }
    ctx.set_fill_style_str("#666");
    ctx.set_font("12px sans-serif");
    let _ = ctx.fill_text("1", 12.0, 16.0);
    let _ = ctx.fill_text("0", 12.0, h - 16.0);
    let _ = ctx.fill_text(label, 36.0, h - 4.0);
    // The legend along the top right: a swatch and a name per series.
    let mut x = w - 8.0;
    for (k, name) in names.iter().enumerate().rev() {
        let colour = colours[k % colours.len()];
        // About 7 px a character at 12 px (no text metrics in this build of web-sys).
        let width = 7.0 * name.len() as f64;
        x -= width + 22.0;
        ctx.set_fill_style_str(colour);
        ctx.fill_rect(x, 6.0, 12.0, 12.0);
        ctx.set_fill_style_str("#444");
        let _ = ctx.fill_text(name, x + 16.0, 16.0);
    }
}

/// Distributions over bins `bin` wide from 0 (the last open-ended), as outlined bars on one axis
/// in percent: `series` are (fractions per bin, colour, legend), the x axis labelled in `unit`.
pub fn histograms(ctx: &Ctx, w: f64, h: f64, series: &[(&[f64], &str, &str)], bin: f32, unit: &str) {
    let (left, bottom, top) = (36.0, 22.0, 10.0);
    ctx.set_fill_style_str("#fff");
    ctx.fill_rect(0.0, 0.0, w, h);
    let bins = series.iter().map(|s| s.0.len()).max().unwrap_or(1).max(1);
    let peak = series.iter().flat_map(|s| s.0.iter()).fold(0.01f64, |m, v| m.max(*v));
    let (x, y) = (|k: usize| left + (w - left - 8.0) * k as f64 / bins as f64, |v: f64| h - bottom - (h - bottom - top) * v / peak);
    ctx.set_fill_style_str("#666");
    ctx.set_font("12px sans-serif");
    for k in (0..=bins).step_by(4) {
        let _ = ctx.fill_text(&format!("{}", k as f32 * bin), x(k) - 4.0, h - 6.0);
    }
    let _ = ctx.fill_text(&format!("{:.0} %", 100.0 * peak), 2.0, top + 4.0);
    let _ = ctx.fill_text(unit, w - 48.0, h - 6.0);
    for (i, (fractions, colour, legend)) in series.iter().enumerate() {
        ctx.set_stroke_style_str(colour);
        ctx.set_line_width(2.0);
        ctx.begin_path();
        ctx.move_to(x(0), y(0.0));
        for (k, f) in fractions.iter().enumerate() {
            ctx.line_to(x(k), y(*f));
            ctx.line_to(x(k + 1), y(*f));
        }
        ctx.line_to(x(fractions.len()), y(0.0));
        ctx.stroke();
        ctx.set_fill_style_str(colour);
        let _ = ctx.fill_text(legend, w - 220.0, top + 14.0 + 16.0 * i as f64);
    }
}

/// Colour of `t` in 0..1 on a perceptual dark-blue → green → yellow scale (viridis, 5 stops).
fn viridis(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let (i, f) = ((x as usize).min(3), x - (x as usize).min(3) as f32);
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * f) as u8)
}

/// A heat map of `values` (`cols` per row, row 0 at the top) over `rect`, scaled to its own
/// range, a colour bar with that range at its right, and a crosshair on the `hover` (column, row).
pub fn heatmap(ctx: &Ctx, rect: (f64, f64, f64, f64), values: &[f32], cols: usize, hover: Option<(usize, usize)>) {
    let (x, y, w, h) = rect;
    let rows = values.len() / cols;
    let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let t = |v: f32| (v - lo) / (hi - lo).max(1e-6);
    let (cw, ch) = (w / cols as f64, h / rows as f64);
    for (i, v) in values.iter().enumerate() {
        ctx.set_fill_style_str(&css(viridis(t(*v)), 1.0));
        // Cells overlap by a pixel's fraction so no seams show between them.
        ctx.fill_rect(x + (i % cols) as f64 * cw, y + (i / cols) as f64 * ch, cw + 0.5, ch + 0.5);
    }
    let bar = x + w + 10.0;
    for k in 0..64 {
        ctx.set_fill_style_str(&css(viridis(1.0 - k as f32 / 63.0), 1.0));
        ctx.fill_rect(bar, y + h * k as f64 / 64.0, 12.0, h / 64.0 + 0.5);
    }
    label(ctx, bar + 16.0, y + 10.0, &format!("{hi:.0}"));
    label(ctx, bar + 16.0, y + h, &format!("{lo:.0}"));
    if let Some((c, r)) = hover {
        ctx.set_stroke_style_str("#fff");
        ctx.set_line_width(1.0);
        ctx.stroke_rect(x + c as f64 * cw, y + r as f64 * ch, cw, ch);
    }
}

/// An upward arrow centred at (x, y): the character's facing on a root-space plot.
pub fn facing_arrow(ctx: &Ctx, x: f64, y: f64, size: f64) {
    ctx.set_fill_style_str("#fff");
    ctx.set_stroke_style_str("#222");
    ctx.set_line_width(1.0);
    ctx.begin_path();
    ctx.move_to(x, y - size);
    ctx.line_to(x + size * 0.5, y + size * 0.6);
    ctx.line_to(x - size * 0.5, y + size * 0.6);
    ctx.close_path();
    ctx.fill();
    ctx.stroke();
}

/// Plot text, 12 px grey.
pub fn label(ctx: &Ctx, x: f64, y: f64, text: &str) {
    ctx.set_fill_style_str("#555");
    ctx.set_font("12px sans-serif");
    let _ = ctx.fill_text(text, x, y);
}
