//! Synthetic transitions between clips of different gait or speed (`trainer import --transitions`).
//!
//! No locomotion clip of the data starts, stops or changes gait, so an MVAE trained on it never
//! sees a walk become a run. These clips supply it the way motion graphs build transitions
//! (Kovar, Gleicher and Pighin 2002): the pair of frames of two clips whose root-space poses match
//! best (joint positions and velocities, so the feet are in the same phase), a blend over a short
//! window in root space with the root velocity ramped from the first clip's to the second's, and
//! a margin of each clip's own frames around the blend so that training rollouts cross it.
//!
//! The runs never turn either (5.7 °/s against the walk turns' 21 °/s, `stats_by_content_style.csv`),
//! so a running character can only turn by slowing to a walk. [`bend`] makes turning runs by path
//! editing (Gleicher 2001): each frame turned a little more about the lower foot, so the foot in
//! stance stays where it was and the turn teaches no skating.

use glam::{Mat3, Quat, Vec3};
use mvae::pose::{root_of, wrap_angle, RootAxes, WorldFrame};
use rand::rngs::SmallRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};

/// Velocities weigh in the match as the displacement they make in this many frames (1/6 s at
/// 30 Hz): large enough that a foot going down does not match one going up.
const VELOCITY_FRAMES: f32 = 5.0;

/// A continuation starts in this many last frames of its clip (before the blend), half a walk
/// cycle, so that both feet can be matched.
const CONTINUE_SPAN: usize = 15;
/// Clips searched for the best continuation of each clip.
const CONTINUE_CANDIDATES: usize = 40;

/// A frame is at rest when its root moves less than this (m per frame, 0.2 m/s at 30 Hz) and
/// neither foot more than [`REST_FOOT_SPEED`]. The data's fighters sway in their guard: the kick's
/// root moves up to 0.16 m/s in the 1.4 s it stands before it kicks.
const REST_ROOT_SPEED: f32 = 0.2 / 30.0;
/// 0.3 m/s at 30 Hz: a foot at rest (and in [`still_tail`] every joint).
const REST_FOOT_SPEED: f32 = 0.01;
/// A clip is [`Class::StillStart`] (or [`Class::StillEnd`]) when this many of its first (last)
/// frames are at rest. The data's raise-up clips stand still throughout (but for the arms), its
/// kick for 43 frames before the kick.
const MIN_REST_FRAMES: usize = 5;
/// Stops from a walk and starts blend over this many times the options' window ([`Kind::window`]).
const REST_WINDOW_FACTOR: usize = 2;
/// A stop from a run over this many times it: from the runs' 2.3–3 m/s to rest in 1.5 s at the
/// default window, about as hard as a walk's stop (1.1 m/s in 1 s).
const RUN_STOP_WINDOW_FACTOR: usize = 3;

/// How many transitions, how long, which random pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionOptions {
    /// Pairs of source clips drawn for each [`Kind`]; each pair gives one transition per stance foot.
    pub pairs_per_kind: usize,
    /// Frames over which the pose and the root velocity are blended.
    pub window: usize,
    /// Frames of each source clip kept before and after the blend (at least the rollout length,
    /// so that rollouts start before the blend and end after it).
    pub margin: usize,
    pub seed: u64,
    /// The share of the run clips also bent into a turn ([`run_turns`]): 0 none, 1 every one.
    pub run_turn_share: f32,
}

impl Default for TransitionOptions {
    fn default() -> Self {
        Self { pairs_per_kind: 30, window: 15, margin: 10, seed: 1, run_turn_share: 0.0 }
    }
}

/// A gait, and for transitions between speeds of one gait the slowest or fastest third of its clips.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Walk,
    Run,
    SlowWalk,
    FastWalk,
    SlowRun,
    FastRun,
    /// A clip other than locomotion that starts standing still (an action): walks and runs stop
    /// at the last of its first rest frames, where the action begins.
    StillStart,
    /// A clip other than locomotion that ends standing still: walks start from its last rest frames.
    StillEnd,
}

/// The transitions made: from one class of clips to another, or (`RunOn`, `WalkOn`) from the
/// end of every clip of a gait into another clip of it. The clips are cut from longer takes and
/// the runs accelerate through theirs, so without these the last frames of a run lead nowhere:
/// a random walk that reaches them leaves running for good (motion graphs prune such dead ends).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    WalkToRun,
    RunToWalk,
    SlowToFastWalk,
    FastToSlowWalk,
    SlowToFastRun,
    FastToSlowRun,
    RunOn,
    WalkOn,
    /// A run bent into a turn ([`bend`]), not a blend of two clips.
    RunTurnLeft,
    RunTurnRight,
    /// A walk slowing to a stop in the rest frames that start a [`Class::StillStart`] clip, and a
    /// walk starting from those that end a [`Class::StillEnd`] one: the locomotion data never
    /// stops or starts.
    WalkToRest,
    RestToWalk,
    /// A run slowing to a stop the same way: without it an action asked for while running has no
    /// data to follow (the model knows only walks stopping).
    RunToRest,
}

impl Kind {
    pub const ALL: [Kind; 8] = [
        Kind::WalkToRun,
        Kind::RunToWalk,
        Kind::SlowToFastWalk,
        Kind::FastToSlowWalk,
        Kind::SlowToFastRun,
        Kind::FastToSlowRun,
        Kind::RunOn,
        Kind::WalkOn,
    ];

    /// The kinds between locomotion and rest, made where the data has still clips.
    pub const REST: [Kind; 3] = [Kind::WalkToRest, Kind::RestToWalk, Kind::RunToRest];

    /// What a kind's random pairs are seeded by: the blends' index in [`Kind::ALL`], the bends
    /// after them, the rest kinds after those (so a kind's clips do not change when another is added).
    fn seed_index(self) -> u64 {
        match self {
            Kind::RunTurnLeft | Kind::RunTurnRight => Kind::ALL.len() as u64,
            Kind::WalkToRest => Kind::ALL.len() as u64 + 1,
            Kind::RestToWalk => Kind::ALL.len() as u64 + 2,
            Kind::RunToRest => Kind::ALL.len() as u64 + 3,
            k => Kind::ALL.iter().position(|&a| a == k).unwrap_or(0) as u64,
        }
    }

    /// Frames a transition of this kind blends over, for the window the options give: a stop or
    /// a start takes longer than a change of gait (from 1.1 m/s to rest in 1 s at 30 Hz with the
    /// default 15).
    fn window(self, window: usize) -> usize {
        match self {
            Kind::RunToRest => RUN_STOP_WINDOW_FACTOR * window,
            Kind::WalkToRest | Kind::RestToWalk => REST_WINDOW_FACTOR * window,
            _ => window,
        }
    }

    /// A stop: it ends at rest at the last of the first still frames of an action clip, which it
    /// is typed as.
    pub fn stops(self) -> bool {
        matches!(self, Kind::WalkToRest | Kind::RunToRest)
    }

    /// A continuation of every clip's end rather than random pairs.
    fn continues(self) -> bool {
        matches!(self, Kind::RunOn | Kind::WalkOn)
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::WalkToRun => "walk-to-run",
            Kind::RunToWalk => "run-to-walk",
            Kind::SlowToFastWalk => "slow-to-fast-walk",
            Kind::FastToSlowWalk => "fast-to-slow-walk",
            Kind::SlowToFastRun => "slow-to-fast-run",
            Kind::FastToSlowRun => "fast-to-slow-run",
            Kind::RunOn => "run-on",
            Kind::WalkOn => "walk-on",
            Kind::RunTurnLeft => "run-turn-left",
            Kind::RunTurnRight => "run-turn-right",
            Kind::WalkToRest => "walk-to-rest",
            Kind::RestToWalk => "rest-to-walk",
            Kind::RunToRest => "run-to-rest",
        }
    }

    fn classes(self) -> (Class, Class) {
        match self {
            Kind::WalkToRun => (Class::Walk, Class::Run),
            Kind::RunToWalk => (Class::Run, Class::Walk),
            Kind::SlowToFastWalk => (Class::SlowWalk, Class::FastWalk),
            Kind::FastToSlowWalk => (Class::FastWalk, Class::SlowWalk),
            Kind::SlowToFastRun => (Class::SlowRun, Class::FastRun),
            Kind::FastToSlowRun => (Class::FastRun, Class::SlowRun),
            Kind::RunOn | Kind::RunTurnLeft | Kind::RunTurnRight => (Class::Run, Class::Run),
            Kind::WalkOn => (Class::Walk, Class::Walk),
            Kind::WalkToRest => (Class::Walk, Class::StillStart),
            Kind::RestToWalk => (Class::StillEnd, Class::Walk),
            Kind::RunToRest => (Class::Run, Class::StillStart),
        }
    }
}

/// A clip transitions may start or end in: its world frames and content label.
#[derive(Clone)]
pub struct SourceClip<'a> {
    pub name: &'a str,
    pub content: Option<&'a str>,
    pub frames: &'a [WorldFrame],
}

/// One synthesised clip.
#[derive(Clone, Debug)]
pub struct Transition {
    pub kind: Kind,
    pub from: String,
    pub to: String,
    /// The matched frames: the blend starts after frame `from_frame` of `from`, aligned with `to_frame` of `to`.
    pub from_frame: usize,
    pub to_frame: usize,
    /// The foot joint in stance (the lower one) at the first blended frame.
    pub stance_foot: usize,
    /// The match's cost (squared metres summed over joints, see [`VELOCITY_FRAMES`]); 0 for a bend.
    pub cost: f32,
    /// A bent run's full turn rate (°/s, [`run_turns`]); `None` for a blend.
    pub turn_deg_per_s: Option<f32>,
    pub frames: Vec<WorldFrame>,
}

impl Transition {
    pub fn name(&self) -> String {
        match self.turn_deg_per_s {
            Some(deg) => format!("transition_{}_{}_{deg:.0}dps", self.kind.name(), self.from),
            None => format!("transition_{}_{}_to_{}_foot{}", self.kind.name(), self.from, self.to, self.stance_foot),
        }
    }
}

/// The turn rates runs are bent to, °/s, drawn uniformly. The walk turns of the data turn 90° in
/// about 5 s (21 °/s on average); 90 °/s at 2.5 m/s is a 1.6 m radius, which a runner takes leaning
/// about 20° into it (the bend does not lean).
pub const TURN_RATES_DEG_PER_S: (f32, f32) = (30.0, 90.0);
/// Frames over which a bend's turn rate rises from 0 and falls back to 0; it is straight for the
/// [`TransitionOptions::margin`] frames at either end, so the clip leaves and joins straight runs.
const TURN_RAMP: usize = 15;

/// The share of the full turn rate at frame `t` of an `n`-frame bend: 0 in the margins, a smooth
/// ramp of [`TURN_RAMP`] frames up and down, 1 between.
fn turn_profile(t: usize, n: usize, margin: usize) -> f32 {
    let from_ends = t.saturating_sub(margin).min((n - 1).saturating_sub(margin).saturating_sub(t));
    if t < margin || t + margin >= n {
        return 0.0;
    }
    smoothstep((from_ends as f32 / TURN_RAMP as f32).min(1.0))
}

/// `frames` turned by `rate` (rad per frame, positive to the left) times [`turn_profile`]: each
/// frame's pose is the source's, carried by a planar rigid motion that turns by the frame's share
/// of the rate about the lower of the two `feet`. The foot in stance therefore moves in each frame
/// exactly as it did in the capture (there, by no more than its own skate), and the root path bends.
pub fn bend(frames: &[WorldFrame], feet: [usize; 2], rate: f32, margin: usize) -> Vec<WorldFrame> {
    let n = frames.len();
    let (mut rot, mut shift) = (Mat3::IDENTITY, Vec3::ZERO);
    let mut out = Vec::with_capacity(n);
    for (t, f) in frames.iter().enumerate() {
        let lower = if f.positions[feet[0]].y <= f.positions[feet[1]].y { feet[0] } else { feet[1] };
        let mut pivot = rot * f.positions[lower] + shift;
        pivot.y = 0.0;
        // Turn about the vertical through the pivot: x ↦ r (x − pivot) + pivot, after the motion so far.
        let r = Mat3::from_rotation_y(rate * turn_profile(t, n, margin));
        rot = r * rot;
        shift = r * (shift - pivot) + pivot;
        out.push(WorldFrame {
            positions: f.positions.iter().map(|p| rot * *p + shift).collect(),
            rotations: f.rotations.iter().map(|g| rot * *g).collect(),
            // Synthesised frames take their root from the root joint, as captured ones do.
            root: None,
        });
    }
    out
}

/// Run clips bent once ([`bend`]), to the left or the right at random, at a rate drawn from
/// [`TURN_RATES_DEG_PER_S`]: `run_turn_share` of them, chosen at random (every one at 1); clips
/// too short for the ramps and margins are skipped. The turn rate is kept in `turn_deg_per_s`.
pub fn run_turns(clips: &[SourceClip], feet: [usize; 2], fps: f32, opts: &TransitionOptions) -> Vec<Transition> {
    // Seeded as the kind after the blends would be; each clip's turn is drawn whether or not it is
    // bent, so a share of 1 and a smaller one bend the clips they share alike.
    let mut rng = SmallRng::seed_from_u64(opts.seed ^ Kind::RunTurnLeft.seed_index().wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let min_len = 2 * (opts.margin + TURN_RAMP) + 1;
    let runs: Vec<(&SourceClip, bool, f32)> = clips
        .iter()
        .filter(|c| gait_of(c.content) == Some(Class::Run) && c.frames.len() >= min_len)
        .map(|c| (c, rng.random_bool(0.5), rng.random_range(TURN_RATES_DEG_PER_S.0..=TURN_RATES_DEG_PER_S.1)))
        .collect();
    let mut chosen: Vec<usize> = (0..runs.len()).collect();
    chosen.shuffle(&mut SmallRng::seed_from_u64(opts.seed.wrapping_add(0xB5E7)));
    chosen.truncate((opts.run_turn_share.clamp(0.0, 1.0) * runs.len() as f32).round() as usize);
    chosen.sort_unstable();
    chosen
        .into_iter()
        .map(|i| {
            let (c, left, deg) = runs[i];
            let rate = if left { deg } else { -deg }.to_radians() / fps;
            Transition {
                kind: if left { Kind::RunTurnLeft } else { Kind::RunTurnRight },
                from: c.name.to_string(),
                to: c.name.to_string(),
                from_frame: 0,
                to_frame: 0,
                stance_foot: feet[0],
                cost: 0.0,
                turn_deg_per_s: Some(deg),
                frames: bend(c.frames, feet, rate, opts.margin),
            }
        })
        .collect()
}

/// A clip in root space: per frame its root (ground position, heading), joint positions and
/// rotations relative to the root, and the root's displacement from the previous frame measured
/// in that frame's root space (`[dx, dz]`, heading change), as `mvae::pose::features` measures it.
struct Local {
    roots: Vec<(Vec3, f32)>,
    positions: Vec<Vec<Vec3>>,
    rotations: Vec<Vec<Quat>>,
    deltas: Vec<(Vec3, f32)>,
    /// Joint displacements into each frame in its root space (frame 0: zero), for the match.
    velocities: Vec<Vec<Vec3>>,
    mean_speed: f32,
    /// Frames at rest at the clip's start and at its end.
    rest: (usize, usize),
}

impl Local {
    fn new(frames: &[WorldFrame], axes: &RootAxes) -> Self {
        let roots: Vec<(Vec3, f32)> = frames.iter().map(|f| root_of(f, axes)).collect();
        let to_root = |t: usize| Mat3::from_rotation_y(-roots[t].1);
        let positions = (0..frames.len()).map(|t| frames[t].positions.iter().map(|p| to_root(t) * (*p - roots[t].0)).collect()).collect();
        let rotations = (0..frames.len())
            .map(|t| frames[t].rotations.iter().map(|g| Quat::from_mat3(&(to_root(t) * *g)).normalize()).collect())
            .collect();
        let deltas: Vec<(Vec3, f32)> = (0..frames.len())
            .map(|t| {
                if t == 0 {
                    (Vec3::ZERO, 0.0)
                } else {
                    (to_root(t - 1) * (roots[t].0 - roots[t - 1].0), wrap_angle(roots[t].1 - roots[t - 1].1))
                }
            })
            .collect();
        let n = (frames.len() - 1).max(1) as f32;
        let mean_speed = deltas.iter().skip(1).map(|d| d.0.length()).sum::<f32>() / n;
        let mut l = Self { roots, positions, rotations, deltas, velocities: Vec::new(), mean_speed, rest: (0, 0) };
        l.velocities = (0..frames.len())
            .map(|t| (0..l.positions[t].len()).map(|j| if t == 0 { Vec3::ZERO } else { l.velocity(t, j) }).collect())
            .collect();
        l
    }

    /// The clip with its frames at rest counted ([`Local::rest`]): the root below
    /// [`REST_ROOT_SPEED`] and both `feet` below [`REST_FOOT_SPEED`] (the arms of an action clip
    /// move from its first frame).
    fn with_rest(mut self, feet: [usize; 2]) -> Self {
        let at_rest = |t: usize| {
            self.deltas[t].0.length() < REST_ROOT_SPEED && feet.iter().all(|&f| self.velocities[t][f].length() < REST_FOOT_SPEED)
        };
        let n = self.positions.len();
        // Frame 0 has no velocity: a clip at rest from frame 1 is at rest from its start.
        let start = (1..n).take_while(|&t| at_rest(t)).count() + usize::from(n > 1 && at_rest(1));
        let end = (1..n).rev().take_while(|&t| at_rest(t)).count();
        self.rest = (start.min(n), end);
        self
    }

    /// Joint `j`'s displacement into frame `t` (`t ≥ 1`) in frame `t`'s root space.
    fn velocity(&self, t: usize, j: usize) -> Vec3 {
        let (r0, h0) = self.roots[t - 1];
        let (r1, h1) = self.roots[t];
        let world_prev = Mat3::from_rotation_y(h0) * self.positions[t - 1][j] + r0;
        let world_cur = Mat3::from_rotation_y(h1) * self.positions[t][j] + r1;
        Mat3::from_rotation_y(-h1) * (world_cur - world_prev)
    }
}

/// The match cost of frame `a` of `x` against frame `b` of `y` (both `≥ 1`), from the velocities
/// computed once per clip (this runs for every frame pair of every pair of clips).
fn cost(x: &Local, a: usize, y: &Local, b: usize) -> f32 {
    (0..x.positions[a].len())
        .map(|j| {
            (x.positions[a][j] - y.positions[b][j]).length_squared()
                + (VELOCITY_FRAMES * (x.velocities[a][j] - y.velocities[b][j])).length_squared()
        })
        .sum()
}

/// How many of a clip's last frames stand still: the root below [`REST_ROOT_SPEED`] and every joint
/// below [`REST_FOOT_SPEED`], after the clip's last movement (0 for a clip that never moves). An
/// action is over there: the import types them as locomotion, so that the data has the type change
/// back that the model must predict (the starts leave from such frames, typed locomotion).
pub fn still_tail(frames: &[WorldFrame], axes: &RootAxes) -> usize {
    let l = Local::new(frames, axes);
    let still = |t: usize| l.deltas[t].0.length() < REST_ROOT_SPEED && l.velocities[t].iter().all(|v| v.length() < REST_FOOT_SPEED);
    let n = frames.len();
    let tail = (1..n).rev().take_while(|&t| still(t)).count();
    if tail + 1 >= n {
        0
    } else {
        tail
    }
}

/// A run clip is cut after its last frame at this fraction of its peak speed (smoothed over
/// [`SPEED_SMOOTHING`] frames).
const TAIL_SPEED_FRACTION: f32 = 0.95;
const SPEED_SMOOTHING: usize = 9;

/// How many frames of a run clip to keep: its decelerating tail cut off. The runs cross the capture
/// volume, speeding up from about 2.3 to 2.9 m/s and slowing to 2.7 in their last tenth; a model
/// trained on those tails slows every run down to a walk when the clip would have ended (a random
/// walk from a run's start kept running for about the clip's length, whatever the latent). With
/// the tails cut, a run's last frames lead only into the `RunOn` continuations and the run-to-walk
/// transitions.
pub fn run_length_without_tail(frames: &[WorldFrame], axes: &RootAxes) -> usize {
    let n = frames.len();
    if n < SPEED_SMOOTHING + 2 {
        return n;
    }
    let speed: Vec<f32> = frames.windows(2).map(|w| (root_of(&w[1], axes).0 - root_of(&w[0], axes).0).length()).collect();
    let smooth: Vec<f32> = speed.windows(SPEED_SMOOTHING).map(|w| w.iter().sum::<f32>() / SPEED_SMOOTHING as f32).collect();
    let peak = smooth.iter().copied().fold(0.0, f32::max);
    // smooth[k] covers frames k..=k+SPEED_SMOOTHING: keep to its middle (so a clip that never
    // slows down loses its last SPEED_SMOOTHING / 2 frames too).
    let last = smooth.iter().rposition(|&v| v >= TAIL_SPEED_FRACTION * peak).unwrap_or(smooth.len() - 1);
    (last + SPEED_SMOOTHING / 2 + 2).min(n)
}

fn smoothstep(x: f32) -> f32 {
    x * x * (3.0 - 2.0 * x)
}

/// The frames of a transition from frame `a` of `x` to frame `b` of `y`: `x`'s frames
/// `a − margin ..= a` as they are, then `window` blended frames (`x`'s `a + k` with `y`'s `b + k`,
/// weight of `y` rising smoothly), then `y`'s frames up to `b + window + margin`, the root
/// integrated from the blended displacements so the path is continuous. A stop holds `y` still
/// at `b` through the window (then goes on from `b`), a start holds `x` at `a`: the rest frames
/// are few, and what follows them in an action clip is the action.
#[allow(clippy::too_many_arguments)]
fn blend(x: &Local, xf: &[WorldFrame], a: usize, y: &Local, b: usize, window: usize, margin: usize, kind: Kind) -> Vec<WorldFrame> {
    let mut out: Vec<WorldFrame> = xf[a - margin..=a].to_vec();
    let (mut root, mut heading) = x.roots[a];
    for k in 1..=window + margin {
        let w = if k <= window { smoothstep(k as f32 / (window + 1) as f32) } else { 1.0 };
        let (ta, tb) = match kind {
            Kind::RestToWalk => (a, b + k),
            _ if kind.stops() => ((a + k).min(x.positions.len() - 1), b + k.saturating_sub(window)),
            _ => ((a + k).min(x.positions.len() - 1), b + k),
        };
        let (dx, dhx) = x.deltas[ta];
        let (dy, dhy) = y.deltas[tb];
        root += Mat3::from_rotation_y(heading) * dx.lerp(dy, w);
        heading = wrap_angle(heading + dhx + (dhy - dhx) * w);
        let to_world = Mat3::from_rotation_y(heading);
        let joints = y.positions[tb].len();
        let positions = (0..joints).map(|j| root + to_world * x.positions[ta][j].lerp(y.positions[tb][j], w)).collect();
        let rotations = (0..joints)
            .map(|j| {
                let (qa, mut qb) = (x.rotations[ta][j], y.rotations[tb][j]);
                if qa.dot(qb) < 0.0 {
                    qb = -qb;
                }
                to_world * Mat3::from_quat(qa.slerp(qb, w))
            })
            .collect();
        out.push(WorldFrame { positions, rotations, root: None });
    }
    out
}

/// `frames` moved over the ground from `blended.start` on so that in each frame of `blended` the
/// lower of `feet` stays where the frame before left it (the frames after move with the last).
/// A stop blends a walking stance into a standing one, whose feet slide against each other; the
/// changes of gait blend two stances matched in phase and skate about as their source clips do
/// without it (the import summary gives each kind's).
fn plant_lower_foot(frames: &mut [WorldFrame], feet: [usize; 2], blended: std::ops::Range<usize>) {
    let mut shift = Vec3::ZERO;
    for t in blended.start.max(1)..frames.len() {
        if blended.contains(&t) {
            let height = |f: usize| frames[t - 1].positions[f].y + frames[t].positions[f].y;
            let lower = if height(feet[0]) <= height(feet[1]) { feet[0] } else { feet[1] };
            let slid = frames[t].positions[lower] - shift - frames[t - 1].positions[lower];
            shift += Vec3::new(slid.x, 0.0, slid.z);
        }
        for p in &mut frames[t].positions {
            *p -= shift;
        }
    }
}

/// The class of a clip by its content label (`run`, or any label with `walk`) and, for speed
/// classes, its mean speed against the terciles of its gait.
fn classes_of(content: Option<&str>, l: &Local, walk_terciles: (f32, f32), run_terciles: (f32, f32)) -> Vec<Class> {
    let (speed, (rest_start, rest_end)) = (l.mean_speed, l.rest);
    let gait = match gait_of(content) {
        Some(g) => g,
        None => {
            let still = [(rest_start, Class::StillStart), (rest_end, Class::StillEnd)];
            return still.into_iter().filter(|(n, _)| *n >= MIN_REST_FRAMES).map(|(_, c)| c).collect();
        }
    };
    let ((lo, hi), slow, fast) = match gait {
        Class::Run => (run_terciles, Class::SlowRun, Class::FastRun),
        _ => (walk_terciles, Class::SlowWalk, Class::FastWalk),
    };
    let mut c = vec![gait];
    if speed <= lo {
        c.push(slow);
    }
    if speed >= hi {
        c.push(fast);
    }
    c
}

/// The gait of a clip by its content label: `run`, or any label with `walk` (walk, the turns).
pub fn gait_of(content: Option<&str>) -> Option<Class> {
    match content {
        Some("run") => Some(Class::Run),
        Some(c) if c.contains("walk") => Some(Class::Walk),
        _ => None,
    }
}

/// The first and second tercile of `speeds` (0 and ∞ when there are none).
fn terciles(mut speeds: Vec<f32>) -> (f32, f32) {
    if speeds.is_empty() {
        return (0.0, f32::INFINITY);
    }
    speeds.sort_by(f32::total_cmp);
    (speeds[speeds.len() / 3], speeds[(2 * speeds.len()) / 3])
}

/// Transitions of every [`Kind`] between `clips`, with `feet` the two foot joints (one
/// transition per pair of clips and stance foot). Pairs whose clips are too short for the
/// window and margins are skipped.
pub fn synthesize(clips: &[SourceClip], feet: [usize; 2], axes: &RootAxes, opts: &TransitionOptions) -> Vec<Transition> {
    let locals: Vec<Local> = clips.iter().map(|c| Local::new(c.frames, axes).with_rest(feet)).collect();
    let gait_speeds = |gait: Class| -> Vec<f32> {
        clips.iter().zip(&locals).filter(|(c, _)| gait_of(c.content) == Some(gait)).map(|(_, l)| l.mean_speed).collect()
    };
    let (walk_t, run_t) = (terciles(gait_speeds(Class::Walk)), terciles(gait_speeds(Class::Run)));
    let classes: Vec<Vec<Class>> = clips.iter().zip(&locals).map(|(c, l)| classes_of(c.content, l, walk_t, run_t)).collect();
    let margin = opts.margin;
    let mut out = Vec::new();
    for kind in Kind::ALL.into_iter().chain(Kind::REST) {
        let window = kind.window(opts.window);
        let (from_class, to_class) = kind.classes();
        let from: Vec<usize> = (0..clips.len()).filter(|&i| classes[i].contains(&from_class)).collect();
        let to: Vec<usize> = (0..clips.len()).filter(|&i| classes[i].contains(&to_class)).collect();
        if from.is_empty() || to.is_empty() {
            continue;
        }
        let mut rng = SmallRng::seed_from_u64(opts.seed ^ kind.seed_index().wrapping_mul(0x9E37_79B9_7F4A_7C15));
        // Random pairs, each searched whole, one transition per stance foot; or each clip's end
        // (its last CONTINUE_SPAN frames before the blend) against the first halves of some clips
        // of its gait, the best one.
        let pairs: Vec<(usize, Vec<usize>)> = if kind.continues() {
            let pick = |rng: &mut SmallRng| to[rng.random_range(0..to.len())];
            from.iter().map(|&i| (i, (0..CONTINUE_CANDIDATES.min(to.len())).map(|_| pick(&mut rng)).collect())).collect()
        } else if Kind::REST.contains(&kind) {
            // Stops into (starts out of) every kind of action alike, however few its clips: the
            // options' pairs for each content of the still clips.
            let stop = kind.stops();
            let (still, moving) = if stop { (&to, &from) } else { (&from, &to) };
            let mut contents: Vec<Option<&str>> = still.iter().map(|&i| clips[i].content).collect();
            contents.sort_unstable();
            contents.dedup();
            let mut pairs = Vec::new();
            for content in contents {
                let of: Vec<usize> = still.iter().copied().filter(|&i| clips[i].content == content).collect();
                for _ in 0..opts.pairs_per_kind {
                    let s = of[rng.random_range(0..of.len())];
                    let w = moving[rng.random_range(0..moving.len())];
                    pairs.push(if stop { (w, vec![s]) } else { (s, vec![w]) });
                }
            }
            pairs
        } else {
            (0..opts.pairs_per_kind).map(|_| (from[rng.random_range(0..from.len())], vec![to[rng.random_range(0..to.len())]])).collect()
        };
        for (i, targets) in pairs {
            let x = &locals[i];
            // a needs `margin` frames before it and `window` after; b needs `window + margin` after.
            let na = x.positions.len();
            if na < margin + window + 2 {
                continue;
            }
            // A start from rest leaves from the clip's last rest frames.
            let first_a = match kind {
                k if k.continues() => (na - window - 1).saturating_sub(CONTINUE_SPAN),
                Kind::RestToWalk => na.saturating_sub(x.rest.1),
                _ => 0,
            };
            // A start holds its first clip at `a` (blend): it needs no frames after it.
            let last_a = if kind == Kind::RestToWalk { na } else { na - window };
            let a_range = first_a.max(margin).max(1)..last_a;
            let mut best: [Option<(f32, usize, usize, usize)>; 2] = [None, None];
            for &k in targets.iter().filter(|&&k| k != i && locals[k].positions.len() >= window + margin + 2) {
                let y = &locals[k];
                let nb = y.positions.len();
                // A stop ends at the last frame of the clip's first rest, so that the action
                // follows it at once: the rest frames are alike, and a stop into the first of the
                // kick's 43 (it stands in guard before it kicks) showed the kick 3 s after the trigger.
                let b_range = match kind {
                    k if k.continues() => 1..(nb / 2).clamp(2, nb - window - margin),
                    k if k.stops() => {
                        let last = y.rest.0.clamp(2, nb - margin - 1) - 1;
                        last..last + 1
                    }
                    _ => 1..nb - window - margin,
                };
                for a in a_range.clone() {
                    let lower = usize::from(x.positions[a][feet[1]].y < x.positions[a][feet[0]].y);
                    for b in b_range.clone() {
                        let c = cost(x, a, y, b);
                        if best[lower].is_none_or(|(bc, ..)| c < bc) {
                            best[lower] = Some((c, k, a, b));
                        }
                    }
                }
            }
            if kind.continues() {
                // One continuation per clip: the better-matched foot.
                if let [Some(l), Some(r)] = best {
                    best = if l.0 <= r.0 { [Some(l), None] } else { [None, Some(r)] };
                }
            }
            for (f, m) in best.into_iter().enumerate() {
                let Some((cost, k, a, b)) = m else { continue };
                let mut frames = blend(x, clips[i].frames, a, &locals[k], b, window, margin, kind);
                if Kind::REST.contains(&kind) {
                    plant_lower_foot(&mut frames, feet, margin + 1..margin + 1 + window);
                }
                out.push(Transition {
                    kind,
                    from: clips[i].name.to_string(),
                    to: clips[k].name.to_string(),
                    from_frame: a,
                    to_frame: b,
                    stance_foot: feet[f],
                    cost,
                    turn_deg_per_s: None,
                    frames,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mvae::pose::features;

    const AXES: RootAxes = RootAxes { root_joint: 0, forward: Vec3::Z, up: Vec3::X };

    /// A two-joint "character": a root at height 1 m and a foot swinging forward and back with
    /// period `period` frames, walking along its heading at `speed` m/frame while turning `turn`
    /// rad/frame.
    fn clip(n: usize, speed: f32, period: f32, turn: f32) -> Vec<WorldFrame> {
        let (mut p, mut h) = (Vec3::ZERO, 0.3f32);
        (0..n)
            .map(|t| {
                let r = Mat3::from_rotation_y(h);
                let phase = std::f32::consts::TAU * t as f32 / period;
                let foot = Vec3::new(0.1, 0.05 + 0.05 * phase.cos(), 0.2 * phase.sin());
                let frame = WorldFrame { positions: vec![p + Vec3::Y, p + r * foot], rotations: vec![r, r], root: None };
                p += r * Vec3::new(0.0, 0.0, speed);
                h += turn;
                frame
            })
            .collect()
    }

    #[test]
    fn a_bent_run_turns_as_profiled_and_its_stance_foot_does_not_slide_more() {
        let frames = clip(90, 0.08, 20.0, 0.0);
        let rate = 60f32.to_radians() / 30.0;
        let out = bend(&frames, [1, 0], rate, 10);
        let rows = features(&out, &AXES);
        // Straight in the margins, the full rate in the middle, to the left (positive heading change).
        assert!(rows[1..10].iter().all(|r| r[2].abs() < 1e-5));
        assert!(rows[80..].iter().all(|r| r[2].abs() < 1e-5));
        assert!(rows[30..60].iter().all(|r| (r[2] - rate).abs() < 1e-4), "{:?}", rows[45]);
        let turned = wrap_angle(root_of(&out[89], &AXES).1 - root_of(&frames[89], &AXES).1);
        let expected: f32 = (0..90).map(|t| rate * turn_profile(t, 90, 10)).sum();
        assert!((turned - expected).abs() < 1e-3 && expected > 60f32.to_radians(), "{turned} {expected}");
        // The lower foot moves frame to frame by just as much as in the source (the toy's foot, always
        // the lower joint, slides as it swings: the bend adds nothing to that); the root's path bends.
        for t in 1..90 {
            let (a, b) =
                ((out[t].positions[1] - out[t - 1].positions[1]).length(), (frames[t].positions[1] - frames[t - 1].positions[1]).length());
            assert!((a - b).abs() < 1e-5, "frame {t}: {a} against {b}");
        }
        // Joint positions and rotations in root space are the source's, to the displacement of the pivot.
        let (lo, ls) = (Local::new(&out, &AXES), Local::new(&frames, &AXES));
        for t in 0..90 {
            assert!((lo.positions[t][1] - ls.positions[t][1]).length() < 1e-4, "frame {t}");
        }
        // Too short for the margins and ramps: not bent.
        let runs = [
            SourceClip { name: "r", content: Some("run"), frames: &frames },
            SourceClip { name: "s", content: Some("run"), frames: &frames[..40] },
        ];
        let every = TransitionOptions { run_turn_share: 1.0, ..Default::default() };
        let made = run_turns(&runs, [1, 0], 30.0, &every);
        assert_eq!(made.len(), 1);
        assert!((TURN_RATES_DEG_PER_S.0..=TURN_RATES_DEG_PER_S.1).contains(&made[0].turn_deg_per_s.unwrap()));
        assert!(made[0].name().starts_with("transition_run-turn-"));
    }

    #[test]
    fn a_share_of_the_runs_is_bent_as_every_run_would_be() {
        let frames = clip(90, 0.08, 20.0, 0.0);
        let names = ["a", "b", "c", "d", "e", "f"];
        let runs: Vec<SourceClip> = names.iter().map(|n| SourceClip { name: n, content: Some("run"), frames: &frames }).collect();
        let share = |s: f32| run_turns(&runs, [1, 0], 30.0, &TransitionOptions { run_turn_share: s, ..Default::default() });
        let (every, half) = (share(1.0), share(0.5));
        assert_eq!((every.len(), half.len(), share(0.0).len()), (6, 3, 0));
        for t in &half {
            let same = every.iter().find(|e| e.from == t.from).unwrap();
            assert_eq!((same.kind, same.turn_deg_per_s), (t.kind, t.turn_deg_per_s));
        }
    }

    #[test]
    fn a_run_is_cut_where_it_slows_down() {
        // 60 frames at 8 cm per frame, then 20 slowing to 4 cm: cut near frame 60.
        let mut frames = clip(61, 0.08, 30.0, 0.0);
        let mut p = frames.last().unwrap().positions[0] - Vec3::Y;
        for k in 1..=20 {
            p += Vec3::new(0.0, 0.0, 0.08 - 0.002 * k as f32);
            let r = Mat3::IDENTITY;
            frames.push(WorldFrame { positions: vec![p + Vec3::Y, p], rotations: vec![r, r], root: None });
        }
        let axes = RootAxes { root_joint: 0, forward: Vec3::Z, up: Vec3::X };
        let kept = run_length_without_tail(&frames, &axes);
        assert!((60..=66).contains(&kept), "{kept}");
        // A steady clip is cut at the middle of its last smoothing window: 4 frames.
        assert_eq!(run_length_without_tail(&clip(80, 0.08, 30.0, 0.0), &axes), 76);
    }

    #[test]
    fn blending_a_clip_with_itself_reproduces_it() {
        let frames = clip(60, 0.04, 30.0, 0.01);
        let l = Local::new(&frames, &AXES);
        let out = blend(&l, &frames, 20, &l, 20, 15, 10, Kind::WalkOn);
        assert_eq!(out.len(), 10 + 1 + 15 + 10);
        for (k, f) in out.iter().enumerate() {
            let g = &frames[10 + k];
            for j in 0..2 {
                assert!((f.positions[j] - g.positions[j]).length() < 1e-4, "frame {k} joint {j}");
                assert!((f.rotations[j] - g.rotations[j]).abs_diff_eq(Mat3::ZERO, 1e-4), "frame {k} joint {j}");
            }
        }
    }

    #[test]
    fn the_root_velocity_ramps_from_one_clip_to_the_other() {
        let (slow, fast) = (clip(80, 0.03, 36.0, 0.0), clip(80, 0.08, 24.0, 0.02));
        let (ls, lf) = (Local::new(&slow, &AXES), Local::new(&fast, &AXES));
        let (window, margin) = (15, 10);
        let out = blend(&ls, &slow, 30, &lf, 12, window, margin, Kind::SlowToFastWalk);
        let rows = features(&out, &AXES);
        let speed: Vec<f32> = rows.iter().map(|r| (r[0] * r[0] + r[1] * r[1]).sqrt()).collect();
        // Before the blend: the slow clip's 3 cm per frame; after it: the fast clip's 8 cm and its turn.
        assert!(speed[..margin].iter().all(|s| (s - 0.03).abs() < 1e-4), "{speed:?}");
        assert!(speed[margin + window..].iter().all(|s| (s - 0.08).abs() < 1e-4), "{speed:?}");
        assert!(rows[margin + window..].iter().all(|r| (r[2] - 0.02).abs() < 1e-4));
        // In between it never falls back or jumps: monotone, steps under a fifth of the change.
        for w in speed.windows(2) {
            assert!(w[1] >= w[0] - 1e-5 && w[1] - w[0] < 0.2 * 0.05, "{speed:?}");
        }
    }

    #[test]
    fn the_match_is_in_phase_and_both_stance_feet_are_made() {
        // The same motion labelled twice, the second 7 frames later in its cycle: the best match
        // of a frame is the one in the same phase. (At different speeds the root's part of the
        // velocities moves this toy's match off phase: its feet, unlike a capture's, do not plant.)
        let walk = clip(120, 0.05, 30.0, 0.0);
        let run = clip(127, 0.05, 30.0, 0.0)[7..].to_vec();
        let clips =
            [SourceClip { name: "w", content: Some("walk"), frames: &walk }, SourceClip { name: "r", content: Some("run"), frames: &run }];
        let opts = TransitionOptions { pairs_per_kind: 4, ..Default::default() };
        let ts = synthesize(&clips, [1, 0], &AXES, &opts);
        let walk_to_run: Vec<&Transition> = ts.iter().filter(|t| t.kind == Kind::WalkToRun).collect();
        assert!(!walk_to_run.is_empty());
        assert!(ts.iter().all(|t| t.from != t.to));
        // One clip per pair and stance foot: with joint 0 (the root, always higher) and the foot
        // as the two "feet", only the foot is ever the lower, so every transition names it.
        assert!(walk_to_run.iter().all(|t| t.stance_foot == 1 && t.from == "w" && t.to == "r"));
        for t in &walk_to_run {
            assert_eq!(t.from_frame % 30, (t.to_frame + 7) % 30, "in phase");
            assert_eq!(t.frames.len(), opts.margin + 1 + opts.window + opts.margin);
        }
        // Speed classes and continuations need more than one clip per gait: none of those here.
        assert!(ts.iter().all(|t| matches!(t.kind, Kind::WalkToRun | Kind::RunToWalk)));
        // With a second run, each run's end continues into the other's first half.
        let run2 = clip(120, 0.09, 30.0, 0.01);
        let three = [clips[0].clone(), clips[1].clone(), SourceClip { name: "r2", content: Some("run"), frames: &run2 }];
        let on: Vec<Transition> = synthesize(&three, [1, 0], &AXES, &opts).into_iter().filter(|t| t.kind == Kind::RunOn).collect();
        assert_eq!(on.len(), 2, "one per run clip");
        for t in &on {
            assert_ne!(t.from, t.to);
            assert!(t.from_frame >= 120 - 1 - opts.window - CONTINUE_SPAN && t.to_frame < 60, "{} {}", t.from_frame, t.to_frame);
        }
    }

    /// An "action" clip: standing still for 20 frames, the foot lifted and put back over 40, still
    /// for 20 more.
    fn action() -> Vec<WorldFrame> {
        (0..80)
            .map(|t| {
                let lift = if (20..60).contains(&t) { 0.2 * (std::f32::consts::PI * (t - 20) as f32 / 40.0).sin() } else { 0.0 };
                let r = Mat3::from_rotation_y(0.3);
                WorldFrame { positions: vec![Vec3::Y, r * Vec3::new(0.1, 0.1 + lift, 0.0)], rotations: vec![r, r], root: None }
            })
            .collect()
    }

    #[test]
    fn walks_and_runs_stop_where_an_actions_first_rest_ends_and_walks_start_from_its_last_rest() {
        let (walk, run, act) = (clip(120, 0.04, 30.0, 0.0), clip(120, 0.09, 20.0, 0.0), action());
        let l = Local::new(&act, &AXES).with_rest([1, 0]);
        // Frames 0–20 are still; frame 60 has the pose of rest but the foot moved into it.
        assert_eq!(l.rest, (21, 19));
        let clips = [
            SourceClip { name: "w", content: Some("walk"), frames: &walk },
            SourceClip { name: "r", content: Some("run"), frames: &run },
            SourceClip { name: "a", content: Some("raise-up-left-hand"), frames: &act },
        ];
        let opts = TransitionOptions { pairs_per_kind: 2, ..Default::default() };
        let ts = synthesize(&clips, [1, 0], &AXES, &opts);
        for kind in Kind::REST {
            let made: Vec<&Transition> = ts.iter().filter(|t| t.kind == kind).collect();
            assert!(!made.is_empty(), "{kind:?}");
            let (window, pace) = match kind {
                Kind::RunToRest => (RUN_STOP_WINDOW_FACTOR * opts.window, 0.09),
                _ => (REST_WINDOW_FACTOR * opts.window, 0.04),
            };
            for t in made {
                let from = match kind {
                    Kind::RunToRest => "r",
                    Kind::WalkToRest => "w",
                    _ => "a",
                };
                assert_eq!(t.from, from);
                assert_eq!(t.frames.len(), opts.margin + 1 + window + opts.margin);
                let speed: Vec<f32> = features(&t.frames, &AXES).iter().map(|r| r[0].hypot(r[1])).collect();
                let (first, last) = (&speed[..opts.margin], &speed[opts.margin + window..]);
                let (moving, still) = if kind.stops() { (first, last) } else { (last, first) };
                assert!(moving.iter().all(|s| (s - pace).abs() < 1e-4) && still.iter().all(|s| *s < 1e-4), "{kind:?} {speed:?}");
                // The lower foot (this toy's only foot, which slides as it swings) stays put
                // through the blend.
                for f in opts.margin + 1..=opts.margin + window {
                    let slid = t.frames[f].positions[1] - t.frames[f - 1].positions[1];
                    assert!(slid.x.hypot(slid.z) < 1e-5, "{kind:?} frame {f}: {slid}");
                }
                if kind.stops() {
                    assert_eq!(t.to_frame, 20, "stops in the last of the first rest frames");
                } else {
                    assert!(t.from_frame >= 60, "starts from the last rest frames: {}", t.from_frame);
                }
            }
        }
        // Locomotion alone has no rest clips, and makes none of these.
        assert!(synthesize(&clips[..2], [1, 0], &AXES, &opts).iter().all(|t| !Kind::REST.contains(&t.kind)));
    }
}
