// Which build of the module this browser runs, shared by the page (app.js) and the MPC workers
// (worker.js): the relaxed-simd build (relaxed/, fused multiply-add: a faster decoder) where the
// browser validates relaxed SIMD, otherwise the simd128 module.

/** A one-function module `() -> v128` with this body validates? */
function validates(body) {
  const bytes = [
    0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00, // header
    0x01, 0x05, 0x01, 0x60, 0x00, 0x01, 0x7b, // type () -> v128
    0x03, 0x02, 0x01, 0x00, // one function of that type
    0x0a, body.length + 2, 0x01, body.length, ...body, // its code
  ];
  return typeof WebAssembly === 'object' && WebAssembly.validate(new Uint8Array(bytes));
}

const v128 = (x) => [0xfd, 0x0c, ...new Array(16).fill(x)]; // v128.const

/** Does this browser run wasm SIMD (simd128), which every build needs? */
export const hasSimd = () => validates([0x00, ...v128(0), 0x0b]);

/** Does this browser validate `f32x4.relaxed_madd`? */
export const hasRelaxedSimd = () => validates([0x00, ...v128(0), ...v128(0), ...v128(0), 0xfd, 0x85, 0x02, 0x0b]);

/**
 * The initialised module to run, its kernel, and why relaxed SIMD was not used where the browser
 * has it. `simd128` gives the simd128 module initialised; it is only called when that is the build.
 */
export async function loadModule(simd128) {
  let fallback = null;
  if (hasRelaxedSimd()) {
    try {
      const wasm = await import('./relaxed/mvae.js');
      await wasm.default();
      return { wasm, kernel: 'relaxed-simd', fallback };
    } catch (err) {
      fallback = `relaxed-simd module unavailable (${err}); using simd128`;
      console.warn(fallback);
    }
  }
  return { wasm: await simd128(), kernel: 'simd128', fallback };
}
