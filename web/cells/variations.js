// Cell 8: variations, the Target policy with random actions mixed in (src/web/cells/variations.rs).
import { $, SEEDS, addCell, slider } from '../page.js';

export function setupVariations({ wasm, model, clips }, targetPolicy) {
  const variations = new wasm.VariationsCell(model, clips, targetPolicy, SEEDS.variations);
  slider('variations-count', (n) => variations.set_count(n), { value: variations.count(), max: wasm.VariationsCell.max_count() });
  slider('variations-p', (p) => variations.set_probability(p), { value: variations.probability() });
  $('variations-follow').addEventListener('change', (e) => variations.set_follow(e.target.checked));
  const variationsCell = addCell('variations', $('variations-canvas'), variations, () => ({ steps: variations.steps(), reached: variations.reached() }));
  variationsCell.onClick = (x, y) => variations.click(x, y);
  window.mvae.variationsReset = () => variations.reset();
  window.mvae.variationsRoots = () => {
    const r = Array.from(variations.roots());
    return r.filter((_, i) => i % 2 === 0).map((x, i) => [x, r[2 * i + 1]]);
  };
}
