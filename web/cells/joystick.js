// Cell 5: the Joystick policy (src/web/cells/joystick.rs), steered with keys, a gamepad or a
// touch drag.
import { $, SEEDS, addCell, readout, slider } from '../page.js';

/**
 * The Joystick cell's command from the keyboard (while the canvas is hovered or focused), a
 * gamepad's left stick (polled every step) or a touch drag, as (right, forward, speed).
 */
function joystickControls(cell, sim, speedEl, range, deadzone) {
  const DIRS = { w: [0, 1], arrowup: [0, 1], s: [0, -1], arrowdown: [0, -1], a: [-1, 0], arrowleft: [-1, 0], d: [1, 0], arrowright: [1, 0] };
  const held = new Set();
  let run = false;
  let touch = [0, 0];
  const [lo, hi] = range;
  const active = () => cell.hovered || document.activeElement === cell.canvas;
  window.addEventListener('keydown', (e) => {
    if (!active() || e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    const k = e.key.toLowerCase();
    if (k in DIRS) {
      held.add(k);
      e.preventDefault(); // arrows would scroll the page
    } else if (e.key === 'Shift') run = true;
    else if (/^[1-9]$/.test(e.key)) {
      speedEl.value = (lo + ((hi - lo) * (Number(e.key) - 1)) / 8).toFixed(1);
      speedEl.dispatchEvent(new Event('input'));
    }
  });
  window.addEventListener('keyup', (e) => {
    held.delete(e.key.toLowerCase());
    if (e.key === 'Shift') run = false;
  });
  window.addEventListener('blur', () => {
    held.clear();
    run = false;
  });
  cell.touchStick = (x, y) => (touch = [x, y]);
  const gamepad = () => [...(navigator.getGamepads?.() ?? [])].find((g) => g?.connected && g.axes.length >= 2);
  const pushed = (x, y) => Math.hypot(x, y) >= deadzone;
  // A stick or drag sets the speed by how far it is pushed, over the trained range.
  const bySpeed = (x, y) => lo + (hi - lo) * Math.min(1, (Math.hypot(x, y) - deadzone) / (1 - deadzone));
  cell.beforeStep = () => {
    const pad = gamepad();
    cell.gamepad = pad?.id ?? null;
    if (pad && pushed(pad.axes[0], -pad.axes[1])) return sim.set_command(pad.axes[0], -pad.axes[1], bySpeed(pad.axes[0], -pad.axes[1]));
    if (pushed(...touch)) return sim.set_command(touch[0], touch[1], bySpeed(...touch));
    const [x, y] = [...held].reduce(([x, y], k) => [x + DIRS[k][0], y + DIRS[k][1]], [0, 0]);
    sim.set_command(x, y, run ? hi : Number(speedEl.value));
  };
}

export function setupJoystick({ wasm, model, clips }, policy) {
  const joystick = new wasm.JoystickCell(model, clips, policy, SEEDS.joystick);
  const range = Array.from(joystick.speed_range());
  const speedEl = $('joystick-speed');
  speedEl.min = range[0];
  slider('joystick-speed', () => {}, { value: joystick.walk_speed().toFixed(1), max: range[1] }, (v) => `${Number(v).toFixed(1)} m/s`);
  $('joystick-follow').addEventListener('change', (e) => joystick.set_follow(e.target.checked));
  const joystickCell = addCell('joystick', $('joystick-canvas'), joystick, () => ({
    controlStepsPerSecond: joystick.steps_per_second(),
    viewRight: joystick.view_heading(1, 0),
    gamepad: joystickCell.gamepad ?? null,
    heading: joystick.heading(),
    direction: joystick.direction(),
    speed: joystick.speed(),
    desiredSpeed: joystick.desired_speed(),
    position: Array.from(joystick.position()),
    diverged: joystick.diverged(),
  }));
  joystickControls(joystickCell, joystick, speedEl, range, wasm.JoystickCell.stick_deadzone());
  const deg = (a) => ((a * 180) / Math.PI).toFixed(0);
  joystickCell.afterDraw = readout($('joystick-readout'), () => {
    $('joystick-gamepad').textContent = joystickCell.gamepad ? `gamepad: ${joystickCell.gamepad}` : 'no gamepad';
    const diverged = joystick.diverged();
    return `heading off by ${deg(joystick.heading_offset())}° · speed ${(joystick.speed() ?? 0).toFixed(2)} of ${joystick.desired_speed().toFixed(2)} m/s · ` +
      `${joystick.steps_per_second().toFixed(1)} control steps/s` + (diverged ? ` · ${diverged} reset(s) after a diverged pose` : '');
  });
  window.mvae.joystick = joystick;
}
