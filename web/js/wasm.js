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

  /** Loads a scene; width/height 0 keep the scene's, seed < 0 keeps the scene's. */
  load(source, fileName, width = 0, height = 0, seed = -1) {
    return this.withString(source, (sp, sl) =>
      this.withString(fileName, (np, nl) => {
        const info = this.outJson(this.ex.glint_load(sp, sl, np, nl, width, height, seed));
        if (info.error) {
          throw new Error(info.error);
        }
        return info;
      }),
    );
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
