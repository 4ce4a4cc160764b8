// The 2D explainer: the eye, an image plane with one point per pixel, two spheres (seen as
// circles in the z = 0 plane) and the ray through the chosen pixel, followed through its
// mirror bounces. All maths is glint-core's, via glint.explain (Sphere::quadratic,
// Sphere::intersect, reflect); this file only draws and handles input.

export const PIXELS = 17; // points on the image plane
const PLANE_X = 1; // the image plane is at distance 1 in front of the eye
const PLANE_HALF = 2; // and spans y in [-2, 2]: the top pixel aims along (1, 2)
const EYE = [0, 0];
const MAX_SEGMENTS = 8;
const COLORS = ['#e07a2f', '#2f8fe0'];

export const WORKED_EXAMPLE = {
  pixel: (PIXELS - 1) / 2,
  spheres: [
    [3, 0, 1],
    [1.7, -2.6, 0.7],
  ],
};

// What the page opens with: one pixel below the worked example, where the ray bounces off
// sphere 1 onto sphere 2 and then sails off.
export const INITIAL = { pixel: WORKED_EXAMPLE.pixel + 1, spheres: structuredClone(WORKED_EXAMPLE.spheres) };

/** The image-plane point of pixel i (0 = top). */
export function pixelPoint(i) {
  return [PLANE_X, PLANE_HALF - (2 * PLANE_HALF * i) / (PIXELS - 1)];
}

export function fmt(x) {
  if (x === null || x === undefined) {
    return '—';
  }
  if (Math.abs(x) < 1e-12) {
    return '0';
  }
  return String(Number(x.toPrecision(6)));
}

export class Explainer {
  constructor(glint, root) {
    this.glint = glint;
    this.canvas = root.querySelector('#explainer-canvas');
    this.ctx = this.canvas.getContext('2d');
    this.root = root;
    this.state = structuredClone(INITIAL);
    this.selected = 0;
    this.drag = null;
    this.result = null;
    this.bindInputs();
    this.bindPointer();
    this.bindKeys();
    new ResizeObserver(() => this.draw()).observe(this.canvas.parentElement);
    this.update();
  }

  // --- state -------------------------------------------------------------------------

  set(partial) {
    Object.assign(this.state, structuredClone(partial));
    this.update();
  }

  setPixel(i) {
    this.state.pixel = Math.max(0, Math.min(PIXELS - 1, Math.round(i)));
    this.update();
  }

  setSphere(k, [x, y, r]) {
    const s = this.state.spheres[k];
    if (Number.isFinite(x)) s[0] = x;
    if (Number.isFinite(y)) s[1] = y;
    if (Number.isFinite(r)) s[2] = Math.max(0.1, Math.min(10, r));
    this.update();
  }

  direction() {
    const p = pixelPoint(this.state.pixel);
    return [p[0] - EYE[0], p[1] - EYE[1]];
  }

  update() {
    const [s1, s2] = this.state.spheres;
    this.result = this.glint.explain(EYE, this.direction(), s1, s2, MAX_SEGMENTS);
    this.writeReadout();
    this.draw();
  }

  // --- readout -----------------------------------------------------------------------

  writeReadout() {
    const $ = (id) => this.root.querySelector(`#${id}`);
    const d = this.direction();
    $('pixel-slider').value = this.state.pixel;
    $('pixel-out').value = `${this.state.pixel} (aims along D = (${fmt(d[0])}, ${fmt(d[1])}, 0))`;
    this.state.spheres.forEach((s, k) => {
      for (const [i, f] of ['x', 'y', 'r'].entries()) {
        const input = $(`s${k}-${f}`);
        if (document.activeElement !== input) input.value = fmt(s[i]);
      }
    });
    const segs = this.result.segments;
    const first = segs[0];
    $('ray-desc').textContent =
      `The primary ray P(t) = O + tD with O = (0, 0, 0) and D = (${fmt(d[0])}, ${fmt(d[1])}, 0); m = O − C.`;
    first.spheres.forEach((q, k) => {
      $(`s${k}-a`).textContent = fmt(q.a);
      $(`s${k}-b`).textContent = fmt(q.b);
      $(`s${k}-c`).textContent = fmt(q.c);
      $(`s${k}-disc`).textContent = fmt(q.discriminant);
      $(`s${k}-roots`).textContent = q.roots.length ? q.roots.map(fmt).join(', ') : 'none';
      $(`s${k}-t`).textContent = q.hit ? fmt(q.t) : '—';
      $(`s${k}-verdict`).textContent = q.verdict;
    });
    $('verdict').textContent = first.hit
      ? `Hit: the ray meets sphere ${first.hit.sphere + 1} first, at t = ${fmt(first.hit.t)}.`
      : 'Miss: the ray sails past both spheres.';
    $('verdict').dataset.verdict = first.hit ? 'hit' : 'miss';
    const list = $('bounces');
    list.replaceChildren(
      ...segs.map((s, i) => {
        const li = document.createElement('li');
        const what = i === 0 ? 'Primary ray' : `Bounce ${i}`;
        if (s.hit) {
          const h = s.hit;
          li.textContent =
            `${what}: hits sphere ${h.sphere + 1} at t = ${fmt(h.t)}, point (${fmt(h.point[0])}, ${fmt(h.point[1])}),` +
            ` normal (${fmt(h.normal[0])}, ${fmt(h.normal[1])}), reflected (${fmt(h.reflected[0])}, ${fmt(h.reflected[1])})` +
            (h.inside ? ' — from inside the sphere: the path stops here.' : '.');
        } else {
          li.textContent = `${what}: misses everything and sails off.`;
        }
        return li;
      }),
    );
    if (segs.length === MAX_SEGMENTS && segs[segs.length - 1].hit) {
      const li = document.createElement('li');
      li.textContent = `…and so on (only the first ${MAX_SEGMENTS} segments are followed).`;
      list.append(li);
    }
  }

  // --- drawing -----------------------------------------------------------------------

  layout() {
    const parent = this.canvas.parentElement;
    const cssW = Math.max(200, parent.clientWidth);
    const cssH = Math.round(Math.min(cssW * 0.8, 560));
    const dpr = window.devicePixelRatio || 1;
    if (this.canvas.width !== Math.round(cssW * dpr) || this.canvas.height !== Math.round(cssH * dpr)) {
      this.canvas.width = Math.round(cssW * dpr);
      this.canvas.height = Math.round(cssH * dpr);
      this.canvas.style.height = `${cssH}px`;
    }
    // World window: x in [-1, 6.5], y centred on 0, uniform scale.
    const scale = Math.min(cssW / 7.5, cssH / 7);
    this.view = { cssW, cssH, dpr, scale, ox: (cssW - 7.5 * scale) / 2 + scale, oy: cssH / 2 };
  }

  toScreen([x, y]) {
    const v = this.view;
    return [v.ox + x * v.scale, v.oy - y * v.scale];
  }

  toWorld([sx, sy]) {
    const v = this.view;
    return [(sx - v.ox) / v.scale, (v.oy - sy) / v.scale];
  }

  draw() {
    if (!this.result) return;
    this.layout();
    const { ctx, view } = this;
    const css = getComputedStyle(this.canvas);
    const ink = css.getPropertyValue('--ink').trim() || '#222';
    const muted = css.getPropertyValue('--muted').trim() || '#888';
    ctx.setTransform(view.dpr, 0, 0, view.dpr, 0, 0);
    ctx.clearRect(0, 0, view.cssW, view.cssH);
    ctx.lineCap = 'round';
    ctx.font = '13px system-ui, sans-serif';

    // Spheres.
    this.state.spheres.forEach(([x, y, r], k) => {
      const [sx, sy] = this.toScreen([x, y]);
      ctx.beginPath();
      ctx.arc(sx, sy, r * view.scale, 0, 2 * Math.PI);
      ctx.fillStyle = COLORS[k] + '33';
      ctx.fill();
      ctx.lineWidth = this.selected === k ? 3 : 1.5;
      ctx.strokeStyle = COLORS[k];
      ctx.stroke();
      ctx.fillStyle = COLORS[k];
      ctx.fillText(`sphere ${k + 1}`, sx - 24, sy - r * view.scale - 6);
      ctx.beginPath();
      ctx.arc(sx, sy, 3, 0, 2 * Math.PI);
      ctx.fill();
    });

    // Eye and image plane.
    const [ex, ey] = this.toScreen(EYE);
    ctx.fillStyle = ink;
    ctx.beginPath();
    ctx.ellipse(ex, ey, 10, 6, 0, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillText('eye', ex - 10, ey + 22);
    const top = this.toScreen(pixelPoint(0));
    const bottom = this.toScreen(pixelPoint(PIXELS - 1));
    ctx.strokeStyle = muted;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(top[0], top[1] - 8);
    ctx.lineTo(bottom[0], bottom[1] + 8);
    ctx.stroke();
    ctx.fillStyle = muted;
    ctx.fillText('image plane', top[0] - 30, top[1] - 14);
    for (let i = 0; i < PIXELS; i++) {
      const [px, py] = this.toScreen(pixelPoint(i));
      ctx.beginPath();
      ctx.arc(px, py, i === this.state.pixel ? 6 : 2.5, 0, 2 * Math.PI);
      ctx.fillStyle = i === this.state.pixel ? '#d33' : muted;
      ctx.fill();
    }

    // The path.
    const segs = this.result.segments;
    segs.forEach((s, i) => {
      const from = this.toScreen(s.origin);
      ctx.strokeStyle = i === 0 ? '#d33' : '#9b3fd3';
      ctx.lineWidth = 2;
      if (s.hit) {
        const to = this.toScreen(s.hit.point);
        ctx.setLineDash([]);
        ctx.beginPath();
        ctx.moveTo(...from);
        ctx.lineTo(...to);
        ctx.stroke();
        // Hit point and normal.
        ctx.fillStyle = ink;
        ctx.beginPath();
        ctx.arc(to[0], to[1], 4, 0, 2 * Math.PI);
        ctx.fill();
        const n = s.hit.normal;
        arrow(ctx, to, this.toScreen([s.hit.point[0] + 0.7 * n[0], s.hit.point[1] + 0.7 * n[1]]), '#2a2', 2);
        if (i === segs.length - 1 && !s.hit.inside) {
          // The reflected ray beyond the last followed segment.
          const r = s.hit.reflected;
          const len = Math.hypot(r[0], r[1]) || 1;
          arrow(ctx, to, this.toScreen([s.hit.point[0] + (r[0] / len) * 1.2, s.hit.point[1] + (r[1] / len) * 1.2]), '#9b3fd3', 2);
        }
      } else {
        // A miss: the ray sails past, off the picture.
        const d = s.direction;
        const len = Math.hypot(d[0], d[1]) || 1;
        const far = this.toScreen([s.origin[0] + (d[0] / len) * 30, s.origin[1] + (d[1] / len) * 30]);
        ctx.setLineDash([6, 5]);
        ctx.beginPath();
        ctx.moveTo(...from);
        ctx.lineTo(...far);
        ctx.stroke();
        ctx.setLineDash([]);
      }
    });
  }

  // --- input -------------------------------------------------------------------------

  bindInputs() {
    const $ = (id) => this.root.querySelector(`#${id}`);
    $('pixel-slider').max = PIXELS - 1;
    $('pixel-slider').addEventListener('input', (e) => this.setPixel(Number(e.target.value)));
    $('worked-example').addEventListener('click', () => {
      this.state = structuredClone(WORKED_EXAMPLE);
      this.update();
    });
    for (const k of [0, 1]) {
      ['x', 'y', 'r'].forEach((f, i) => {
        $(`s${k}-${f}`).addEventListener('input', (e) => {
          const v = [NaN, NaN, NaN];
          v[i] = parseFloat(e.target.value);
          if (Number.isFinite(v[i])) this.setSphere(k, v);
        });
      });
    }
  }

  bindPointer() {
    const c = this.canvas;
    const pos = (e) => {
      const r = c.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };
    c.addEventListener('pointerdown', (e) => {
      const p = pos(e);
      const w = this.toWorld(p);
      const tol = 10 / this.view.scale;
      // The image plane (pick the nearest pixel).
      const plane = pixelPoint(0)[0];
      if (Math.abs(w[0] - plane) < tol * 1.5 && Math.abs(w[1]) <= PLANE_HALF + tol) {
        this.drag = { kind: 'pixel' };
      } else {
        // Spheres: the rim resizes, the inside moves. The selected sphere wins ties.
        const order = this.selected === 0 ? [0, 1] : [1, 0];
        for (const k of order) {
          const [x, y, r] = this.state.spheres[k];
          const dist = Math.hypot(w[0] - x, w[1] - y);
          if (Math.abs(dist - r) < tol) {
            this.drag = { kind: 'resize', k };
            break;
          }
          if (dist < r) {
            this.drag = { kind: 'move', k, dx: w[0] - x, dy: w[1] - y };
            break;
          }
        }
      }
      if (!this.drag) return;
      if (this.drag.k !== undefined) this.selected = this.drag.k;
      c.setPointerCapture(e.pointerId);
      this.onDrag(w);
      e.preventDefault();
    });
    c.addEventListener('pointermove', (e) => {
      if (this.drag) this.onDrag(this.toWorld(pos(e)));
    });
    const end = () => {
      this.drag = null;
    };
    c.addEventListener('pointerup', end);
    c.addEventListener('pointercancel', end);
    c.addEventListener('wheel', (e) => {
      const w = this.toWorld(pos(e));
      const k = this.state.spheres.findIndex(([x, y, r]) => Math.hypot(w[0] - x, w[1] - y) < r);
      if (k < 0) return;
      e.preventDefault();
      this.selected = k;
      this.setSphere(k, [NaN, NaN, this.state.spheres[k][2] * (e.deltaY < 0 ? 1.05 : 1 / 1.05)]);
    }, { passive: false });
  }

  onDrag(w) {
    const d = this.drag;
    if (d.kind === 'pixel') {
      const i = ((PLANE_HALF - w[1]) / (2 * PLANE_HALF)) * (PIXELS - 1);
      this.setPixel(i);
    } else if (d.kind === 'move') {
      this.setSphere(d.k, [round2(w[0] - d.dx), round2(w[1] - d.dy), NaN]);
    } else {
      const [x, y] = this.state.spheres[d.k];
      this.setSphere(d.k, [NaN, NaN, round2(Math.hypot(w[0] - x, w[1] - y))]);
    }
  }

  bindKeys() {
    this.canvas.addEventListener('keydown', (e) => {
      const k = this.selected;
      const [x, y, r] = this.state.spheres[k];
      const step = e.shiftKey ? 0.5 : 0.1;
      const actions = {
        ArrowUp: () => this.setPixel(this.state.pixel - 1),
        ArrowDown: () => this.setPixel(this.state.pixel + 1),
        1: () => { this.selected = 0; this.draw(); },
        2: () => { this.selected = 1; this.draw(); },
        w: () => this.setSphere(k, [NaN, round2(y + step), NaN]),
        s: () => this.setSphere(k, [NaN, round2(y - step), NaN]),
        a: () => this.setSphere(k, [round2(x - step), NaN, NaN]),
        d: () => this.setSphere(k, [round2(x + step), NaN, NaN]),
        '+': () => this.setSphere(k, [NaN, NaN, round2(r + step)]),
        '=': () => this.setSphere(k, [NaN, NaN, round2(r + step)]),
        '-': () => this.setSphere(k, [NaN, NaN, round2(r - step)]),
      };
      const f = actions[e.key.length === 1 ? e.key.toLowerCase() : e.key];
      if (f) {
        f();
        e.preventDefault();
      }
    });
  }
}

function round2(v) {
  return Math.round(v * 100) / 100;
}

function arrow(ctx, from, to, color, width) {
  ctx.strokeStyle = color;
  ctx.fillStyle = color;
  ctx.lineWidth = width;
  ctx.setLineDash([]);
  ctx.beginPath();
  ctx.moveTo(...from);
  ctx.lineTo(...to);
  ctx.stroke();
  const a = Math.atan2(to[1] - from[1], to[0] - from[0]);
  ctx.beginPath();
  ctx.moveTo(...to);
  ctx.lineTo(to[0] - 9 * Math.cos(a - 0.4), to[1] - 9 * Math.sin(a - 0.4));
  ctx.lineTo(to[0] - 9 * Math.cos(a + 0.4), to[1] - 9 * Math.sin(a + 0.4));
  ctx.closePath();
  ctx.fill();
}
