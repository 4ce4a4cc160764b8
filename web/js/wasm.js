// Loads glint's WebAssembly module (crates/glint-wasm, built by web/build.sh) and wraps its
// plain extern "C" exports: numbers in, JSON out through the module's output buffer.

const MODULE_URL = new URL('../pkg/glint_wasm.wasm', import.meta.url);

export async function loadGlint(url = MODULE_URL) {
  const response = await fetch(url);
  if (!response.ok) {
    throw new Error(`cannot fetch ${url}: HTTP ${response.status} (run web/build.sh first)`);
  }
  // instantiate(bytes) rather than instantiateStreaming: works whatever MIME type the
  // server gives .wasm files.
  const { instance } = await WebAssembly.instantiate(await response.arrayBuffer(), {});
  return new Glint(instance.exports);
}

const encoder = new TextEncoder();
const decoder = new TextDecoder();

export class Glint {
  constructor(exports) {
    this.ex = exports;
  }

  outText(len) {
    return decoder.decode(new Uint8Array(this.ex.memory.buffer, this.ex.glint_out_ptr(), len));
  }

  outJson(len) {
    return JSON.parse(this.outText(len));
  }

  withString(text, f) {
    const bytes = encoder.encode(text);
    const ptr = this.ex.glint_alloc(bytes.length);
    new Uint8Array(this.ex.memory.buffer, ptr, bytes.length).set(bytes);
    try {
      return f(ptr, bytes.length);
    } finally {
      this.ex.glint_free(ptr, bytes.length);
    }
  }

  /** Sphere::quadratic for a 3D ray and sphere: {a, b, c, discriminant, roots, t, ...}. */
  quadratic(origin, direction, center, radius) {
    return this.outJson(this.ex.glint_quadratic(...origin, ...direction, ...center, radius));
  }

  /** The 2D explainer: a ray among two circles (spheres cut by z = 0), mirror bounces. */
  explain(origin, direction, s1, s2, maxSegments = 8) {
    return this.outJson(this.ex.glint_explain(...origin, ...direction, ...s1, ...s2, maxSegments));
  }

  showcaseToml() {
    return this.outText(this.ex.glint_showcase());
  }

  /** Loads a scene; width/height 0 keep the scene's, seed < 0 keeps the scene's, integrator
   * '' keeps the scene's ('path': the one the GPU kernel implements). */
  load(source, fileName, width = 0, height = 0, seed = -1, integrator = '') {
    return this.withString(source, (sp, sl) =>
      this.withString(fileName, (np, nl) =>
        this.withString(integrator, (ip, il) => {
          const info = this.outJson(this.ex.glint_load(sp, sl, np, nl, width, height, seed, ip, il));
          if (info.error) {
            throw new Error(info.error);
          }
          return info;
        }),
      ),
    );
  }

  /** The GPU kernel's WGSL source (glint-gpu's path.wgsl, compiled into the module). */
  gpuKernel() {
    return this.outText(this.ex.glint_gpu_kernel());
  }

  /** Lays the loaded scene out for the GPU kernel: {buffers: [{binding, kind, name, size}],
   * workgroups, storage_buffers, entry_point, accum}, or {error} naming what it lacks. */
  gpuPrepare() {
    return this.outJson(this.ex.glint_gpu_prepare());
  }

  /** Buffer i's initial bytes (a view into the module's memory: use it at once). */
  gpuBuffer(i, size) {
    return new Uint8Array(this.ex.memory.buffer, this.ex.glint_gpu_buffer_ptr(i), size);
  }

  /** The uniform bytes of the pass that takes sample `index` (a copy). */
  gpuParams(index) {
    const n = this.ex.glint_gpu_params(index);
    return new Uint8Array(this.ex.memory.buffer, this.ex.glint_out_ptr(), n).slice();
  }

  /** Shows the GPU's accumulation (the accum output's bytes) after `passes` passes. */
  gpuShow(bytes, passes) {
    const ptr = this.ex.glint_alloc(bytes.length);
    try {
      new Uint8Array(this.ex.memory.buffer, ptr, bytes.length).set(bytes);
      if (this.ex.glint_gpu_show(ptr, bytes.length, passes) !== passes) {
        throw new Error(`the GPU's accumulation (${bytes.length} bytes) does not fit the image`);
      }
    } finally {
      this.ex.glint_free(ptr, bytes.length);
    }
  }

  width() {
    return this.ex.glint_width();
  }

  height() {
    return this.ex.glint_height();
  }

  renderRows(y0, y1) {
    this.ex.glint_render_rows(y0, y1);
  }

  finishPass() {
    return this.ex.glint_finish_pass();
  }

  /** Copies of the mean linear RGB (Float32Array, 3 a pixel) and the RGBA bytes. */
  images() {
    const n = this.width() * this.height();
    const mem = this.ex.memory.buffer;
    return {
      linear: new Float32Array(mem, this.ex.glint_mean_ptr(), n * 3).slice(),
      rgba: new Uint8ClampedArray(mem, this.ex.glint_rgba_ptr(), n * 4).slice(),
    };
  }

  trace(x, y) {
    return this.outJson(this.ex.glint_trace(x, y));
  }
}
