// The progressive renderer, in a Web Worker so the page stays responsive. It has its own
// instance of the WebAssembly module. Each pass is rendered a few rows at a time; between
// chunks the worker yields to its event loop so that "stop" (and "trace") messages are
// answered at once.
//
// Messages in:  {type: 'load', source, name, width, height, seed}
//               {type: 'start', maxPasses}   {type: 'stop'}   {type: 'trace', x, y}
// Messages out: {type: 'loaded', info} | {type: 'error', message}
//               {type: 'progress', pass, row, height}
//               {type: 'pass', passes, width, height, rgba, linear}
//               {type: 'stopped', passes} | {type: 'done', passes} | {type: 'trace', x, y, path}

import { loadGlint } from './wasm.js';

const glintReady = loadGlint();
let glint = null;
// Bumped to cancel the loop in flight (stop, or a new scene).
let generation = 0;
// The first row of the pass in progress not rendered yet (a stopped pass resumes there).
let nextRow = 0;
let passes = 0;
// Whether the last 'load' succeeded (a failed load leaves nothing to render).
let loaded = false;

const yieldToEvents = () => new Promise((resolve) => setTimeout(resolve, 0));

async function renderLoop(myGeneration, maxPasses) {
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
    const { linear, rgba } = glint.images();
    postMessage(
      { type: 'pass', passes, width: glint.width(), height, rgba, linear },
      [rgba.buffer, linear.buffer],
    );
    await yieldToEvents();
  }
  if (myGeneration === generation) {
    postMessage({ type: 'done', passes });
  }
}

self.onmessage = async (event) => {
  const msg = event.data;
  try {
    glint = await glintReady;
    switch (msg.type) {
      case 'load': {
        generation++;
        loaded = false;
        const info = glint.load(msg.source, msg.name, msg.width || 0, msg.height || 0, msg.seed ?? -1);
        passes = 0;
        nextRow = 0;
        loaded = true;
        postMessage({ type: 'loaded', info, name: msg.name });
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
};
