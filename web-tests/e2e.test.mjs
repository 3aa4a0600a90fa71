// End-to-end tests of `touchline serve` in headless Debian Chromium
// (playwright-core; no browser download). Run: `npm test` in web-tests/
// after `cargo build -p touchline`. Environment:
//   TOUCHLINE_BIN     the binary (default ../target/debug/touchline)
//   TOUCHLINE_FRAMES  the labelled real frames (default ../../shared/data/frames)
//   ARTIFACTS         where screenshots go (default ../artifacts)
//   CHROMIUM          the browser (default /usr/bin/chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const ROOT = path.resolve(HERE, '..');
const BIN = process.env.TOUCHLINE_BIN || path.join(ROOT, 'target/debug/touchline');
const FRAMES = process.env.TOUCHLINE_FRAMES || path.resolve(ROOT, '../shared/data/frames');
const ARTIFACTS = process.env.ARTIFACTS || path.join(ROOT, 'artifacts');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const PITCH1 = path.join(FRAMES, 'pitch1.png');

fs.mkdirSync(ARTIFACTS, { recursive: true });
const TMP = fs.mkdtempSync(path.join(os.tmpdir(), 'touchline-e2e-'));
const servers = [];
let context;

// Start `touchline serve --port 0 ARGS...`; resolves with its base URL.
function startServer(args) {
  return new Promise((resolve, reject) => {
    const proc = spawn(BIN, ['serve', '--port', '0', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
    servers.push(proc);
    let out = '', err = '';
    const timer = setTimeout(() => reject(new Error(`serve did not start: ${out}${err}`)), 20000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/serving on (http:\/\/[^/\s]+)\//);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`serve exited ${code}: ${out}${err}`)); });
  });
}

before(async () => {
  assert.ok(fs.existsSync(BIN), `no binary at ${BIN}: cargo build -p touchline first`);
  assert.ok(fs.existsSync(PITCH1), `no frame at ${PITCH1} (set TOUCHLINE_FRAMES)`);
  context = await chromium.launchPersistentContext(path.join(TMP, 'profile'), {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1500, height: 1000 },
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run'],
  });
});

after(async () => {
  if (context) await context.close();
  for (const p of servers) p.kill('SIGINT');
});

async function newPage() {
  const page = await context.newPage();
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  return { page, problems };
}

// A replay of 150 ticks (25 per second): two yellow robots of ours with
// decisions, two blue ones, the ball with a predicted path, a goal at frame 20.
function writeReplay() {
  const lines = [];
  for (let f = 0; f < 150; f++) {
    const robots = [
      { id: '1', team: 'yellow', role: 'pink', pitch_mm: [600 + 4 * f, 1100], heading_deg: 0, goal: 'Score', action: 'Kick', program: 'kick 900' , px: [200, 150], heading_px_deg: 0 },
      { id: '2', team: 'yellow', role: 'green', pitch_mm: [300, 800], heading_deg: 90, goal: 'Defend', action: 'GuardGoalLine', program: 'move 0 120' },
      { id: '3', team: 'blue', role: 'pink', pitch_mm: [2500, 1500], heading_deg: 180, ours: false },
      { id: '4', team: 'blue', role: 'green', pitch_mm: [2700, 1000], heading_deg: 270, ours: false, lost: f % 10 === 0 },
    ];
    lines.push(JSON.stringify({
      frame: f, time_ms: f * 40, width: 640, height: 480, image: PITCH1,
      score: { yellow: f >= 20 ? 1 : 0, blue: 0 },
      clock: { elapsed_s: f * 0.04, duration_s: 180, half: 1 },
      detections: { robots: [{ team: 'yellow', role: 'pink', px: [498.2, 411.6], heading_deg: 30, pitch_mm: [2270, 360], confidence: 0.9 }], ball: { px: [450, 355], pitch_mm: [2050, 615] } },
      robots,
      ball: { pitch_mm: [2050, 615], velocity_mm_s: [-200, 100], predicted_mm: [[1950, 665], [1850, 715], [1750, 765]] },
      stats: { fps: 25, stages_us: { vision: 410, predictor: 35, planner: 80, radio: 12 } },
      events: f === 20 ? ['goal: yellow'] : [],
    }));
  }
  const file = path.join(TMP, 'replay.jsonl');
  fs.writeFileSync(file, lines.join('\n') + '\n');
  return file;
}

test('live view: frames arrive, overlays show the right robots; pause, step, seek', async () => {
  const url = await startServer(['--replay', writeReplay(), '--calibration', path.join(TMP, 'unused.toml')]);
  const { page, problems } = await newPage();
  await page.goto(url + '/');
  await page.waitForFunction(() => window.touchline.images >= 2 && window.touchline.ticks >= 25, null, { timeout: 15000 });

  // The robots table lists exactly the replay's robots.
  const rows = await page.$$eval('#robots tbody tr', (trs) => trs.map((tr) => [tr.dataset.id, tr.dataset.team, tr.dataset.role, tr.children[3].textContent, tr.children[4].textContent]));
  assert.deepEqual(rows, [
    ['1', 'yellow', 'pink', 'Score', 'Kick'], ['2', 'yellow', 'green', 'Defend', 'GuardGoalLine'],
    ['3', 'blue', 'pink', '–', '–'], ['4', 'blue', 'green', '–', '–'],
  ]);
  // Every robot, the ball and the raw detection were drawn on the frame, where they are.
  const drawn = await page.evaluate(() => window.touchline.drawn);
  const robots = drawn.filter((d) => d.kind === 'robot');
  assert.deepEqual(robots.map((r) => r.id), ['1', '2', '3', '4']);
  assert.deepEqual([robots[0].x, robots[0].y], [200, 150]);
  for (const r of robots) assert.ok(r.x > 0 && r.x < 640 && r.y > 0 && r.y < 480, JSON.stringify(r));
  // Positions filled in from pitch mm: blue (x = 2500 mm) right of yellow 2 (x = 300 mm); y up.
  assert.ok(robots[2].x > robots[1].x + 300, JSON.stringify(robots));
  assert.ok(robots[2].y < robots[3].y, 'pitch y = 1500 should be above y = 1000');
  assert.ok(drawn.some((d) => d.kind === 'ball') && drawn.some((d) => d.kind === 'detection' && d.team === 'yellow'));
  // The overlay is really on the canvas: robot 1's yellow ring (radius 16) left of its centre.
  const ring = await page.evaluate(() => Array.from(document.getElementById('frame').getContext('2d').getImageData(184, 150, 1, 1).data));
  assert.ok(ring[0] > 200 && ring[1] > 170 && ring[2] < 120, `ring pixel ${ring}`);
  // Score and stats.
  await page.waitForFunction(() => window.touchline.lastTick.frame > 20, null, { timeout: 10000 });
  assert.equal(await page.textContent('#score-yellow'), '1');
  assert.match(await page.textContent('#stats'), /vision.*410 µs/);
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-live.png') });

  // Pause: frames stop. Step: exactly one more.
  await page.click('#play');
  await page.waitForFunction(() => window.touchline.status.paused);
  await page.waitForTimeout(300);
  const paused = await page.evaluate(() => window.touchline.lastTick.frame);
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.touchline.lastTick.frame), paused);
  await page.click('#step');
  await page.waitForFunction((f) => window.touchline.lastTick.frame === f + 1, paused, { timeout: 5000 });
  // Seek back to frame 5.
  await page.$eval('#seek', (el) => { el.value = '5'; el.dispatchEvent(new Event('change')); });
  await page.waitForFunction(() => window.touchline.lastTick.frame === 5, null, { timeout: 5000 });
  assert.equal(await page.textContent('#score-yellow'), '0');
  assert.deepEqual(problems, []);
  await page.close();
});

test('still image: vision detections are drawn and match the labelled robots', async () => {
  const url = await startServer(['--image', PITCH1, '--calibration', path.join(TMP, 'still.toml')]);
  const { page, problems } = await newPage();
  await page.goto(url + '/');
  await page.waitForFunction(() => window.touchline.images >= 1 && window.touchline.ticks >= 2, null, { timeout: 15000 });
  const tick = await page.evaluate(() => window.touchline.lastTick);
  const drawn = await page.evaluate(() => window.touchline.drawn.filter((d) => d.kind === 'detection'));
  assert.equal(drawn.length, tick.detections.robots.length);
  assert.ok(drawn.length >= 1, 'vision found no robot in pitch1.png');
  const labels = JSON.parse(fs.readFileSync(path.join(FRAMES, 'labels.json'), 'utf8')).find((l) => l.image === 'pitch1.png');
  for (const d of drawn) {
    const match = labels.robots.find((l) => l.team === d.team && l.role === d.role && Math.hypot(l.centre[0] - d.x, l.centre[1] - d.y) < 3);
    assert.ok(match, `drawn robot ${JSON.stringify(d)} is not a labelled robot`);
  }
  assert.ok(tick.detections.ball && Math.hypot(tick.detections.ball.px[0] - labels.ball[0], tick.detections.ball.px[1] - labels.ball[1]) < 3);
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-still.png') });
  assert.deepEqual(problems, []);
  await page.close();
});

test('sim-rendered frame: the live view draws exactly the robots of the ground truth', async () => {
  const dir = path.join(TMP, 'sim');
  await new Promise((resolve, reject) => {
    const p = spawn(BIN, ['sim', 'render', '--seed', '3', '--frames', '8', '--out', dir], { stdio: 'ignore' });
    p.on('exit', (code) => (code === 0 ? resolve() : reject(new Error(`sim render exited ${code}`))));
  });
  const truth = JSON.parse(fs.readFileSync(path.join(dir, 'truth.json'), 'utf8'));
  const frame = truth.reduce((a, b) => (b.robots.length > a.robots.length ? b : a));
  assert.ok(frame.robots.length >= 3, 'seed 3 should give a frame with several robots');
  const url = await startServer(['--image', path.join(dir, frame.image), '--calibration', path.join(dir, 'calibration.toml')]);
  const { page, problems } = await newPage();
  await page.goto(url + '/');
  await page.waitForFunction(() => window.touchline.images >= 1 && window.touchline.ticks >= 2, null, { timeout: 15000 });
  const drawn = await page.evaluate(() => window.touchline.drawn.filter((d) => d.kind === 'detection'));
  const key = (r) => `${r.team}/${r.role}`;
  assert.deepEqual(drawn.map(key).sort(), frame.robots.map(key).sort());
  for (const t of frame.robots) {
    const d = drawn.find((d) => key(d) === key(t));
    assert.ok(Math.hypot(d.x - t.px[0], d.y - t.px[1]) < 2, `${key(t)} drawn at ${d.x},${d.y}, truth ${t.px}`);
  }
  const rows = await page.$$eval('#robots tbody tr', (trs) => trs.map((tr) => `${tr.dataset.team}/${tr.dataset.role}`));
  assert.deepEqual(rows.sort(), frame.robots.map(key).sort());
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-sim-frame.png') });
  assert.deepEqual(problems, []);
  await page.close();
});

test('live simulated match: frames arrive with all four robots and their decisions; pause and step; calibrate on the live frame', async () => {
  const url = await startServer(['--match', '--seed', '1', '--calibration', path.join(TMP, 'match.toml')]);
  const { page, problems } = await newPage();
  await page.goto(url + '/');
  await page.waitForFunction(() => window.touchline.images >= 3 && window.touchline.ticks >= 10, null, { timeout: 30000 });
  // One snapshot: the tick and what was drawn for it.
  const [tick, drawnAll] = await page.evaluate(() => [window.touchline.lastTick, window.touchline.drawn]);
  assert.equal(tick.width, 640);
  const key = (r) => `${r.team}/${r.role}`;
  assert.deepEqual(tick.robots.map(key).sort(), ['blue/green', 'blue/pink', 'yellow/green', 'yellow/pink']);
  for (const r of tick.robots) assert.ok(r.goal && r.action, `robot ${key(r)} has no goal/action`);
  const rows = await page.$$eval('#robots tbody tr', (trs) => trs.map((tr) => `${tr.dataset.team}/${tr.dataset.role}:${tr.children[3].textContent}`));
  assert.equal(rows.length, 4);
  const drawn = drawnAll.filter((d) => d.kind === 'robot');
  assert.deepEqual(drawn.map(key).sort(), tick.robots.map(key).sort());
  // The world's robots are drawn with the camera vision used: the world's
  // estimate may lead vision (latency compensation), but its pixel offset
  // from the detection must match its offset in mm (about 5 mm a pixel).
  for (const d of tick.detections.robots) {
    const w = drawn.find((r) => key(r) === key(d));
    const world = tick.robots.find((r) => key(r) === key(d));
    const mm = Math.hypot(world.pitch_mm[0] - d.pitch_mm[0], world.pitch_mm[1] - d.pitch_mm[1]);
    const px = Math.hypot(w.x - d.px[0], w.y - d.px[1]);
    assert.ok(px < mm / 3.5 + 4, `${key(d)}: drawn ${px.toFixed(1)} px from where vision saw it, but only ${mm.toFixed(0)} mm away`);
  }
  assert.match(await page.textContent('#stats'), /vision/);
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-match.png') });
  await page.click('#play');
  await page.waitForFunction(() => window.touchline.status.paused);
  await page.waitForTimeout(200);
  const paused = await page.evaluate(() => window.touchline.lastTick.frame);
  await page.click('#step');
  await page.waitForFunction((f) => window.touchline.lastTick.frame === f + 1, paused, { timeout: 10000 });

  // The calibration page takes the live (rendered) frame.
  const cal = await context.newPage();
  await cal.goto(url + '/calibrate');
  await cal.click('#live-frame');
  await cal.waitForFunction(() => window.touchline.frame && /live frame/.test(document.getElementById('frame-origin').textContent), null, { timeout: 10000 });
  // Same frame, same calibration (the sim camera's): the same robots as the match's vision saw.
  const seen = await page.evaluate(() => window.touchline.lastTick.detections.robots.length);
  await cal.waitForFunction((n) => new RegExp(`detections: ${n} robot`).test(document.getElementById('detections-message').textContent), seen, { timeout: 10000 });
  await cal.screenshot({ path: path.join(ARTIFACTS, 'web-match-calibrate.png') });
  await cal.close();
  assert.deepEqual(problems, []);
  await page.close();
});

test('replay of a real match file from `touchline match --replay`: plays, shows the four robots, seeks', async () => {
  const file = path.join(TMP, 'match-replay.jsonl');
  await new Promise((resolve, reject) => {
    const p = spawn(BIN, ['match', '--duration', '3', '--seed', '2', '--replay', file], { stdio: 'ignore' });
    p.on('exit', (code) => (code === 0 ? resolve() : reject(new Error(`match exited ${code}`))));
  });
  const lines = fs.readFileSync(file, 'utf8').trim().split('\n').map((l) => JSON.parse(l));
  assert.ok(lines.length >= 60, `only ${lines.length} ticks`);
  const url = await startServer(['--replay', file, '--calibration', path.join(TMP, 'replay.toml')]);
  const { page, problems } = await newPage();
  await page.goto(url + '/');
  await page.waitForFunction(() => window.touchline.ticks >= 5, null, { timeout: 15000 });
  assert.equal(await page.evaluate(() => window.touchline.status.frames), lines.length);
  const rows = await page.$$eval('#robots tbody tr', (trs) => trs.map((tr) => `${tr.dataset.team}/${tr.dataset.role}`));
  assert.deepEqual(rows.sort(), ['blue/green', 'blue/pink', 'yellow/green', 'yellow/pink']);
  await page.$eval('#seek', (el) => { el.value = '40'; el.dispatchEvent(new Event('change')); });
  await page.waitForFunction(() => window.touchline.lastTick.frame === 40, null, { timeout: 5000 });
  const tick = await page.evaluate(() => window.touchline.lastTick);
  assert.deepEqual(tick.score, lines[40].score);
  const drawn = await page.evaluate(() => window.touchline.drawn.filter((d) => d.kind === 'detection'));
  const want = lines[40].detections.robots.map((r) => r.px);
  assert.equal(drawn.length, want.length);
  drawn.forEach((d, i) => assert.ok(Math.hypot(d.x - want[i][0], d.y - want[i][1]) < 1e-6, `${[d.x, d.y]} vs ${want[i]}`));
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-replay.png') });
  assert.deepEqual(problems, []);
  await page.close();
});

// `min = [..]` of `[colours.NAME]` in the saved TOML (arrays may span lines).
function tomlColour(text, name, key) {
  const start = text.indexOf(`[colours.${name}]`);
  assert.ok(start >= 0, `no [colours.${name}] in\n${text}`);
  const rest = text.slice(start + 1);
  const end = rest.search(/\n\[/);
  const section = end < 0 ? rest : rest.slice(0, end);
  const m = section.match(new RegExp(`\\b${key}\\s*=\\s*\\[([^\\]]*)\\]`));
  assert.ok(m, `no ${key} in ${section}`);
  return m[1].split(',').map((s) => s.trim()).filter(Boolean).map(Number);
}

test('calibration page: a click calibrates a colour, a slider moves a threshold and the mask, saving writes the file', async () => {
  const calFile = path.join(TMP, 'cal.toml');
  const original = 'note = "keep me"\n\n[plate]\nheading_offset_deg = 38\n';
  fs.writeFileSync(calFile, original);
  const url = await startServer(['--image', PITCH1, '--calibration', calFile]);
  const { page, problems } = await newPage();
  await page.goto(url + '/calibrate');
  await page.waitForFunction(() => window.touchline.frame && window.touchline.maskCount !== null, null, { timeout: 15000 });
  const box = await page.locator('#cal-frame').boundingBox();
  const at = (x, y) => [box.x + (x + 0.5) * box.width / 640, box.y + (y + 0.5) * box.height / 480];
  const range = (c) => page.evaluate((c) => window.touchline.view.colours.find(([n]) => n === c)[1], c);

  // A click on the ball calibrates red (and the page moves on to yellow).
  const redBefore = await range('red');
  await page.mouse.click(...at(450, 355));
  await page.waitForFunction(() => /red from/.test(document.getElementById('message').textContent), null, { timeout: 5000 });
  const redAfter = await range('red');
  assert.notDeepEqual(redAfter, redBefore);
  assert.equal(redAfter.max[1], 255);
  assert.ok(await page.$('#colours label.done[data-colour=red]'));
  await page.waitForFunction(() => window.touchline.colour === 'yellow', null, { timeout: 5000 });
  assert.equal(fs.readFileSync(calFile, 'utf8'), original, 'clicking must not write the file');
  await page.waitForFunction(() => document.getElementById('mask-colour').textContent === 'yellow' && window.touchline.maskCount > 0);
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-calibrate-click.png') });

  // A yellow click on the red ball is refused with a reason; yellow unchanged.
  const yellowBefore = await range('yellow');
  await page.mouse.click(...at(450, 355));
  await page.waitForFunction(() => document.getElementById('message').classList.contains('error'), null, { timeout: 5000 });
  assert.match(await page.textContent('#message'), /not on yellow/);
  assert.deepEqual(await range('yellow'), yellowBefore);

  // The S-min slider of yellow: threshold moves, mask shrinks.
  const before = await page.evaluate(() => [window.touchline.maskCount, window.touchline.maskRequests]);
  assert.ok(before[0] > 0, 'yellow mask empty to start with');
  await page.locator('#slider-min-1').fill('250');
  await page.waitForFunction((n) => window.touchline.maskRequests > n, before[1], { timeout: 5000 });
  await page.waitForFunction(() => window.touchline.view.colours.find(([n]) => n === 'yellow')[1].min[1] === 250);
  const after = await page.evaluate(() => window.touchline.maskCount);
  assert.ok(after < before[0], `mask ${before[0]} -> ${after} px`);
  assert.equal(Number(await page.textContent('#mask-count')), after);

  // Drag the top-left pitch corner.
  await page.mouse.move(...at(0, 0));
  await page.mouse.down();
  await page.mouse.move(...at(20, 15), { steps: 4 });
  await page.mouse.move(...at(30, 20), { steps: 4 });
  await page.mouse.up();
  await page.waitForFunction(() => Math.abs(window.touchline.view.corners_px[0][0] - 30) < 1.5 && Math.abs(window.touchline.view.corners_px[0][1] - 20) < 1.5, null, { timeout: 5000 });

  // Heading offset.
  await page.locator('#heading').fill('45');
  await page.waitForFunction(() => window.touchline.view.calibration.plate.heading_offset_deg === 45, null, { timeout: 5000 });
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-calibrate.png') });

  // Save: the file holds what the page shows, keeps its other keys, and the old one is the backup.
  await page.click('#save');
  await page.waitForFunction(() => /saved/.test(document.getElementById('message').textContent), null, { timeout: 5000 });
  const saved = fs.readFileSync(calFile, 'utf8');
  assert.match(saved, /note = "keep me"/);
  assert.match(saved, /heading_offset_deg = 45/);
  assert.deepEqual(tomlColour(saved, 'red', 'min'), redAfter.min);
  assert.deepEqual(tomlColour(saved, 'yellow', 'min')[1], 250);
  assert.equal(fs.readFileSync(calFile + '.bak', 'utf8'), original);
  assert.match(await page.textContent('#file'), /saved/);
  await page.screenshot({ path: path.join(ARTIFACTS, 'web-calibrate-saved.png') });

  // Bad input from a page gets a clear error, not a crash.
  const bad = await page.evaluate(async () => {
    const r = await fetch('/api/calibration/click', { method: 'POST', body: '{"colour":"red","x":9999,"y":1}' });
    return [r.status, (await r.json()).error];
  });
  assert.equal(bad[0], 400);
  assert.match(bad[1], /off the 640x480 image/);
  // The two refused clicks show as failed requests in the console; nothing else may.
  assert.equal(problems.filter((p) => /status of 400/.test(p)).length, 2, problems.join('\n'));
  assert.deepEqual(problems.filter((p) => !/status of 400/.test(p)), []);
  await page.close();
});
