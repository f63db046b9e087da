//! Live readouts of the cells: rolling means over the last seconds and control-step rates.

use std::collections::VecDeque;

/// Mean of the last `window` values.
#[derive(Clone, Debug)]
pub struct Rolling {
    window: usize,
    values: VecDeque<f32>,
    sum: f64,
}

impl Rolling {
    pub fn new(window: usize) -> Self {
        Self { window, values: VecDeque::with_capacity(window + 1), sum: 0.0 }
    }

    pub fn push(&mut self, v: f32) {
        self.values.push_back(v);
        self.sum += v as f64;
        if self.values.len() > self.window {
            self.sum -= self.values.pop_front().unwrap_or(0.0) as f64;
        }
    }

    /// None before the first value.
    pub fn mean(&self) -> Option<f32> {
        (!self.values.is_empty()).then(|| (self.sum / self.values.len() as f64) as f32)
    }

    pub fn clear(&mut self) {
        self.values.clear();
        self.sum = 0.0;
    }
}

/// Steps per second over the last second of the page's clock.
#[derive(Clone, Debug, Default)]
pub struct StepRate(VecDeque<f64>);

/// Window of the rate (ms).
const RATE_WINDOW_MS: f64 = 1000.0;

impl StepRate {
    pub fn record(&mut self, now_ms: f64) {
        self.0.push_back(now_ms);
        while self.0.front().is_some_and(|t| now_ms - t > RATE_WINDOW_MS) {
            self.0.pop_front();
        }
    }

    pub fn per_second(&self) -> f64 {
        match (self.0.front(), self.0.back()) {
            (Some(a), Some(b)) if b > a => (self.0.len() - 1) as f64 * 1000.0 / (b - a),
            _ => 0.0,
        }
    }
}
