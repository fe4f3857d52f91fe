// The report page in headless Chromium. What it guards:
//  - the 3D view draws (non-blank pixels) and moves with the frame slider (pixels change);
//  - the soles' outlines the page draws are the library's sole corners;
//  - the joint plots list every joint of the CSV the same run wrote, in order;
//  - the summary on the page equals the summary the command printed (link errors, mean,
//    limit contacts, step time), string for string;
//  - hovering a plot shows a value, clicking it moves the 3D view to that time;
//  - the front, side and top views place the camera where they say (ahead of the robot, on its
//    left, above) and draw different images; with `follow` the camera's centre moves with the
//    pair;
//  - the person is drawn at the robot's height (measured from the drawn points) and the page
//    states the scale;
//  - the timeline marks one span per run of consecutive frames of each kind in the data (counted
//    here), and a click on one jumps to its first frame;
//  - no console error or uncaught exception.
// Usage: node check_report.mjs REPORT.html RUN.csv RUN.stdout SCREENSHOT_DIR
import { chromium } from 'playwright-core';
import { readFileSync, mkdirSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import path from 'node:path';

const [reportPath, csvPath, stdoutPath, shots] = process.argv.slice(2);
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`); };

// What the command said: the CSV's joint columns and the printed summary.
const header = readFileSync(csvPath, 'utf8').split('\n')[0].split(',');
const baseColumns = header[1] === 'base_x' ? 8 : 1;
const joints = header.slice(baseColumns);
const printed = readFileSync(stdoutPath, 'utf8').split('\n');
const linkRows = [];
let inLinks = false, meanOverLinks = null, contacts = null, median = null, p99 = null, max = null;
for (const line of printed) {
  if (/^\s+robot link\s+human segment/.test(line)) { inLinks = true; continue; }
  const mean = line.match(/mean over links: (\S+) deg/);
  if (mean) { inLinks = false; meanOverLinks = mean[1]; continue; }
  if (inLinks) { const f = line.trim().split(/\s+/); if (f.length === 4) linkRows.push(f); }
  const c = line.match(/joint-limit contacts: (\d+) joint-frames/);
  if (c) contacts = c[1];
  const t = line.match(/step time: median (\S+) us, p99 (\S+) us, max (\S+) us/);
  if (t) { median = t[1]; p99 = t[2]; max = t[3]; }
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
const errors = [];
page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
page.on('pageerror', (e) => errors.push(String(e)));
await page.goto(pathToFileURL(path.resolve(reportPath)).href);
await page.waitForFunction(() => window.retargetReport && window.retargetReport.ready);
mkdirSync(shots, { recursive: true });

// 3D view: count pixels that differ from the background, and a fingerprint of the image.
const canvasState = () => page.evaluate(() => {
  const c = document.getElementById('view');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let drawn = 0, hash = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (Math.abs(d[i] - 251) + Math.abs(d[i + 1] - 252) + Math.abs(d[i + 2] - 253) > 30) drawn++;
    hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) >>> 0;
  }
  return { drawn, hash, frame: window.retargetReport.frame() };
});
const first = await canvasState();
check(first.drawn > 2000, `3D view draws (${first.drawn} non-background pixels)`);
await page.screenshot({ path: path.join(shots, 'report.png'), fullPage: false });
const frames = await page.evaluate(() => window.retargetReport.frames);
await page.evaluate((k) => {  // the slider, as a user moves it
  const s = document.getElementById('slider');
  s.value = String(k);
  s.dispatchEvent(new Event('input'));
}, Math.floor(frames / 2));
const moved = await canvasState();
check(moved.frame === Math.floor(frames / 2), `the slider sets the frame (${moved.frame})`);
check(moved.hash !== first.hash && moved.drawn > 2000, 'the 3D view changes with the slider');

// The page's forward kinematics (it draws the robot from the joint trajectory) against the
// library's, at the first frame: the body origins the command wrote into the page.
const fk = await page.evaluate(() => {
  const r = window.retargetReport, mine = r.robotPoints(0), theirs = r.libraryBodyOrigins;
  let worst = 0;
  theirs.forEach((q, i) => { worst = Math.max(worst, Math.hypot(q[0] - mine[i][0], q[1] - mine[i][1], q[2] - mine[i][2])); });
  return { worst, count: theirs.length };
});
check(fk.count > 1 && fk.worst < 2e-3, `the page's robot FK matches the library's (${fk.count} bodies, worst ${(1000 * fk.worst).toFixed(3)} mm)`);

// The soles the page outlines, against the library's corners at the first frame.
const soles = await page.evaluate(() => {
  const r = window.retargetReport, mine = r.soleCorners(0), theirs = r.librarySoleCorners;
  let worst = mine.length === theirs.length ? 0 : Infinity;
  theirs.forEach((q, i) => { if (mine[i]) worst = Math.max(worst, Math.hypot(q[0] - mine[i][0], q[1] - mine[i][1], q[2] - mine[i][2])); });
  return { worst, count: theirs.length };
});
check(soles.worst < 2e-3, `the page's sole outlines match the library's corners (${soles.count / 4} soles, worst ${(1000 * soles.worst).toFixed(3)} mm)`);

// Plots: one per joint, in the CSV's order.
const plotted = await page.$$eval('.joint-plot', (ds) => ds.map((d) => d.dataset.joint));
check(plotted.length === joints.length && plotted.every((j, i) => j === joints[i]),
      `a plot for every joint (${plotted.length} of ${joints.length})`);

// Summary: the page's strings against the command's.
const pageLinks = await page.$$eval('#links tbody tr', (rows) => rows.map((r) => [...r.cells].map((c) => c.textContent)));
check(JSON.stringify(pageLinks) === JSON.stringify(linkRows) && linkRows.length > 0,
      `per-link mean/max errors equal the command's (${linkRows.length} links)`);
const cell = (key) => page.$eval(`#summary td[data-key="${key}"]`, (td) => td.textContent);
check((await cell('mean error over links')) === `${meanOverLinks} deg`, `mean over links ${meanOverLinks} deg`);
check((await cell('joint-limit contacts')).startsWith(`${contacts} joint-frames`), `limit contacts ${contacts}`);
check((await cell('step time')).startsWith(`median ${median} us, p99 ${p99} us, max ${max} us`), `step time median ${median} us, p99 ${p99} us, max ${max} us`);

// Hover shows a value; a click moves the view to that time.
const plot = await page.$('.joint-plot canvas');
await plot.scrollIntoViewIfNeeded();
const box = await plot.boundingBox();
await page.mouse.move(box.x + box.width * 0.25, box.y + box.height / 2);
const tip = await page.$eval('#tip', (t) => (t.hidden ? '' : t.textContent));
check(/rad/.test(tip), `hovering a joint plot shows its value ("${tip}")`);
await page.mouse.click(box.x + box.width * 0.25, box.y + box.height / 2);
const clicked = await canvasState();
check(clicked.frame !== moved.frame && clicked.hash !== moved.hash, `a click moves the view (frame ${clicked.frame})`);

// Views: the camera where each button says, and three different images.
const views = {};
for (const name of ['front', 'side', 'top']) {
  await page.click(`#view-${name}`);
  views[name] = { ...(await canvasState()), ...(await page.evaluate(() => {
    const r = window.retargetReport, f = r.placement.forward;
    return { yaw: r.camera.yaw, pitch: r.camera.pitch, heading: Math.atan2(f[1], f[0]) };
  })) };
}
const angle = (a) => Math.atan2(Math.sin(a), Math.cos(a));
check(Math.abs(angle(views.front.yaw - views.front.heading)) < 1e-9 && views.front.pitch < 0.2,
      'the front view looks at the robot from ahead');
check(Math.abs(angle(views.side.yaw - views.side.heading - Math.PI / 2)) < 1e-9 && views.side.pitch < 0.2,
      'the side view looks from the robot\'s left');
check(views.top.pitch > 1.5, `the top view looks down (pitch ${views.top.pitch.toFixed(2)} rad)`);
check(new Set([views.front.hash, views.side.hash, views.top.hash]).size === 3 &&
      views.top.drawn > 2000, 'the three views draw three different images');
const follows = await page.evaluate(() => {
  const r = window.retargetReport, a = r.viewCenter(0), b = r.viewCenter(r.frames - 1);
  const robotMoved = Math.hypot(...[0, 1].map((i) => r.robotPoints(r.frames - 1)[0][i] - r.robotPoints(0)[0][i]));
  return { moved: Math.hypot(a[0] - b[0], a[1] - b[1]), robotMoved };
});
check(follows.robotMoved < 0.05 || follows.moved > 0.01,
      `with follow, the camera's centre moves with the pair (${follows.moved.toFixed(3)} m; the robot ${follows.robotMoved.toFixed(3)} m)`);
await page.click('#view-front');

// Scale: the drawn person's height against the robot's, over the frames, and the caption.
const heights = await page.evaluate(() => {
  const r = window.retargetReport;
  if (!r.placement.hasHuman) return null;
  let top = -Infinity, bottom = Infinity, rtop = -Infinity, rbottom = Infinity;
  for (let k = 0; k < r.frames; k += Math.max(1, Math.floor(r.frames / 100))) {
    for (const q of r.humanPoints(k)) { top = Math.max(top, q[2]); bottom = Math.min(bottom, q[2]); }
    for (const q of r.robotPoints(k)) { rtop = Math.max(rtop, q[2]); rbottom = Math.min(rbottom, q[2]); }
  }
  return { human: top - bottom, robot: rtop - rbottom, scale: r.placement.humanScale,
           caption: document.getElementById('scale').textContent };
});
if (heights) {
  check(Math.abs(heights.human / heights.robot - 1) < 0.1,
        `the person is drawn at the robot's height (${heights.human.toFixed(3)} m against ${heights.robot.toFixed(3)} m)`);
  check(heights.caption.includes(`${heights.scale.toFixed(2)}×`), `the page states the scale ("${heights.caption}")`);
}

// Timeline marks: one per run of consecutive frames in the page's data, counted here.
const expectedRuns = await page.evaluate(() => {
  const marks = JSON.parse(document.getElementById('data').textContent).marks || {};
  let runs = 0;
  for (const list of Object.values(marks))
    for (let i = 0; i < list.length; ++i) if (i === 0 || list[i] !== list[i - 1] + 1) ++runs;
  return runs;
});
const markCount = await page.$$eval('#marks .mark', (m) => m.length);
check(markCount === expectedRuns, `the timeline marks every run of marked frames (${markCount} of ${expectedRuns})`);
if (markCount > 0) {
  const target = await page.$eval('#marks .mark:last-child', (m) => Number(m.dataset.frame));
  await page.click('#marks .mark:last-child');
  const at = await page.evaluate(() => window.retargetReport.frame());
  check(at === target, `a click on a mark jumps to its frame (${at})`);
}

// Scrubbing: time to draw a frame (printed, for docs/performance.md).
const perFrame = await page.evaluate(() => {
  const r = window.retargetReport, n = Math.min(200, r.frames), t0 = performance.now();
  for (let k = 0; k < n; ++k) r.setFrame(Math.floor(k * r.frames / n));
  return (performance.now() - t0) / n;
});
console.log(`scrub: ${perFrame.toFixed(2)} ms per frame (${frames} frames)`);
await page.screenshot({ path: path.join(shots, 'report_full.png'), fullPage: true });

check(errors.length === 0, `no console errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
await browser.close();
if (failures.length) { console.error(`${failures.length} check(s) failed`); process.exit(1); }
