// Cell 6: the Path follower (src/web/cells/path_follower.rs) on the figure 8 or a drawn path.
import { $, SEEDS, addCell, readout, slider } from '../page.js';

export function setupPath({ wasm, model, clips }, policy) {
  const path = new wasm.PathFollowerCell(model, clips, policy, SEEDS.path);
  const [lo, hi] = Array.from(wasm.PathFollowerCell.rate_range());
  const rateEl = $('path-rate');
  rateEl.min = lo;
  slider('path-rate', (r) => path.set_rate(r), { value: 1, max: hi }, (v) => `${Number(v).toFixed(2)}×`);
  const drawBox = $('path-draw');
  const followBox = $('path-follow');
  drawBox.addEventListener('change', () => {
    path.set_drawing(drawBox.checked);
    $('path-canvas').classList.toggle('drawing', drawBox.checked); // a touch drag draws instead of scrolling
    followBox.checked = !drawBox.checked;
    path.set_follow(followBox.checked);
  });
  $('path-figure8').addEventListener('click', () => path.use_figure_eight());
  $('path-variations').addEventListener('change', (e) => path.set_variations(e.target.checked));
  followBox.addEventListener('change', () => path.set_follow(followBox.checked));
  // The cell's readout, as the page shows it and the tests read it.
  const values = () => ({
    pathDistance: path.path_distance(),
    meanPathDistance: path.mean_path_distance(),
    targetDistance: path.target_distance(),
    withinReach: path.within_reach(),
    pathSeconds: path.path_seconds(),
    pathSpeed: path.path_speed(),
    rate: path.rate(),
    characters: path.characters(),
    energy: path.energy(),
    skateOverMocap: path.skate_over_mocap(),
    diverged: path.diverged(),
  });
  const pathCell = addCell('path', $('path-canvas'), path, () => ({
    steps: path.steps(),
    controlStepsPerSecond: path.steps_per_second(),
    drawing: path.drawing(),
    ...values(),
  }));
  let penNote = '';
  pathCell.pen = {
    active: () => path.drawing(),
    down: (x, y) => path.pen_down(x, y),
    move: (x, y) => path.pen_move(x, y),
    up: () => {
      penNote = path.pen_up();
      pathCell.dirty = true;
    },
  };
  const fmt = (v, d) => (v == null ? '–' : v.toFixed(d));
  pathCell.afterDraw = readout($('path-readout'), () => {
    const r = values();
    return (penNote ? `${penNote} · ` : '') +
      `${fmt(r.pathDistance, 2)} m from the path (last 5 s), ${fmt(r.meanPathDistance, 2)} m since the start · ` +
      `${fmt(r.targetDistance, 2)} m behind the target, within 0.6 m (the paper's 2 ft) of it ${fmt(100 * (r.withinReach ?? 0), 0)}% of the time · ` +
      `target at ${r.pathSpeed.toFixed(2)} m/s, a lap in ${(r.pathSeconds / r.rate).toFixed(0)} s · ` +
      `E ${fmt(r.energy, 3)} · foot skate ${fmt(r.skateOverMocap, 2)}× the mocap's · ${path.steps_per_second().toFixed(1)} control steps/s` +
      (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
  });
  window.mvae.path = path;
}
