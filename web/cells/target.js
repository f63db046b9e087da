// Cell 3: the Target policy, with and without the energy penalty side by side
// (src/web/cells/target_policy.rs); returns the cell, whose character the value maps follow.
import { $, SEEDS, addCell, readout } from '../page.js';

export function setupTarget({ wasm, model, clips }, targetPolicy, noEnergyPolicy, targetInfo) {
  const target = new wasm.TargetPolicyCell(model, clips, targetPolicy, 'with the energy penalty', SEEDS.target);
  if (noEnergyPolicy) target.add_policy(noEnergyPolicy, 'without it', SEEDS.target);
  else $('target-mode').disabled = true;
  targetInfo.textContent = [targetPolicy, noEnergyPolicy].filter(Boolean).map((p) => p.describe()).join(' · ');
  $('target-mode').addEventListener('change', (e) => target.set_mode(Number(e.target.value)));
  $('target-respawn').addEventListener('change', (e) => target.set_respawn(e.target.checked));
  $('target-new').addEventListener('click', () => target.new_target());
  $('target-follow').addEventListener('change', (e) => target.set_follow(e.target.checked));
  // One row per policy shown, as the page shows it and the tests read it.
  const rows = () => Array.from(target.shown_policies(), (k) => ({
    label: target.label(k),
    reached: target.reached(k),
    secondsPerTarget: target.seconds_per_target(k),
    distance: target.distance(k),
    target: Array.from(target.target_of(k)),
    root: Array.from(target.root_of(k)),
    energy: target.energy(k),
    skateOverMocap: target.skate_over_mocap(k),
    diverged: target.diverged(k),
  }));
  const targetCell = addCell('target', $('target-canvas'), target, () => ({
    controlStepsPerSecond: target.steps_per_second(),
    policies: rows(),
  }));
  targetCell.onClick = (x, y) => target.click(x, y);
  const fmt = (v, d) => (v == null ? '–' : v.toFixed(d));
  targetCell.afterDraw = readout($('target-readout'), () =>
    rows().map((r) => `${r.label}: targets reached ${r.reached} · ${fmt(r.secondsPerTarget, 1)} s per target · ` +
      `E ${fmt(r.energy, 3)} · foot skate ${fmt(r.skateOverMocap, 2)}× the mocap's` +
      (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '')).join('\n') +
    ` · ${target.steps_per_second().toFixed(1)} control steps/s`);
  window.mvae.target = target;

  return { target, targetCell };
}
