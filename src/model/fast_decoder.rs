//! The MVAE decoder for inference on plain `f32` slices, with a register-blocked matmul that uses
//! wasm simd128 in the browser (chosen over candle by measurement, see DEVELOPERS.md) and the
//! `gemm` crate's kernels natively ([`F32Layer`]).
//! Same maths as [`crate::model::Decoder`]: stacked experts, blended per layer by the gate.
//!
//! Two shortcuts serve sampling-based control, both exact: a previous pose shared by the whole
//! batch ([`Condition::Shared`]) enters the first layers once instead of per row, and
//! [`FastDecoder::root_velocities`] computes only the root-velocity outputs of the last layer.
//! The same kernel runs the policy critic's value maps (`crate::controller::policy::ValueMap`).
//!
//! The decoder's structure is generic over its [`Layer`]s: f32 ([`PackedLayer`]) for every pose
//! that is shown or applied, 16-bit integers ([`Int16Layer`], twice the multiply-adds per
//! simd128 instruction) for the MPC's rollouts, where only the ranking of candidates matters.

use super::mvae::{Decoder, MvaeConfig, RawLayer};
use super::shape::{Activation, DecoderShape, LayerShape, Part};
use crate::pose::PoseLayout;

// Four f32 lanes (`V`), eight i16 (`W`) and four i32 sums (`I`), for each target below. Safety of
// their `unsafe` loads and stores: `p` points at as many readable (for `store`, writable) elements
// as the value holds, at any alignment; `load_splat` reads one `f32`, `splat_pair` two `i16`.
#[cfg(target_arch = "wasm32")]
mod lanes {
    use core::arch::wasm32::*;
    pub type V = v128;
    /// `a + b · c`. The relaxed-simd build (the page's MPC workers, where the browser has it)
    /// fuses this into one instruction: V8 is limited by instructions issued here, not by
    /// arithmetic, and the fused form ran the decoder 1.26× faster (DEVELOPERS.md).
    #[inline(always)]
    pub fn madd(a: V, b: V, c: V) -> V {
        #[cfg(target_feature = "relaxed-simd")]
        return f32x4_relaxed_madd(b, c, a);
        #[cfg(not(target_feature = "relaxed-simd"))]
        f32x4_add(a, f32x4_mul(b, c))
    }
    /// 16 bytes: `load` (four `f32`) and `load_w` (eight `i16`) are one instruction.
    #[inline(always)]
    pub unsafe fn load16<T>(p: *const T) -> v128 {
        v128_load(p.cast())
    }
    /// 4 bytes in every lane: `load_splat` (one `f32`) and `splat_pair` (two `i16`).
    #[inline(always)]
    pub unsafe fn splat4<T>(p: *const T) -> v128 {
        v128_load32_splat(p.cast())
    }
    pub use {load16 as load, load16 as load_w, splat4 as load_splat, splat4 as splat_pair};
    #[inline(always)]
    pub unsafe fn store(p: *mut f32, v: V) {
        v128_store(p as *mut v128, v)
    }
    #[inline(always)]
    pub fn mul(a: V, b: V) -> V {
        f32x4_mul(a, b)
    }
    /// Eight `i16` (weights, or an input pair repeated) and four `i32` sums.
    pub type W = v128;
    pub type I = v128;
    #[inline(always)]
    pub fn zero() -> I {
        i32x4_splat(0)
    }
    /// `acc + (a₀b₀ + a₁b₁, …)`: pairs of 16-bit products summed into 32-bit lanes (one
    /// `i32x4.dot_i16x8_s`: 8 multiply-adds where `f32x4` does 4).
    #[inline(always)]
    pub fn dot_add(acc: I, a: W, b: W) -> I {
        i32x4_add(acc, i32x4_dot_i16x8(a, b))
    }
    #[inline(always)]
    pub fn to_f32(v: I) -> V {
        f32x4_convert_i32x4(v)
    }
}

/// The same four lanes with SSE, part of every x86-64 CPU, for native use (the trainer's
/// evaluation, tests): plain `[f32; 4]` arithmetic did not vectorise and ran 4× slower.
#[cfg(target_arch = "x86_64")]
mod lanes {
    use core::arch::x86_64::*;
    pub type V = __m128;
    #[inline(always)]
    pub fn madd(a: V, b: V, c: V) -> V {
        // SAFETY: SSE is in the x86-64 baseline.
        unsafe { _mm_add_ps(a, _mm_mul_ps(b, c)) }
    }
    #[inline(always)]
    pub unsafe fn load(p: *const f32) -> V {
        _mm_loadu_ps(p)
    }
    #[inline(always)]
    pub unsafe fn load_splat(p: *const f32) -> V {
        _mm_load1_ps(p)
    }
    #[inline(always)]
    pub unsafe fn store(p: *mut f32, v: V) {
        _mm_storeu_ps(p, v)
    }
    #[inline(always)]
    pub fn mul(a: V, b: V) -> V {
        // SAFETY: SSE2 is in the x86-64 baseline, as for every function here.
        unsafe { _mm_mul_ps(a, b) }
    }
    pub type W = __m128i;
    pub type I = __m128i;
    #[inline(always)]
    pub fn zero() -> I {
        unsafe { _mm_setzero_si128() }
    }
    #[inline(always)]
    pub fn dot_add(acc: I, a: W, b: W) -> I {
        unsafe { _mm_add_epi32(acc, _mm_madd_epi16(a, b)) }
    }
    #[inline(always)]
    pub unsafe fn load_w(p: *const i16) -> W {
        _mm_loadu_si128(p as *const __m128i)
    }
    #[inline(always)]
    pub unsafe fn splat_pair(p: *const i16) -> W {
        _mm_set1_epi32((p as *const i32).read_unaligned())
    }
    #[inline(always)]
    pub fn to_f32(v: I) -> V {
        unsafe { _mm_cvtepi32_ps(v) }
    }
}

/// Portable lanes for other hosts.
#[cfg(not(any(target_arch = "wasm32", target_arch = "x86_64")))]
mod lanes {
    pub type V = [f32; 4];
    #[inline(always)]
    pub fn madd(a: V, b: V, c: V) -> V {
        [a[0] + b[0] * c[0], a[1] + b[1] * c[1], a[2] + b[2] * c[2], a[3] + b[3] * c[3]]
    }
    #[inline(always)]
    pub unsafe fn load(p: *const f32) -> V {
        (p as *const V).read_unaligned()
    }
    #[inline(always)]
    pub unsafe fn load_splat(p: *const f32) -> V {
        [*p; 4]
    }
    #[inline(always)]
    pub unsafe fn store(p: *mut f32, v: V) {
        (p as *mut V).write_unaligned(v)
    }
    #[inline(always)]
    pub fn mul(a: V, b: V) -> V {
        [a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]]
    }
    pub type W = [i16; 8];
    pub type I = [i32; 4];
    #[inline(always)]
    pub fn zero() -> I {
        [0; 4]
    }
    #[inline(always)]
    pub fn dot_add(acc: I, a: W, b: W) -> I {
        std::array::from_fn(|k| acc[k] + a[2 * k] as i32 * b[2 * k] as i32 + a[2 * k + 1] as i32 * b[2 * k + 1] as i32)
    }
    #[inline(always)]
    pub unsafe fn load_w(p: *const i16) -> W {
        (p as *const W).read_unaligned()
    }
    #[inline(always)]
    pub unsafe fn splat_pair(p: *const i16) -> W {
        let (a, b) = (*p, *p.add(1));
        [a, b, a, b, a, b, a, b]
    }
    #[inline(always)]
    pub fn to_f32(v: I) -> V {
        v.map(|x| x as f32)
    }
}

use lanes::*;

/// Columns per weight panel: two vectors.
const NR: usize = 8;
/// Rows per register block. V8 maps simd128 onto the 16 x86-64 vector registers and loads all
/// of a step's broadcasts before using them: 4 × 2 accumulators, two weight vectors and four
/// broadcasts fit; a 6 × 2 block spilled to the stack and ran at two thirds of this speed.
const MR: usize = 4;

/// The f32 layers of this build's decoder: `gemm`'s natively ([`GemmLayer`]), the register-blocked
/// kernel in wasm ([`PackedLayer`]), each the faster where it runs.
#[cfg(not(target_arch = "wasm32"))]
pub type F32Layer = GemmLayer;
#[cfg(target_arch = "wasm32")]
pub type F32Layer = PackedLayer;

/// The arithmetic of a decoder: [`PackedLayer`] (f32) or [`Int16Layer`] (16-bit integers,
/// for the MPC's rollouts, which only rank latents; the applied step stays f32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    #[default]
    F32,
    Int16,
}

/// What every layer kind keeps of a dense layer besides its weights: inputs, output columns, and
/// the bias padded with zeros to a multiple of [`NR`], the width of the layer's output rows.
pub struct Shape {
    inn: usize,
    cols: usize,
    bias: Vec<f32>,
}

impl Shape {
    fn of(l: &RawLayer) -> Self {
        let (inn, cols) = (l.in_dim, l.bias.len());
        let mut bias = l.bias.clone();
        bias.resize(cols.div_ceil(NR) * NR, 0.0);
        Self { inn, cols, bias }
    }

    fn panels(&self) -> usize {
        self.bias.len() / NR
    }

    /// What every `forward_partial` call must satisfy.
    fn check_partial(&self, x: &[f32], xs: usize, rows: usize, inputs: usize, base: &[f32]) {
        assert!(inputs <= self.inn && inputs <= xs && base.len() == self.bias.len());
        assert!(rows == 0 || x.len() >= (rows - 1) * xs + inputs, "input of {} numbers for {rows} rows of {inputs}", x.len());
    }
}

/// A dense layer `y = b + x · W` as the decoder runs it.
pub trait Layer: Sized {
    fn new(l: &RawLayer) -> Self;
    fn shape(&self) -> &Shape;
    /// `y = base + x [rows, inputs] · W[..inputs]`, where `x`'s rows are `xs ≥ inputs` apart:
    /// only the first `inputs` rows of `W`, added to `base` (one row of `width`).
    fn forward_partial(&self, x: &[f32], xs: usize, rows: usize, inputs: usize, base: &[f32], y: &mut Vec<f32>);

    fn inn(&self) -> usize {
        self.shape().inn
    }
    /// Output columns, and the row width of the outputs (padded to a multiple of [`NR`]).
    fn cols(&self) -> usize {
        self.shape().cols
    }
    fn width(&self) -> usize {
        self.shape().bias.len()
    }
    fn bias(&self) -> &[f32] {
        &self.shape().bias
    }
    /// `y [rows, width] = x [rows, inn] · W + b`.
    fn forward(&self, x: &[f32], xs: usize, rows: usize, y: &mut Vec<f32>) {
        self.forward_partial(x, xs, rows, self.inn(), self.bias(), y)
    }
}

/// One layer call's register blocks: `block::<M>(p, b, base, y, w)` writes rows
/// `b · MR .. b · MR + M` of panel `p`'s [`NR`] output columns, its accumulators in registers:
/// `base` is that panel's `NR` numbers of the row added to every output, `y` the block's first
/// output, its rows `w` apart.
trait Blocks {
    /// # Safety
    /// `p` and `b` must be a panel and a row block of the call, `M` the rows that block has, and
    /// `base`, `y` and `w` as [`run_blocks`] gives them.
    unsafe fn block<const M: usize>(&self, p: usize, b: usize, base: *const f32, y: *mut f32, w: usize);
}

/// `y [rows, width] = base + the call`, every panel × row block of it. Panels outermost: one
/// panel (inn × NR, ≤ 9.2 KB in f32) stays in L1 while every row block reads it; all of the
/// packed rows (≤ 240 KB at B = 200) stay in L2.
fn run_blocks(k: &impl Blocks, shape: &Shape, rows: usize, base: &[f32], y: &mut Vec<f32>) {
    let w = shape.bias.len();
    y.clear();
    y.resize(rows * w, 0.0);
    let (base, y) = (base.as_ptr(), y.as_mut_ptr());
    for p in 0..shape.panels() {
        for b in 0..rows.div_ceil(MR) {
            // SAFETY: p < panels and b < blocks, so base + p · NR .. + NR lies in `base` (of
            // width w, as check_partial asserts) and y's rows b · MR .. b · MR + M in `y`; the
            // match gives block b's row count.
            unsafe {
                let (base, y) = (base.add(p * NR), y.add(b * MR * w + p * NR));
                match MR.min(rows - b * MR) {
                    4 => k.block::<4>(p, b, base, y, w),
                    3 => k.block::<3>(p, b, base, y, w),
                    2 => k.block::<2>(p, b, base, y, w),
                    _ => k.block::<1>(p, b, base, y, w),
                }
            }
        }
    }
}

/// A dense layer with `W [inn, cols]` packed in panels of [`NR`] columns, each panel `[inn, NR]`
/// contiguous so the inner loop reads memory in order. Columns are padded with zeros to a
/// multiple of `NR`; outputs keep that padded width.
pub struct PackedLayer {
    shape: Shape,
    panels: Vec<f32>,
}

impl Layer for PackedLayer {
    fn new(l: &RawLayer) -> Self {
        let shape = Shape::of(l);
        let (inn, cols) = (shape.inn, shape.cols);
        let mut panels = vec![0.0; shape.panels() * inn * NR];
        for i in 0..inn {
            for c in 0..cols {
                panels[(c / NR) * inn * NR + i * NR + c % NR] = l.weight[i * cols + c];
            }
        }
        Self { shape, panels }
    }

    fn shape(&self) -> &Shape {
        &self.shape
    }

    fn forward_partial(&self, x: &[f32], xs: usize, rows: usize, inputs: usize, base: &[f32], y: &mut Vec<f32>) {
        self.shape.check_partial(x, xs, rows, inputs, base);
        // x rearranged in blocks of MR rows, interleaved so that a block's column i is MR
        // consecutive floats; missing rows of the last block are zeros.
        let mut packed = vec![0.0; rows.div_ceil(MR) * inputs * MR];
        for r in 0..rows {
            let dst = &mut packed[(r / MR) * inputs * MR + r % MR..];
            for (i, v) in x[r * xs..r * xs + inputs].iter().enumerate() {
                dst[i * MR] = *v;
            }
        }
        run_blocks(&F32Blocks { x: &packed, inputs, layer: self }, &self.shape, rows, base, y);
    }
}

struct F32Blocks<'a> {
    x: &'a [f32],
    inputs: usize,
    layer: &'a PackedLayer,
}

impl Blocks for F32Blocks<'_> {
    /// `y[k, 0..NR] = base + Σ_i x[i, k] · panel[i, 0..NR]`.
    #[inline(always)]
    unsafe fn block<const M: usize>(&self, p: usize, b: usize, base: *const f32, y: *mut f32, w: usize) {
        // SAFETY: block b of the packed rows holds inputs × MR floats, panel p inn × NR ≥
        // inputs × NR.
        let inn = self.layer.shape.inn;
        let mut x = self.x.as_ptr().add(b * self.inputs * MR);
        let mut panel = self.layer.panels.as_ptr().add(p * inn * NR);
        let bias = [load(base), load(base.add(4))];
        let mut acc = [bias; M];
        for _ in 0..self.inputs {
            let w0 = load(panel);
            let w1 = load(panel.add(4));
            for (k, a) in acc.iter_mut().enumerate() {
                let s = load_splat(x.add(k));
                a[0] = madd(a[0], s, w0);
                a[1] = madd(a[1], s, w1);
            }
            x = x.add(MR);
            panel = panel.add(NR);
        }
        for (k, a) in acc.iter().enumerate() {
            store(y.add(k * w), a[0]);
            store(y.add(k * w + 4), a[1]);
        }
    }
}

/// A dense layer through the `gemm` crate, for native builds: its kernels use the CPU's widest
/// vectors with fused multiply-adds (AVX2 or AVX-512, chosen at run time), where [`PackedLayer`]
/// has wasm's 128-bit lanes; at the trainer's batches that decodes about twice the rows per second
/// (DEVELOPERS.md). Same padding and output width as [`PackedLayer`].
#[cfg(not(target_arch = "wasm32"))]
pub struct GemmLayer {
    shape: Shape,
    /// `W [inn, cols]`, row major.
    weight: Vec<f32>,
}

#[cfg(not(target_arch = "wasm32"))]
impl Layer for GemmLayer {
    fn new(l: &RawLayer) -> Self {
        Self { shape: Shape::of(l), weight: l.weight.clone() }
    }

    fn shape(&self) -> &Shape {
        &self.shape
    }

    fn forward_partial(&self, x: &[f32], xs: usize, rows: usize, inputs: usize, base: &[f32], y: &mut Vec<f32>) {
        self.shape.check_partial(x, xs, rows, inputs, base);
        let (w, cols) = (self.width(), self.shape.cols);
        y.clear();
        for _ in 0..rows {
            y.extend_from_slice(base);
        }
        if inputs == 0 {
            return;
        }
        crate::matmul::matmul(rows, cols, inputs, y, w, true, x, xs, false, &self.weight, cols, false);
    }
}

/// A dense layer in 16-bit integers: each column's weights scaled by their own quantum (per
/// output channel), each row of inputs by its own (per row, at every call), both to at most `q`
/// in magnitude, with `q` chosen so that no sum of products overflows `i32`. Panels of [`NR`]
/// columns hold the inputs in pairs, a column's two weights adjacent, as `i32x4.dot_i16x8_s`
/// multiplies and adds them. Same padding and output width as [`PackedLayer`].
pub struct Int16Layer {
    shape: Shape,
    /// Per panel, per pair of inputs: `NR × 2` weights.
    panels: Vec<i16>,
    /// Each column's quantum (the padded columns' is 0).
    quantum: Vec<f32>,
    q: f32,
}

impl Layer for Int16Layer {
    fn new(l: &RawLayer) -> Self {
        let shape = Shape::of(l);
        let (inn, cols, pairs) = (shape.inn, shape.cols, shape.inn.div_ceil(2));
        // 2 · pairs products of at most q² each: ⌊√(i32::MAX / (2 · pairs))⌋ (2,675 for the
        // decoder's ~300 inputs: 11.4 bits of each number, where the ranking needs far fewer).
        let q = ((i32::MAX as f64 / (2 * pairs.max(1)) as f64).sqrt().floor()).min(i16::MAX as f64) as f32;
        let mut quantum = vec![0.0; shape.panels() * NR];
        for (c, s) in quantum.iter_mut().enumerate().take(cols) {
            let m = (0..inn).map(|i| l.weight[i * cols + c].abs()).fold(0.0, f32::max);
            *s = if m > 0.0 { m / q } else { 0.0 };
        }
        let mut panels = vec![0i16; shape.panels() * pairs * NR * 2];
        for i in 0..inn {
            for c in 0..cols {
                let v = if quantum[c] > 0.0 { (l.weight[i * cols + c] / quantum[c]).round_ties_even() } else { 0.0 };
                panels[((c / NR) * pairs + i / 2) * NR * 2 + (c % NR) * 2 + i % 2] = v as i16;
            }
        }
        Self { shape, panels, quantum, q }
    }

    fn shape(&self) -> &Shape {
        &self.shape
    }

    fn forward_partial(&self, x: &[f32], xs: usize, rows: usize, inputs: usize, base: &[f32], y: &mut Vec<f32>) {
        self.shape.check_partial(x, xs, rows, inputs, base);
        // Rows quantised and packed in blocks of MR: per pair of inputs, MR rows' pairs in turn
        // (an odd last input pairs with 0). A row with a non-finite number gets a NaN quantum, so
        // its outputs are NaN as in f32 (a diverged rollout must not look finite).
        let used = inputs.div_ceil(2);
        let blocks = rows.div_ceil(MR);
        let mut packed = vec![0i16; blocks * used * MR * 2];
        let mut row_quantum = vec![0.0f32; blocks * MR];
        for r in 0..rows {
            let row = &x[r * xs..r * xs + inputs];
            let m = row.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            let s = if !row.iter().all(|v| v.is_finite()) {
                f32::NAN
            } else if m > 0.0 {
                m / self.q
            } else {
                0.0
            };
            row_quantum[r] = s;
            let dst = &mut packed[(r / MR) * used * MR * 2 + (r % MR) * 2..];
            if s > 0.0 {
                // Ties to even: wasm's `f32.nearest`, where `round` is a libm call.
                let inv = 1.0 / s;
                for (i, v) in row.iter().enumerate() {
                    dst[(i / 2) * MR * 2 + i % 2] = (v * inv).round_ties_even() as i16;
                }
            }
        }
        run_blocks(&Int16Blocks { x: &packed, used, row_quantum: &row_quantum, layer: self }, &self.shape, rows, base, y);
    }
}

struct Int16Blocks<'a> {
    x: &'a [i16],
    /// Pairs of inputs in each packed row.
    used: usize,
    row_quantum: &'a [f32],
    layer: &'a Int16Layer,
}

impl Blocks for Int16Blocks<'_> {
    /// `y[k, 0..NR] = base + quantum · row_quantum[k] · Σ_pairs x[pair, k] · panel[pair]`.
    #[inline(always)]
    unsafe fn block<const M: usize>(&self, p: usize, b: usize, base: *const f32, y: *mut f32, w: usize) {
        // SAFETY: block b of the packed rows holds used × MR pairs, panel p pairs ≥ used of NR × 2
        // weights, `quantum` width ≥ p · NR + NR numbers, `row_quantum` blocks × MR.
        let l = self.layer;
        let mut x = self.x.as_ptr().add(b * self.used * MR * 2);
        let mut panel = l.panels.as_ptr().add(p * l.shape.inn.div_ceil(2) * NR * 2);
        let quantum = l.quantum.as_ptr().add(p * NR);
        let row_quantum = self.row_quantum.as_ptr().add(b * MR);
        let mut acc = [[zero(); 2]; M];
        for _ in 0..self.used {
            let w0 = load_w(panel);
            let w1 = load_w(panel.add(8));
            for (k, a) in acc.iter_mut().enumerate() {
                let s = splat_pair(x.add(2 * k));
                a[0] = dot_add(a[0], s, w0);
                a[1] = dot_add(a[1], s, w1);
            }
            x = x.add(MR * 2);
            panel = panel.add(NR * 2);
        }
        let (q0, q1, b0, b1) = (load(quantum), load(quantum.add(4)), load(base), load(base.add(4)));
        for (k, a) in acc.iter().enumerate() {
            let r = load_splat(row_quantum.add(k));
            store(y.add(k * w), madd(b0, mul(to_f32(a[0]), r), q0));
            store(y.add(k * w + 4), madd(b1, mul(to_f32(a[1]), r), q1));
        }
    }
}

/// ELU, `e^x − 1` below zero. Branch-free and without a libm call so that the loop vectorises
/// (a scalar `exp` per negative activation was 5% of the decoder's time).
fn elu(v: &mut [f32]) {
    for x in v {
        *x = if *x < 0.0 { exp_neg(*x) - 1.0 } else { *x };
    }
}

/// `e^x` for `x ≤ 0` to about 2e-7 relative: `2^n · e^r` with `n` the nearest integer to
/// `x · log2 e`, `r = x − n ln 2` (ln 2 in two parts, so `r` is exact) and a degree-7 Taylor
/// polynomial for `e^r`, `|r| ≤ 0.35`.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75; // 16 significant bits: n · LN2_HI is exact
    const LN2_LO: f32 = 1.428_606_8e-6;
    const C: [f32; 8] = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0, 1.0 / 5040.0];
    // Below −87 the result is under f32's smallest normal; clamping keeps 2^n's exponent valid.
    let x = x.max(-87.0);
    let n = (x * std::f32::consts::LOG2_E).round_ties_even();
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = C.iter().rev().fold(0.0, |acc, c| acc * r + c);
    p * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

/// The previous poses (normalised) a decoder step is conditioned on.
#[derive(Clone, Copy, Debug)]
pub enum Condition<'a> {
    /// One pose representation per row, `B × X` (X = F without motion types).
    Rows(&'a [f32]),
    /// One pose representation `X` for every row, as at the first step of MPC rollouts.
    Shared(&'a [f32]),
}

/// What one layer's input is made of, for one decoder call: the parts' sources and the previous
/// layer's output, `rows` of it, `stride` apart.
struct Sources<'a> {
    cond: Condition<'a>,
    z: &'a [f32],
    previous: &'a [f32],
    stride: usize,
    batch: usize,
}

impl Sources<'_> {
    /// Rows of the given parts side by side.
    fn gather(&self, parts: &[(Part, usize, usize)]) -> Vec<f32> {
        let n: usize = parts.iter().map(|p| p.2).sum();
        let mut out = Vec::with_capacity(self.batch * n);
        for r in 0..self.batch {
            for &(p, _, w) in parts {
                out.extend_from_slice(match (p, self.cond) {
                    (Part::Latent, _) => &self.z[r * w..(r + 1) * w],
                    (Part::Condition, Condition::Rows(c)) => &c[r * w..(r + 1) * w],
                    (Part::Condition, Condition::Shared(c)) => c,
                    (Part::Previous, _) => &self.previous[r * self.stride..r * self.stride + w],
                });
            }
        }
        out
    }
}

pub struct FastDecoder<L = PackedLayer> {
    pub config: MvaeConfig,
    shape: DecoderShape,
    gate: Vec<L>,
    experts: Vec<L>,
    /// The last expert layer's root-velocity columns only.
    root: L,
}

impl<L: Layer> FastDecoder<L> {
    pub fn new(d: &Decoder) -> candle_core::Result<Self> {
        let (gate, experts) = d.raw_layers()?;
        let (e, f) = (d.shape.experts, d.shape.pose_size());
        let last = experts.last().ok_or_else(|| candle_core::Error::msg("a decoder without expert layers"))?;
        let keep: Vec<usize> = (0..e).flat_map(|ex| PoseLayout::ROOT_VELOCITY.map(move |j| ex * f + j)).collect();
        let root = RawLayer {
            weight: (0..last.in_dim).flat_map(|i| keep.iter().map(move |&c| last.weight[i * e * f + c])).collect(),
            bias: keep.iter().map(|&c| last.bias[c]).collect(),
            in_dim: last.in_dim,
        };
        let pack = |ls: &[RawLayer]| ls.iter().map(L::new).collect();
        Ok(Self { config: d.config.clone(), shape: d.shape.clone(), gate: pack(&gate), experts: pack(&experts), root: L::new(&root) })
    }

    /// Next pose representations `B × X` and blending coefficients `B × E` (all row major, normalised space).
    pub fn forward(&self, cond: Condition, z: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>) {
        self.run(cond, z, batch, self.experts.last().expect("checked in new"))
    }

    /// The root-velocity features of the next poses, `B × 3` (normalised space): the same
    /// numbers as [`FastDecoder::forward`]'s first columns at a small part of the last layer's cost.
    pub fn root_velocities(&self, cond: Condition, z: &[f32], batch: usize) -> Vec<f32> {
        self.run(cond, z, batch, &self.root).0
    }

    /// The gate's coefficients, then the expert stack with `last` as its last layer.
    fn run(&self, cond: Condition, z: &[f32], batch: usize, last: &L) -> (Vec<f32>, Vec<f32>) {
        let (s, e) = (&self.shape, self.shape.experts);
        let (mut h, mut y) = (Vec::new(), Vec::new());
        let mut stride = 0;
        for (k, l) in self.gate.iter().enumerate() {
            self.layer(l, &s.gate, k, &Sources { cond, z, previous: &h, stride, batch }, &mut y);
            if s.gate[k].activation == Activation::Elu {
                elu(&mut y);
            }
            (h, stride) = (std::mem::take(&mut y), l.width());
        }
        let mut gates = Vec::with_capacity(batch * e);
        for row in h.chunks_exact(stride) {
            let g = &row[..e];
            let m = g.iter().copied().fold(f32::MIN, f32::max);
            let s: f32 = g.iter().map(|v| (v - m).exp()).sum();
            gates.extend(g.iter().map(|v| (v - m).exp() / s));
        }
        // Experts, blended per layer.
        let n = self.experts.len();
        let mut h = Vec::new();
        for (k, l) in self.experts.iter().enumerate() {
            let l = if k + 1 == n { last } else { l };
            let src = Sources { cond, z, previous: &h, stride: s.expert_layers[k.max(1) - 1].outputs, batch };
            self.layer(l, &s.expert_layers, k, &src, &mut y);
            h = blend_rows(&y, l, &gates, e);
            if s.expert_layers[k].activation == Activation::Elu {
                elu(&mut h);
            }
        }
        (h, gates)
    }

    /// Layer `k` of `stack` on its parts. A part alone is read in place; a shared condition that
    /// ends the input enters once, as the base row that the other parts' product is added to.
    fn layer(&self, l: &L, stack: &[LayerShape], k: usize, src: &Sources, y: &mut Vec<f32>) {
        let parts = self.shape.columns(stack, k);
        let batch = src.batch;
        match (parts.as_slice(), src.cond) {
            ([(Part::Latent, _, w)], _) => l.forward(src.z, *w, batch, y),
            ([(Part::Previous, _, _)], _) => l.forward(src.previous, src.stride, batch, y),
            ([(Part::Condition, _, w)], Condition::Rows(c)) => l.forward(c, *w, batch, y),
            ([rest @ .., (Part::Condition, at, _)], Condition::Shared(c)) => {
                let mut base = Vec::new();
                l.forward(&[&vec![0.0; *at][..], c].concat(), at + c.len(), 1, &mut base);
                if rest.is_empty() {
                    *y = base.repeat(batch);
                } else {
                    l.forward_partial(&src.gather(rest), *at, batch, *at, &base, y);
                }
            }
            _ => l.forward(&src.gather(&parts), l.inn(), batch, y),
        }
    }
}

/// `out[r] = Σ_e gates[r, e] · y[r, e-th expert's columns]` for the stacked outputs `y` of `l`.
fn blend_rows(y: &[f32], l: &impl Layer, gates: &[f32], e: usize) -> Vec<f32> {
    let o = l.cols() / e;
    let mut out = vec![0.0; gates.len() / e * o];
    for (r, dst) in out.chunks_exact_mut(o).enumerate() {
        for ex in 0..e {
            let g = gates[r * e + ex];
            for (d, s) in dst.iter_mut().zip(&y[r * l.width() + ex * o..][..o]) {
                *d += g * s;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn exp_neg_matches_libm() {
        for k in 0..=20_000 {
            let x = -(k as f32) * 0.005; // 0 down to −100
            let (got, want) = (super::exp_neg(x), x.exp());
            // Below −87 the clamp returns e^−87 ≈ 1.6e−38 instead of smaller numbers.
            assert!((got - want).abs() <= 2e-7 * want + 1.7e-38, "exp({x}) = {want}, got {got}");
        }
    }
}
