// Cell 10: the mocap clips played back (src/web/cells/mocap_player.rs).
import { $, addCell } from '../page.js';

export function setupPlayback({ wasm, clips, clipNames }) {
  const player = new wasm.ClipPlayer(clips);
  const select = $('playback-clip');
  clipNames.forEach((n, i) => select.add(new Option(n, i)));
  select.addEventListener('change', () => player.set_clip(Number(select.value)));
  $('playback-follow').addEventListener('change', (e) => player.set_follow(e.target.checked));
  player.reset = () => player.set_clip(Number(select.value));
  addCell('playback', $('playback-canvas'), player, () => ({ frames: player.steps() }));
}
