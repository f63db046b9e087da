//! `trainer import`: BVH files → one pose dataset file (docs/formats.md).

use crate::io::write_atomic;
use crate::transition::{gait_of, run_length_without_tail, run_turns, still_tail, synthesize, Class, SourceClip, TransitionOptions};
use anyhow::{bail, Context, Result};
use glam::{Mat3, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use mvae::bvh::{Bvh, BvhError, Rig};
use mvae::dataset::{Clip, Dataset};
use mvae::foot_skate::{clips_skate_cm, foot_joints, Feet, SKATE_HEIGHT};
use mvae::pose::{features, PoseLayout, RootAxes, WorldFrame};
use mvae::skeleton::{mates_of, mirrored_name, Skeleton};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct ImportOptions {
    pub mirror: bool,
    pub skip_bad: bool,
    /// Joint whose ground projection is the root; default: the first joint that is kept.
    pub root_joint: Option<String>,
    /// Local axes of the root joint: forward (facing) and up. Also the two columns stored per joint.
    pub forward: Vec3,
    pub up: Vec3,
    /// BVH units to metres.
    pub scale: f32,
    /// Add synthesised transitions between gaits and speeds (`crate::transition`).
    pub transitions: Option<TransitionOptions>,
    /// Write each frame's motion type, from its clip's content.
    pub motion_types: Option<TypeMap>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            mirror: false,
            skip_bad: false,
            root_joint: None,
            forward: Vec3::Z,
            up: Vec3::X,
            scale: 0.01,
            transitions: None,
            motion_types: None,
        }
    }
}

/// The motion type of each content label (`--motion-types FILE`, e.g. data/subsets/motion-types.txt):
/// lines `CONTENT TYPE`, `#` comments. A content not listed (and a synthesised transition) is
/// [`LOCOMOTION`], the first type; TYPE `-` leaves the content's clips out. Mirrored clips
/// are looked up by their mirrored content, so a left-hand action's mirror is the right-hand one.
#[derive(Clone, Debug, PartialEq)]
pub struct TypeMap {
    pub names: Vec<String>,
    of_content: BTreeMap<String, Option<u8>>,
}

/// The type of every content a [`TypeMap`] does not list.
pub const LOCOMOTION: &str = "locomotion";

impl TypeMap {
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut names = vec![LOCOMOTION.to_string()];
        let mut of_content = BTreeMap::new();
        for (n, line) in text.lines().enumerate().map(|(n, l)| (n + 1, l.split('#').next().unwrap_or("").trim())) {
            if line.is_empty() {
                continue;
            }
            let [content, ty] = line.split_whitespace().collect::<Vec<_>>()[..] else {
                return Err(format!("line {n}: `{line}` is not `CONTENT TYPE`"));
            };
            let index = match names.iter().position(|t| t == ty) {
                _ if ty == "-" => None,
                Some(i) => Some(i as u8),
                None if names.len() == mvae::dataset::MAX_MOTION_TYPES => {
                    return Err(format!("line {n}: more than {} motion types", mvae::dataset::MAX_MOTION_TYPES))
                }
                None => {
                    names.push(ty.to_string());
                    Some((names.len() - 1) as u8)
                }
            };
            if of_content.insert(content.to_string(), index).is_some() {
                return Err(format!("line {n}: content `{content}` is listed twice"));
            }
        }
        Ok(Self { names, of_content })
    }

    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The type of a clip with this content; `None` when its clips are left out.
    pub fn type_of(&self, content: Option<&str>) -> Option<u8> {
        content.and_then(|c| self.of_content.get(c).copied()).unwrap_or(Some(0))
    }
}

/// The `content` label of synthesised transition clips.
pub const TRANSITION_CONTENT: &str = "transition";

/// Parse `+z`, `-x`, ... into a unit axis.
pub fn parse_axis(s: &str) -> Result<Vec3, String> {
    let (sign, a) = match s.as_bytes().first() {
        Some(b'-') => (-1.0, &s[1..]),
        Some(b'+') => (1.0, &s[1..]),
        _ => (1.0, s),
    };
    let v = match a.to_ascii_lowercase().as_str() {
        "x" => Vec3::X,
        "y" => Vec3::Y,
        "z" => Vec3::Z,
        _ => return Err(format!("axis must be one of +x -x +y -y +z -z, got `{s}`")),
    };
    Ok(v * sign)
}

/// Expand `--data` arguments (files or folders, searched recursively) or resolve `--list` files
/// (their files one after the other).
pub fn collect_files(data: &[PathBuf], lists: &[PathBuf]) -> Result<Vec<PathBuf>> {
    if !lists.is_empty() {
        let mut files = Vec::new();
        for list in lists {
            let text = std::fs::read_to_string(list).with_context(|| format!("reading list {}", list.display()))?;
            let base = match data {
                [d] if d.is_dir() => d.clone(),
                _ => list.parent().unwrap_or(Path::new(".")).to_path_buf(),
            };
            files.extend(text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')).map(|l| base.join(l)));
        }
        return Ok(files);
    }
    let mut found = Found::default();
    for d in data {
        if d.is_dir() {
            found.walk(d)?;
        } else if !d.is_file() {
            // A FIFO or device would block the read, or never end.
            bail!("{} is not a regular file (nor a folder)", d.display());
        } else {
            found.add(d);
        }
    }
    if found.files.is_empty() {
        bail!("no .bvh files found in {data:?}");
    }
    Ok(found.files)
}

/// The BVH files of a search, each once however many links lead to it.
#[derive(Default)]
struct Found {
    files: Vec<PathBuf>,
    /// Folders and files already taken, symlinks resolved: a link back up the tree is not followed again.
    seen: std::collections::HashSet<PathBuf>,
}

impl Found {
    fn add(&mut self, p: &Path) {
        if self.seen.insert(p.canonicalize().unwrap_or_else(|_| p.to_path_buf())) {
            self.files.push(p.to_path_buf());
        }
    }

    fn walk(&mut self, dir: &Path) -> Result<()> {
        if !self.seen.insert(dir.canonicalize().with_context(|| format!("reading {}", dir.display()))?) {
            return Ok(());
        }
        let entries = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
        let mut entries: Vec<PathBuf> = entries.map(|e| e.map(|e| e.path())).collect::<Result<_, _>>()?;
        entries.sort();
        for p in entries {
            if p.is_dir() {
                self.walk(&p)?;
            } else if p.is_file() && p.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
                self.add(&p);
            }
        }
        Ok(())
    }
}

/// A BVH file read and parsed; errors name the file.
pub fn load_bvh(path: &Path) -> Result<Bvh, BvhError> {
    let err = |msg: String| BvhError { file: path.display().to_string(), line: 0, msg };
    // A FIFO or a device would block the read or never end.
    if !path.is_file() {
        return Err(err("not a regular file".into()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    Bvh::parse(&text, &path.display().to_string())
}

/// Content/style labels from the `.json` sidecar and `cfg/{content,style}_label.txt` beside it.
fn labels(bvh: &Path) -> (Option<String>, Option<String>) {
    let Ok(text) = std::fs::read_to_string(bvh.with_extension("json")) else { return (None, None) };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { return (None, None) };
    let cfg = bvh.parent().unwrap_or(Path::new(".")).join("cfg");
    let lookup = |key: &str| -> Option<String> {
        let i = v.get(key)?.as_u64()? as usize;
        let names = std::fs::read_to_string(cfg.join(format!("{key}_label.txt"))).ok();
        let name = names.as_deref().and_then(|n| n.lines().nth(i)).map(str::trim).unwrap_or("");
        if name.is_empty() {
            return Some(i.to_string());
        }
        // `dataset-2_walk` → `walk`
        Some(name.strip_prefix("dataset").and_then(|r| r.split_once('_')).map(|(_, r)| r).unwrap_or(name).to_string())
    };
    (lookup("content"), lookup("style"))
}

/// The error for the first joint where `b` differs from the reference hierarchy.
fn check_same_hierarchy(reference: &Bvh, reference_file: &Path, b: &Bvh, file: &Path) -> Result<(), BvhError> {
    let err = |line, msg: String| BvhError { file: file.display().to_string(), line, msg };
    for (i, j) in b.joints.iter().enumerate() {
        let Some(r) = reference.joints.get(i) else {
            return Err(err(j.line, format!("joint `{}` is not in the hierarchy of {}", j.name, reference_file.display())));
        };
        if r.name != j.name || r.parent != j.parent || r.channels != j.channels {
            return Err(err(
                j.line,
                format!("joint `{}` differs from joint `{}` of {} (name, parent or channels)", j.name, r.name, reference_file.display()),
            ));
        }
    }
    if b.joints.len() != reference.joints.len() {
        return Err(err(1, format!("{} joints, {} has {}", b.joints.len(), reference_file.display(), reference.joints.len())));
    }
    Ok(())
}

/// Left/right mirroring of world frames: reflect world X, swap mates, and fix each joint's local
/// handedness with a per-joint reflection `Ml` (`G'_j = M · G_mate(j) · Ml_j`).
pub struct Mirror {
    mates: Vec<usize>,
    local: Vec<Mat3>,
}

const WORLD_MIRROR: Mat3 = Mat3::from_cols(Vec3::NEG_X, Vec3::Y, Vec3::Z);

impl Mirror {
    /// `Ml_j` is the reflection (one of −I or a single-axis flip) that maps the local bone offsets of
    /// `j`'s children onto those of its mate's children; when the offsets do not decide (a single
    /// bone along one axis, or a leaf) the parent's choice is kept, so chains stay consistent.
    pub fn new(names: &[String], parents: &[i32], frames: &[WorldFrame]) -> Self {
        let mates = mates_of(names);
        let n = names.len();
        let (first, last) = (&frames[0], &frames[frames.len() - 1]);
        let local_t = |f: &WorldFrame, c: usize| {
            let p = parents[c] as usize;
            f.rotations[p].transpose() * (f.positions[c] - f.positions[p])
        };
        let candidates = [Vec3::NEG_ONE, Vec3::new(-1.0, 1.0, 1.0), Vec3::new(1.0, -1.0, 1.0), Vec3::new(1.0, 1.0, -1.0)];
        let mut local = vec![Mat3::IDENTITY; n];
        for j in 0..n {
            let m = mates[j];
            // Constraints from children with a fixed offset (not from root motion) of j and of its mate.
            let mut cons = Vec::new();
            for c in (0..n).filter(|&c| parents[c] == j as i32) {
                let mc = mates[c];
                if parents[mc] != m as i32 {
                    continue;
                }
                let (t0, t1) = (local_t(first, c), local_t(last, c));
                if (t0 - t1).length() < 1e-4 {
                    cons.push((t0, local_t(first, mc)));
                    cons.push((local_t(first, mc), t0));
                }
            }
            let fits = |s: Vec3| cons.iter().all(|(a, b)| (s * *a - *b).length() <= 0.05 * b.length() + 2e-3);
            let inherited = if parents[j] >= 0 { Some(local[parents[j] as usize]) } else { None };
            let choice = inherited
                .filter(|mlp| fits(mlp.diagonal()))
                .or_else(|| {
                    let order: Vec<Vec3> =
                        if parents[j] < 0 { vec![candidates[1], candidates[0], candidates[2], candidates[3]] } else { candidates.to_vec() };
                    order.into_iter().find(|s| fits(*s)).map(Mat3::from_diagonal)
                })
                .unwrap_or_else(|| Mat3::from_diagonal(if parents[j] < 0 { candidates[1] } else { candidates[0] }));
            local[j] = choice;
        }
        Self { mates, local }
    }

    pub fn apply(&self, f: &WorldFrame) -> WorldFrame {
        WorldFrame {
            positions: self.mates.iter().map(|&m| WORLD_MIRROR * f.positions[m]).collect(),
            rotations: self.mates.iter().zip(&self.local).map(|(&m, ml)| WORLD_MIRROR * f.rotations[m] * *ml).collect(),
            root: f.root.map(|(p, h)| (WORLD_MIRROR * p, -h)),
        }
    }
}

trait Diagonal {
    fn diagonal(&self) -> Vec3;
}

impl Diagonal for Mat3 {
    fn diagonal(&self) -> Vec3 {
        Vec3::new(self.x_axis.x, self.y_axis.y, self.z_axis.z)
    }
}

/// A parsed clip, with the skipped dummy root already removed.
struct Source {
    path: PathBuf,
    frames: Vec<WorldFrame>,
    content: Option<String>,
    style: Option<String>,
}

pub struct ImportReport {
    pub dataset: Dataset,
    pub skipped: Vec<String>,
}

/// Read, check and convert every file. Fails on the first bad file unless `skip_bad`.
/// The files parsed, and with `--skip-bad` the reasons of those left out.
struct Parsed {
    files: Vec<(PathBuf, Bvh)>,
    skipped: Vec<String>,
}

/// Every file parsed, each checked against the first (hierarchy, frame time); with `--skip-bad` an
/// unreadable one is reported and left out.
fn parse_files(files: &[PathBuf], opts: &ImportOptions, progress: bool) -> Result<Parsed> {
    let bar = if progress { ProgressBar::new(files.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("{spinner} parsing [{bar:40}] {pos}/{len} {msg} ({eta})").unwrap());
    let mut parsed: Vec<(PathBuf, Bvh)> = Vec::new();
    let mut skipped = Vec::new();
    for path in files {
        bar.set_message(path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default());
        let result = load_bvh(path).and_then(|b| match parsed.first() {
            Some((rp, rb)) => check_same_hierarchy(rb, rp, &b, path).map(|_| b),
            None => Ok(b),
        });
        let result = result.and_then(|b| match parsed.first() {
            Some((_, rb)) if (rb.frame_time - b.frame_time).abs() > 1e-4 => Err(BvhError {
                file: path.display().to_string(),
                line: 0,
                msg: format!("frame time {} differs from {} of the first file", b.frame_time, rb.frame_time),
            }),
            _ => Ok(b),
        });
        match result {
            Ok(b) => parsed.push((path.clone(), b)),
            Err(e) if opts.skip_bad => {
                bar.println(format!("skipping: {e}"));
                skipped.push(e.to_string());
            }
            Err(e) => return Err(e.into()),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(Parsed { files: parsed, skipped })
}

pub fn import(files: &[PathBuf], opts: &ImportOptions, progress: bool) -> Result<ImportReport> {
    let Parsed { files: parsed, mut skipped } = parse_files(files, opts, progress)?;
    let Some((_, reference)) = parsed.first() else { bail!("no readable BVH files") };
    let reference = reference.clone();
    let frame_time = reference.frame_time;

    // Skip a dummy root that never moves in any file: it carries no motion and would be a constant
    // joint. One that stays on the ground turning about the vertical in every file (root motion, as
    // `trainer generate` writes) is skipped too, and is the character's root.
    let root_motion = parsed.iter().all(|(_, b)| b.carries_root_motion(opts.scale));
    let drop_root = reference.joints.len() > 1 && (root_motion || parsed.iter().all(|(_, b)| b.joint_is_static(0)));
    let first = usize::from(drop_root);
    let names: Vec<String> = reference.joints[first..].iter().map(|j| j.name.clone()).collect();
    let parents: Vec<i32> =
        reference.joints[first..].iter().map(|j| j.parent.map(|p| p as i32 - first as i32).filter(|p| *p >= 0).unwrap_or(-1)).collect();
    let root_joint = match &opts.root_joint {
        Some(n) => names.iter().position(|x| x == n).with_context(|| format!("root joint `{n}` not in {names:?}"))?,
        None => 0,
    };
    // Offsets and channels of the first file (with position channels on every joint, as in
    // Bandai-Namco's files, the offsets are only the rest pose other tools show).
    let rig = Rig {
        joints: reference.joints.clone(),
        first,
        scale: opts.scale,
        root_joint,
        forward: opts.forward.into(),
        up: opts.up.into(),
        root_motion,
    };
    let axes = rig.axes();

    let sources: Vec<Source> = parsed
        .iter()
        .map(|(path, b)| {
            let frames = b.world_frames(&rig);
            let (content, style) = labels(path);
            Source { path: path.clone(), frames, content, style }
        })
        .collect();
    let f0 = &sources[0].frames[0];
    let bone_lengths =
        parents.iter().enumerate().map(|(j, &p)| if p < 0 { 0.0 } else { (f0.positions[j] - f0.positions[p as usize]).length() }).collect();
    let skeleton = Skeleton { names: names.clone(), parents: parents.clone(), bone_lengths, rig: Some(rig) };
    let mirror = opts.mirror.then(|| Mirror::new(&names, &parents, &sources[0].frames));

    let layout = PoseLayout::new(names.len());
    let mut clips: Vec<(Clip, Vec<WorldFrame>)> = Vec::new();
    for s in &sources {
        if s.frames.len() < 2 {
            let msg = format!("{}: needs at least 2 frames for velocities", s.path.display());
            if opts.skip_bad {
                skipped.push(msg);
                continue;
            }
            bail!(msg);
        }
        let name = s.path.file_stem().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        // A mirrored left turn is a right turn: swap side words in the content label too.
        let content = |mirrored: bool| s.content.as_deref().map(|c| if mirrored { mirrored_name(c) } else { c.to_string() });
        let clip = |name: String, mirrored| Clip {
            name,
            start: 0,
            end: 0,
            content: content(mirrored),
            style: s.style.clone(),
            mirrored,
            sources: vec![],
            trimmed: 0,
        };
        clips.push((clip(name.clone(), false), s.frames.clone()));
        if let Some(m) = &mirror {
            clips.push((clip(format!("{name}_mirror"), true), s.frames.iter().map(|f| m.apply(f)).collect()));
        }
    }
    if let Some(types) = &opts.motion_types {
        clips.retain(|(c, _)| types.type_of(c.content.as_deref()).is_some());
        if clips.is_empty() {
            bail!("--motion-types leaves every clip out");
        }
    }
    // The captured clip whose motion type each clip has: its own, or for a stop into an action
    // the action's; other transitions are locomotion, the first type.
    let mut typed_as: Vec<Option<String>> = clips.iter().map(|(c, _)| Some(c.name.clone())).collect();
    if let Some(t) = &opts.transitions {
        for (c, frames) in clips.iter_mut().filter(|(c, _)| gait_of(c.content.as_deref()) == Some(Class::Run)) {
            let keep = run_length_without_tail(frames, &axes);
            c.trimmed = frames.len() - keep;
            frames.truncate(keep);
        }
        for (clip, frames, takes) in transitions(&clips, &skeleton, &axes, 1.0 / frame_time, t)? {
            clips.push((clip, frames));
            typed_as.push(takes);
        }
    }
    // A captured action's last still frames, where it is over: typed locomotion (see below).
    let tails: Vec<usize> = match &opts.motion_types {
        Some(t) => clips
            .iter()
            .map(|(c, frames)| if t.type_of(c.content.as_deref()).unwrap_or(0) != 0 { still_tail(frames, &axes) } else { 0 })
            .collect(),
        None => vec![],
    };
    let clips: Vec<_> = clips.into_iter().map(|(c, frames)| (c, features(&frames, &axes))).collect();
    let mut dataset = Dataset::new(layout, skeleton, clips, 1.0 / frame_time);
    if let Some(t) = &opts.motion_types {
        let content: HashMap<&str, Option<&str>> = dataset.clips.iter().map(|c| (c.name.as_str(), c.content.as_deref())).collect();
        // Each clip's frames typed as the clip it takes its type from, but for the still frames that
        // end a captured action: the action is over and it is locomotion again, the change back the
        // model must learn to predict (without it a character held in an action type stood still:
        // docs/mvae-training.md, "Acyclic actions").
        let mut of_frame = Vec::with_capacity(dataset.num_frames());
        for (k, (c, takes)) in dataset.clips.iter().zip(&typed_as).enumerate() {
            let ty = takes.as_deref().map_or(0, |name| t.type_of(content[name]).unwrap_or(0));
            let over = tails[k];
            of_frame.extend(std::iter::repeat_n(ty, c.len() - over).chain(std::iter::repeat_n(0, over)));
        }
        dataset = dataset.with_frame_types(t.names.clone(), of_frame);
    }
    // What the dataset reader would refuse is not written (extreme but finite values, a frame time
    // outside 1 ms to 1 s); the error names the clip (its file) and frame.
    dataset.check_values().map_err(|e| anyhow::anyhow!("the import cannot be used: {e} (--scale {} m per BVH unit)", opts.scale))?;
    Ok(ImportReport { dataset, skipped })
}

/// A synthesised clip, its world frames, and the captured clip whose motion type it has.
type Synthesised = (Clip, Vec<WorldFrame>, Option<String>);

/// Transition clips between the captured `clips` (`crate::transition`), labelled
/// [`TRANSITION_CONTENT`] with the two clips they join as their sources, each with the clip whose
/// motion type it has: a stop into an action clip the action's (the paper labels the locomotion
/// leading up to a kick as the kick), none (locomotion) for the others.
fn transitions(
    clips: &[(Clip, Vec<WorldFrame>)],
    skeleton: &Skeleton,
    axes: &RootAxes,
    fps: f32,
    opts: &TransitionOptions,
) -> Result<Vec<Synthesised>> {
    let feet: [usize; 2] = foot_joints(skeleton).try_into().map_err(|f: Vec<usize>| {
        let names: Vec<&str> = f.iter().map(|&j| skeleton.names[j].as_str()).collect();
        anyhow::anyhow!("--transitions needs two foot joints (names with `toe`, else `foot`), found {names:?}")
    })?;
    let sources: Vec<SourceClip> =
        clips.iter().map(|(c, frames)| SourceClip { name: &c.name, content: c.content.as_deref(), frames }).collect();
    let style_of = |name: &str| clips.iter().find(|(c, _)| c.name == name).and_then(|(c, _)| c.style.clone());
    let mut made = synthesize(&sources, feet, axes, opts);
    let mut costs: Vec<f32> = made.iter().map(|t| t.cost).collect();
    costs.sort_by(f32::total_cmp);
    if let (Some(first), Some(last)) = (costs.first(), costs.last()) {
        let q = |p: f32| costs[((costs.len() - 1) as f32 * p) as usize];
        println!(
            "transition matches (squared metres over the joints): min {first:.3}, median {:.3}, p90 {:.3}, max {last:.3}",
            q(0.5),
            q(0.9)
        );
    }
    made.extend(run_turns(&sources, feet, fps, opts));
    Ok(made
        .into_iter()
        .map(|t| {
            let style = Some(style_of(&t.from)).filter(|s| *s == style_of(&t.to)).flatten();
            let clip = Clip {
                name: t.name(),
                start: 0,
                end: 0,
                content: Some(TRANSITION_CONTENT.into()),
                style,
                mirrored: false,
                sources: if t.from == t.to { vec![t.from.clone()] } else { vec![t.from.clone(), t.to.clone()] },
                trimmed: 0,
            };
            let takes = t.kind.stops().then(|| t.to.clone());
            (clip, t.frames, takes)
        })
        .collect())
}

/// The summary `trainer import` prints.
pub fn summary(d: &Dataset) -> String {
    let n = d.num_frames();
    let mut by_content: BTreeMap<String, usize> = BTreeMap::new();
    let mut by_style: BTreeMap<String, usize> = BTreeMap::new();
    for c in &d.clips {
        *by_content.entry(c.content.clone().unwrap_or_else(|| "(unlabelled)".into())).or_default() += c.len();
        *by_style.entry(c.style.clone().unwrap_or_else(|| "(unlabelled)".into())).or_default() += c.len();
    }
    let mut s = format!(
        "clips {} ({} mirrored), frames {}, {:.1} min at {:.0} fps, joints {}, F = {}\n",
        d.clips.len(),
        d.clips.iter().filter(|c| c.mirrored).count(),
        n,
        n as f32 / d.fps / 60.0,
        d.fps,
        d.layout.joints,
        d.layout.dim()
    );
    let types = &d.motion_types;
    let by_type = types.names.iter().cloned().zip(types.frames_by_type()).collect();
    for (title, map) in [("content", by_content), ("style", by_style), ("motion type", by_type)].into_iter().filter(|(_, m)| !m.is_empty())
    {
        s += &format!("frames by {title}:\n");
        for (k, v) in map {
            s += &format!("  {k:<24} {v:>7}\n");
        }
    }
    let synthetic: Vec<&Clip> = d.clips.iter().filter(|c| c.is_synthetic()).collect();
    if !synthetic.is_empty() {
        let frames: usize = synthetic.iter().map(|c| c.len()).sum();
        s += &format!(
            "synthesised transitions: {} clips, {frames} frames ({:.1} % of the dataset)\n",
            synthetic.len(),
            100.0 * frames as f32 / n.max(1) as f32
        );
        // Foot skate against the captured clips the transitions were made from, per kind and in
        // all (standing clips skate less than walks: the whole mocap's figure would flatter a
        // change of gait and wrong a stop).
        let feet = Feet::of(d);
        let skate_of = |keep: &dyn Fn(&Clip) -> bool| clips_skate_cm(d, keep, &feet.joints, feet.stance, SKATE_HEIGHT);
        let against_sources = |keep: &dyn Fn(&Clip) -> bool| {
            let sources: HashSet<&str> = d.clips.iter().filter(|c| keep(c)).flat_map(|c| c.sources.iter().map(String::as_str)).collect();
            (skate_of(keep), skate_of(&|c: &Clip| sources.contains(c.name.as_str())))
        };
        let kind_of = |c: &Clip| c.name.split('_').nth(1).unwrap_or("?").to_string();
        let mut by_kind: BTreeMap<String, usize> = BTreeMap::new();
        for c in &synthetic {
            *by_kind.entry(kind_of(c)).or_default() += 1;
        }
        for (k, v) in by_kind {
            let (skate, sources) = against_sources(&|c: &Clip| c.is_synthetic() && kind_of(c) == k);
            s += &format!("  {k:<24} {v:>7} clips, foot skate {:.2} × their source clips'\n", skate / sources);
        }
        let cut: Vec<&Clip> = d.clips.iter().filter(|c| c.trimmed > 0).collect();
        s += &format!("decelerating run tails cut: {} frames of {} clips\n", cut.iter().map(|c| c.trimmed).sum::<usize>(), cut.len());
        let (skate, sources) = against_sources(&Clip::is_synthetic);
        s += &format!(
            "foot skate (H = {:.1} cm): transitions {skate:.3} cm/frame, their source clips {sources:.3} ({:.2} ×), all captured clips {:.3} ({:.2} ×)\n",
            100.0 * SKATE_HEIGHT,
            skate / sources,
            feet.mocap_skate_cm,
            skate / feet.mocap_skate_cm
        );
    }
    s
}

/// Command-line arguments of `trainer import`.
#[derive(clap::Args)]
pub struct ImportArgs {
    /// BVH files or folders (searched recursively). With --list, the folder the list is relative to.
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Output dataset file.
    #[arg(long)]
    pub out: PathBuf,
    /// Also add a left/right mirrored copy of every clip.
    #[arg(long)]
    pub mirror: bool,
    /// Text files with one BVH path per line, relative to --data (several: their files together).
    #[arg(long, num_args = 1..)]
    pub list: Vec<PathBuf>,
    /// Report and skip unreadable files instead of failing.
    #[arg(long)]
    pub skip_bad: bool,
    /// Joint whose ground projection is the root (default: first joint after a static dummy root).
    #[arg(long)]
    pub root_joint: Option<String>,
    /// Local forward axis of the root joint.
    #[arg(long, default_value = "+z", value_parser = parse_axis)]
    pub forward_axis: glam::Vec3,
    /// Local up axis of the root joint (stored with forward as each joint's orientation).
    #[arg(long, default_value = "+x", value_parser = parse_axis)]
    pub up_axis: glam::Vec3,
    /// Scale from BVH units to metres.
    #[arg(long, default_value_t = 0.01, value_parser = crate::flags::positive)]
    pub scale: f32,
    /// Add synthesised transitions between walks and runs, between slow and fast clips of each gait
    /// and from every clip's end into another clip of its gait (content `transition`), and cut the
    /// decelerating tails off the run clips (docs/mvae-training.md, "Motion range").
    #[arg(long)]
    pub transitions: bool,
    /// Pairs of clips drawn per kind of transition; each gives one clip per stance foot.
    #[arg(long, default_value_t = TransitionOptions::default().pairs_per_kind, value_parser = crate::flags::count_to(crate::flags::MAX_TRANSITION_PAIRS))]
    pub transition_pairs: usize,
    /// Frames over which a transition blends pose and root velocity.
    #[arg(long, default_value_t = TransitionOptions::default().window, value_parser = crate::flags::count_to(crate::flags::MAX_TRANSITION_WINDOW))]
    pub transition_window: usize,
    /// With --transitions: also bend run clips into a turn to the left or right at 30–90 °/s about
    /// their stance foot (the runs of the data do not turn): every one, or the share given
    /// (`--run-turns 0.5`: half of them, chosen at random).
    #[arg(long, requires = "transitions", num_args = 0..=1, default_missing_value = "1", value_name = "SHARE",
          value_parser = crate::flags::unit)]
    pub run_turns: Option<f32>,
    /// Write each frame's motion type (the condition of an MVAE with actions): a file of lines
    /// `CONTENT TYPE`; contents not listed are `locomotion`, TYPE `-` leaves a content out
    /// (data/subsets/motion-types.txt for the Bandai-Namco data).
    #[arg(long, value_name = "FILE", value_parser = |s: &str| TypeMap::read(Path::new(s)))]
    pub motion_types: Option<TypeMap>,
}

/// `trainer import`: read the files, write the dataset, print its summary.
pub fn run(args: ImportArgs) -> Result<()> {
    let ImportArgs {
        data,
        out,
        mirror,
        list,
        skip_bad,
        root_joint,
        forward_axis,
        up_axis,
        scale,
        transitions,
        transition_pairs,
        transition_window,
        run_turns,
        motion_types,
    } = args;
    if forward_axis.cross(up_axis).length() < 0.5 {
        bail!("--forward-axis and --up-axis must be different axes (got {forward_axis} and {up_axis})");
    }
    let t = Instant::now();
    let files = collect_files(&data, &list)?;
    let inputs: Vec<(&str, &Path)> =
        files.iter().map(|f| ("--data", f.as_path())).chain(list.iter().map(|l| ("--list", l.as_path()))).collect();
    crate::io::distinct_outputs(&[("--out", &out)], &inputs)?;
    let transitions = transitions.then_some(TransitionOptions {
        pairs_per_kind: transition_pairs,
        window: transition_window,
        run_turn_share: run_turns.unwrap_or(0.0),
        ..Default::default()
    });
    let opts = ImportOptions { mirror, skip_bad, root_joint, forward: forward_axis, up: up_axis, scale, transitions, motion_types };
    let report = import(&files, &opts, true)?;
    write_atomic(&out, &report.dataset.to_bytes())?;
    print!("{}", summary(&report.dataset));
    if !report.skipped.is_empty() {
        println!("skipped {} file(s):", report.skipped.len());
        for s in &report.skipped {
            println!("  {s}");
        }
    }
    println!("wrote {} in {:.1} s", out.display(), t.elapsed().as_secs_f32());
    Ok(())
}
