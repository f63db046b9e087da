// Cell 7: the Maze runner (src/web/cells/maze.rs), the hierarchical policy over the Target policy.
import { $, SEEDS, addCell, readout } from '../page.js';

export function setupMaze({ wasm, model, clips }, mazePolicy, targetPolicy) {
  const maze = new wasm.MazeCell(model, clips, mazePolicy, targetPolicy, SEEDS.maze);
  $('maze-above').addEventListener('change', (e) => maze.set_view_from_above(e.target.checked));
  const mazeCell = addCell('maze', $('maze-canvas'), maze, () => ({
    controlStepsPerSecond: maze.steps_per_second(),
    ...JSON.parse(maze.readout()),
  }));
  $('maze-drop').addEventListener('click', () => maze.drop_next_click());
  mazeCell.onClick = (x, y) => maze.click(x, y);
  mazeCell.afterDraw = readout($('maze-readout'), () => {
    const r = JSON.parse(maze.readout());
    return (r.dropping ? 'click inside the maze to drop the character · ' : '') +
      `${r.sectors} sectors in ${r.seconds.toFixed(0)} s this episode` +
      (r.episodes ? ` · ${r.episodes} episode(s) before, ${r.meanSectors.toFixed(0)} sectors each, ${r.endedByWall} ended by a wall` : '') +
      ` · ${maze.steps_per_second().toFixed(1)} control steps/s` + (r.diverged ? ` · ${r.diverged} reset(s) after a diverged pose` : '');
  });
  window.mvae.maze = maze;
}
