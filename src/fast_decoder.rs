//! The MVAE decoder for inference on plain `f32` slices, with a register-blocked matmul that uses
//! wasm simd128 in the browser (chosen over candle by measurement, see DEVELOPERS.md).
//! Same maths as [`crate::model::Decoder`]: stacked experts, blended per layer by the gate.

use crate::model::{Decoder, MvaeConfig, RawLayer};

#[cfg(target_arch = "wasm32")]
mod lanes {
    use core::arch::wasm32::*;
    pub type V = v128;
    #[inline(always)]
    pub fn splat(x: f32) -> V {
        f32x4_splat(x)
    }
    /// `a + b · c`
    #[inline(always)]
    pub fn madd(a: V, b: V, c: V) -> V {
        f32x4_add(a, f32x4_mul(b, c))
    }
    #[inline(always)]
    pub fn load(s: &[f32]) -> V {
        assert!(s.len() >= 4);
        // SAFETY: four f32 are in bounds (checked above); v128_load allows unaligned reads.
        unsafe { v128_load(s.as_ptr() as *const v128) }
    }
    #[inline(always)]
    pub fn store(s: &mut [f32], v: V) {
        assert!(s.len() >= 4);
        // SAFETY: as in `load`.
        unsafe { v128_store(s.as_mut_ptr() as *mut v128, v) }
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod lanes {
    pub type V = [f32; 4];
    #[inline(always)]
    pub fn splat(x: f32) -> V {
        [x; 4]
    }
    #[inline(always)]
    pub fn madd(a: V, b: V, c: V) -> V {
        [a[0] + b[0] * c[0], a[1] + b[1] * c[1], a[2] + b[2] * c[2], a[3] + b[3] * c[3]]
    }
    #[inline(always)]
    pub fn load(s: &[f32]) -> V {
        [s[0], s[1], s[2], s[3]]
    }
    #[inline(always)]
    pub fn store(s: &mut [f32], v: V) {
        s[..4].copy_from_slice(&v);
    }
}

use lanes::*;

/// `y[r, c] = bias[c] + Σ_i x[r, i] · w[i, c]` for `rows` rows; `w` is `[inn, cols]`.
/// Column blocks of 16 are the outer loop so that block of `w` (inn × 16, ~18 KB) stays in L1
/// while every row block uses it; 4 rows × 16 columns live in 16 vector accumulators.
pub fn matmul_bias(x: &[f32], rows: usize, inn: usize, w: &[f32], bias: &[f32], y: &mut [f32]) {
    let cols = bias.len();
    let cb = cols / 16 * 16;
    for c in (0..cb).step_by(16) {
        let mut r = 0;
        while rows - r >= 4 {
            block::<4>(x, r, inn, w, bias, c, y);
            r += 4;
        }
        while r < rows {
            block::<1>(x, r, inn, w, bias, c, y);
            r += 1;
        }
    }
    // Leftover columns (fewer than 16).
    for r in 0..rows {
        for c in cb..cols {
            let mut s = bias[c];
            for i in 0..inn {
                s += x[r * inn + i] * w[i * cols + c];
            }
            y[r * cols + c] = s;
        }
    }
}

/// Rows `r..r + N`, columns `c..c + 16`; `N` is a constant so the accumulators stay in registers.
#[inline(always)]
fn block<const N: usize>(x: &[f32], r: usize, inn: usize, w: &[f32], bias: &[f32], c: usize, y: &mut [f32]) {
    let cols = bias.len();
    let b = [load(&bias[c..]), load(&bias[c + 4..]), load(&bias[c + 8..]), load(&bias[c + 12..])];
    let mut acc = [b; N];
    let xs: [&[f32]; N] = std::array::from_fn(|k| &x[(r + k) * inn..(r + k + 1) * inn]);
    for i in 0..inn {
        let wr = &w[i * cols + c..i * cols + c + 16];
        let wv = [load(wr), load(&wr[4..]), load(&wr[8..]), load(&wr[12..])];
        for k in 0..N {
            let s = splat(xs[k][i]);
            acc[k][0] = madd(acc[k][0], s, wv[0]);
            acc[k][1] = madd(acc[k][1], s, wv[1]);
            acc[k][2] = madd(acc[k][2], s, wv[2]);
            acc[k][3] = madd(acc[k][3], s, wv[3]);
        }
    }
    for (k, a) in acc.iter().enumerate() {
        for (q, v) in a.iter().enumerate() {
            store(&mut y[(r + k) * cols + c + 4 * q..], *v);
        }
    }
}

fn elu(v: &mut [f32]) {
    for x in v {
        if *x < 0.0 {
            *x = x.exp() - 1.0;
        }
    }
}

/// Row-wise `[a, b]` concatenation into `out`.
fn concat(a: &[f32], an: usize, b: &[f32], bn: usize, rows: usize, out: &mut Vec<f32>) {
    out.clear();
    for r in 0..rows {
        out.extend_from_slice(&a[r * an..(r + 1) * an]);
        out.extend_from_slice(&b[r * bn..(r + 1) * bn]);
    }
}

pub struct FastDecoder {
    pub config: MvaeConfig,
    gate: Vec<RawLayer>,
    experts: Vec<RawLayer>,
}

impl FastDecoder {
    pub fn new(d: &Decoder) -> candle_core::Result<Self> {
        let (gate, experts) = d.raw_layers()?;
        Ok(Self { config: d.config.clone(), gate, experts })
    }

    /// Next poses `B × F` and blending coefficients `B × E` (all row major, normalised space).
    pub fn forward(&self, z: &[f32], prev: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>) {
        let (zd, f, e) = (self.config.latent_size, self.config.frame_size, self.config.num_experts);
        let mut x = Vec::new();
        concat(z, zd, prev, f, batch, &mut x);
        // Gating network.
        let mut h = x.clone();
        for (k, l) in self.gate.iter().enumerate() {
            let mut y = vec![0.0; batch * l.bias.len()];
            matmul_bias(&h, batch, l.in_dim, &l.weight, &l.bias, &mut y);
            if k < 2 {
                elu(&mut y);
            }
            h = y;
        }
        for g in h.chunks_exact_mut(e) {
            let m = g.iter().copied().fold(f32::MIN, f32::max);
            let mut s = 0.0;
            for v in g.iter_mut() {
                *v = (*v - m).exp();
                s += *v;
            }
            g.iter_mut().for_each(|v| *v /= s);
        }
        let gates = h;
        // Experts, blended per layer; z joins every layer's input.
        let mut out = Vec::new();
        for (k, l) in self.experts.iter().enumerate() {
            let o = l.bias.len() / e;
            let mut y = vec![0.0; batch * e * o];
            matmul_bias(&x, batch, l.in_dim, &l.weight, &l.bias, &mut y);
            out = vec![0.0; batch * o];
            for r in 0..batch {
                for ex in 0..e {
                    let g = gates[r * e + ex];
                    let src = &y[(r * e + ex) * o..(r * e + ex + 1) * o];
                    for (d, s) in out[r * o..(r + 1) * o].iter_mut().zip(src) {
                        *d += g * s;
                    }
                }
            }
            if k < 2 {
                elu(&mut out);
                concat(z, zd, &out, o, batch, &mut x);
            }
        }
        (out, gates)
    }
}
