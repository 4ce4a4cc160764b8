// Negative controls of the native-versus-WebAssembly comparison (no browser needed):
// node web/tests/compare.test.mjs
import assert from 'node:assert/strict';
import { compareImages } from './compare.mjs';

const image = (data, width = 2, height = 1) => ({ width, height, data: Float32Array.from(data) });
const good = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];

const same = compareImages(image(good), image(good), 1, 1e-3);
assert.ok(same.ok, JSON.stringify(same));
assert.equal(same.differing_values, 0);

const close = compareImages(image(good), image(good.map((v) => v + 1e-5)), 1, 1e-3);
assert.ok(close.ok && close.differing_values === 6, JSON.stringify(close));

const far = compareImages(image(good), image(good.map((v, i) => (i === 4 ? v + 0.5 : v))), 1, 1e-3);
assert.ok(!far.ok && far.worst_pixel[0] === 1, JSON.stringify(far));

for (const bad of [NaN, Infinity]) {
  for (const side of ['native', 'web']) {
    const data = good.slice();
    data[3] = bad;
    const r = side === 'native' ? compareImages(image(data), image(good), 1, 1e-3) : compareImages(image(good), image(data), 1, 1e-3);
    assert.ok(!r.ok && /non-finite/.test(r.problem), `${side} ${bad}: ${JSON.stringify(r)}`);
  }
}

const short = compareImages(image(good), { width: 2, height: 1, data: Float32Array.from(good.slice(0, 5)) }, 1, 1e-3);
assert.ok(!short.ok && /buffer lengths/.test(short.problem), JSON.stringify(short));
const shortNative = compareImages({ width: 2, height: 1, data: Float32Array.from(good.slice(0, 3)) }, image(good), 1, 1e-3);
assert.ok(!shortNative.ok && /buffer lengths/.test(shortNative.problem), JSON.stringify(shortNative));
const resized = compareImages(image(good), image(good, 1, 2), 1, 1e-3);
assert.ok(!resized.ok && /size/.test(resized.problem), JSON.stringify(resized));

console.log('compare.test.mjs: 9 checks passed (NaN, infinity, short buffers and sizes fail the comparison)');
