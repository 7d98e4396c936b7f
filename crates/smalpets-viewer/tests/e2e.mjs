// Drives the viewer in headless Chromium (playwright-core) for tests/browser.rs:
//   node e2e.mjs PLAYWRIGHT_DIR SERVER_URL HTML_FILE OUT_DIR
// Writes screenshots and what the page reports into OUT_DIR; the Rust test judges them.
import { createRequire } from 'node:module';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';

const [dir, base, htmlFile, out] = process.argv.slice(2);
const { chromium } = createRequire(join(dir, 'x.js'))('playwright-core');
const browser = await chromium.launch({
  executablePath: process.env.SMALPETS_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
const errors = [];
page.on('pageerror', (e) => errors.push(String(e)));
const view = 'motion=walk&t=0.5&paused=1&az=30&el=12';

async function ready() {
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 60000 });
}

// 1. The avatar mid-walk, and its skinned means.
await page.goto(`${base}/?${view}&probe=1`);
await ready();
await page.waitForFunction(() => document.getElementById('probe').textContent.length > 0);
await page.screenshot({ path: join(out, 'mid_walk.png') });
writeFileSync(join(out, 'probe.json'), await page.textContent('#probe'));

// 2. A slider lifts the left front leg.
await page.evaluate(() => {
  document.body.dataset.ready = '0';
  const r = document.querySelector('input[data-word="left_front_leg"][data-axis="1"]');
  r.value = '-70';
  r.dispatchEvent(new Event('input'));
});
await ready();
await page.screenshot({ path: join(out, 'slider.png') });

// 3. A motion plays: two moments of a playing walk. The walk loops and its frames are whole
// steps of 1/fps, so a second moment taken by the clock can land on the first one's frame a
// whole period later (about one try in the loop's frame count): take it again, a few frames on.
await page.goto(`${base}/?motion=walk&az=30&el=12`);
await page.waitForFunction(() => /Gaussians/.test(document.getElementById('status').textContent));
await page.waitForTimeout(300);
const first = await page.screenshot({ path: join(out, 'play_a.png') });
for (let i = 0; i < 5; i++) {
  const drawn = await page.evaluate(() => Number(document.body.dataset.drawn));
  await page.waitForFunction((n) => Number(document.body.dataset.drawn) >= n + 4, drawn, { timeout: 60000 });
  await page.waitForTimeout(300 + 70 * i);
  const second = await page.screenshot({ path: join(out, 'play_b.png') });
  if (!second.equals(first)) break;
}

// 4. Frame timing at 1280x720 while the walk plays.
await page.goto(`${base}/?motion=walk&az=30&el=12&bench=40`);
await page.waitForFunction(() => document.getElementById('bench').textContent.length > 0, null, { timeout: 120000 });
writeFileSync(join(out, 'bench.json'), await page.textContent('#bench'));

// 5. The one-file export draws the same frame as the server's page.
await page.goto(`file://${htmlFile}?${view}`);
await ready();
await page.screenshot({ path: join(out, 'export.png') });

writeFileSync(join(out, 'errors.json'), JSON.stringify(errors));
await browser.close();
