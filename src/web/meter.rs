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

/// Steps per second over the last second of the page's clock, up to the latest step. A stall
/// inside that second counts: a rate taken from the first to the last step in the window left out
/// a stall at its start, so a busy page that kept 22 steps/s could read near 30.
#[derive(Clone, Debug, Default)]
pub struct StepRate {
    times: VecDeque<f64>,
    first: Option<f64>,
}

/// Window of the rate (ms).
const RATE_WINDOW_MS: f64 = 1000.0;

impl StepRate {
    pub fn record(&mut self, now_ms: f64) {
        self.first.get_or_insert(now_ms);
        self.times.push_back(now_ms);
        while self.times.front().is_some_and(|t| now_ms - t >= RATE_WINDOW_MS) {
            self.times.pop_front();
        }
    }

    /// Steps in the window over its length; in the first second, over the time since the first step.
    pub fn per_second(&self) -> f64 {
        let (Some(first), Some(last)) = (self.first, self.times.back()) else { return 0.0 };
        let since = last - first;
        if since >= RATE_WINDOW_MS {
            self.times.len() as f64 * 1000.0 / RATE_WINDOW_MS
        } else if since > 0.0 {
            (self.times.len() - 1) as f64 * 1000.0 / since
        } else {
            0.0
        }
    }
}
