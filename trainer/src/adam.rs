//! Adam (Kingma & Ba) as one fused in-place loop per parameter.
//!
//! `candle_nn::AdamW` builds a dozen temporary tensors per parameter per step, which measured about
//! half of a small MVAE step; this updates the parameter storage directly with `m` and `v` kept as
//! plain vectors.

use candle_core::{CpuStorage, InplaceOp2, Layout, Result, Var};
use candle_core::backprop::GradStore;
use std::sync::Mutex;

pub struct Adam {
    params: Vec<Var>,
    state: Vec<Moments>,
    pub beta1: f32,
    pub beta2: f32,
    pub eps: f32,
    /// Number of updates done (for bias correction).
    pub step: u64,
}

struct Moments {
    m: Mutex<Vec<f32>>,
    v: Mutex<Vec<f32>>,
}

struct Update<'a> {
    moments: &'a Moments,
    lr: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    /// Bias corrections 1 − βᵗ.
    c1: f32,
    c2: f32,
}

impl InplaceOp2 for Update<'_> {
    fn name(&self) -> &'static str {
        "adam-update"
    }

    fn cpu_fwd(&self, param: &mut CpuStorage, pl: &Layout, grad: &CpuStorage, gl: &Layout) -> Result<()> {
        let (CpuStorage::F32(p), CpuStorage::F32(g)) = (param, grad) else {
            candle_core::bail!("adam: only f32 parameters are supported")
        };
        let (Some((p0, p1)), Some((g0, g1))) = (pl.contiguous_offsets(), gl.contiguous_offsets()) else {
            candle_core::bail!("adam: parameters and gradients must be contiguous")
        };
        let (p, g) = (&mut p[p0..p1], &g[g0..g1]);
        let mut m = self.moments.m.lock().unwrap();
        let mut v = self.moments.v.lock().unwrap();
        let step = self.lr / self.c1;
        let inv_c2 = 1.0 / self.c2;
        for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            *m = self.beta1 * *m + (1.0 - self.beta1) * g;
            *v = self.beta2 * *v + (1.0 - self.beta2) * g * g;
            *p -= step * *m / ((*v * inv_c2).sqrt() + self.eps);
        }
        Ok(())
    }
}

impl Adam {
    pub fn new(params: Vec<Var>) -> Self {
        let state = params
            .iter()
            .map(|p| Moments { m: Mutex::new(vec![0.0; p.elem_count()]), v: Mutex::new(vec![0.0; p.elem_count()]) })
            .collect();
        Self { params, state, beta1: 0.9, beta2: 0.999, eps: 1e-8, step: 0 }
    }

    pub fn params(&self) -> &[Var] {
        &self.params
    }

    /// One update with learning rate `lr`; parameters without a gradient are left alone.
    pub fn step(&mut self, grads: &GradStore, lr: f32) -> Result<()> {
        self.step += 1;
        let t = self.step as i32;
        for (p, s) in self.params.iter().zip(&self.state) {
            if let Some(g) = grads.get(p) {
                let op = Update {
                    moments: s,
                    lr,
                    beta1: self.beta1,
                    beta2: self.beta2,
                    eps: self.eps,
                    c1: 1.0 - self.beta1.powi(t),
                    c2: 1.0 - self.beta2.powi(t),
                };
                p.as_tensor().inplace_op2(&g.contiguous()?, &op)?;
            }
        }
        Ok(())
    }

    /// First and second moments of parameter `i`, for checkpoints.
    pub fn moments(&self, i: usize) -> (Vec<f32>, Vec<f32>) {
        (self.state[i].m.lock().unwrap().clone(), self.state[i].v.lock().unwrap().clone())
    }

    pub fn set_moments(&mut self, i: usize, m: Vec<f32>, v: Vec<f32>) {
        *self.state[i].m.lock().unwrap() = m;
        *self.state[i].v.lock().unwrap() = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};

    #[test]
    fn minimises_a_quadratic() {
        let x = Var::from_tensor(&Tensor::new(&[3.0f32, -2.0], &Device::Cpu).unwrap()).unwrap();
        let mut opt = Adam::new(vec![x.clone()]);
        for _ in 0..2000 {
            let loss = x.as_tensor().sqr().unwrap().sum_all().unwrap();
            opt.step(&loss.backward().unwrap(), 0.01).unwrap();
        }
        let v: Vec<f32> = x.as_tensor().to_vec1().unwrap();
        assert!(v.iter().all(|a| a.abs() < 1e-2), "{v:?}");
    }
}
