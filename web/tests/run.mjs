// Browser tests for web/: Debian's Chromium, driven by playwright-core (no browser download).
//
//   node web/tests/run.mjs        (web/test.sh builds everything first)
//
// Environment: CHROMIUM (default /usr/bin/chromium), GLINT (the native binary, default
// target/release/glint). Screenshots and the native PFM go to web/test-artifacts/.

import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { join, resolve } from 'node:path';
import assert from 'node:assert/strict';
import { startServer } from '../server.mjs';
import { compareImages } from './compare.mjs';

const WEB = resolve(fileURLToPath(new URL('..', import.meta.url)));
const REPO = resolve(WEB, '..');
const ARTIFACTS = join(WEB, 'test-artifacts');
const GLINT = process.env.GLINT ?? join(REPO, 'target', 'release', 'glint');
const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';

// The native comparison: showcase scene, this size and seed, one pass.
const W = 160;
const H = 90;
const SEED = 7;
// Tolerance on linear values (max abs diff over all channels), see web/README.md.
const TOLERANCE = 1e-5;

// The WebGPU comparison: the showcase with the path integrator, this size, this many passes.
const GW = 48;
const GH = 27;
const GPASSES = 4;
// See web/README.md: the same kernel, random numbers and film arithmetic on two CPU drivers
// (lavapipe natively, SwiftShader in Chromium); they differ only where floating-point
// rounding differs (fused multiply-adds, transcendental functions), which can send a sample
// down another path. So: most values equal to rounding, the rest few, and the means equal.
const GPU_CLOSE = 1e-3; // |diff| <= GPU_CLOSE * max(1, |native|): equal up to rounding
const GPU_MAX_FAR = 0.05; // at most this fraction of values differ by more
const GPU_MEAN = 0.02; // image means (per channel) within 2% of each other

mkdirSync(ARTIFACTS, { recursive: true });

/** native GPU ({width, height, data}) vs WebGPU: the summary, ok with the tolerances above. */
function compareGpu(native, web) {
  const out = { width: native.width, height: native.height, far_fraction: 0, max_abs_diff: 0, mean_ratio: [], ok: false, problem: null };
  if (web.width !== native.width || web.height !== native.height || web.data.length !== native.data.length) {
    out.problem = `size ${web.width}x${web.height} (${web.data.length} values), native ${native.width}x${native.height} (${native.data.length})`;
    return out;
  }
  let far = 0;
  const sums = [[0, 0, 0], [0, 0, 0]];
  for (let i = 0; i < native.data.length; i++) {
    const a = native.data[i];
    const b = web.data[i];
    if (!Number.isFinite(a) || !Number.isFinite(b)) {
      out.problem = `non-finite value ${i}: native ${a}, web ${b}`;
      return out;
    }
    const d = Math.abs(a - b);
    out.max_abs_diff = Math.max(out.max_abs_diff, d);
    if (d > GPU_CLOSE * Math.max(1, Math.abs(a))) far++;
    sums[0][i % 3] += a;
    sums[1][i % 3] += b;
  }
  out.far_fraction = far / native.data.length;
  out.mean_ratio = [0, 1, 2].map((c) => sums[1][c] / Math.max(sums[0][c], 1e-12));
  const meansOk = out.mean_ratio.every((r) => Math.abs(r - 1) <= GPU_MEAN);
  out.ok = out.far_fraction <= GPU_MAX_FAR && meansOk;
  if (!out.ok) out.problem = `${(100 * out.far_fraction).toFixed(2)}% of values differ beyond rounding (at most ${100 * GPU_MAX_FAR}%), mean ratios ${out.mean_ratio}`;
  return out;
}

/** Reads a PFM (little- or big-endian, colour), returning rows top first. */
export function readPfm(path) {
  const buf = readFileSync(path);
  let pos = 0;
  const token = () => {
    while (/\s/.test(String.fromCharCode(buf[pos]))) pos++;
    const start = pos;
    while (!/\s/.test(String.fromCharCode(buf[pos]))) pos++;
    return buf.toString('latin1', start, pos);
  };
  const magic = token();
  assert.equal(magic, 'PF', 'colour PFM expected');
  const width = Number(token());
  const height = Number(token());
  const scale = Number(token());
  pos++; // the single whitespace byte before the data
  const little = scale < 0;
  const data = new Float32Array(width * height * 3);
  for (let row = 0; row < height; row++) {
    const y = height - 1 - row; // PFM rows run bottom to top
    for (let i = 0; i < width * 3; i++) {
      const off = pos + 4 * (row * width * 3 + i);
      data[y * width * 3 + i] = little ? buf.readFloatLE(off) : buf.readFloatBE(off);
    }
  }
  return { width, height, data };
}

const results = [];
async function test(name, f) {
  const start = Date.now();
  try {
    await f();
    results.push({ name, ok: true });
    console.log(`ok   ${name} (${Date.now() - start} ms)`);
  } catch (e) {
    results.push({ name, ok: false });
    console.log(`FAIL ${name}\n${e.stack}`);
  }
}

const server = await startServer(0);
const base = `http://127.0.0.1:${server.address().port}/`;
const browser = await chromium.launch({
  executablePath: CHROMIUM,
  headless: true,
  args: ['--no-sandbox', '--disable-dev-shm-usage'],
});
// A second browser with WebGPU: on a machine without a GPU, Chromium's SwiftShader adapter
// (WebGPU needs a secure context: http://127.0.0.1 is one).
const webgpuBrowser = await chromium.launch({
  executablePath: CHROMIUM,
  headless: true,
  args: ['--no-sandbox', '--disable-dev-shm-usage', '--enable-unsafe-webgpu'],
});

/** Opens the page, collecting console errors, page errors and failed requests. */
async function open(query = '', viewport = { width: 1280, height: 900 }, using = browser) {
  const context = await using.newContext({ viewport });
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));
  page.on('response', (r) => {
    if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  await page.goto(base + query);
  await page.waitForFunction(() => window.__glint && (window.__glint.ready || window.__glint.errors.length));
  return { page, context, problems };
}

const text = (page, sel) => page.locator(sel).innerText();

try {
  await test('the page loads with no console errors', async () => {
    const { page, context, problems } = await open(`?w=${W}&h=${H}&seed=${SEED}&passes=2`);
    await page.waitForFunction(() => window.__glint.passes >= 2, null, { timeout: 60000 });
    assert.deepEqual(await page.evaluate(() => window.__glint.errors), []);
    await page.screenshot({ path: join(ARTIFACTS, 'page.png'), fullPage: true });
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test('explainer: the worked example gives discriminant 4 and t = 2; aiming high misses', async () => {
    const { page, context, problems } = await open('?passes=1&w=64');
    // Move away from the worked example first, then back with the button.
    await page.locator('#s0-x').fill('4.5');
    await page.locator('#pixel-slider').fill('3');
    assert.notEqual(await text(page, '#s0-disc'), '4');
    await page.locator('#worked-example').click();
    assert.equal(await text(page, '#s0-a'), '1');
    assert.equal(await text(page, '#s0-b'), '-6');
    assert.equal(await text(page, '#s0-c'), '8');
    assert.equal(await text(page, '#s0-disc'), '4');
    assert.equal(await text(page, '#s0-roots'), '2, 4');
    assert.equal(await text(page, '#s0-t'), '2');
    assert.match(await text(page, '#verdict'), /^Hit: .*sphere 1.* t = 2\./);
    // The hit's normal and reflected ray are listed.
    assert.match(await text(page, '#bounces li:first-child'), /normal \(-1, 0\), reflected \(-1, 0\)/);
    await page.locator('#explainer-canvas').screenshot({ path: join(ARTIFACTS, 'explainer-hit.png') });

    // Aim high with the keyboard: focus the picture, arrow up to the top pixel, D = (1, 2).
    await page.locator('#explainer-canvas').focus();
    for (let i = 0; i < 8; i++) await page.keyboard.press('ArrowUp');
    assert.equal(await page.locator('#pixel-slider').inputValue(), '0');
    assert.equal(await text(page, '#s0-disc'), '-124');
    assert.equal(await text(page, '#s0-roots'), 'none');
    assert.match(await text(page, '#s0-verdict'), /^miss/);
    assert.equal(await page.locator('#verdict').getAttribute('data-verdict'), 'miss');
    assert.match(await text(page, '#verdict'), /sails past/);
    await page.locator('#explainer-canvas').screenshot({ path: join(ARTIFACTS, 'explainer-miss.png') });

    // Keyboard moves and resizes the selected sphere.
    await page.locator('#worked-example').click();
    await page.locator('#explainer-canvas').focus();
    await page.keyboard.press('d');
    await page.keyboard.press('+');
    assert.equal(await page.locator('#s0-x').inputValue(), '3.1');
    assert.equal(await page.locator('#s0-r').inputValue(), '1.1');
    // The mouse drags a sphere: grab sphere 1's centre and move it up by one unit.
    await page.locator('#worked-example').click();
    const box = await page.locator('#explainer-canvas').boundingBox();
    const view = await page.evaluate(() => window.__glint.explainer.view);
    const at = (x, y) => [box.x + view.ox + x * view.scale, box.y + view.oy - y * view.scale];
    await page.mouse.move(...at(3, 0));
    await page.mouse.down();
    await page.mouse.move(...at(3, 1), { steps: 4 });
    await page.mouse.up();
    assert.equal(Number(await page.locator('#s0-y').inputValue()), 1);
    // A bounce off the second sphere: sphere 2 placed where the reflection goes.
    await page.locator('#worked-example').click();
    await page.locator('#s1-x').fill('-3');
    await page.locator('#s1-y').fill('0');
    assert.match(await text(page, '#bounces li:nth-child(2)'), /^Bounce 1: hits sphere 2 at/);
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test('phone-sized screen: one column, nothing wider than the screen', async () => {
    const { page, context, problems } = await open('?passes=1&w=64', { width: 390, height: 844 });
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `page is ${overflow}px wider than the screen`);
    const canvasWidth = (await page.locator('#explainer-canvas').boundingBox()).width;
    assert.ok(canvasWidth <= 390 && canvasWidth > 300, `explainer canvas ${canvasWidth}px wide`);
    await page.screenshot({ path: join(ARTIFACTS, 'phone.png'), fullPage: true });
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test('the render progresses, stops, resumes and traces a clicked pixel', async () => {
    const { page, context, problems } = await open(`?w=${W}&h=${H}&seed=${SEED}`);
    await page.waitForFunction(() => window.__glint.passes >= 1, null, { timeout: 60000 });
    const first = Number(await text(page, '#samples'));
    await page.waitForFunction((n) => window.__glint.passes > n + 1, first, { timeout: 60000 });
    const later = Number(await text(page, '#samples'));
    assert.ok(later > first, `samples ${first} -> ${later}`);
    // The page stays responsive while the worker renders: the explainer answers at once.
    const t0 = Date.now();
    await page.locator('#pixel-slider').fill('2');
    assert.ok(Date.now() - t0 < 2000);
    await page.locator('#stop').click();
    await page.waitForFunction(() => window.__glint.state === 'stopped');
    const stoppedAt = await page.evaluate(() => window.__glint.passes);
    await page.waitForTimeout(500);
    assert.equal(await page.evaluate(() => window.__glint.passes), stoppedAt, 'no passes after stop');
    await page.locator('#start').click();
    await page.waitForFunction((n) => window.__glint.passes > n, stoppedAt, { timeout: 60000 });
    await page.locator('#stop').click();
    // Click the middle of the image: the path is drawn and listed.
    const box = await page.locator('#render-canvas').boundingBox();
    await page.mouse.click(box.x + box.width * 0.5 + 0.01, box.y + box.height * 0.55);
    await page.waitForFunction(() => window.__glint.trace);
    const tr = await page.evaluate(() => window.__glint.trace);
    assert.equal(tr.segments[0].kind, 'primary');
    assert.ok((await page.locator('#trace-list li').count()) === tr.segments.length);
    assert.ok((await page.locator('#path-overlay line').count()) >= 1);
    await page.locator('#live').screenshot({ path: join(ARTIFACTS, 'render-trace.png') });
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test('a dropped scene file renders; a broken one shows its error', async () => {
    const { page, context, problems } = await open(`?w=48&h=32&passes=2`);
    await page.waitForFunction(() => window.__glint.passes >= 1, null, { timeout: 60000 });
    const drop = async (name, content) => {
      const dt = await page.evaluateHandle(
        ([n, c]) => {
          const d = new DataTransfer();
          d.items.add(new File([c], n, { type: 'text/plain' }));
          return d;
        },
        [name, content],
      );
      await page.dispatchEvent('#drop-zone', 'drop', { dataTransfer: dt });
    };
    await drop('cornell.toml', readFileSync(join(REPO, 'scenes', 'cornell.toml'), 'utf8'));
    await page.waitForFunction(() => window.__glint.info && document.querySelector('#scene-name').textContent === 'cornell.toml');
    await page.waitForFunction(() => window.__glint.passes >= 1, null, { timeout: 60000 });
    assert.equal(await page.evaluate(() => window.__glint.info.width), 48);
    await page.locator('#live').screenshot({ path: join(ARTIFACTS, 'dropped-cornell.png') });
    await drop('broken.toml', '[camera]\neye = [0, 0, 1]\nlook_at = "nowhere"\n');
    await page.waitForFunction(() => document.querySelector('#render-error').textContent !== '');
    assert.match(await text(page, '#render-error'), /^broken\.toml:3:/);
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test(`one pass matches the native renderer (${W}x${H}, seed ${SEED}, max abs diff < ${TOLERANCE})`, async () => {
    const pfm = join(ARTIFACTS, 'native.pfm');
    execFileSync(GLINT, ['render', '--width', W, '--height', H, '--spp', '1', '--seed', SEED, '-o', pfm, '--quiet'].map(String), {
      stdio: 'inherit',
    });
    const native = readPfm(pfm);
    const { page, context, problems } = await open(`?w=${W}&h=${H}&seed=${SEED}&passes=1`);
    await page.waitForFunction(() => window.__glint.firstPass, null, { timeout: 60000 });
    const web = await page.evaluate(() => {
      const f = window.__glint.firstPass;
      return { width: f.width, height: f.height, exposure: window.__glint.info.exposure, data: Array.from(f.linear) };
    });
    // PFM holds linear values times 2^exposure (0 for the showcase).
    const summary = { seed: SEED, ...compareImages(native, web, 2 ** web.exposure, TOLERANCE) };
    writeFileSync(join(ARTIFACTS, 'native-vs-wasm.json'), JSON.stringify(summary, null, 2) + '\n');
    console.log(`     native vs wasm: ${JSON.stringify(summary)}`);
    assert.ok(summary.ok, summary.problem);
    assert.deepEqual(problems, []);
    await context.close();
  });

  await test('without WebGPU the page renders in WebAssembly and says so', async () => {
    // This browser has no --enable-unsafe-webgpu: no adapter (or no navigator.gpu at all).
    const { page, context, problems } = await open(`?w=32&h=18&seed=${SEED}&passes=1&integrator=path`);
    await page.waitForFunction(() => window.__glint.renderer && window.__glint.passes >= 1, null, { timeout: 60000 });
    const r = await page.evaluate(() => window.__glint.renderer);
    assert.equal(r.kind, 'wasm', JSON.stringify(r));
    assert.match(await text(page, '#renderer'), /^renderer: WebAssembly \(no WebGPU/);
    assert.deepEqual(problems, []);
    await context.close();
  });

  // WebGPU: the same kernel and buffers as `glint render --device gpu`, on another adapter.
  const gpuPfm = join(ARTIFACTS, 'native-gpu.pfm');
  const native = (() => {
    try {
      execFileSync(
        GLINT,
        ['render', '--integrator', 'path', '--device', 'gpu', '--width', GW, '--height', GH, '--spp', GPASSES, '--seed', SEED, '-o', gpuPfm, '--quiet'].map(String),
        { stdio: ['ignore', 'inherit', 'pipe'] },
      );
      return readPfm(gpuPfm);
    } catch (e) {
      return { error: String(e.stderr ?? e.message).trim() };
    }
  })();

  /** The page at `query` in the WebGPU browser, its renderer checked to be WebGPU; null
   *  (the test skipped, saying so) where this Chromium offers no WebGPU adapter. */
  const openWebGpu = async (query) => {
    const opened = await open(query, undefined, webgpuBrowser);
    await opened.page.waitForFunction(() => window.__glint.renderer, null, { timeout: 60000 });
    const r = await opened.page.evaluate(() => window.__glint.renderer);
    if (r.kind !== 'webgpu' && /no WebGPU adapter/.test(r.reason ?? '')) {
      console.log(`     SKIP: this Chromium offers no WebGPU adapter even with --enable-unsafe-webgpu (${r.label})`);
      await opened.context.close();
      return null;
    }
    assert.equal(r.kind, 'webgpu', JSON.stringify(r));
    return opened;
  };

  await test(`with WebGPU the page runs the GPU kernel, says so, and matches glint render --device gpu (${GW}x${GH}, ${GPASSES} passes)`, async () => {
    const opened = await openWebGpu(`?w=${GW}&h=${GH}&seed=${SEED}&passes=${GPASSES}&integrator=path`);
    if (!opened) return;
    const { page, context, problems } = opened;
    assert.match(await text(page, '#renderer'), /^renderer: WebGPU \(.+\)$/);
    await page.waitForFunction((n) => window.__glint.state === 'done' && window.__glint.passes === n, GPASSES, { timeout: 120000 });
    const web = await page.evaluate(() => {
      const f = window.__glint.latest;
      return { width: f.width, height: f.height, passes: f.passes, data: Array.from(f.linear) };
    });
    await page.locator('#live').screenshot({ path: join(ARTIFACTS, 'webgpu.png') });
    // Deterministic for a seed: Restart renders the same floats again.
    await page.locator('#restart').click();
    await page.waitForFunction((n) => window.__glint.state === 'done' && window.__glint.passes === n, GPASSES, { timeout: 120000 });
    const again = await page.evaluate(() => Array.from(window.__glint.latest.linear));
    assert.ok(again.every((v, i) => Object.is(v, web.data[i])), 'a restart with the same seed gives other floats');
    assert.deepEqual(problems, []);
    await context.close();
    if (native.error) {
      console.log(`     SKIP the native comparison: glint render --device gpu failed here: ${native.error}`);
      return;
    }
    const summary = { seed: SEED, passes: web.passes, ...compareGpu(native, web) };
    writeFileSync(join(ARTIFACTS, 'native-gpu-vs-webgpu.json'), JSON.stringify(summary, null, 2) + '\n');
    console.log(`     native GPU vs WebGPU: ${JSON.stringify(summary)}`);
    assert.ok(summary.ok, summary.problem);
  });

  await test('with WebGPU the showcase (Whitted) runs on the GPU as on the CPU; a scene the kernel refuses falls back to WebAssembly and says why', async () => {
    // The showcase's own integrator is Whitted's: the kernel's `classic` entry point, which
    // draws the CPU's random numbers, so the image is the CPU's up to rounding.
    const opened = await openWebGpu(`?w=32&h=18&seed=${SEED}&passes=2`);
    if (!opened) return;
    const { page, context, problems } = opened;
    await page.waitForFunction(() => window.__glint.state === 'done' && window.__glint.passes === 2, null, { timeout: 120000 });
    const web = await page.evaluate(() => Array.from(window.__glint.latest.linear));
    const pfm = join(ARTIFACTS, 'showcase-cpu.pfm');
    execFileSync(GLINT, ['render', '--width', 32, '--height', 18, '--spp', 2, '--seed', SEED, '-o', pfm, '--quiet'].map(String), {
      stdio: 'inherit',
    });
    const cpu = readPfm(pfm);
    const far = cpu.data.filter((v, i) => Math.abs(v - web[i]) > GPU_CLOSE * Math.max(1, Math.abs(v))).length;
    console.log(`     showcase, WebGPU vs the CPU: ${far} of ${cpu.data.length} values beyond ${GPU_CLOSE}`);
    assert.equal(web.length, cpu.data.length);
    assert.ok(far <= 0.01 * cpu.data.length, `${far} values differ`);
    // A Whitted tree deeper than the kernel's stack of pending rays (32 segments) is the
    // CPU's: the showcase at max_depth 40 falls back, and says why.
    const source = readFileSync(join(REPO, 'scenes', 'showcase.toml'), 'utf8');
    const text_ = source.replace(/^max_depth = 10/m, 'max_depth = 40');
    assert.notEqual(text_, source);
    const dt = await page.evaluateHandle(
      ([n, c]) => {
        const d = new DataTransfer();
        d.items.add(new File([c], n, { type: 'text/plain' }));
        return d;
      },
      ['deep.toml', text_],
    );
    await page.dispatchEvent('#drop-zone', 'drop', { dataTransfer: dt });
    await page.waitForFunction(() => document.querySelector('#scene-name').textContent === 'deep.toml');
    await page.waitForFunction(() => /WebAssembly/.test(document.querySelector('#renderer').textContent), null, { timeout: 60000 });
    assert.match(await text(page, '#renderer'), /^renderer: WebAssembly \(the GPU path tracer does not implement the whitted integrator deeper than 32 segments \(max depth 40\)/);
    // And ?webgpu=0 turns it off for a scene it would run.
    await page.goto(base + `?w=32&h=18&passes=1&integrator=path&webgpu=0`);
    await page.waitForFunction(() => window.__glint.renderer && window.__glint.passes >= 1, null, { timeout: 60000 });
    assert.match(await text(page, '#renderer'), /^renderer: WebAssembly \(WebGPU turned off by the page\)$/);
    assert.deepEqual(problems, []);
    await context.close();
  });
} finally {
  await webgpuBrowser.close();
  await browser.close();
  server.close();
}

const failed = results.filter((r) => !r.ok);
console.log(`\n${results.length - failed.length} passed, ${failed.length} failed; artefacts in ${ARTIFACTS}`);
process.exit(failed.length ? 1 : 0);
