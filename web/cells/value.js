// Cell 4: the critics of the Target and timed Target policies as maps over target positions
// and over distance × time left (src/web/cells/value_function.rs), following cell 3's character.
import { $, context2d } from '../page.js';

// The value maps are recomputed every this many steps of the Target cell (2 Hz at 30 Hz).
const VALUE_REFRESH_STEPS = 15;
// Critic evaluations per frame while a refresh is under way (two maps of 41 × 41 take 8 frames).
const VALUE_POINTS_PER_FRAME = 421;

export function setupValue({ wasm, model }, { target, targetCell }, targetPolicy, timedPolicy) {
  const value = new wasm.ValueFunctionCell(model, targetPolicy);
  if (timedPolicy) value.set_timed(model, timedPolicy);
  const valueCanvas = $('value-canvas');
  const valueCtx = context2d(valueCanvas);
  let valueShown = false;
  let refreshedAt = -Infinity;
  const drawValue = () => value.draw(valueCtx, valueCanvas.width, valueCanvas.height);
  new IntersectionObserver((e) => {
    valueShown = e[0].isIntersecting;
    if (valueShown && value.refreshes() === 0) {
      value.refresh(target.pose(), target.local_target());
      while (!value.work(VALUE_POINTS_PER_FRAME));
      drawValue();
    }
  }).observe(valueCanvas);
  // The maps follow the character of cell 3 while the value canvas is on screen, a slice of
  // grid points per frame: cell 3 runs while either canvas is on screen.
  targetCell.alsoShows(valueCanvas);
  const drawTarget = targetCell.afterDraw;
  targetCell.afterDraw = (shown) => {
    drawTarget(shown);
    if (!valueShown) return;
    if (value.pending()) {
      if (value.work(VALUE_POINTS_PER_FRAME)) drawValue();
    } else if (targetCell.steps - refreshedAt >= VALUE_REFRESH_STEPS) {
      refreshedAt = targetCell.steps;
      value.refresh(target.pose(), target.local_target());
    }
  };
  const hoverText = $('value-readout');
  // Hover with a mouse; a tap (touch) reads the value where it lands.
  const readAt = (e) => {
    const r = valueCanvas.getBoundingClientRect();
    const [x, y] = [((e.clientX - r.left) * valueCanvas.width) / r.width, ((e.clientY - r.top) * valueCanvas.height) / r.height];
    hoverText.textContent = value.hover(x, y, valueCanvas.width, valueCanvas.height) || '\u00a0';
    drawValue();
  };
  valueCanvas.addEventListener('pointermove', readAt);
  valueCanvas.addEventListener('pointerdown', readAt);
  window.mvae.valueStatus = () => ({ refreshes: value.refreshes(), refreshMs: value.refresh_ms(), timed: !!timedPolicy });

}
