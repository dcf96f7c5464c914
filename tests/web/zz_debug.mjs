import { chromium } from 'playwright-core';
const url = 'http://127.0.0.1:8099/';
const scenario = 'system = "robot"\n[initial]\ntheta2 = 0\n[control]\nmode = "lqr"\n';
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', headless: true, args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader'] });
const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
page.on('pageerror', (e) => console.log('ERR', String(e)));
await page.goto(url + '?scenario=' + encodeURIComponent(scenario));
await page.waitForFunction(() => window.lagrangeLab?.state()?.t > 0.5, null, { timeout: 90_000 });
const st = async () => page.evaluate(() => { const s = window.lagrangeLab.state(); return { t: s.t, x: s.x, drag: s.drag, halted: s.halted, running: s.running, handles: s.handles, rt: s.realtime_factor, fi: s.frame_interval_ms }; });
let s = await st(); console.log(JSON.stringify(s));
const [hx, hy] = s.handles.body;
await page.mouse.move(hx, hy);
await page.mouse.down();
await page.mouse.move(hx + 90, hy, { steps: 6 });
for (let i = 0; i < 8; i++) { await page.waitForTimeout(1000); console.log(JSON.stringify(await st())); }
await page.mouse.up();
for (let i = 0; i < 4; i++) { await page.waitForTimeout(1000); console.log(JSON.stringify(await st())); }
await page.screenshot({ path: '/tmp/drag.png' });
await browser.close();
