// The progressive renderer, in a Web Worker so the page stays responsive. It has its own
// instance of the WebAssembly module, which loads the scene. Two renderers, the same passes
// (one sample of every pixel each):
//
// * WebGPU, where the browser has it (navigator.gpu and an adapter) and the GPU kernel
//   implements the scene: glint-gpu's path.wgsl on the buffers glint-gpu lays out (gpu.js);
// * WebAssembly otherwise: glint-core in the module, a few rows at a time; between chunks
//   the worker yields to its event loop so that "stop" (and "trace") are answered at once.
//
// Messages in:  {type: 'load', source, name, width, height, seed, integrator, webgpu}
//               {type: 'start', maxPasses}   {type: 'stop'}   {type: 'trace', x, y}
// Messages out: {type: 'loaded', info, renderer: {kind: 'webgpu' | 'wasm', label, adapter, reason}}
//               {type: 'error', message}
//               {type: 'progress', pass, row, height}
//               {type: 'pass', passes, width, height, rgba, linear}
//               {type: 'stopped', passes} | {type: 'done', passes} | {type: 'trace', x, y, path}

import { loadGlint } from './wasm.js';
import { compileKernel, GpuJob, openWebGpu } from './gpu.js';

const glintReady = loadGlint();
let glint = null;
// Bumped to cancel the loop in flight (stop, or a new scene).
let generation = 0;
// The first row of the pass in progress not rendered yet (a stopped pass resumes there).
let nextRow = 0;
let passes = 0;
// Whether the last 'load' succeeded (a failed load leaves nothing to render).
let loaded = false;
// WebGPU, opened once per worker: {device, adapter, limits, pipelines} or {error}; pipelines
// maps an entry point of the kernel to its compiled pipeline (a promise), 'main' (the path
// tracer) compiled at once, 'classic' (the other integrators) when a scene first asks.
let webgpu = null;
// The loaded scene on the GPU, when the WebGPU renderer runs it.
let job = null;

const yieldToEvents = () => new Promise((resolve) => setTimeout(resolve, 0));

async function gpu() {
  if (!webgpu) {
    webgpu = await openWebGpu();
    if (webgpu.device) {
      try {
        webgpu.pipelines = { main: compileKernel(webgpu.device, glint.gpuKernel(), 'main') };
        await webgpu.pipelines.main;
      } catch (e) {
        webgpu = { error: `WebGPU on ${webgpu.adapter} could not compile the kernel: ${e.message}` };
      }
    }
  }
  return webgpu;
}

/** Frees the GPU buffers of the scene before, once a pass still running on them is over. */
function dropJob() {
  const old = job;
  job = null;
  old?.last.then(() => old.destroy());
}

/** Picks the renderer for the loaded scene and says why. */
async function chooseRenderer(allowed) {
  const wasm = (reason) => ({ kind: 'wasm', label: `renderer: WebAssembly (${reason})`, reason });
  if (!allowed) return wasm('WebGPU turned off by the page');
  // The scene first: one the kernel refuses (the Whitted integrator, say) needs no GPU at all.
  const layout = glint.gpuPrepare();
  if (layout.error) return wasm(layout.error);
  const g = await gpu();
  if (!g.device) return wasm(g.error);
  let pipeline;
  try {
    g.pipelines[layout.entry_point] ??= compileKernel(g.device, glint.gpuKernel(), layout.entry_point);
    pipeline = await g.pipelines[layout.entry_point];
  } catch (e) {
    return wasm(`WebGPU on ${g.adapter} could not compile the kernel's ${layout.entry_point}: ${e.message}`);
  }
  try {
    job = new GpuJob(g.device, pipeline, layout, (i) => glint.gpuBuffer(i, layout.buffers[i].size), g.limits);
  } catch (e) {
    return wasm(`WebGPU on ${g.adapter}, but ${e.message}`);
  }
  return { kind: 'webgpu', label: `renderer: WebGPU (${g.adapter})`, adapter: g.adapter };
}

function postPass() {
  const { linear, rgba } = glint.images();
  postMessage({ type: 'pass', passes, width: glint.width(), height: glint.height(), rgba, linear }, [
    rgba.buffer,
    linear.buffer,
  ]);
}

async function gpuLoop(myGeneration, maxPasses) {
  const height = glint.height();
  const current = job;
  while (myGeneration === generation && current.done < maxPasses) {
    const accum = await current.next((index) => glint.gpuParams(index));
    // Stopped (or another scene) while the pass ran: it stays in the GPU's sum and its count
    // (current.done), and shows with the next pass after a start.
    if (myGeneration !== generation) {
      return;
    }
    passes = current.done;
    glint.gpuShow(accum, passes);
    postMessage({ type: 'progress', pass: passes, row: height, height });
    postPass();
    await yieldToEvents();
  }
  if (myGeneration === generation) {
    postMessage({ type: 'done', passes });
  }
}

async function wasmLoop(myGeneration, maxPasses) {
  const height = glint.height();
  // Rows per chunk adapt so that a chunk takes about 25 ms.
  let rowsPerChunk = 1;
  while (myGeneration === generation && passes < maxPasses) {
    while (nextRow < height) {
      if (myGeneration !== generation) {
        return;
      }
      const start = performance.now();
      const end = Math.min(height, nextRow + rowsPerChunk);
      glint.renderRows(nextRow, end);
      nextRow = end;
      const ms = performance.now() - start;
      rowsPerChunk = Math.max(1, Math.min(64, Math.round((rowsPerChunk * 25) / Math.max(ms, 0.5))));
      postMessage({ type: 'progress', pass: passes + 1, row: nextRow, height });
      await yieldToEvents();
    }
    if (myGeneration !== generation) {
      return;
    }
    passes = glint.finishPass();
    nextRow = 0;
    postPass();
    await yieldToEvents();
  }
  if (myGeneration === generation) {
    postMessage({ type: 'done', passes });
  }
}

async function renderLoop(myGeneration, maxPasses) {
  try {
    if (job) {
      await gpuLoop(myGeneration, maxPasses);
    } else {
      await wasmLoop(myGeneration, maxPasses);
    }
  } catch (e) {
    // A loop that was cancelled has nothing to report.
    if (myGeneration === generation) {
      postMessage({ type: 'error', message: String(e && e.message ? e.message : e) });
    }
  }
}

// Messages are handled one after another: a 'load' waits for WebGPU (opening it, compiling
// the kernel), and the 'start' posted right after it must find the scene loaded. Rendering
// itself is not awaited here, so 'stop' is still answered between passes and chunks.
let queue = Promise.resolve();
self.onmessage = (event) => {
  queue = queue.then(() => handle(event.data));
};

async function handle(msg) {
  try {
    glint = await glintReady;
    switch (msg.type) {
      case 'load': {
        generation++;
        loaded = false;
        dropJob();
        const info = glint.load(msg.source, msg.name, msg.width || 0, msg.height || 0, msg.seed ?? -1, msg.integrator || '');
        passes = 0;
        nextRow = 0;
        const renderer = await chooseRenderer(msg.webgpu !== false);
        loaded = true;
        postMessage({ type: 'loaded', info, name: msg.name, renderer });
        break;
      }
      case 'start':
        generation++;
        if (!loaded) {
          postMessage({ type: 'stopped', passes: 0 });
          break;
        }
        renderLoop(generation, msg.maxPasses ?? Infinity);
        break;
      case 'stop':
        generation++;
        postMessage({ type: 'stopped', passes });
        break;
      case 'trace':
        postMessage({ type: 'trace', x: msg.x, y: msg.y, path: glint.trace(msg.x, msg.y) });
        break;
      default:
        throw new Error(`unknown message ${msg.type}`);
    }
  } catch (e) {
    postMessage({ type: 'error', message: String(e && e.message ? e.message : e) });
  }
}
