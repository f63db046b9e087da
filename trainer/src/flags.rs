//! Parsers for the command-line flags' values: each refuses a value the run cannot use (not a
//! number, out of range, a size the machine cannot hold) before anything is read or allocated.
//! clap names the flag in its error ("invalid value 'NaN' for '--lr <LR>': …").

use clap::builder::RangedU64ValueParser;

/// The largest count a size flag takes unless it has a bound of its own below (epochs, frames,
/// rollouts per epoch, clips): small enough that no product of two counts overflows.
pub const MAX_COUNT: u64 = 1_000_000;
/// Characters simulated side by side (`--envs`, `--episodes`, `--walks`): 100 × the paper's 100;
/// each holds its decoder activations, some 50 KB.
pub const MAX_CHARACTERS: u64 = 10_000;
/// MVAE batch rows (`--batch-size`; the paper: 64), each with its activations at every rollout step.
pub const MAX_BATCH: u64 = 16_384;
/// Rollout steps per sample (`--rollout`; the paper: 8).
pub const MAX_ROLLOUT: u64 = 256;
/// A policy layer's width (`--hidden`), as policy files may have it.
pub const MAX_WIDTH: u64 = mvae::controller::policy::MAX_WIDTH as u64;
/// Transition pairs per kind (`--transition-pairs`, default 30; each searches every frame pair of
/// two clips) and blend frames (`--transition-window`, default 15).
pub const MAX_TRANSITION_PAIRS: u64 = 300;
pub const MAX_TRANSITION_WINDOW: u64 = 120;
/// Frames of one `generate` take (an hour at 30 fps), and of all its takes together (each frame
/// is kept until the files are written, about 1 KB with 21 joints).
pub const MAX_GENERATED_FRAMES: u64 = 108_000;
pub const MAX_GENERATED_TOTAL: u64 = 1_000_000;

fn number(s: &str) -> Result<f32, String> {
    let v: f32 = s.trim().parse().map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s} is not a finite number"))
    }
}

/// A finite number above 0.
pub fn positive(s: &str) -> Result<f32, String> {
    number(s).and_then(|v| if v > 0.0 { Ok(v) } else { Err(format!("{v} is not above 0")) })
}

/// A finite number, 0 or more.
pub fn non_negative(s: &str) -> Result<f32, String> {
    number(s).and_then(|v| if v >= 0.0 { Ok(v) } else { Err(format!("{v} is below 0")) })
}

/// A finite number above 0 and at most 1 (learning rates, discounts).
pub fn unit(s: &str) -> Result<f32, String> {
    positive(s).and_then(|v| if v <= 1.0 { Ok(v) } else { Err(format!("{v} is above 1")) })
}

/// Minutes: a finite number above 0.
pub fn minutes(s: &str) -> Result<f64, String> {
    positive(s).map(f64::from)
}

/// A whole number from 1 to [`MAX_COUNT`].
pub fn count() -> RangedU64ValueParser<usize> {
    count_to(MAX_COUNT)
}

/// A whole number from 1 to `max`.
pub fn count_to(max: u64) -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(1..=max)
}

/// A whole number from 0 to [`MAX_COUNT`] (where 0 means none, or all: said by the flag).
pub fn count_or_zero() -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(0..=MAX_COUNT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::builder::TypedValueParser;

    #[test]
    fn numbers_that_cannot_work_are_refused_with_the_value() {
        for bad in ["NaN", "inf", "-inf", "1e39", "x", ""] {
            assert!(positive(bad).is_err() && non_negative(bad).is_err(), "{bad}");
        }
        assert_eq!(positive("0.5"), Ok(0.5));
        assert!(positive("0").unwrap_err().contains("not above 0"));
        assert!(non_negative("-1").unwrap_err().contains("below 0"));
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(unit("2").is_err() && unit("0").is_err());
        assert_eq!(unit("0.99"), Ok(0.99));
        assert!(minutes("-1").is_err() && minutes("NaN").is_err());
    }

    #[test]
    fn counts_are_bounded() {
        let cmd = clap::Command::new("t");
        let arg = clap::Arg::new("n");
        let parse = |p: RangedU64ValueParser<usize>, s: &str| p.parse_ref(&cmd, Some(&arg), std::ffi::OsStr::new(s));
        assert_eq!(parse(count(), "64").unwrap(), 64);
        for bad in ["0", "1000000000", "-3", "1.5"] {
            assert!(parse(count(), bad).is_err(), "{bad}");
        }
        assert_eq!(parse(count_or_zero(), "0").unwrap(), 0);
        assert!(parse(count_to(MAX_WIDTH), "4096").is_ok() && parse(count_to(MAX_WIDTH), "4097").is_err());
    }
}
