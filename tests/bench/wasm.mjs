// The wasm-bindgen module of a build under node, shared by the benchmarks that run it (bench.mjs,
// vs-ort.mjs).
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

/** The module built in `dir` (mvae.js beside mvae_bg.wasm), initialised. */
export async function load(dir) {
  globalThis.window ??= globalThis; // the panic hook reports through window.mvaeReportError
  globalThis.mvaeReportError ??= (m) => console.error(m);
  const wasm = await import(pathToFileURL(join(dir, 'mvae.js')).href);
  await wasm.default({ module_or_path: readFileSync(join(dir, 'mvae_bg.wasm')) });
  return wasm;
}
