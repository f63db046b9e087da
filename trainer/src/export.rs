//! The page's files from training outputs: the decoder from a checkpoint, a few clips from a dataset.

use crate::io::{distinct_outputs, write_atomic};
use anyhow::{Context, Result};
use mvae::dataset::Dataset;
use std::path::PathBuf;

/// Command-line arguments of `trainer export-model`.
#[derive(clap::Args)]
pub struct ExportModelArgs {
    #[arg(long)]
    pub checkpoint: PathBuf,
    #[arg(long, default_value = "assets/mvae.safetensors")]
    pub out: PathBuf,
    /// Store weights in f16 (half the download).
    #[arg(long)]
    pub f16: bool,
}

/// `trainer export-model`.
pub fn model(args: ExportModelArgs) -> Result<()> {
    let ExportModelArgs { checkpoint, out, f16 } = args;
    distinct_outputs(&[("--out", &out)], &[("--checkpoint", &checkpoint)])?;
    let bytes = std::fs::read(&checkpoint).with_context(|| format!("reading {}", checkpoint.display()))?;
    let model = crate::train::export_checkpoint(&bytes, f16).with_context(|| format!("exporting {}", checkpoint.display()))?;
    // What is written must load as the page loads it: a checkpoint with a missing or mis-shaped
    // decoder tensor stops here, not in the browser.
    mvae::model::MotionModel::from_bytes(&model)
        .with_context(|| format!("the model exported from {} does not load", checkpoint.display()))?;
    write_atomic(&out, &model)?;
    println!("wrote {} ({:.1} MB)", out.display(), model.len() as f64 / 1e6);
    Ok(())
}

/// Command-line arguments of `trainer export-clips`.
#[derive(clap::Args)]
pub struct ExportClipsArgs {
    #[arg(long)]
    pub dataset: PathBuf,
    #[arg(long, default_value = "assets/clips.safetensors")]
    pub out: PathBuf,
    /// Clips taken per content label (captured and unmirrored, in file order).
    #[arg(long, default_value_t = 2, value_parser = crate::flags::count())]
    pub per_content: usize,
}

/// `trainer export-clips`: up to `per_content` captured (not synthesised), unmirrored clips of each
/// content label.
pub fn clips(args: ExportClipsArgs) -> Result<()> {
    let ExportClipsArgs { dataset, out, per_content } = args;
    distinct_outputs(&[("--out", &out)], &[("--dataset", &dataset)])?;
    let data = Dataset::load(&dataset).map_err(anyhow::Error::msg)?;
    let mut taken: std::collections::BTreeMap<Option<String>, usize> = Default::default();
    let picked: Vec<usize> = (0..data.clips.len())
        .filter(|&i| {
            let c = &data.clips[i];
            let n = taken.entry(c.content.clone()).or_default();
            let take = !c.mirrored && !c.is_synthetic() && *n < per_content;
            *n += usize::from(take);
            take
        })
        .collect();
    let sub = data.subset(&picked);
    write_atomic(&out, &sub.to_bytes())?;
    println!("wrote {} clips, {} frames to {}", sub.clips.len(), sub.num_frames(), out.display());
    Ok(())
}
