//! Value function cell (paper Figure 6): the Target critic for the character's current pose over
//! a grid of target positions around it (root space, facing up), and the timed Target critic over
//! target distance × remaining time. Each map is one batched critic call on the decoder's kernel
//! ([`ValueMap`]).

use crate::controller::policy::ValueMap;
use crate::task::{Target, TimedTarget};
use crate::web::{draw, js_err, now_ms, policy_for, Model, PolicyFile};
use glam::Vec2;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

/// Grid points per side (the paper's plots are about this fine).
const CELLS: usize = 41;
/// The target map spans ±HALF metres around the character (±40 ft).
const HALF: f32 = 12.0;
/// The timed map: target straight ahead at 0–MAX_DISTANCE metres, 0–the task's budget seconds.
const MAX_DISTANCE: f32 = 20.0;

/// A panel of the canvas: its rectangle (x, y, w, h).
type Rect = (f64, f64, f64, f64);

/// A refresh under way: the pose it is for and the values computed so far.
struct Pending {
    pose: Vec<f32>,
    marker: Vec2,
    map: Vec<f32>,
    timed_map: Vec<f32>,
    ms: f64,
}

#[wasm_bindgen]
pub struct ValueFunctionCell {
    target: ValueMap,
    timed: Option<ValueMap>,
    max_time: f32,
    map: Vec<f32>,
    timed_map: Vec<f32>,
    /// The character's current target in its root space.
    marker: Vec2,
    hover: Option<(usize, usize, usize)>,
    pending: Option<Pending>,
    refresh_ms: f64,
    refreshes: u64,
}

/// The two panels side by side, square, with room for their colour bars and labels.
/// Tick labels of a map: `x` under its left edge, middle and right edge, `y` beside its top,
/// middle and bottom (right of the map).
fn ticks(ctx: &CanvasRenderingContext2d, r: Rect, x: [String; 3], y: [String; 3]) {
    let (left, top, w, h) = r;
    let width = |t: &str| 6.5 * t.chars().count() as f64;
    for (k, t) in x.iter().enumerate() {
        let at = left + w * k as f64 / 2.0 - width(t) * k as f64 / 2.0;
        draw::label(ctx, at, top + h + 14.0, t);
    }
    for (k, t) in y.iter().enumerate() {
        draw::label(ctx, left + w + 4.0, top + 10.0 + (h - 12.0) * k as f64 / 2.0, t);
    }
}

fn panels(w: f64, h: f64) -> [Rect; 2] {
    let side = (h - 50.0).min(w / 2.0 - 90.0);
    [(30.0, 24.0, side, side), (w / 2.0 + 30.0, 24.0, side, side)]
}

/// Row-major grid point under (x, y) in `r`, if any.
fn cell_at(r: Rect, x: f64, y: f64) -> Option<(usize, usize)> {
    let (c, row) = ((x - r.0) / r.2 * CELLS as f64, (y - r.1) / r.3 * CELLS as f64);
    (c >= 0.0 && row >= 0.0 && c < CELLS as f64 && row < CELLS as f64).then_some((c as usize, row as usize))
}

/// Grid coordinates: column `c`, row `r` (0 at the top) → a fraction 0..1 along the axis.
fn frac(i: usize) -> f32 {
    i as f32 / (CELLS - 1) as f32
}

/// The target map's root-space target (x left, y forward) at a grid point: facing up, left left.
fn map_target(c: usize, r: usize) -> Vec2 {
    Vec2::new(HALF - 2.0 * HALF * frac(c), HALF - 2.0 * HALF * frac(r))
}

/// The timed map's (distance, seconds left) at a grid point: distance to the right, time up.
fn timed_point(c: usize, r: usize, max_time: f32) -> (f32, f32) {
    (MAX_DISTANCE * frac(c), max_time * (1.0 - frac(r)))
}

#[wasm_bindgen]
impl ValueFunctionCell {
    #[wasm_bindgen(constructor)]
    pub fn new(model: &Model, target: &PolicyFile) -> Result<ValueFunctionCell, JsError> {
        Ok(ValueFunctionCell {
            target: ValueMap::new(&*policy_for::<Target>(target, &model.0, None)?).map_err(js_err)?,
            timed: None,
            max_time: TimedTarget::default().max_budget,
            map: Vec::new(),
            timed_map: Vec::new(),
            marker: Vec2::ZERO,
            hover: None,
            pending: None,
            refresh_ms: 0.0,
            refreshes: 0,
        })
    }

    /// The timed Target policy, whose critic the right panel shows.
    pub fn set_timed(&mut self, model: &Model, timed: &PolicyFile) -> Result<(), JsError> {
        self.timed = Some(ValueMap::new(&*policy_for::<TimedTarget>(timed, &model.0, None)?).map_err(js_err)?);
        Ok(())
    }

    /// Start evaluating both critics for `pose` (feature units); `target` is the character's own
    /// target in its root space, marked on the map. [`ValueFunctionCell::work`] computes it in
    /// slices, so that no frame of the page waits for a whole map.
    pub fn refresh(&mut self, pose: &[f32], target: &[f32]) {
        let marker = Vec2::new(target[0], target[1]);
        self.pending = Some(Pending { pose: pose.to_vec(), marker, map: Vec::new(), timed_map: Vec::new(), ms: 0.0 });
    }

    /// Evaluate up to `points` more grid points of the refresh under way; true when that
    /// completed it (the maps then show it).
    pub fn work(&mut self, points: usize) -> bool {
        let Some(p) = &mut self.pending else { return false };
        let t0 = now_ms();
        let n = CELLS * CELLS;
        let slice = |done: usize| done..(done + points).min(n);
        if p.map.len() < n {
            let features: Vec<f32> = slice(p.map.len()).flat_map(|i| map_target(i % CELLS, i / CELLS).to_array()).collect();
            p.map.extend(self.target.values(&p.pose, &features));
        } else if let Some(timed) = &self.timed {
            let features: Vec<f32> = slice(p.timed_map.len())
                .flat_map(|i| {
                    let (d, t) = timed_point(i % CELLS, i / CELLS, self.max_time);
                    [0.0, d, t]
                })
                .collect();
            p.timed_map.extend(timed.values(&p.pose, &features));
        }
        p.ms += now_ms() - t0;
        if p.map.len() < n || (self.timed.is_some() && p.timed_map.len() < n) {
            return false;
        }
        let p = self.pending.take().expect("a refresh under way");
        (self.map, self.timed_map, self.marker, self.refresh_ms) = (p.map, p.timed_map, p.marker, p.ms);
        self.refreshes += 1;
        true
    }

    /// Whether a refresh is under way.
    pub fn pending(&self) -> bool {
        self.pending.is_some()
    }

    /// Milliseconds of computing the last refresh took (both critics, 2 × 41 × 41 evaluations).
    pub fn refresh_ms(&self) -> f64 {
        self.refresh_ms
    }

    pub fn refreshes(&self) -> f64 {
        self.refreshes as f64
    }

    /// Pointer at canvas pixel (x, y) of a `w × h` canvas: remembers the grid point for the
    /// crosshair and describes it (empty off the maps).
    pub fn hover(&mut self, x: f64, y: f64, w: f64, h: f64) -> String {
        let p = panels(w, h);
        self.hover = (0..2).find_map(|k| cell_at(p[k], x, y).map(|(c, r)| (k, c, r)));
        match self.hover {
            Some((0, c, r)) if !self.map.is_empty() => {
                let t = map_target(c, r);
                // "1.2 m to the right", not "-1.2 m left".
                let side = if t.x >= 0.0 { "left" } else { "right" };
                let along = if t.y >= 0.0 { "ahead" } else { "behind" };
                format!("target {:.1} m to the {side}, {:.1} m {along}: value {:.1}", t.x.abs(), t.y.abs(), self.map[r * CELLS + c])
            }
            Some((1, c, r)) if !self.timed_map.is_empty() => {
                let (d, t) = timed_point(c, r, self.max_time);
                format!(
                    "target {:.1} m ({:.0} ft) ahead, {:.1} s left: value {:.1}",
                    d,
                    d / crate::task::FOOT,
                    t,
                    self.timed_map[r * CELLS + c]
                )
            }
            _ => String::new(),
        }
    }

    pub fn draw(&mut self, ctx: &CanvasRenderingContext2d, width: f64, height: f64) {
        ctx.set_fill_style_str("#fff");
        ctx.fill_rect(0.0, 0.0, width, height);
        let [a, b] = panels(width, height);
        let hover = |k: usize| self.hover.filter(|h| h.0 == k).map(|h| (h.1, h.2));
        if !self.map.is_empty() {
            draw::heatmap(ctx, a, &self.map, CELLS, hover(0));
            // The character at the centre facing up, and its current target.
            let to_px = |p: Vec2| (a.0 + a.2 * (0.5 - p.x / (2.0 * HALF)) as f64, a.1 + a.3 * (0.5 - p.y / (2.0 * HALF)) as f64);
            let (cx, cy) = to_px(Vec2::ZERO);
            draw::facing_arrow(ctx, cx, cy, 14.0);
            if self.marker.abs().max_element() < HALF {
                let (tx, ty) = to_px(self.marker);
                ctx.set_stroke_style_str("#d62728");
                ctx.set_line_width(2.0);
                ctx.stroke_rect(tx - 4.0, ty - 4.0, 8.0, 8.0);
            }
            draw::label(
                ctx,
                a.0,
                a.1 - 8.0,
                &format!("Target critic: target within ±{HALF:.0} m (±{:.0} ft), character facing up", HALF / crate::task::FOOT),
            );
            let m = |v: f32, side: &str| format!("{v:.0} m {side}");
            ticks(ctx, a, [m(HALF, "left"), "0".into(), m(HALF, "right")], [m(HALF, "ahead"), "0".into(), m(HALF, "behind")]);
        }
        if self.timed.is_none() {
            draw::label(ctx, b.0, b.1 + 20.0, "the timed Target policy is not loaded");
        } else if !self.timed_map.is_empty() {
            draw::heatmap(ctx, b, &self.timed_map, CELLS, hover(1));
            draw::label(
                ctx,
                b.0,
                b.1 - 8.0,
                &format!("timed Target critic: distance 0–{MAX_DISTANCE:.0} m → , time left 0–{:.0} s ↑", self.max_time),
            );
            let (d, t) = (MAX_DISTANCE, self.max_time);
            ticks(
                ctx,
                b,
                ["0 m".into(), format!("{:.0} m", d / 2.0), format!("{d:.0} m")],
                [format!("{t:.0} s"), format!("{:.0} s", t / 2.0), "0 s".into()],
            );
        }
    }
}
