// The live renderer's WebGPU side: runs glint-gpu's path tracer kernel (path.wgsl, handed
// over by the WebAssembly module, which compiles it in) on the buffers glint-gpu lays out
// (the same Rust code as `glint render --device gpu`, in the module too). Nothing here knows
// what a buffer holds: it creates and binds whatever list the module gives (binding number,
// kind, bytes), so a buffer added to the kernel in Rust reaches the page without a change here.
//
// One pass = one sample of every pixel, accumulated on the GPU, read back and shown through
// the module (the same film arithmetic and tone mapping as natively).

/** Opens WebGPU: {device, adapter: name} or {error: why not}, never throws. */
export async function openWebGpu(nav = self.navigator) {
  if (!nav || !nav.gpu) {
    return { error: 'no WebGPU in this browser' };
  }
  let adapter;
  try {
    adapter = await nav.gpu.requestAdapter();
  } catch (e) {
    return { error: `no WebGPU adapter: ${e.message ?? e}` };
  }
  if (!adapter) {
    return { error: 'no WebGPU adapter in this browser' };
  }
  const info = adapter.info ?? {};
  const name = [info.vendor, info.architecture, info.device, info.description].filter(Boolean).join(' ') || 'unnamed adapter';
  // The adapter's own maxima, as natively (device.rs): the scene's buffers may be as large as
  // it allows, and the kernel binds more storage buffers than WebGPU's default of 8.
  const limits = {};
  for (const k of ['maxStorageBuffersPerShaderStage', 'maxStorageBufferBindingSize', 'maxBufferSize']) {
    limits[k] = adapter.limits[k];
  }
  try {
    const device = await adapter.requestDevice({ requiredLimits: limits });
    return { device, adapter: name, limits };
  } catch (e) {
    return { error: `the WebGPU adapter ${name} gave no device: ${e.message ?? e}` };
  }
}

/** The kernel compiled on `device`: a compute pipeline, or throws with the compiler's messages. */
export async function compileKernel(device, wgsl, entryPoint) {
  device.pushErrorScope('validation');
  const module = device.createShaderModule({ label: 'path.wgsl', code: wgsl });
  const info = await module.getCompilationInfo();
  const errors = info.messages.filter((m) => m.type === 'error');
  if (errors.length) {
    await device.popErrorScope();
    throw new Error(`path.wgsl does not compile: ${errors.map((m) => `${m.lineNum}:${m.linePos}: ${m.message}`).join('; ')}`);
  }
  const pipeline = await device.createComputePipelineAsync({
    label: 'path tracer',
    layout: 'auto',
    compute: { module, entryPoint },
  });
  const err = await device.popErrorScope();
  if (err) throw new Error(`the kernel's pipeline: ${err.message}`);
  return pipeline;
}

const USAGE = {
  uniform: () => GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
  storage: () => GPUBufferUsage.STORAGE,
  output: () => GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC,
};

const MIB = 1024 * 1024;

/**
 * Throws, naming the buffer and both sizes, where the scene needs more than the adapter's
 * `limits` allow (its storage buffers per stage, the largest storage binding or buffer):
 * the same check and wording as natively (glint-gpu's device.rs), so that a scene whose
 * textures are too large falls back to WebAssembly with a reason instead of failing in
 * WebGPU's validation.
 */
export function checkLimits(layout, limits) {
  if (layout.storage_buffers > limits.maxStorageBuffersPerShaderStage) {
    throw new Error(
      `the adapter allows ${limits.maxStorageBuffersPerShaderStage} storage buffers per shader stage; the kernel needs ${layout.storage_buffers}`,
    );
  }
  const most = Math.min(limits.maxStorageBufferBindingSize, limits.maxBufferSize);
  const big = layout.buffers.find((b) => b.kind !== 'uniform' && b.size > most);
  if (big) {
    throw new Error(
      `a ${big.name} buffer of ${Math.floor(big.size / MIB)} MiB (this adapter binds at most ${Math.floor(most / MIB)} MiB)`,
    );
  }
}

/** One loaded scene on the GPU: its buffers and bind group, and the passes. */
export class GpuJob {
  /** `layout` is the module's answer to gpuPrepare(); `bytes(i)` buffer i's initial bytes. */
  constructor(device, pipeline, layout, bytes, limits) {
    checkLimits(layout, limits);
    this.device = device;
    this.pipeline = pipeline;
    this.workgroups = layout.workgroups;
    this.buffers = layout.buffers.map((b, i) => {
      const usage = USAGE[b.kind];
      if (!usage) throw new Error(`buffer ${b.name}: unknown kind ${b.kind}`);
      const buffer = device.createBuffer({ label: b.name, size: b.size, usage: usage(), mappedAtCreation: true });
      new Uint8Array(buffer.getMappedRange()).set(bytes(i));
      buffer.unmap();
      return { ...b, buffer };
    });
    this.uniforms = this.buffers.filter((b) => b.kind === 'uniform');
    const accum = this.buffers.find((b) => b.name === layout.accum);
    if (!accum) throw new Error(`the kernel has no output '${layout.accum}'`);
    this.accum = accum;
    this.staging = device.createBuffer({
      label: 'read back',
      size: accum.size,
      usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST,
    });
    // Passes accumulated into the accum output so far, and the last pass queued.
    this.done = 0;
    this.last = Promise.resolve();
    this.bindGroup = device.createBindGroup({
      label: 'scene',
      layout: pipeline.getBindGroupLayout(0),
      entries: this.buffers.map((b) => ({ binding: b.binding, resource: { buffer: b.buffer } })),
    });
  }

  /** Runs the next pass, sample `done` of every pixel (`paramsFor(index)`: its uniform
   * bytes), and returns the accumulation so far (the accum output's bytes). Passes run one at
   * a time, in order, whoever asks: a stop and a quick restart cannot run one sample twice. */
  next(paramsFor) {
    const run = this.last.then(() => this.run(paramsFor));
    this.last = run.catch(() => {});
    return run;
  }

  async run(paramsFor) {
    const index = this.done;
    const params = paramsFor(index);
    const d = this.device;
    d.pushErrorScope('validation');
    for (const u of this.uniforms) d.queue.writeBuffer(u.buffer, 0, params);
    const enc = d.createCommandEncoder();
    const pass = enc.beginComputePass();
    pass.setPipeline(this.pipeline);
    pass.setBindGroup(0, this.bindGroup);
    pass.dispatchWorkgroups(this.workgroups[0], this.workgroups[1], 1);
    pass.end();
    enc.copyBufferToBuffer(this.accum.buffer, 0, this.staging, 0, this.accum.size);
    d.queue.submit([enc.finish()]);
    const err = await d.popErrorScope();
    if (err) throw new Error(`GPU pass ${index}: ${err.message}`);
    await this.staging.mapAsync(GPUMapMode.READ);
    const bytes = new Uint8Array(this.staging.getMappedRange()).slice();
    this.staging.unmap();
    this.done = index + 1;
    return bytes;
  }

  destroy() {
    for (const b of this.buffers) b.buffer.destroy();
    this.staging.destroy();
  }
}
