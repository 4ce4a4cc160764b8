// The live renderer's page side: starts the Web Worker, shows each finished pass, handles
// stop/start, dropped scene files and clicks that trace a pixel's path.

const SVG = 'http://www.w3.org/2000/svg';

export class LiveRender {
  constructor(root, { showcase, width, height, seed, maxPasses, integrator, webgpu, hook }) {
    this.root = root;
    this.$ = (id) => root.querySelector(`#${id}`);
    this.canvas = this.$('render-canvas');
    this.ctx = this.canvas.getContext('2d');
    this.overlay = this.$('path-overlay');
    this.hook = hook;
    this.maxPasses = maxPasses;
    this.scene = { source: showcase, name: 'showcase.toml' };
    this.$('width').value = width || '';
    this.$('height').value = height || '';
    this.$('seed').value = seed;
    this.$('integrator').value = integrator || '';
    // false: the WebAssembly renderer even where WebGPU is there (?webgpu=0).
    this.webgpu = webgpu !== false;
    this.worker = new Worker(new URL('./render-worker.js', import.meta.url), { type: 'module' });
    this.worker.onmessage = (e) => this.onMessage(e.data);
    this.worker.onerror = (e) => this.showError(`render worker failed: ${e.message}`);
    this.bind();
  }

  settings() {
    const int = (id) => {
      const v = parseInt(this.$(id).value, 10);
      return Number.isFinite(v) && v > 0 ? v : 0;
    };
    const seed = parseInt(this.$('seed').value, 10);
    return {
      width: int('width'),
      height: int('height'),
      seed: Number.isFinite(seed) && seed >= 0 ? seed : 0,
      integrator: this.$('integrator').value,
      webgpu: this.webgpu,
    };
  }

  /** Loads the current scene into the worker and starts rendering. */
  restart() {
    this.showError('');
    this.clearTrace();
    this.hook.firstPass = null;
    this.hook.latest = null;
    this.hook.passes = 0;
    this.$('samples').value = '0';
    this.$('scene-name').textContent = this.scene.name;
    this.$('renderer').textContent = 'renderer: choosing…';
    this.hook.renderer = null;
    const s = this.settings();
    this.worker.postMessage({ type: 'load', source: this.scene.source, name: this.scene.name, ...s });
    this.start();
  }

  start() {
    this.worker.postMessage({ type: 'start', maxPasses: this.maxPasses });
    this.setState('rendering');
  }

  stop() {
    this.worker.postMessage({ type: 'stop' });
  }

  setState(s) {
    this.$('render-state').textContent = s;
    this.hook.state = s;
    this.$('start').disabled = s === 'rendering';
    this.$('stop').disabled = s !== 'rendering';
  }

  showError(text) {
    this.$('render-error').textContent = text;
    if (text) this.hook.errors.push(text);
  }

  onMessage(m) {
    switch (m.type) {
      case 'loaded':
        this.info = m.info;
        this.canvas.width = m.info.width;
        this.canvas.height = m.info.height;
        this.overlay.setAttribute('viewBox', `0 0 ${m.info.width} ${m.info.height}`);
        this.$('width').placeholder = m.info.width;
        this.$('height').placeholder = m.info.height;
        this.hook.info = m.info;
        // Which renderer runs, and why not WebGPU when it is not.
        this.$('renderer').textContent = m.renderer.label;
        this.$('renderer').dataset.kind = m.renderer.kind;
        this.hook.renderer = m.renderer;
        for (const w of m.info.warnings) console.warn(`scene warning: ${w}`);
        break;
      case 'progress':
        this.$('render-state').textContent = `rendering pass ${m.pass}: row ${m.row} of ${m.height}`;
        break;
      case 'pass': {
        this.ctx.putImageData(new ImageData(m.rgba, m.width, m.height), 0, 0);
        this.$('samples').value = String(m.passes);
        const snapshot = { width: m.width, height: m.height, passes: m.passes, linear: m.linear };
        if (m.passes === 1) this.hook.firstPass = snapshot;
        this.hook.latest = snapshot;
        this.hook.passes = m.passes;
        break;
      }
      case 'stopped':
        this.setState(`stopped after ${m.passes} passes`);
        this.hook.state = 'stopped';
        break;
      case 'done':
        this.setState(`done: ${m.passes} passes`);
        this.hook.state = 'done';
        break;
      case 'trace':
        this.showTrace(m.x, m.y, m.path);
        break;
      case 'error':
        this.setState('error');
        this.showError(m.message);
        if (!this.hook.renderer) this.$('renderer').textContent = 'renderer: none (nothing to render)';
        break;
    }
  }

  bind() {
    this.$('start').addEventListener('click', () => this.start());
    this.$('stop').addEventListener('click', () => this.stop());
    this.$('restart').addEventListener('click', () => this.restart());
    this.$('integrator').addEventListener('change', () => this.restart());
    this.$('scene-file').addEventListener('change', async (e) => {
      const f = e.target.files[0];
      if (f) this.openFile(f);
    });
    const zone = this.$('drop-zone');
    zone.addEventListener('dragover', (e) => {
      e.preventDefault();
      zone.classList.add('dragging');
    });
    zone.addEventListener('dragleave', () => zone.classList.remove('dragging'));
    zone.addEventListener('drop', (e) => {
      e.preventDefault();
      zone.classList.remove('dragging');
      const f = e.dataTransfer.files[0];
      if (f) this.openFile(f);
    });
    this.canvas.addEventListener('click', (e) => {
      const r = this.canvas.getBoundingClientRect();
      const x = Math.floor(((e.clientX - r.left) / r.width) * this.canvas.width);
      const y = Math.floor(((e.clientY - r.top) / r.height) * this.canvas.height);
      this.tracePixel(x, y);
    });
  }

  async openFile(file) {
    this.scene = { source: await file.text(), name: file.name };
    this.restart();
  }

  tracePixel(x, y) {
    if (!this.info || x < 0 || y < 0 || x >= this.info.width || y >= this.info.height) return;
    this.worker.postMessage({ type: 'trace', x, y });
  }

  clearTrace() {
    this.overlay.replaceChildren();
    this.$('trace').replaceChildren();
  }

  showTrace(x, y, path) {
    this.hook.trace = path;
    this.clearTrace();
    if (path.error) {
      this.showError(path.error);
      return;
    }
    const line = (from, to, cls) => {
      if (!from || !to) return;
      const l = document.createElementNS(SVG, 'line');
      l.setAttribute('x1', from[0]);
      l.setAttribute('y1', from[1]);
      l.setAttribute('x2', to[0]);
      l.setAttribute('y2', to[1]);
      l.setAttribute('class', cls);
      this.overlay.append(l);
    };
    const dot = (p, cls) => {
      if (!p) return;
      const c = document.createElementNS(SVG, 'circle');
      c.setAttribute('cx', p[0]);
      c.setAttribute('cy', p[1]);
      c.setAttribute('r', Math.max(this.info.width, this.info.height) / 160);
      c.setAttribute('class', cls);
      this.overlay.append(c);
    };
    for (const s of path.segments) {
      for (const sh of s.shadow_rays) line(sh.screen_from, sh.screen_to, sh.blocked ? 'shadow blocked' : 'shadow');
    }
    for (const s of path.segments) {
      // The primary ray runs along the line of sight: it projects to a point, the pixel.
      line(s.screen_from, s.screen_to, `seg ${s.kind}`);
      if (s.hit) dot(s.screen_to, 'hit');
    }
    dot([x + 0.5, y + 0.5], 'pixel');

    const f = (v) => (Array.isArray(v) ? `(${v.map((c) => Number(c.toPrecision(4))).join(', ')})` : String(Number(v.toPrecision(4))));
    const box = this.$('trace');
    const h = document.createElement('h3');
    h.textContent = `Pixel (${x}, ${y}): colour ${f(path.color)}, ${path.rays} rays (${path.integrator})`;
    const ol = document.createElement('ol');
    ol.id = 'trace-list';
    ol.start = 0;
    for (const s of path.segments) {
      const li = document.createElement('li');
      li.style.marginLeft = `${(s.depth - 1) * 1.2}em`;
      let text = `${s.kind} ray (depth ${s.depth}) from ${f(s.origin)} along ${f(s.direction)}: `;
      if (s.hit) {
        text += `hits '${s.hit.object}' (${s.hit.shape}, ${s.hit.material_type} '${s.hit.material}') at t = ${f(s.hit.t)}, point ${f(s.hit.point)}, normal ${f(s.hit.normal)}, ${s.hit.front_face ? 'front' : 'back'} face.`;
      } else if (s.sky) {
        text += `misses everything, sky radiance ${f(s.sky)}.`;
      }
      for (const sh of s.shadow_rays) {
        text += ` Shadow ray to '${sh.light}': ${sh.blocked ? `blocked by '${sh.blocked_by}'` : `adds ${f(sh.contribution)}`}.`;
      }
      if (s.fresnel) {
        text += s.fresnel.total_internal_reflection
          ? ' Total internal reflection.'
          : ` Fresnel: ${f(s.fresnel.reflectance)} reflects.`;
      }
      text += ` Contributes ${f(s.contribution)}.`;
      li.textContent = text;
      ol.append(li);
    }
    box.append(h, ol);
  }
}
