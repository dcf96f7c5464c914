import { test } from 'node:test';
import { chromium } from 'playwright-core';
const URL_BASE = process.env.LAGRANGE_URL;
const SC = 'system = "robot"\n[control]\nmode = "lqr"\nu_max = 5\n[control.sampling]\nsample_rate = 20\n';
const st = (p) => p.evaluate(() => window.lagrangeLab.state());
async function click(page, label) {
  await page.waitForFunction((l) => window.lagrangeLab.state().widgets[l], label, { timeout: 20_000 });
  let r = (await st(page)).widgets[label];
  for (let i = 0; i < 20; i++) { await page.waitForTimeout(250); const n = (await st(page)).widgets[label]; if (JSON.stringify(n) === JSON.stringify(r)) break; r = n; }
  await page.mouse.click(r[0] + Math.min(r[2], 40) / 2, r[1] + r[3] / 2);
}
test('probe', async () => {
  const b = await chromium.launch({ executablePath: '/usr/bin/chromium', args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader'] });
  const page = await b.newPage({ viewport: { width: 1280, height: 800 } });
  await page.goto(URL_BASE + `?scenario=${encodeURIComponent(SC)}`);
  await page.waitForFunction(() => window.lagrangeLab?.state()?.t > 0, null, { timeout: 60_000 });
  await click(page, 'Analysis');
  for (const s of ['Pole map', 'Linear ghost', 'Step response']) await click(page, s);
  await click(page, 'Phase portrait');
  for (let i = 0; i < 5 && !(await st(page)).analysis.map.on; i++) { await click(page, 'map on'); await page.waitForTimeout(1000); }
  const t0 = Date.now();
  await page.waitForFunction(() => window.lagrangeLab.state().analysis.map.done, null, { timeout: 180_000, polling: 100 });
  const m = (await st(page)).analysis.map;
  console.log(`# sampled map done in ${Date.now() - t0} ms; recovered ${m.recovered_fraction}`);
  await page.screenshot({ path: '/tmp/probe_sampled.png' });
  await b.close();
});
