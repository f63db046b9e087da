//! File helpers shared by the subcommands.

use anyhow::{bail, Context, Result};
use mvae::dataset::Dataset;
use mvae::model::MotionModel;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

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

/// The file `path` names, symlinks resolved, whether or not it exists yet (then its folder's).
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    match (dir.canonicalize(), path.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => path.to_path_buf(),
    }
}

/// An error unless every output (flag, path) is a file of its own: not one of the inputs, which it
/// would overwrite, and not another output.
pub fn distinct_outputs(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<()> {
    for (k, (flag, out)) in outputs.iter().enumerate() {
        let o = resolved(out);
        let others = inputs.iter().map(|(f, p)| (f, p, "input")).chain(outputs[..k].iter().map(|(f, p)| (f, p, "output")));
        for (other_flag, other, kind) in others {
            if resolved(other) == o {
                bail!("{flag} {} is also the {kind} {other_flag}: it would be overwritten", out.display());
            }
        }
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
    // A failed write (a full disk) leaves no partial file behind to keep the disk full.
    let written = std::fs::write(&tmp, bytes)
        .with_context(|| format!("writing {}", tmp.display()))
        .and_then(|()| std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display())));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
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
    fn an_output_may_not_be_an_input_or_another_output() {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("data.safetensors");
        std::fs::write(&data, b"x").unwrap();
        let link = dir.path().join("link.safetensors");
        std::os::unix::fs::symlink(&data, &link).unwrap();
        let new = dir.path().join("new.safetensors");
        let inputs = [("--dataset", data.as_path())];
        assert!(super::distinct_outputs(&[("--out", &new)], &inputs).is_ok());
        for out in [&data, &link, &dir.path().join(".").join("data.safetensors")] {
            let e = super::distinct_outputs(&[("--out", out)], &inputs).unwrap_err().to_string();
            assert!(e.contains("--out") && e.contains("--dataset"), "{e}");
        }
        let e = super::distinct_outputs(&[("--out", &new), ("--export", &new)], &inputs).unwrap_err().to_string();
        assert!(e.contains("--export") && e.contains("output --out"), "{e}");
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
