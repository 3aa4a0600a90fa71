// Calibration page: click-calibrate colours, threshold sliders with the
// mask shown live, pitch corners by dragging, heading offset, save.
'use strict';

const $ = (id) => document.getElementById(id);
const canvas = $('cal-frame'), ctx = canvas.getContext('2d');
const ORDER = ['red', 'yellow', 'blue', 'green', 'pink']; // the 2016 click order
const PROMPT = { red: 'the ball', yellow: 'a yellow centre dot', blue: 'a blue centre dot', green: 'a green corner dot', pink: 'a pink corner dot' };
const CORNER_NAMES = ['top-left', 'top-right', 'bottom-right', 'bottom-left'];

const state = window.touchline = {
  view: null, colour: 'red', frame: null, corners: null, drag: null, detections: null,
  clicks: [], maskCount: null, maskRequests: 0, saved: null, maskOverlay: null,
};

function message(text, kind) { TL.showMessage($('message'), text, kind); }

async function load() {
  try { apply(await TL.api('GET', '/api/calibration')); } catch (e) { message(e.message, 'error'); }
  if (state.view && !state.view.frame) {
    // No --image: calibrate on the running source's frame, if it has one.
    try { apply(await TL.api('POST', '/api/calibration/use-live-frame')); } catch (_) { /* none yet */ }
  }
  await loadFrame();
}

async function loadFrame() {
  if (!state.view || !state.view.frame) { state.frame = null; draw(); return; }
  const img = new Image();
  img.onload = () => { state.frame = img; canvas.width = img.width; canvas.height = img.height; draw(); };
  img.src = `/api/calibration/frame.png?t=${Date.now()}`;
  await refreshMask();
  await refreshDetections();
}

function rangeOf(colour) {
  const entry = state.view.colours.find(([c]) => c === colour);
  return entry ? entry[1] : null;
}

function apply(view) {
  state.view = view;
  state.corners = view.corners_px.map((p) => p.slice());
  $('file').textContent = `${view.path}${!view.file_exists ? ' · not written yet' : view.dirty ? ' · unsaved changes' : ' · saved'}`;
  $('frame-origin').textContent = view.frame ? `${view.frame.origin} (${view.frame.width}×${view.frame.height})` : 'no frame: start serve with --image FILE, or use the live frame';
  const heading = view.calibration.plate.heading_offset_deg;
  $('heading').value = heading; $('heading-out').textContent = `${heading}°`;
  buildColours();
  buildSliders();
  buildCorners();
  draw();
}

function buildColours() {
  const box = $('colours');
  box.replaceChildren();
  for (const c of ORDER) {
    const label = document.createElement('label');
    label.dataset.colour = c;
    if (state.view.clicked.includes(c)) label.classList.add('done');
    const input = document.createElement('input');
    input.type = 'radio'; input.name = 'colour'; input.value = c; input.checked = c === state.colour;
    input.onchange = () => selectColour(c);
    const sw = document.createElement('span');
    sw.className = 'swatch'; sw.style.background = TL.colourSwatch[c];
    label.append(input, sw, document.createTextNode(c));
    box.appendChild(label);
  }
  $('prompt').textContent = `Click ${PROMPT[state.colour]} (${state.colour}).`;
}

function selectColour(c) {
  state.colour = c;
  buildColours(); buildSliders(); refreshMask();
}

const SLIDERS = [
  ['H min', 0, 0, 180], ['H max', 0, 0, 360], ['S min', 1, 0, 255], ['S max', 1, 0, 255], ['V min', 2, 0, 255], ['V max', 2, 0, 255],
];

function buildSliders() {
  const box = $('sliders');
  box.replaceChildren();
  const r = rangeOf(state.colour);
  if (!r) return;
  SLIDERS.forEach(([name, idx, lo, hi]) => {
    const side = name.endsWith('min') ? 'min' : 'max';
    const row = document.createElement('div'); row.className = 'slider';
    const label = document.createElement('label'); label.textContent = name;
    const input = document.createElement('input');
    input.type = 'range'; input.min = lo; input.max = hi; input.step = 1; input.value = r[side][idx];
    input.id = `slider-${side}-${idx}`; input.dataset.side = side; input.dataset.index = idx;
    label.htmlFor = input.id;
    const out = document.createElement('output'); out.textContent = r[side][idx];
    input.oninput = () => { out.textContent = input.value; scheduleThreshold(); };
    row.append(label, input, out);
    box.appendChild(row);
  });
}

let thresholdTimer = null;
function scheduleThreshold() {
  clearTimeout(thresholdTimer);
  thresholdTimer = setTimeout(sendThreshold, 60);
}

async function sendThreshold() {
  const range = { min: [0, 0, 0], max: [0, 0, 0] };
  for (const input of $('sliders').querySelectorAll('input')) range[input.dataset.side][Number(input.dataset.index)] = Number(input.value);
  try {
    apply(await TL.api('PUT', `/api/calibration/colours/${state.colour}`, range));
    message(`${state.colour}: min [${range.min}] max [${range.max}]`);
    await refreshMask();
    await refreshDetections();
  } catch (e) { message(e.message, 'error'); }
}

async function refreshMask() {
  $('mask-colour').textContent = state.colour;
  if (!state.view || !state.view.frame) return;
  const colour = state.colour;
  try {
    const resp = await fetch(`/api/calibration/mask.png?colour=${colour}&t=${Date.now()}`);
    if (!resp.ok) throw new Error((await resp.json()).error);
    const count = Number(resp.headers.get('x-mask-pixels'));
    const url = URL.createObjectURL(await resp.blob());
    const img = $('mask');
    img.onload = () => { URL.revokeObjectURL(url); buildMaskOverlay(img); draw(); };
    img.src = url;
    state.maskCount = count; state.maskRequests++;
    $('mask-count').textContent = String(count);
  } catch (e) { message(e.message, 'error'); }
}

async function refreshDetections() {
  if (!state.view || !state.view.frame) return;
  try {
    state.detections = await TL.api('GET', '/api/calibration/detections');
    const n = state.detections.robots.length;
    TL.showMessage($('detections-message'), `detections: ${n} robot${n === 1 ? '' : 's'}, ball ${state.detections.ball ? 'found' : 'not found'}`);
  } catch (e) {
    state.detections = null;
    TL.showMessage($('detections-message'), e.message);
  }
  draw();
}

// The mask as a translucent tint for the frame: white -> colour, black -> clear.
function buildMaskOverlay(img) {
  const off = document.createElement('canvas');
  off.width = img.naturalWidth; off.height = img.naturalHeight;
  const octx = off.getContext('2d');
  octx.drawImage(img, 0, 0);
  const data = octx.getImageData(0, 0, off.width, off.height);
  // A tint that stands out against the colour itself.
  const hex = { red: '#00ffff', yellow: '#00ffff', pink: '#00ffff', blue: '#ff00ff', green: '#ff00ff' }[state.colour] || '#ff00ff';
  const rgb = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  const px = data.data;
  for (let i = 0; i < px.length; i += 4) {
    const on = px[i] > 127;
    px[i] = rgb[0]; px[i + 1] = rgb[1]; px[i + 2] = rgb[2];
    px[i + 3] = on ? 255 : 0;
  }
  octx.putImageData(data, 0, 0);
  state.maskOverlay = off;
}

function buildCorners() {
  const tbody = $('corners').querySelector('tbody');
  tbody.replaceChildren();
  state.corners.forEach((p, i) => {
    const tr = document.createElement('tr');
    for (const v of [CORNER_NAMES[i], p[0].toFixed(1), p[1].toFixed(1)]) { const td = document.createElement('td'); td.textContent = v; tr.appendChild(td); }
    tbody.appendChild(tr);
  });
}

function draw() {
  if (state.frame) ctx.drawImage(state.frame, 0, 0);
  else { ctx.fillStyle = '#3a3f44'; ctx.fillRect(0, 0, canvas.width, canvas.height); }
  if ($('mask-on-frame').checked && state.maskOverlay) {
    ctx.save(); ctx.globalAlpha = 0.85; ctx.drawImage(state.maskOverlay, 0, 0); ctx.restore();
  }
  if (state.corners) {
    ctx.save();
    ctx.strokeStyle = '#fff'; ctx.lineWidth = 1.5; ctx.setLineDash([6, 4]);
    ctx.beginPath();
    state.corners.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
    ctx.closePath(); ctx.stroke(); ctx.setLineDash([]);
    for (const p of state.corners) { ctx.fillStyle = '#fff'; ctx.fillRect(p[0] - 5, p[1] - 5, 10, 10); ctx.strokeStyle = '#000'; ctx.strokeRect(p[0] - 5, p[1] - 5, 10, 10); }
    ctx.restore();
  }
  if ($('show-detections').checked && state.detections) {
    for (const r of state.detections.robots) TL.robot(ctx, r.px[0], r.px[1], r.heading_deg, r.team, r.role, `${r.team[0].toUpperCase()}${r.role[0]}`, { radius: 14 });
    if (state.detections.ball) { const b = state.detections.ball; ctx.strokeStyle = '#fff'; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(b.px[0], b.px[1], 9, 0, 2 * Math.PI); ctx.stroke(); }
  }
  for (const c of state.clicks.slice(-10)) {
    ctx.strokeStyle = TL.colourSwatch[c.colour]; ctx.lineWidth = 2;
    ctx.strokeRect(c.x - 2.5, c.y - 2.5, 5, 5);
  }
}

// Canvas position of a mouse event, in raw image pixels.
function imagePoint(ev) {
  const rect = canvas.getBoundingClientRect();
  return [(ev.clientX - rect.left) * canvas.width / rect.width, (ev.clientY - rect.top) * canvas.height / rect.height];
}

function nearCorner(p) {
  const rect = canvas.getBoundingClientRect();
  const tol = 10 * canvas.width / rect.width;
  let best = -1, bestD = Infinity;
  (state.corners || []).forEach((c, i) => { const d = Math.hypot(c[0] - p[0], c[1] - p[1]); if (d < bestD) { bestD = d; best = i; } });
  return bestD <= tol ? best : -1;
}

canvas.addEventListener('mousedown', (ev) => {
  if (!state.view) return;
  const p = imagePoint(ev);
  const corner = nearCorner(p);
  if (corner >= 0) { state.drag = { corner, moved: false }; ev.preventDefault(); return; }
  clickColour(p);
});

window.addEventListener('mousemove', (ev) => {
  if (!state.drag) return;
  const [x, y] = imagePoint(ev);
  state.corners[state.drag.corner] = [Math.min(Math.max(x, 0), canvas.width - 1), Math.min(Math.max(y, 0), canvas.height - 1)];
  state.drag.moved = true;
  draw(); buildCorners();
});

window.addEventListener('mouseup', async () => {
  if (!state.drag) return;
  const moved = state.drag.moved;
  state.drag = null;
  if (!moved) return;
  const corners = state.corners.map((p) => [Math.round(p[0] * 10) / 10, Math.round(p[1] * 10) / 10]);
  try {
    apply(await TL.api('PUT', '/api/calibration/corners', { corners_px: corners }));
    message('pitch corners set');
    await refreshDetections();
  } catch (e) {
    message(e.message, 'error');
    state.corners = state.view.corners_px.map((p) => p.slice());
    draw(); buildCorners();
  }
});

async function clickColour([x, y]) {
  const colour = state.colour;
  try {
    const out = await TL.api('POST', '/api/calibration/click', { colour, x, y });
    state.clicks.push({ colour, x, y });
    apply(out.calibration);
    const r = out.click.range;
    message(`${colour} from (${Math.round(x)}, ${Math.round(y)}): ${out.click.pixels} pixels of ${out.click.clicks} click${out.click.clicks === 1 ? '' : 's'} → min [${r.min}] max [${r.max}]`, 'ok');
    const next = ORDER.find((c) => !state.view.clicked.includes(c));
    if (next && next !== state.colour) selectColour(next); // the 2016 routine: colours in turn
    else await refreshMask();
    await refreshDetections();
  } catch (e) { message(e.message, 'error'); }
}

$('skip').onclick = () => {
  const i = ORDER.indexOf(state.colour);
  selectColour(ORDER[(i + 1) % ORDER.length]);
};
$('heading').oninput = () => { $('heading-out').textContent = `${$('heading').value}°`; };
$('heading').onchange = async () => {
  try {
    apply(await TL.api('PUT', '/api/calibration/plate', { heading_offset_deg: Number($('heading').value) }));
    await refreshDetections();
  } catch (e) { message(e.message, 'error'); }
};
$('save').onclick = async () => {
  try {
    const out = await TL.api('POST', '/api/calibration/save');
    state.saved = out.saved;
    apply(out.calibration);
    message(`saved ${out.saved.path} (${out.saved.bytes} bytes)${out.saved.backup ? '; old file kept as ' + out.saved.backup : ''}`, 'ok');
  } catch (e) { message(e.message, 'error'); }
};
$('reload').onclick = async () => {
  try { apply(await TL.api('POST', '/api/calibration/reload')); message('changes discarded'); await refreshMask(); await refreshDetections(); } catch (e) { message(e.message, 'error'); }
};
$('forget').onclick = async () => {
  try { apply(await TL.api('POST', '/api/calibration/forget', { colour: state.colour })); message(`next ${state.colour} click starts afresh`); } catch (e) { message(e.message, 'error'); }
};
$('live-frame').onclick = async () => {
  try { apply(await TL.api('POST', '/api/calibration/use-live-frame')); await loadFrame(); message('calibrating on the live frame'); } catch (e) { message(e.message, 'error'); }
};
$('show-detections').onchange = draw;
$('mask-on-frame').onchange = draw;
load();
