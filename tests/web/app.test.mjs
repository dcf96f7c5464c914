// The web app in a real browser: Debian's Chromium driven by Playwright, on both graphics paths
// (WebGL2 through SwiftShader, and WebGPU on SwiftShader's Vulkan). The page is served by
// `cargo xtask test`, which sets LAGRANGE_URL (and LAGRANGE_BIN, the native CLI).
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync, mkdtempSync, readFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { decodePng, variety } from './png.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const URL_BASE = process.env.LAGRANGE_URL ?? 'http://127.0.0.1:8080/';
const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';
const ARTIFACTS = join(here, 'artifacts');
mkdirSync(ARTIFACTS, { recursive: true });

const COMMON = ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync'];
const PATHS = {
  webgl2: [...COMMON, '--disable-gpu', '--enable-unsafe-swiftshader'],
  webgpu: [...COMMON, '--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader',
    '--use-angle=swiftshader', '--use-webgpu-adapter=swiftshader'],
};
const SYSTEMS = ['pulleys', 'pendulum', 'drone', 'robot'];

async function open(browser, query, { running = true, viewport = { width: 1280, height: 800 }, route } = {}) {
  const page = await browser.newPage({ viewport });
  const errors = [];
  // What the page and its workers fetched: `status url`.
  const responses = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('response', (r) => responses.push(`${r.status()} ${r.url()}`));
  if (route) await page.route(route.pattern, route.handler);
  await page.goto(URL_BASE + query);
  if (running) {
    await page.waitForFunction(() => window.lagrangeLab?.state()?.t > 0, null, { timeout: 60_000 });
  } else {
    await page.waitForFunction(() => window.lagrangeLab?.state() != null, null, { timeout: 60_000 });
  }
  return { page, errors, responses };
}

const state = (page) => page.evaluate(() => window.lagrangeLab.state());

/// Waits until the simulation has advanced to `t` seconds (simulated time).
async function waitForSimTime(page, t, timeout = 60_000) {
  await page.waitForFunction((t) => window.lagrangeLab.state().t >= t, t, { timeout, polling: 50 });
}

/// The 3D view: the canvas minus the panels (left 340 px, top bar, bottom plots).
async function viewShot(page, name) {
  const s = await state(page);
  const png = await page.screenshot({ clip: { x: 380, y: 60, width: 860, height: 480 } });
  writeFileSync(join(ARTIFACTS, `${name}.png`), png);
  return { image: decodePng(png), state: s };
}

/// The robot under saturated LQR: the setup of the map tests (and of the README's map).
const MAP_SCENARIO = 'system = "robot"\n[control]\nmode = "lqr"\nu_max = 5\n';

/// Clicks a widget once it holds still (sections open and close with an animation, and what
/// lies below them moves meanwhile). Still means the same rectangle over two new frames: on a
/// slow software renderer frames come close to a second apart, and two looks within one frame
/// prove nothing.
async function clickWidget(page, label) {
  await page.waitForFunction((l) => window.lagrangeLab.state().widgets[l], label, { timeout: 20_000 });
  const look = () => page.evaluate((l) => {
    const s = window.lagrangeLab.state();
    return { frame: s.frame, rect: s.widgets[l] };
  }, label);
  let last = await look();
  let stillFrames = 0;
  for (let i = 0; i < 200 && stillFrames < 2; i++) {
    await page.waitForTimeout(100);
    const now = await look();
    if (now.frame === last.frame) continue;
    stillFrames = now.rect && JSON.stringify(now.rect) === JSON.stringify(last.rect) ? stillFrames + 1 : 0;
    last = now;
  }
  const r = last.rect ?? (await state(page)).widgets[label];
  await page.mouse.click(r[0] + r[2] / 2, r[1] + r[3] / 2);
}

/// Waits for `frames` new frames (a click is handled in the frame after it).
async function nextFrames(page, frames = 2, timeout = 20_000) {
  const f0 = (await state(page)).frame;
  await page.waitForFunction(([f0, n]) => window.lagrangeLab.state().frame >= f0 + n, [f0, frames], { timeout }).catch(() => {});
}

/// Opens the analysis panel's phase portrait alone and switches its map on. A slow frame can
/// swallow a click, so each step is checked and, where it did not take, clicked again.
async function mapOn(page) {
  const has = async (label) => (await state(page)).widgets[label] != null;
  for (let i = 0; i < 5 && !(await has('Pole map')); i++) {
    await clickWidget(page, 'Analysis');
    await nextFrames(page);
  }
  // The other sections closed (room for the portrait): best effort, the map needs none of it.
  for (const section of ['Pole map', 'Linear ghost', 'Step response']) {
    await clickWidget(page, section);
    await nextFrames(page);
  }
  for (let i = 0; i < 5 && !(await has('map on')); i++) {
    await clickWidget(page, 'Phase portrait');
    await nextFrames(page, 3);
  }
  for (let i = 0; i < 5 && !(await state(page)).analysis.map.on; i++) {
    await clickWidget(page, 'map on');
    await page.waitForFunction(() => window.lagrangeLab.state().analysis.map.on, null, { timeout: 5_000 }).catch(() => {});
  }
  assert.ok((await state(page)).analysis.map.on, 'the map is on');
}

for (const [path, args] of Object.entries(PATHS)) {
  describe(`${path} path`, () => {
    let browser;
    before(async () => {
      // Playwright gives every launch a fresh, empty profile directory.
      browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args });
    });
    after(async () => { await browser?.close(); });

    test('loads with no console errors, reports the backend, draws the first frame within 1 s', async () => {
      const { page, errors } = await open(browser, '');
      const s = await state(page);
      assert.equal(s.system, 'pulleys');
      assert.equal(s.control, 'open-loop');
      assert.equal(s.backend, path, `backend ${s.backend} on the ${path} path`);
      // WebGPU browsers get the smaller module without the WebGL2 fallback.
      const module = await page.evaluate(() => window.lagrangeLab.module);
      assert.equal(module, path === 'webgpu' ? 'lagrange_lab_webgpu' : 'lagrange_lab');
      const { image } = await viewShot(page, `${path}-first-frame`);
      const v = variety(image);
      assert.ok(v.colors > 50 && v.stddev > 5, `the view looks blank: ${JSON.stringify(v)}`);
      const firstFrame = await page.evaluate(() => window.lagrangeLabFirstFrameMs);
      console.log(`# ${path}: first frame ${firstFrame.toFixed(0)} ms after navigation, frame ${s.frame_ms.toFixed(2)} ms CPU`);
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('?renderer=webgl forces the WebGL2 path', async () => {
      const { page, errors } = await open(browser, '?renderer=webgl&system=drone');
      const s = await state(page);
      assert.equal(s.backend, 'webgl2');
      assert.equal(await page.evaluate(() => window.lagrangeLab.module), 'lagrange_lab');
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('each system renders', async () => {
      for (const system of SYSTEMS) {
        const { page, errors } = await open(browser, `?system=${system}`);
        await waitForSimTime(page, 0.5);
        const { image, state: s } = await viewShot(page, `${path}-${system}`);
        assert.equal(s.system, system);
        const v = variety(image);
        assert.ok(v.colors > 50 && v.stddev > 5, `${system} looks blank: ${JSON.stringify(v)}`);
        assert.deepEqual(errors, [], `${system}: console errors`);
        await page.close();
      }
    });

    test('the robot stays upright for 5 s under LQR and falls open loop', async () => {
      const { page } = await open(browser, '?system=robot&control=lqr');
      let worst = 0;
      for (;;) {
        const s = await state(page);
        worst = Math.max(worst, Math.abs(s.x.theta2));
        if (s.t >= 5) break;
        await page.waitForTimeout(50);
      }
      const s = await state(page);
      assert.equal(s.control, 'lqr');
      assert.ok(worst < 0.2, `theta2 reached ${worst} rad under LQR`);
      assert.ok(!s.events.some((e) => e.kind === 'fell'));
      await page.close();

      const open_ = await open(browser, '?system=robot');
      await waitForSimTime(open_.page, 5);
      const fallen = await state(open_.page);
      assert.ok(fallen.events.some((e) => e.kind === 'fell'), 'the open-loop robot should fall');
      await open_.page.close();
    });

    test('Save PNG downloads exactly the 3D view, without moving the layout', async () => {
      // Paused: the page and the saved picture show the same instant.
      const { page } = await open(browser, '?system=pendulum&paused=1', { running: false });
      await page.waitForTimeout(500);
      const s = await state(page);
      const view = s.widgets['3D view'];
      // A click that a slow early frame lays out elsewhere is tried again (software WebGL2
      // draws a few frames a second).
      let download;
      for (let attempt = 0; attempt < 3 && !download; attempt++) {
        const [x, y, w, h] = (await state(page)).widgets['Save PNG'];
        [download] = await Promise.all([
          page.waitForEvent('download', { timeout: 8_000 }).catch(() => undefined),
          page.mouse.click(x + w / 2, y + h / 2),
        ]);
      }
      assert.ok(download, 'Save PNG gave no download in three clicks');
      assert.match(download.suggestedFilename(), /^lagrange-lab-pendulum-t[0-9.]+\.png$/);
      const file = join(ARTIFACTS, `${path}-save-png.png`);
      await download.saveAs(file);
      const image = decodePng(readFileSync(file));
      // The view's edges fall between pixels; egui's crop takes the pixels they touch.
      assert.ok(Math.abs(image.width - view[2]) <= 1.5 && Math.abs(image.height - view[3]) <= 1.5,
        `the PNG is ${image.width} x ${image.height}, the view ${view}`);
      const v = variety(image);
      assert.ok(v.colors > 50 && v.stddev > 5, `the saved view looks blank: ${JSON.stringify(v)}`);
      await page.waitForFunction(() => window.lagrangeLab.state().notice?.startsWith('saved'), null, { timeout: 10_000 });
      const after = await state(page);
      assert.deepEqual(after.widgets['3D view'], view, 'the layout moved when the notice appeared');
      // The saved picture is what the page shows there (the lower half: the notice sits on top).
      const shot = decodePng(await page.screenshot({ clip: { x: view[0], y: view[1], width: view[2], height: view[3] } }));
      let diff = 0, n = 0;
      const rows = Math.min(shot.height, image.height);
      for (let r = Math.floor(rows / 2); r < rows; r++) {
        for (let c = 0; c < Math.min(shot.width, image.width); c++) {
          for (let k = 0; k < 3; k++) {
            diff += Math.abs(shot.data[(r * shot.width + c) * 4 + k] - image.data[(r * image.width + c) * 4 + k]);
            n++;
          }
        }
      }
      assert.ok(diff / n < 4, `the saved PNG differs from the page's view by ${(diff / n).toFixed(1)} per channel`);
      await page.close();
    });

    test('a scenario link opens that setup', async () => {
      const scenario = readFileSync(join(here, '../../docs/scenarios/robot-lqr.toml'), 'utf8');
      const { page } = await open(browser, `?scenario=${encodeURIComponent(scenario)}`);
      const s = await state(page);
      assert.equal(s.system, 'robot');
      assert.equal(s.control, 'lqr');
      assert.equal(s.error, null);
      await page.close();
      // A wrong key in the link leaves that key out, not the setup: the notice names it.
      const wrong = `${scenario}\n[parameters]\nm1 = -1\n`;
      const { page: second } = await open(browser, `?scenario=${encodeURIComponent(wrong)}`);
      const t = await state(second);
      assert.equal(t.system, 'robot');
      assert.equal(t.control, 'lqr');
      assert.ok(t.notice?.includes("'parameters.m1'") && t.notice.includes('the rest of the scenario applies'), t.notice);
      await second.close();
    });

    test('the pole map shows the core\'s poles, a Q slider moves them, the ghost runs beside', async () => {
      const { page, errors } = await open(browser, '?system=robot&control=lqr');
      const click = async (label) => {
        const r = (await state(page)).widgets[label];
        assert.ok(r, `no '${label}' among ${Object.keys((await state(page)).widgets)}`);
        await page.mouse.click(r[0] + r[2] / 2, r[1] + r[3] / 2);
      };
      await click('Analysis');
      await page.waitForFunction(() => window.lagrangeLab.state().widgets['pole map'], null, { timeout: 20_000 });
      const before = await state(page);
      const a = before.analysis;
      assert.equal(a.open_loop_poles.length, 4);
      assert.equal(a.closed_loop_poles.length, 4);
      assert.equal(a.stability, 'unstable');
      assert.ok(a.closed_loop_poles.every((p) => p.re < 0), JSON.stringify(a.closed_loop_poles));
      const bin = process.env.LAGRANGE_BIN;
      if (bin) {
        // The same core in the CLI: the same poles.
        const native = JSON.parse(execFileSync(bin, ['lqr', 'robot']));
        const sorted = (v) => v.map((p) => [p.re, p.im]).sort((p, q) => p[0] - q[0] || p[1] - q[1]);
        const [got, want] = [sorted(a.closed_loop_poles), sorted(native.closed_loop_eigenvalues)];
        got.forEach((p, i) => {
          assert.ok(Math.hypot(p[0] - want[i][0], p[1] - want[i][1]) < 1e-9, `${p} against ${want[i]}`);
        });
      }
      // Drag Q theta2 to the right: the closed-loop poles move.
      const [x, y, w, h] = before.widgets['Q theta2'];
      const track = Math.min(w, 140);
      await page.mouse.move(x + track * 0.5, y + h / 2);
      await page.mouse.down();
      await page.mouse.move(x + track * 0.9, y + h / 2, { steps: 6 });
      await page.mouse.up();
      await page.waitForFunction((p0) => JSON.stringify(window.lagrangeLab.state().analysis.closed_loop_poles) !== p0,
        JSON.stringify(a.closed_loop_poles), { timeout: 20_000 });
      const after = (await state(page)).analysis;
      assert.deepEqual(after.open_loop_poles, a.open_loop_poles, 'Q does not move the open-loop poles');
      assert.ok(after.closed_loop_poles.every((p) => p.re < 0));
      // The linear ghost runs in step with the model.
      await click('linear ghost');
      await page.waitForFunction(() => window.lagrangeLab.state().analysis.ghost != null, null, { timeout: 20_000 });
      await waitForSimTime(page, (await state(page)).t + 0.3);
      const s = await state(page);
      assert.ok(Math.abs(s.analysis.ghost.t - s.t) < 1e-9, `ghost at ${s.analysis.ghost.t}, run at ${s.t}`);
      assert.equal(s.analysis.ghost.halted, null);
      assert.ok(Number.isFinite(s.analysis.ghost.gap.theta2));
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('the region-of-attraction map fills while frames keep coming, and matches the CLI bit for bit', async () => {
      const { page, errors, responses } = await open(browser, `?scenario=${encodeURIComponent(MAP_SCENARIO)}`);
      await mapOn(page);
      // Frames as the browser delivers them while the map computes.
      await page.evaluate(() => {
        window.mapFrames = [];
        const tick = (t) => { window.mapFrames.push(t); if (window.mapFrames.length < 100000) requestAnimationFrame(tick); };
        requestAnimationFrame(tick);
      });
      const t0 = Date.now();
      await page.waitForFunction(() => window.lagrangeLab.state().analysis.map.coarse_done, null, { timeout: 120_000, polling: 20 });
      const coarse = Date.now() - t0;
      await page.waitForFunction(() => window.lagrangeLab.state().analysis.map.done, null, { timeout: 180_000, polling: 50 });
      const full = Date.now() - t0;
      const frames = await page.evaluate(() => window.mapFrames);
      const gaps = frames.slice(1).map((t, i) => t - frames[i]).sort((a, b) => a - b);
      const median = gaps[Math.floor(gaps.length / 2)];
      const s = await state(page);
      const map = s.analysis.map;
      console.log(`# ${path}: 32 x 32 map in web workers, coarse pass ${coarse} ms, complete ${full} ms; ${frames.length} frames meanwhile, median ${median.toFixed(0)} ms, longest ${gaps.at(-1).toFixed(0)} ms; frame CPU ${s.frame_ms.toFixed(1)} ms`);
      assert.equal(map.remote_failed, null, 'the map ran in web workers');
      assert.ok(responses.some((r) => /^200 .*\/lagrange_lab_core_bg\.wasm$/.test(r)),
        `the workers loaded the core module: ${responses.join(', ')}`);
      assert.ok(frames.length >= 2, 'frames kept coming while the map computed');
      assert.ok(gaps.at(-1) < 2000, `a frame took ${gaps.at(-1)} ms`);
      assert.equal(map.total, 32 * 32);
      assert.ok(map.recovered_fraction > 0 && map.recovered_fraction < 1, `${map.recovered_fraction}`);
      const bin = process.env.LAGRANGE_BIN;
      if (bin) {
        // The same map from the CLI: the same end states, bit for bit, of all 1024 runs.
        const native = JSON.parse(execFileSync(bin, ['roa', 'robot', '--control', 'lqr', '--u-max', '5', '--x', 'theta2=-0.6:0.6:32',
          '--y', 'theta2_dot=-3:3:32', '--horizon', '10', '--tol', 'theta2=0.01', '--tol', 'theta2_dot=0.01']));
        assert.equal(map.digest, native.digest, 'the page and the CLI ran different trajectories');
        assert.equal(map.recovered_fraction, native.recovered_fraction);
      }
      // A gain changes: the map starts afresh and is drawn again, in the workers.
      const [qx, qy, qw, qh] = s.widgets['Q theta2'];
      const changed = Date.now();
      await page.mouse.click(qx + Math.min(qw, 140) * 0.8, qy + qh / 2);
      await page.waitForFunction((g) => {
        const m = window.lagrangeLab.state().analysis.map;
        return m.generation > g && m.done;
      }, map.generation, { timeout: 120_000, polling: 20 });
      console.log(`# ${path}: Q changed, the map complete again ${Date.now() - changed} ms later`);
      // A click on the map restarts the run from that cell.
      const before = await state(page);
      const [x, y, w, h] = before.widgets['phase portrait'];
      await page.mouse.click(x + w * 0.5, y + h * 0.5);
      // The run restarts (its time goes back) from a cell near the middle of the map.
      await page.waitForFunction((t) => window.lagrangeLab.state().t < t, before.t, { timeout: 20_000 });
      const after = await state(page);
      assert.ok(Math.abs(after.x.theta2) < 0.6, `restarted from theta2 = ${after.x.theta2}`);
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('where the core module does not load, the map workers run the page\'s own, to the same outcomes', async () => {
      const { page, responses } = await open(browser, `?scenario=${encodeURIComponent(MAP_SCENARIO)}`, {
        route: { pattern: '**/lagrange_lab_core_bg.wasm', handler: (route) => route.fulfill({ status: 404, body: 'not found' }) },
      });
      await mapOn(page);
      await page.waitForFunction(() => window.lagrangeLab.state().analysis.map.done, null, { timeout: 180_000, polling: 50 });
      const map = (await state(page)).analysis.map;
      assert.equal(map.remote_failed, null, 'the map still ran in web workers');
      assert.ok(responses.some((r) => /^404 .*\/lagrange_lab_core_bg\.wasm$/.test(r)), 'the core module was refused');
      const bin = process.env.LAGRANGE_BIN;
      if (bin) {
        const native = JSON.parse(execFileSync(bin, ['roa', 'robot', '--control', 'lqr', '--u-max', '5', '--x', 'theta2=-0.6:0.6:32',
          '--y', 'theta2_dot=-3:3:32', '--horizon', '10', '--tol', 'theta2=0.01', '--tol', 'theta2_dot=0.01']));
        assert.equal(map.digest, native.digest, 'the page\'s module ran different trajectories');
      }
      await page.close();
    });

    test('dragging a parameter slider changes the simulation', async () => {
      const { page } = await open(browser, '?system=pendulum');
      const before = await state(page);
      const rect = before.widgets['l [m]'];
      assert.ok(rect, `no 'l [m]' slider among ${Object.keys(before.widgets)}`);
      // The slider's track is the left part of the widget (the value box and label follow).
      const [x, y, w, h] = rect;
      const trackWidth = Math.min(w, 140);
      await page.mouse.move(x + trackWidth * 0.5, y + h / 2);
      await page.mouse.down();
      await page.mouse.move(x + trackWidth * 0.95, y + h / 2, { steps: 8 });
      await page.mouse.up();
      await page.waitForFunction((l0) => window.lagrangeLab.state().params.l !== l0, before.params.l, { timeout: 10_000 });
      const after = await state(page);
      assert.ok(after.params.l > before.params.l, `l went from ${before.params.l} to ${after.params.l}`);
      // The run controls answer the mouse too: pause stops simulated time.
      const pause = after.widgets['Pause'];
      await page.mouse.click(pause[0] + pause[2] / 2, pause[1] + pause[3] / 2);
      await page.waitForFunction(() => !window.lagrangeLab.state().running, null, { timeout: 10_000 });
      const t0 = (await state(page)).t;
      await page.waitForTimeout(300);
      assert.equal((await state(page)).t, t0, 'paused: time stands still');
      await page.close();
    });

    test('the keyboard plays, pauses and switches systems', async () => {
      const { page } = await open(browser, '?system=robot&paused=1', { running: false });
      const view = (await state(page)).widgets['3D view'];
      // Focus the canvas with a click on the view (a click, not a drag: the camera stays).
      await page.mouse.click(view[0] + view[2] / 2, view[1] + view[3] / 2);
      await page.keyboard.press('Space');
      await page.waitForFunction(() => window.lagrangeLab.state().t > 0.1, null, { timeout: 20_000 });
      await page.keyboard.press('Space');
      await page.waitForFunction(() => !window.lagrangeLab.state().running, null, { timeout: 10_000 });
      await page.keyboard.press('2');
      await page.waitForFunction(() => window.lagrangeLab.state().system === 'pendulum', null, { timeout: 10_000 });
      await page.close();
    });

    test('the start-up shows the download as it goes', async () => {
      const { page, errors } = await open(browser, '?paused=1', { running: false });
      const startup = await page.evaluate(() => window.lagrangeLab.startup);
      assert.equal(startup.error, null);
      const p = startup.progress;
      assert.ok(p.length >= 2, `${p.length} progress updates`);
      for (let i = 1; i < p.length; i++) assert.ok(p[i].loaded > p[i - 1].loaded, 'the bytes only grow');
      const last = p.at(-1);
      assert.ok(last.total > 1e6 && last.loaded === last.total, `ended at ${last.loaded} of ${last.total} bytes`);
      assert.equal(await page.locator('#loading').count(), 0, 'the progress bar is gone once the app runs');
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('a start-up that fails says what failed and what to try', async () => {
      const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
      await page.route('**/*_bg.wasm', (route) => route.fulfill({ status: 404, body: 'not found' }));
      await page.goto(URL_BASE);
      await page.waitForSelector('#error', { state: 'visible', timeout: 30_000 });
      assert.equal(await page.locator('#error-title').textContent(), 'The app could not be downloaded');
      assert.match(await page.locator('#error-text').textContent(), /answered 404/);
      assert.match(await page.locator('#error-tries').textContent(), /reload the page/);
      writeFileSync(join(ARTIFACTS, `${path}-start-failed.png`), await page.screenshot());
      await page.close();
    });

    test('a phone: the view takes the width, the panels are tabs, touch orbits and pinches', async () => {
      const context = await browser.newContext({ viewport: { width: 390, height: 844 }, hasTouch: true, isMobile: true });
      const page = await context.newPage();
      const messages = [];
      // What touch handling could log (a preventDefault in a passive listener, or an error);
      // not the browser's notes on adapters and GL stalls.
      page.on('console', (m) => {
        if (m.type() === 'error' || /preventDefault|passive/i.test(m.text())) messages.push(m.text());
      });
      page.on('pageerror', (e) => messages.push(String(e)));
      await page.goto(URL_BASE + '?system=pendulum&paused=1');
      await page.waitForFunction(() => window.lagrangeLab?.state()?.widgets?.['3D view'] != null, null, { timeout: 60_000 });
      let s = await state(page);
      const [vx, vy, vw, vh] = s.widgets['3D view'];
      assert.ok(vw >= 389 && vh >= 0.6 * 844, `the view is ${vw} x ${vh} on a 390 x 844 screen`);
      writeFileSync(join(ARTIFACTS, `${path}-phone.png`), await page.screenshot());
      const tap = async (label) => {
        const [x, y, w, h] = (await state(page)).widgets[label];
        await page.touchscreen.tap(x + w / 2, y + h / 2);
      };
      assert.ok('l [m]' in s.widgets, 'the controls tab is open first');
      await tap('tab Plots');
      await page.waitForFunction(() => !('l [m]' in window.lagrangeLab.state().widgets), null, { timeout: 10_000 });
      // The analysis tab: the pole map, and a finger drawn up over it scrolls the sheet
      // (it does not pan the map).
      await tap('tab Analysis');
      await page.waitForFunction(() => 'pole map' in window.lagrangeLab.state().widgets, null, { timeout: 10_000 });
      const cdp0 = await context.newCDPSession(page);
      const map = (await state(page)).widgets['pole map'];
      const [mx, my] = [map[0] + map[2] / 2, Math.min(map[1] + map[3] / 2, 835)];
      await cdp0.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: [{ x: mx, y: my }] });
      for (let i = 1; i <= 6; i++) {
        await cdp0.send('Input.dispatchTouchEvent', { type: 'touchMove', touchPoints: [{ x: mx, y: my - 15 * i }] });
      }
      await cdp0.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
      await page.waitForFunction((y0) => window.lagrangeLab.state().widgets['pole map'][1] < y0 - 20, map[1], { timeout: 10_000 });
      await tap('tab Controls');
      await page.waitForFunction(() => 'l [m]' in window.lagrangeLab.state().widgets, null, { timeout: 10_000 });
      // One finger orbits, two fingers pinch (through the DevTools protocol: Playwright has no pinch).
      const cdp = await context.newCDPSession(page);
      const touch = async (type, points) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points });
      const cx = vx + vw / 2, cy = vy + vh / 2;
      const before = (await state(page)).camera;
      await touch('touchStart', [{ x: cx, y: cy }]);
      for (let i = 1; i <= 6; i++) await touch('touchMove', [{ x: cx + 15 * i, y: cy }]);
      await touch('touchEnd', []);
      await page.waitForFunction((yaw) => window.lagrangeLab.state().camera.yaw !== yaw, before.yaw, { timeout: 10_000 });
      const orbited = (await state(page)).camera;
      await touch('touchStart', [{ x: cx - 20, y: cy, id: 1 }, { x: cx + 20, y: cy, id: 2 }]);
      for (let i = 1; i <= 8; i++) await touch('touchMove', [{ x: cx - 20 - 10 * i, y: cy, id: 1 }, { x: cx + 20 + 10 * i, y: cy, id: 2 }]);
      await touch('touchEnd', []);
      await page.waitForFunction((d) => window.lagrangeLab.state().camera.distance < d, orbited.distance, { timeout: 10_000 });
      // The sheet grows for a map or the plots (the view keeps about a third), and back.
      await tap('sheet size');
      await page.waitForFunction(() => window.lagrangeLab.state().widgets['3D view'][3] < 0.45 * 844, null, { timeout: 10_000 });
      writeFileSync(join(ARTIFACTS, `${path}-phone-larger-sheet.png`), await page.screenshot());
      await tap('sheet size');
      await page.waitForFunction(() => window.lagrangeLab.state().widgets['3D view'][3] >= 0.6 * 844, null, { timeout: 10_000 });
      assert.deepEqual(messages, [], 'console warnings or errors on touch');
      await context.close();
    });

    test('dragging the robot body pushes it, and LQR recovers', async () => {
      const scenario = 'system = "robot"\n[initial]\ntheta2 = 0\n[control]\nmode = "lqr"\n';
      const { page, errors } = await open(browser, `?scenario=${encodeURIComponent(scenario)}`);
      await waitForSimTime(page, 0.5);
      const before = await state(page);
      const [hx, hy] = before.handles.body;
      assert.ok(Number.isFinite(hx) && Number.isFinite(hy), `the body's handle is on screen: ${before.handles}`);
      await page.mouse.move(hx, hy);
      await page.mouse.down();
      await page.mouse.move(hx + 90, hy, { steps: 6 });
      await page.waitForFunction(() => window.lagrangeLab.state().drag?.force > 0, null, { timeout: 20_000 });
      const held = await state(page);
      assert.equal(held.drag.handle, 'body');
      // Hold it for a second of simulated time: the spring pulls the body and the wheel follows.
      await waitForSimTime(page, held.t + 1.0);
      const pulled = await state(page);
      await page.mouse.up();
      await page.waitForFunction(() => window.lagrangeLab.state().drag === null, null, { timeout: 20_000 });
      const moved = Math.abs(pulled.x.theta1 - before.x.theta1);
      assert.ok(moved > 0.2, `the drag moved the robot: theta1 ${before.x.theta1} -> ${pulled.x.theta1}`);
      // Let go, LQR brings it back upright: no fall, no halt.
      await waitForSimTime(page, pulled.t + 8);
      const after = await state(page);
      assert.ok(Math.abs(after.x.theta2) < 0.01, `upright again: theta2 = ${after.x.theta2}`);
      assert.equal(after.halted, null);
      assert.ok(after.events.every((e) => e.kind !== 'fell'), JSON.stringify(after.events));
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('the address follows the setup, and back and forward restore it', async () => {
      const { page, errors } = await open(browser, '?system=pendulum&paused=1', { running: false });
      const search = () => page.evaluate(() => decodeURIComponent(location.search));
      const [x, y, w, h] = (await state(page)).widgets['l [m]'];
      const track = Math.min(w, 140);
      await page.mouse.move(x + track * 0.5, y + h / 2);
      await page.mouse.down();
      await page.mouse.move(x + track * 0.9, y + h / 2, { steps: 4 });
      await page.mouse.up();
      const l = (await state(page)).params.l;
      assert.notEqual(l, 1);
      await page.waitForFunction(() => location.search.includes('scenario='), null, { timeout: 10_000 });
      assert.match(await search(), /system = "pendulum"/);
      // A later change (after a pause) is a new entry.
      await page.waitForTimeout(2500);
      const drone = (await state(page)).widgets['Drone'];
      await page.mouse.click(drone[0] + drone[2] / 2, drone[1] + drone[3] / 2);
      await page.waitForFunction(() => decodeURIComponent(location.search).includes('system = "drone"'), null, { timeout: 10_000 });
      await page.evaluate(() => history.back());
      await page.waitForFunction(() => window.lagrangeLab.state().system === 'pendulum', null, { timeout: 10_000 });
      assert.equal((await state(page)).params.l, l, 'back: the pendulum with the dragged length');
      await page.evaluate(() => history.forward());
      await page.waitForFunction(() => window.lagrangeLab.state().system === 'drone', null, { timeout: 10_000 });
      // The address opens what it says in a new page.
      const again = await open(browser, await page.evaluate(() => location.search), { running: false });
      assert.equal((await state(again.page)).system, 'drone');
      await again.page.close();
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('Export CSV downloads the plotted history, number for number', async () => {
      const { page, errors } = await open(browser, '?system=robot&control=lqr');
      await waitForSimTime(page, 1);
      const click = async (label) => {
        // A fresh frame first (a move draws one, even paused), so the rectangle is today's.
        await page.mouse.move(640, 790);
        await page.waitForTimeout(400);
        await page.waitForFunction((l) => l in window.lagrangeLab.state().widgets, label, { timeout: 10_000 });
        const [x, y, w, h] = (await state(page)).widgets[label];
        await page.mouse.click(x + w / 2, y + h / 2);
      };
      // Step: pauses, and the last sample is the state now.
      await click('Step');
      await page.waitForFunction(() => !window.lagrangeLab.state().running, null, { timeout: 10_000 });
      const s = await state(page);
      // The menu, then its entry; on software rendering a frame can come between the two that
      // closes or moves the menu, so the pair is tried again (the download is the check).
      let download = null;
      for (let attempt = 0; attempt < 3 && !download; attempt++) {
        if (!('CSV' in (await state(page)).widgets)) await click('Export');
        [download] = await Promise.all([page.waitForEvent('download', { timeout: 8_000 }).catch(() => null), click('CSV')]);
      }
      assert.ok(download, 'no download after three tries of Export > CSV');
      assert.match(download.suggestedFilename(), /^lagrange-lab-robot-t[0-9.]+\.csv$/);
      const file = join(ARTIFACTS, `${path}-export.csv`);
      await download.saveAs(file);
      const lines = readFileSync(file, 'utf8').trimEnd().split('\n');
      assert.equal(lines[0], 't [s],theta1 [rad],theta2 [rad],theta1_dot [rad/s],theta2_dot [rad/s],tau [N m],T+V [J],W_in [J],events');
      assert.equal(lines.length - 1, s.history, 'one row per plotted sample');
      const last = lines.at(-1).split(',');
      assert.equal(Number(last[0]), s.t);
      assert.deepEqual(last.slice(1, 5).map(Number), Object.values(s.x), 'the last row is the state shown');
      assert.equal(Number(last[5]), s.u.tau);
      // The rows before the Step's are the history's samples, one every 20 ms of simulated time
      // whatever the frames: the CLI's run at that spacing, digit for digit.
      const bin = process.env.LAGRANGE_BIN;
      if (bin) {
        const rows = lines.slice(1, -1);
        assert.ok(rows.length > 20, `only ${rows.length} rows before the step`);
        const tEnd = rows.at(-1).split(',')[0];
        const native = execFileSync(bin, ['simulate', 'robot', '--control', 'lqr', '--t-end', tEnd, '--every', '0.02',
          '--format', 'csv', '--energy']).toString().trimEnd().split('\n');
        assert.equal(native[0], lines[0]);
        const byTime = new Map(native.slice(1).map((r) => [r.split(',')[0], r]));
        for (const row of rows) assert.equal(byTime.get(row.split(',')[0]), row, 'the page and the CLI differ');
      }
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('time is honest: 1x runs at real time or the page says how fast it runs', async () => {
      const { page, errors } = await open(browser, '?system=pendulum');
      await page.waitForTimeout(2000);
      // Simulated time against the page's clock, and the frames as the browser delivers them.
      const measured = await page.evaluate(async () => {
        const hook = window.lagrangeLab;
        let frames = 0;
        let counting = true;
        const count = () => { frames++; if (counting) requestAnimationFrame(count); };
        requestAnimationFrame(count);
        const t0 = hook.state().t, w0 = performance.now();
        await new Promise((r) => setTimeout(r, 6000));
        counting = false;
        const s = hook.state();
        const wall = (performance.now() - w0) / 1e3;
        return { factor: (s.t - t0) / wall, frameMs: (wall * 1e3) / frames, state: s };
      });
      const s = measured.state;
      console.log(`# ${path}: ${measured.factor.toFixed(2)}x real time at 1x, frames every ${measured.frameMs.toFixed(0)} ms ` +
        `(the page says ${s.frame_interval_ms.toFixed(0)} ms, factor ${s.realtime_factor?.toFixed(2)}, 3D scale ${s.render_scale})`);
      assert.equal(s.speed, 1);
      assert.equal(s.halted, null);
      // The frame time shown is the whole frame's, not the CPU's share of it.
      assert.ok(s.frame_interval_ms > 0.5 * measured.frameMs && s.frame_interval_ms < 2 * measured.frameMs,
        `the page reports frames every ${s.frame_interval_ms} ms; they came every ${measured.frameMs} ms`);
      if (measured.factor < 0.9) {
        assert.ok('runs at' in s.widgets, `the run goes at ${measured.factor.toFixed(2)}x and the page does not say so`);
        // (The page's factor is an average that forgets over 3 s, this one is flat over 6 s:
        // with software frames of 250 to 400 ms the two have read up to 16 % apart, 0.60x
        // against 0.71x, both honest.)
        assert.ok(Math.abs(s.realtime_factor / measured.factor - 1) < 0.2,
          `the page says ${s.realtime_factor}x, the run goes at ${measured.factor}x`);
      } else {
        assert.ok(measured.factor < 1.1, `1x runs at ${measured.factor}x`);
      }
      assert.deepEqual(errors, []);
      await page.close();
    });

    test('when WebGPU has an adapter but its device fails, the page starts on WebGL2', async (t) => {
      if (path !== 'webgpu') {
        t.skip('the WebGL2 path never tries WebGPU');
        return;
      }
      const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
      await page.addInitScript(() => {
        GPUAdapter.prototype.requestDevice = () => Promise.reject(new Error('simulated device failure'));
      });
      await page.goto(URL_BASE + '?system=drone');
      await page.waitForFunction(() => window.lagrangeLab?.state()?.t > 0, null, { timeout: 60_000 });
      const s = await state(page);
      assert.equal(s.backend, 'webgl2');
      assert.equal(s.system, 'drone', 'the reload keeps the setup');
      assert.equal(await page.evaluate(() => window.lagrangeLab.module), 'lagrange_lab');
      assert.match(await page.evaluate(() => window.lagrangeLab.startup.fallback), /simulated device failure/);
      assert.match(await page.locator('#banner').textContent(), /WebGPU did not start here/);
      assert.equal(await page.locator('#error').isVisible(), false, 'no error page');
      await page.close();
    });

    test('a monkey cannot break the page', async () => {
      const seed = Number(process.env.LAGRANGE_MONKEY_SEED ?? 7) + (path === 'webgpu' ? 1 : 0);
      const count = Number(process.env.LAGRANGE_MONKEY_ACTIONS ?? 150);
      // Smaller than the other tests' page: software WebGL2 draws it three times as fast.
      const size = { width: 900, height: 640 };
      const { page, errors } = await open(browser, '', { viewport: size });
      // mulberry32: a small seeded generator, so a failure replays from its seed.
      let a = seed >>> 0;
      const random = () => {
        a = (a + 0x6d2b79f5) >>> 0;
        let t = Math.imul(a ^ (a >>> 15), 1 | a);
        t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
        return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
      };
      const pick = (list) => list[Math.floor(random() * list.length)];
      const junk = ['0', '-5', 'NaN', 'inf', '-0', '1e308', '-1e308', '1e-320', 'pi', '', 'abc', '2,5', '3', '0.6', '1e3'];
      const keys = ['Space', 'Period', 'r', '1', '2', '3', '4'];
      const done = [];
      const report = () => `seed ${seed} (LAGRANGE_MONKEY_SEED), actions:\n  ${done.join('\n  ')}`;
      const started = Date.now();
      for (let i = 0; i < count; i++) {
        if (i > 0) done[done.length - 1] += ` (${((Date.now() - started) / 1e3).toFixed(1)} s)`;
        const s = await state(page);
        assert.ok(s, `the page stopped answering after ${report()}`);
        // Only what is on screen can be touched (panels may scroll).
        const widgets = Object.entries(s.widgets)
          .filter(([, [x, y, w, h]]) => w > 0 && h > 0 && x >= 0 && y >= 0 && x + w <= size.width && y + h <= size.height);
        const roll = random();
        if (roll < 0.1) {
          const view = s.widgets['3D view'];
          const key = pick(keys);
          if (view) await page.mouse.click(view[0] + view[2] / 2, view[1] + view[3] / 2);
          await page.keyboard.press(key);
          done.push(`key ${key}`);
        } else if (widgets.length > 0) {
          const [label, [x, y, w, h]] = pick(widgets);
          if (label.endsWith(' value')) {
            const text = random() < 0.5 ? pick(junk) : String((random() - 0.3) * 10 ** Math.floor(random() * 8 - 4));
            await page.mouse.click(x + w / 2, y + h / 2);
            await page.keyboard.press('Control+A');
            // One input event for the whole text: software WebGL2 takes a frame per key.
            await page.keyboard.insertText(text);
            await page.keyboard.press(random() < 0.9 ? 'Enter' : 'Escape');
            done.push(`type ${JSON.stringify(text)} into "${label}"`);
          } else if (`${label} value` in s.widgets) {
            const track = Math.min(w, 160);
            const to = random() < 0.3 ? (random() < 0.5 ? -20 : track + 20) : random() * track;
            await page.mouse.move(x + track / 2, y + h / 2);
            await page.mouse.down();
            await page.mouse.move(x + to, y + h / 2, { steps: 2 });
            await page.mouse.up();
            done.push(`slider "${label}" to ${to.toFixed(0)} px of ${track.toFixed(0)}`);
          } else {
            // Save PNG would only download; a click on the view is one more input.
            const target = label === 'Save PNG' ? s.widgets['3D view'] ?? [x, y, w, h] : [x, y, w, h];
            await page.mouse.click(target[0] + target[2] / 2, target[1] + target[3] / 2);
            done.push(`click "${label}"`);
          }
        }
        if (random() < 0.2) {
          const ms = Math.floor(random() * 600);
          await page.waitForTimeout(ms);
          done.push(`wait ${ms} ms`);
        }
        // Wait for a frame after the action (any input draws one, even paused), then check
        // what it left.
        const frame = s.frame;
        await page.waitForFunction((f) => window.lagrangeLab.state()?.frame !== f, frame, { timeout: 20_000, polling: 20 })
          .catch(() => assert.fail(`no new frame within 20 s after ${report()}`));
        const after = await state(page);
        const values = [after.t, ...Object.values(after.x)];
        assert.ok(values.every(Number.isFinite), `a non-finite state ${JSON.stringify(after.x)} after ${report()}`);
        // A halt is its reason.
        assert.ok(after.halted === null || (typeof after.halted === 'string' && after.halted.length > 0),
          `halted without a reason after ${report()}`);
        assert.deepEqual(errors, [], `console errors after ${report()}`);
      }
      console.log(`# ${path}: ${count} monkey actions, seed ${seed}, in ${((Date.now() - started) / 1e3).toFixed(0)} s`);
      if (process.env.LAGRANGE_MONKEY_LOG) console.log(report());
      await page.close();
    });
  });
}

describe('wasm and native agree', () => {
  test('the same scenario gives bit-identical states in the page and in the CLI', async (t) => {
    const bin = process.env.LAGRANGE_BIN;
    if (!bin) {
      t.skip('LAGRANGE_BIN is not set');
      return;
    }
    const browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: PATHS.webgl2 });
    const { page } = await open(browser, '?paused=1', { running: false });
    for (const system of SYSTEMS) {
      for (const control of system === 'pendulum' ? ['open-loop'] : ['open-loop', 'lqr']) {
        const scenario = `system = "${system}"\n[control]\nmode = "${control}"\n`;
        const file = join(mkdtempSync(join(tmpdir(), 'lagrange-')), 's.toml');
        writeFileSync(file, scenario);
        const native = JSON.parse(execFileSync(bin, ['simulate', '--scenario', file, '--t-end', '3', '--every', '3']));
        const wasm = await page.evaluate(([s, t]) => window.lagrangeLab.simulate(s, t), [scenario, 3]);
        assert.equal(wasm.error, undefined, wasm.error);
        assert.deepEqual(wasm.x, native.samples.at(-1).x, `${system} ${control}: wasm and native differ`);
      }
    }
    // A seeded noisy, quantized, delayed LQG loop, a continuous filter on a discrete design, and
    // forces from outside (seeded noise, a sine, two kicks that overlap):
    // the same noise, the same estimate, the same bits.
    const noisy = [
      'system = "robot"\n[initial]\ntheta2 = 0.15\n[control]\nmode = "lqr"\n[control.sampling]\nsample_rate = 200\n'
        + 'delay = 1\nmeasure = ["theta1", "theta2"]\nnoise = { theta2 = 0.002 }\ncounts = { theta1 = 2048 }\n'
        + 'seed = 12345\nobserver = "kalman"\nv = [1e-6, 4e-6, 1, 1]\n',
      'system = "drone"\n[control]\nmode = "lqr"\n[control.sampling]\nsample_rate = 100\ngain_design = "discrete"\n'
        + 'measure = ["omega", "x_m"]\nnoise = { omega = 0.5, x_m = 0.001 }\nseed = 9\nobserver = "kalman-continuous"\n',
      'system = "robot"\n[control]\nmode = "lqr"\n[control.disturbance]\ncoordinate = "theta2"\nwaveform = "noise"\n'
        + 'amplitude = 1.5\nfrequency = 20\nseed = 5\n',
      'system = "pendulum"\n[control.disturbance]\ncoordinate = "y"\nwaveform = "sine"\namplitude = 2\nfrequency = 0.7\n'
        + '[[control.kick]]\ncoordinate = "x"\nimpulse = 0.2\nat = 0.5\n[[control.kick]]\ncoordinate = "y"\nimpulse = -0.1\nat = 0.505\n',
    ];
    for (const scenario of noisy) {
      const file = join(mkdtempSync(join(tmpdir(), 'lagrange-')), 's.toml');
      writeFileSync(file, scenario);
      const native = JSON.parse(execFileSync(bin, ['simulate', '--scenario', file, '--t-end', '2', '--every', '2']));
      const wasm = await page.evaluate(([s, t]) => window.lagrangeLab.simulate(s, t), [scenario, 2]);
      assert.equal(wasm.error, undefined, wasm.error);
      const last = native.samples.at(-1);
      assert.deepEqual(wasm.x, last.x, `noisy run: wasm and native differ\n${scenario}`);
      if (scenario.includes('observer')) {
        assert.deepEqual(wasm.estimate, last.estimate, `noisy run: the estimates differ\n${scenario}`);
        assert.ok(Array.isArray(wasm.estimate) && wasm.estimate.length > 0, 'the observer ran');
      }
    }
    await browser.close();
  });
});
