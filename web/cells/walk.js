// Cell 1: the random walk (src/web/cells/random_walk.rs), with its trajectories, speed mix and
// the gating plot of cell 9.
import { $, SEEDS, addCell, context2d, readout, slider } from '../page.js';

export function setupWalk({ wasm, model, clips, clipNames }) {
  const walk = new wasm.RandomWalkCell(model, clips, SEEDS.walk);
  const walkClip = $('walk-clip');
  clipNames.forEach((n, i) => walkClip.add(new Option(n, i)));
  walkClip.value = '0';
  $('walk-at').value = Math.round(wasm.RandomWalkCell.first_start_at() * 100);
  const restartWalk = () => walk.set_start(Number(walkClip.value), Number($('walk-at').value) / 100);
  walkClip.addEventListener('change', restartWalk);
  $('walk-at').addEventListener('change', restartWalk);
  $('walk-restart').addEventListener('click', restartWalk);
  $('walk-follow').addEventListener('change', (e) => walk.set_follow(e.target.checked));
  slider('walk-count', (n) => {
    walk.set_count(n);
    $('gating-char').max = n;
  }, { value: walk.count(), max: wasm.RandomWalkCell.max_count() });
  $('gating-char').max = walk.count();
  slider('gating-char', (i) => walk.select(i - 1));
  const walkStatus = () => ({ frames: walk.steps(), resets: walk.resets(), running: walk.walk_running_fraction(), mocapRunning: walk.mocap_running_fraction() });
  const walkCell = addCell('walk', $('walk-canvas'), walk, walkStatus, [$('walk-plot'), $('walk-speeds'), $('gating-canvas')]);
  const plot = context2d($('walk-plot'));
  const speeds = context2d($('walk-speeds'));
  const gating = context2d($('gating-canvas'));
  // Where the walks start when it is not a shipped clip (cell 10's "start the random walk" button).
  let startedFrom = '';
  const walkResets = readout($('walk-readout'), () => [startedFrom, walk.resets() ? `${walk.resets()} character(s) reset after a diverged pose` : '']
    .filter(Boolean).join(' · '));
  for (const el of [walkClip, $('walk-at'), $('walk-restart')]) el.addEventListener(el.tagName === 'BUTTON' ? 'click' : 'change', () => (startedFrom = ''));
  walkCell.afterDraw = (shown) => {
    walkResets();
    if (shown(plot.canvas)) walk.draw_trajectories(plot, plot.canvas.width, plot.canvas.height);
    if (shown(speeds.canvas)) walk.draw_speed_mix(speeds, speeds.canvas.width, speeds.canvas.height);
    if (shown(gating.canvas)) walk.draw_gating(gating, gating.canvas.width, gating.canvas.height);
  };
  return {
    /** Start the walks from `pose` (feature units), a frame of `name`. */
    startFrom(pose, name) {
      walk.set_start_pose(pose);
      startedFrom = `started from a frame of ${name}`;
    },
  };
}
