//! File helpers shared by the subcommands.

use anyhow::{bail, Context, Result};
use mvae::dataset::Dataset;
use mvae::model::MotionModel;
use serde::de::DeserializeOwned;
use serde::Serialize;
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

/// One row of a training log: an update's or an epoch's numbers, serde field names as the header.
pub trait LogRow: Serialize + DeserializeOwned {
    /// The row's number, counted from 1 (its first field).
    fn number(&self) -> usize;
}

/// The rows of the CSV log at `path`; none where there is no file yet.
pub fn read_log<R: LogRow>(path: &Path) -> Result<Vec<R>> {
    match std::fs::read(path) {
        Ok(bytes) => csv::Reader::from_reader(&bytes[..])
            .deserialize()
            .collect::<Result<_, _>>()
            .with_context(|| format!("reading the training log {} (another run's, or edited?)", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// Append `row` to the CSV log at `path`, written atomically, and return every row. Rows numbered
/// as `row` or later are dropped first: a run killed between writing its log and its checkpoint
/// logs that row again when resumed.
pub fn append_log_row<R: LogRow>(path: &Path, row: R) -> Result<Vec<R>> {
    let mut rows: Vec<R> = read_log(path)?;
    rows.retain(|r| r.number() < row.number());
    rows.push(row);
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        w.serialize(r)?;
    }
    write_atomic(path, &w.into_inner().context("writing a training log row")?)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Row {
        n: usize,
        v: String,
    }

    impl super::LogRow for Row {
        fn number(&self) -> usize {
            self.n
        }
    }

    #[test]
    fn a_resumed_row_replaces_the_rows_from_it_on() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        for (n, v) in [(1, "a"), (2, "b"), (3, "c"), (2, "B")] {
            super::append_log_row(&path, Row { n, v: v.into() }).unwrap();
        }
        // Killed after logging 3 but before its checkpoint: resumed at 2, which replaces 2 and 3.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "n,v\n1,a\n2,B\n");
        // Another run's log under the same name is an error naming it, not a silent rewrite.
        std::fs::write(&path, "epoch,recon\n1,0.5\n").unwrap();
        let e = super::append_log_row(&path, Row { n: 1, v: "x".into() }).unwrap_err();
        assert!(format!("{e:#}").contains("log.csv"), "{e:#}");
    }
}
