//! Adam (Kingma & Ba) as one fused in-place loop over a flat parameter buffer.
//!
//! The gradient arrives in parts (one per shard of the batch, see `backprop`); they are added in
//! order inside the update loop, so summing them costs no extra pass over memory. The loop is
//! split over rayon's threads in fixed chunks: every element is updated on its own, so the result
//! does not depend on the split.

use rayon::prelude::*;

pub struct Adam {
    /// First and second moment estimates, one each per parameter.
    pub m: Vec<f32>,
    pub v: Vec<f32>,
    /// Number of updates done (for bias correction).
    pub step: u64,
    /// The denominator's ε (PyTorch's 1e-8; the authors' PPO sets 1e-5).
    pub eps: f32,
}

/// The moments' decay rates: PyTorch's defaults, which both the MVAE and the PPO code use.
const BETA1: f32 = 0.9;
const BETA2: f32 = 0.999;

/// Elements per parallel chunk: large enough to amortise scheduling, small enough to balance.
const CHUNK: usize = 1 << 15;
/// Elements whose summed gradient is kept on the stack at once.
const BLOCK: usize = 512;

impl Adam {
    pub fn new(num_params: usize) -> Self {
        Self { m: vec![0.0; num_params], v: vec![0.0; num_params], eps: 1e-8, step: 0 }
    }

    /// One update of `params` with learning rate `lr` and the gradient `scale · Σ grads[k]`
    /// (`scale` clips a gradient's norm without another pass over it).
    pub fn step(&mut self, params: &mut [f32], grads: &[&[f32]], lr: f32, scale: f32) {
        assert!(params.len() == self.m.len() && grads.iter().all(|g| g.len() == params.len()), "adam: sizes");
        self.step += 1;
        let t = self.step as i32;
        let (b1, b2, eps) = (BETA1, BETA2, self.eps);
        let step = lr / (1.0 - b1.powi(t));
        let inv_c2 = 1.0 / (1.0 - b2.powi(t));
        params.par_chunks_mut(CHUNK).zip(self.m.par_chunks_mut(CHUNK)).zip(self.v.par_chunks_mut(CHUNK)).enumerate().for_each(
            |(c, ((p, m), v))| {
                // The summed gradient of a block, then the update: both loops vectorise.
                let mut g = [0f32; BLOCK];
                for (b, ((p, m), v)) in p.chunks_mut(BLOCK).zip(m.chunks_mut(BLOCK)).zip(v.chunks_mut(BLOCK)).enumerate() {
                    let at = c * CHUNK + b * BLOCK;
                    let g = &mut g[..p.len()];
                    g.copy_from_slice(&grads[0][at..at + p.len()]);
                    for part in &grads[1..] {
                        g.iter_mut().zip(&part[at..at + p.len()]).for_each(|(g, x)| *g += x);
                    }
                    if scale != 1.0 {
                        g.iter_mut().for_each(|g| *g *= scale);
                    }
                    for (((p, m), v), g) in p.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g.iter()) {
                        *m = b1 * *m + (1.0 - b1) * g;
                        *v = b2 * *v + (1.0 - b2) * g * g;
                        *p -= step * *m / ((*v * inv_c2).sqrt() + eps);
                    }
                }
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_a_quadratic() {
        let mut x = vec![3.0f32, -2.0];
        let mut opt = Adam::new(2);
        for _ in 0..2000 {
            // Gradient of Σ x² in two parts that must be added.
            let g = x.clone();
            opt.step(&mut x, &[&g, &g], 0.01, 1.0);
        }
        assert!(x.iter().all(|a| a.abs() < 1e-2), "{x:?}");
    }

    #[test]
    fn one_step_matches_the_formula() {
        let mut x = vec![1.0f32; 70_000];
        let g = vec![0.5f32; 70_000];
        let mut opt = Adam::new(x.len());
        opt.step(&mut x, &[&g], 0.1, 1.0);
        // First step: m̂ = g, v̂ = g², so the update is lr · g / (|g| + eps) = lr.
        assert!(x.iter().all(|v| (v - 0.9).abs() < 1e-6), "{}", x[69_999]);
        assert_eq!(opt.step, 1);
    }
}
