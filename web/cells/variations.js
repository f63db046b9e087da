// Cell 8: variations, the Target policy with random actions mixed in (src/web/cells/variations.rs).
import { $, SEEDS, addCell, readout, slider } from '../page.js';

export function setupVariations({ wasm, model, clips }, targetPolicy) {
  const variations = new wasm.VariationsCell(model, clips, targetPolicy, SEEDS.variations);
  slider('variations-count', (n) => variations.set_count(n), { value: variations.count(), max: wasm.VariationsCell.max_count() });
  slider('variations-p', (p) => variations.set_probability(p), { value: variations.probability() });
  $('variations-follow').addEventListener('change', (e) => variations.set_follow(e.target.checked));
  const variationsCell = addCell('variations', $('variations-canvas'), variations, () => ({
    steps: variations.steps(),
    reached: variations.reached(),
    controlStepsPerSecond: variations.steps_per_second(),
  }));
  variationsCell.onClick = (x, y) => variations.click(x, y);
  variationsCell.afterDraw = readout($('variations-readout'), () => {
    const diverged = variations.diverged();
    return `${variations.reached()} targets reached · ${variations.steps_per_second().toFixed(1)} control steps/s` +
      (diverged ? ` · ${diverged} reset(s) after a diverged pose` : '');
  });
  window.mvae.variationsReset = () => variations.reset();
  window.mvae.variationsRoots = () => {
    const r = Array.from(variations.roots());
    return r.filter((_, i) => i % 2 === 0).map((x, i) => [x, r[2 * i + 1]]);
  };
}
