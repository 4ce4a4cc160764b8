// Entry point: loads the WebAssembly module, starts the explainer and the live renderer,
// and exposes window.__glint for the browser tests.
//
// URL parameters (all optional): w, h (render size; default the scene's, keeping its aspect
// when only one is given), seed (default 0), passes (stop after this many; default 1024),
// integrator (path, whitted, ...; default the scene's), webgpu=0 (the WebAssembly renderer
// even where the browser has WebGPU).

import { loadGlint } from './wasm.js';
import { Explainer } from './explainer.js';
import { LiveRender } from './live.js';

const hook = { ready: false, errors: [], firstPass: null, latest: null, passes: 0, state: 'idle' };
window.__glint = hook;

async function main() {
  const status = document.querySelector('#status');
  try {
    const glint = await loadGlint();
    hook.glint = glint;
    hook.explainer = new Explainer(glint, document.querySelector('#explainer'));
    const params = new URLSearchParams(location.search);
    const num = (k, d) => (params.has(k) && Number.isFinite(Number(params.get(k))) ? Number(params.get(k)) : d);
    const live = new LiveRender(document.querySelector('#live'), {
      showcase: glint.showcaseToml(),
      width: num('w', 0),
      height: num('h', 0),
      seed: num('seed', 0),
      maxPasses: num('passes', 1024),
      integrator: params.get('integrator') ?? '',
      webgpu: params.get('webgpu') !== '0',
      hook,
    });
    hook.live = live;
    live.restart();
    status.textContent = 'Ready: the maths below runs in glint-core, compiled to WebAssembly.';
    hook.ready = true;
  } catch (e) {
    status.textContent = `Could not start: ${e.message}`;
    status.classList.add('error');
    hook.errors.push(String(e));
    throw e;
  }
}

main();
