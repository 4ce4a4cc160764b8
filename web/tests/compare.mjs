// The native-versus-WebAssembly pixel comparison, as a pure function so that its
// failure cases can be tested without a browser (compare.test.mjs): a NaN, an infinity
// or a buffer of the wrong length fails instead of slipping through the arithmetic
// (|NaN - x| > max is false; a missing value reads as undefined, which is NaN).

/** Compares `native` ({width, height, data}) with `web` scaled by `scale`. Returns the
 * summary; `ok` is false (with `problem` saying why) on a size or length mismatch, a
 * non-finite value on either side, or a difference of `tolerance` or more. */
export function compareImages(native, web, scale, tolerance) {
  const summary = {
    width: native.width,
    height: native.height,
    max_abs_diff: 0,
    differing_values: 0,
    values: native.data.length,
    worst_pixel: null,
    tolerance,
    ok: false,
    problem: null,
  };
  const expected = native.width * native.height * 3;
  if (web.width !== native.width || web.height !== native.height) {
    summary.problem = `size ${web.width}x${web.height}, native ${native.width}x${native.height}`;
    return summary;
  }
  if (native.data.length !== expected || web.data.length !== expected) {
    summary.problem = `buffer lengths native ${native.data.length}, web ${web.data.length}, expected ${expected}`;
    return summary;
  }
  let worst = -1;
  for (let i = 0; i < expected; i++) {
    const a = native.data[i];
    const b = web.data[i];
    if (!Number.isFinite(a) || !Number.isFinite(b)) {
      const px = Math.floor(i / 3);
      summary.problem = `non-finite value at pixel ${px % native.width},${Math.floor(px / native.width)}: native ${a}, web ${b}`;
      return summary;
    }
    const d = Math.abs(a - b * scale);
    if (d > 0) summary.differing_values++;
    if (d > summary.max_abs_diff) {
      summary.max_abs_diff = d;
      worst = i;
    }
  }
  if (worst >= 0) {
    const px = Math.floor(worst / 3);
    summary.worst_pixel = [px % native.width, Math.floor(px / native.width)];
  }
  summary.ok = summary.max_abs_diff < tolerance;
  if (!summary.ok) summary.problem = `max abs diff ${summary.max_abs_diff}`;
  return summary;
}
