// Cell 10: the mocap clips played back, or a BVH file the visitor drops or picks, with the
// model's random walk beside it (src/web/cells/mocap_player.rs).
import { $, addCell } from '../page.js';

export function setupPlayback({ wasm, model, clips, clipNames }, walk) {
  const player = new wasm.ClipPlayer(model, clips, 10);
  const select = $('playback-clip');
  const readout = $('playback-readout');
  clipNames.forEach((n, i) => select.add(new Option(n, i)));
  select.addEventListener('change', () => {
    player.set_clip(Number(select.value));
    readout.textContent = '';
  });
  $('playback-follow').addEventListener('change', (e) => player.set_follow(e.target.checked));
  $('playback-beside').addEventListener('change', (e) => player.set_beside(e.target.checked));
  // A file is read here and parsed in wasm by the trainer's reader; its error (file and line)
  // shows in the cell and the clip playing goes on.
  const play = async (file) => {
    if (!file) return;
    try {
      readout.textContent = player.load_bvh(await file.text(), file.name);
      readout.classList.remove('error-text');
    } catch (err) {
      readout.textContent = err.message ?? String(err);
      readout.classList.add('error-text');
    }
  };
  $('playback-file').addEventListener('change', (e) => play(e.target.files[0]));
  const canvas = $('playback-canvas');
  canvas.addEventListener('dragover', (e) => e.preventDefault());
  canvas.addEventListener('drop', (e) => {
    e.preventDefault();
    play(e.dataTransfer.files[0]);
  });
  $('playback-to-walk').addEventListener('click', () => walk.startFrom(player.pose(), player.clip_name()));
  player.reset = () => player.set_clip(Number(select.value));
  addCell('playback', canvas, player, () => ({ frames: player.steps(), clip: player.clip_name(), readout: readout.textContent }));
}
