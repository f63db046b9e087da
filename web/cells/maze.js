// Cell 7: the Maze runner (src/web/cells/maze.rs), the hierarchical policy over the Target policy.
import { $, SEEDS, addCell, readout } from '../page.js';

export function setupMaze({ wasm, model, clips }, mazePolicy, targetPolicy) {
  const maze = new wasm.MazeCell(model, clips, mazePolicy, targetPolicy, SEEDS.maze);
  $('maze-above').addEventListener('change', (e) => maze.set_view_from_above(e.target.checked));
  // The cell's readout, as the page shows it and the tests read it.
  const values = () => ({
    sectors: maze.sectors(),
    seconds: maze.seconds(),
    episodes: maze.episodes(),
    endedByWall: maze.ended_by_wall(),
    meanSectors: maze.mean_sectors(),
    position: Array.from(maze.position()),
    dropping: maze.dropping(),
    diverged: maze.diverged(),
  });
  const mazeCell = addCell('maze', $('maze-canvas'), maze, () => ({ controlStepsPerSecond: maze.steps_per_second(), ...values() }));
  $('maze-drop').addEventListener('click', () => maze.drop_next_click());
  mazeCell.onClick = (x, y) => maze.click(x, y);
  mazeCell.afterDraw = readout($('maze-readout'), () => {
    const r = values();
    return (r.dropping ? 'click inside the maze to drop the character · ' : '') +
      `${r.sectors} sectors in ${r.seconds.toFixed(0)} s this episode` +
      (r.episodes ? ` · ${r.episodes} episode(s) before, ${r.meanSectors.toFixed(0)} sectors each, ${r.endedByWall} ended by a wall` : '') +
      ` · ${maze.steps_per_second().toFixed(1)} control steps/s` + (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
  });
  window.mvae.maze = maze;
}
