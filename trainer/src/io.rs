//! File helpers shared by the subcommands.

use anyhow::{bail, Context, Result};
use mvae::dataset::Dataset;
use mvae::model::MotionModel;
use std::path::Path;

/// A model file (or checkpoint), with the file named in any error.
pub fn load_model(path: &Path) -> Result<MotionModel> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    MotionModel::from_bytes(&bytes).with_context(|| format!("loading {}", path.display()))
}

/// A model and a dataset (or clips file) that must describe poses the same way.
pub fn load_model_and_data(model: &Path, data: &Path) -> Result<(MotionModel, Dataset)> {
    let m = load_model(model)?;
    let d = Dataset::load(data).map_err(anyhow::Error::msg)?;
    same_layout(&m, model, &d, data)?;
    Ok((m, d))
}

/// An error naming both files unless model `m` (from `model`) and dataset `d` (from `data`)
/// describe poses the same way.
pub fn same_layout(m: &MotionModel, model: &Path, d: &Dataset, data: &Path) -> Result<()> {
    if d.layout != m.info.layout {
        bail!(
            "{} and {} have different pose layouts ({} and {} joints)",
            data.display(),
            model.display(),
            d.layout.joints,
            m.info.layout.joints
        );
    }
    Ok(())
}

/// Write `bytes` to `path` atomically: a kill leaves either the old file or the new one, never half.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // Beside the file, named after all of it: `a.ckpt.csv` and `a.ckpt.safetensors` get their own.
    let mut name = path.file_name().with_context(|| format!("{} is not a file name", path.display()))?.to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Append row number `n` (its first field, counted from 1) to the CSV log at `path`, written
/// atomically, and return the log. Rows numbered `n` or later are dropped first: a run killed
/// between writing its log and its checkpoint logs that row again when resumed.
pub fn append_log_row(path: &Path, header: &str, n: usize, row: &str) -> Result<String> {
    let old = std::fs::read_to_string(path).unwrap_or_default();
    let mut log = format!("{header}\n");
    for line in old.lines().skip(1).filter(|l| l.split(',').next().and_then(|k| k.parse::<usize>().ok()).is_some_and(|k| k < n)) {
        log += line;
        log.push('\n');
    }
    log += row.trim_end();
    log.push('\n');
    write_atomic(path, log.as_bytes())?;
    Ok(log)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_resumed_row_replaces_the_rows_from_it_on() {
        let path = std::env::temp_dir().join(format!("log-rows-{}.csv", std::process::id()));
        let _ = std::fs::remove_file(&path);
        for (n, row) in [(1, "1,a"), (2, "2,b"), (3, "3,c"), (2, "2,B")] {
            super::append_log_row(&path, "n,v", n, row).unwrap();
        }
        // Killed after logging 3 but before its checkpoint: resumed at 2, which replaces 2 and 3.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "n,v\n1,a\n2,B\n");
        std::fs::remove_file(&path).unwrap();
    }
}
