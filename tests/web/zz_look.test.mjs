import { test } from 'node:test';
import { writeFileSync } from 'node:fs';
import { chromium } from 'playwright-core';
const URL_BASE = process.env.LAGRANGE_URL;
test('look', async () => {
  const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader'] });
  const scenario = 'system = "robot"\n[control]\nmode = "lqr"\n[control.sampling]\nsample_rate = 100\nmeasure = ["theta1", "theta2"]\nnoise = { theta2 = 0.002 }\nobserver = "kalman-continuous"\nv = [1e-6, 4e-6, 1e-6, 1e-6]\n[[control.kick]]\ncoordinate = "theta2"\nimpulse = 0.5\nat = 1\n[[control.kick]]\ncoordinate = "theta1"\nimpulse = -0.2\nat = 2.5\n';
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(URL_BASE + `?scenario=${encodeURIComponent(scenario)}`);
  await page.waitForFunction(() => window.lagrangeLab?.state()?.t > 3, null, { timeout: 90_000 });
  const click = async (label) => {
    await page.waitForFunction((l) => window.lagrangeLab.state().widgets[l], label, { timeout: 20_000 });
    let r = (await page.evaluate(() => window.lagrangeLab.state())).widgets[label];
    for (let i = 0; i < 10; i++) { await page.waitForTimeout(250); const now = (await page.evaluate(() => window.lagrangeLab.state())).widgets[label]; if (JSON.stringify(now) === JSON.stringify(r)) break; r = now; }
    await page.mouse.click(r[0] + r[2] / 2, r[1] + r[3] / 2);
  };
  const s = await page.evaluate(() => window.lagrangeLab.state());
  console.log(Object.keys(s.widgets).filter((k) => /Sampling|Disturbance|Control|Parameters|Initial/.test(k)));
  for (const l of ['Parameters', 'Initial state']) { try { await click(l); } catch (e) { console.log('no', l); } }
  try { await click('Sampling, sensors, observer'); } catch (e) { console.log('no sampling'); }
  await page.waitForTimeout(1500);
  writeFileSync('/tmp/shots/sampling.png', await page.screenshot());
  try { await click('Sampling, sensors, observer'); await click('Disturbance'); } catch (e) { console.log('no dist', e.message); }
  await page.waitForTimeout(1500);
  writeFileSync('/tmp/shots/disturbance.png', await page.screenshot());
  console.log('errors', errors, 't', (await page.evaluate(() => window.lagrangeLab.state())).t);
  await browser.close();
});
