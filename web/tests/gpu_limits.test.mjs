// The WebGPU side's size checks (no browser needed): node web/tests/gpu_limits.test.mjs
// A scene whose buffers exceed the adapter's limits must be refused by name and size before
// any buffer is created, so the page falls back to WebAssembly and says why.
import assert from 'node:assert/strict';
import { checkLimits } from '../js/gpu.js';

const MIB = 1024 * 1024;
const limits = { maxStorageBuffersPerShaderStage: 11, maxStorageBufferBindingSize: 128 * MIB, maxBufferSize: 256 * MIB };
const layout = (dataBytes, storage = 11) => ({
  storage_buffers: storage,
  buffers: [
    { name: 'params', kind: 'uniform', size: 256 },
    { name: 'nodes', kind: 'storage', size: 4 * MIB },
    { name: 'data', kind: 'storage', size: dataBytes },
    { name: 'accum', kind: 'output', size: 16 * 64 * 64 },
  ],
});

// Fits: exactly at the binding limit is allowed.
checkLimits(layout(128 * MIB), limits);
checkLimits(layout(64 * MIB), limits);

// One byte over the binding: refused with the buffer's name and both sizes.
assert.throws(() => checkLimits(layout(128 * MIB + 1), limits), /a data buffer of 128 MiB \(this adapter binds at most 128 MiB\)/);
// A 256 MiB data buffer (DamagedHelmet's textures as f32), in the native wording.
assert.throws(() => checkLimits(layout(256 * MIB + 4096), limits), /a data buffer of 256 MiB \(this adapter binds at most 128 MiB\)/);
// The smaller of the two limits decides.
assert.throws(
  () => checkLimits(layout(100 * MIB), { ...limits, maxBufferSize: 96 * MIB }),
  /a data buffer of 100 MiB \(this adapter binds at most 96 MiB\)/,
);
// Too many storage buffers for the adapter.
assert.throws(() => checkLimits(layout(MIB, 12), limits), /allows 11 storage buffers per shader stage; the kernel needs 12/);

console.log('gpu_limits.test.mjs: passed');
