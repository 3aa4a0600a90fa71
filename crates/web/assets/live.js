// Live view and replay viewer: frames and ticks over the websocket (see
// crates/web/README.md for the messages), overlays drawn on a canvas.
'use strict';

const $ = (id) => document.getElementById(id);
const frameCanvas = $('frame'), fctx = frameCanvas.getContext('2d');
const pitchCanvas = $('pitch'), pctx = pitchCanvas.getContext('2d');

// State, also read by the end-to-end tests.
const state = window.touchline = {
  ticks: 0, images: 0, lastTick: null, status: null, drawn: [], errors: [],
  bitmap: null, bitmapFrame: -1, socket: null,
};

function send(msg) {
  if (state.socket && state.socket.readyState === WebSocket.OPEN) state.socket.send(JSON.stringify(msg));
}

function connect() {
  const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
  ws.binaryType = 'arraybuffer';
  state.socket = ws;
  ws.onopen = () => { $('status').textContent = 'connected'; };
  ws.onclose = () => { $('status').textContent = 'disconnected, retrying…'; setTimeout(connect, 1000); };
  ws.onmessage = async (ev) => {
    if (typeof ev.data !== 'string') return onImage(ev.data);
    let msg;
    try { msg = JSON.parse(ev.data); } catch (e) { return; }
    if (msg.type === 'tick') onTick(msg);
    else if (msg.type === 'status') onStatus(msg);
    else if (msg.type === 'error') { state.errors.push(msg.message); TL.showMessage($('message'), msg.message, 'error'); }
  };
}

async function onImage(buf) {
  const head = new Uint8Array(buf, 0, 4);
  if (String.fromCharCode(...head) !== 'TLF1') return;
  const frame = Number(new DataView(buf, 4, 8).getBigUint64(0, true));
  const bitmap = await createImageBitmap(new Blob([new Uint8Array(buf, 12)], { type: 'image/jpeg' }));
  if (frame >= state.bitmapFrame || frame < state.bitmapFrame - 1000) {
    state.bitmap = bitmap; state.bitmapFrame = frame; state.images++;
    if (state.lastTick && state.lastTick.frame === frame) draw();
  }
}

function onTick(t) {
  state.ticks++;
  state.lastTick = t;
  draw();
  drawPitch(t);
  updatePanel(t);
}

function onStatus(s) {
  state.status = s;
  const live = s.source !== 'none';
  $('play').disabled = !s.can_pause; $('step').disabled = !s.can_pause; $('speed').disabled = !s.can_pause;
  $('seek').disabled = !s.can_seek;
  if (s.frames) $('seek').max = Math.max(0, s.frames - 1);
  $('play').textContent = s.paused || s.ended ? 'Play' : 'Pause';
  $('speed').value = String(s.speed);
  let text = live ? `${s.source}${s.name ? ': ' + s.name : ''}` : 'no source (start serve with --match, --replay FILE or --image FILE)';
  if (s.paused) text += ' · paused';
  if (s.ended) text += ' · ended';
  $('status').textContent = text;
  if (s.error) TL.showMessage($('message'), s.error, 'error');
}

function draw() {
  const t = state.lastTick;
  if (!t) return;
  if (frameCanvas.width !== t.width || frameCanvas.height !== t.height) {
    frameCanvas.width = t.width; frameCanvas.height = t.height;
  }
  const drawn = [];
  if (t.has_image && state.bitmap) fctx.drawImage(state.bitmap, 0, 0);
  else { fctx.fillStyle = '#3a3f44'; fctx.fillRect(0, 0, t.width, t.height); }
  if ($('show-detections').checked) {
    for (const r of t.detections.robots || []) {
      TL.robot(fctx, r.px[0], r.px[1], r.heading_deg, r.team, r.role, (t.robots && t.robots.length) ? null : `${r.team} ${r.role} ${(r.confidence * 100).toFixed(0)}%`, { radius: 13, dashed: true, alpha: 0.9 });
      drawn.push({ kind: 'detection', team: r.team, role: r.role, x: r.px[0], y: r.px[1] });
    }
    if (t.detections.ball) {
      const b = t.detections.ball;
      fctx.strokeStyle = '#fff'; fctx.setLineDash([3, 3]);
      fctx.beginPath(); fctx.arc(b.px[0], b.px[1], 9, 0, 2 * Math.PI); fctx.stroke(); fctx.setLineDash([]);
      // with no world model on show (a still image), say how sure vision is
      if (!(t.robots && t.robots.length) && typeof b.confidence === 'number') {
        TL.label(fctx, `ball ${(b.confidence * 100).toFixed(0)}%`, b.px[0], b.px[1], 9);
      }
      drawn.push({ kind: 'detected-ball', x: b.px[0], y: b.px[1] });
    }
  }
  if (t.ball && t.ball.px) {
    TL.path(fctx, [t.ball.px, ...(t.ball.predicted_px || [])], '#ff9f0a');
    TL.ball(fctx, t.ball.px[0], t.ball.px[1]);
    drawn.push({ kind: 'ball', x: t.ball.px[0], y: t.ball.px[1] });
  }
  const labels = [];
  for (const r of t.robots || []) {
    if (!r.px) continue;
    TL.robot(fctx, r.px[0], r.px[1], r.heading_px_deg, r.team, r.role, null, { alpha: r.lost ? 0.4 : 1 });
    drawn.push({ kind: 'robot', id: r.id, team: r.team, role: r.role, x: r.px[0], y: r.px[1] });
    const lines = [`${r.team[0].toUpperCase()}${r.id} ${r.role}${r.lost ? ' (lost)' : ''}`];
    if ($('show-decisions').checked && (r.goal || r.action)) lines.push(`${r.goal || '–'} / ${r.action || '–'}`);
    labels.push({ x: r.px[0], y: r.px[1], lines, team: r.team });
  }
  placeLabels(labels);
  state.drawn = drawn;
}

// Robot labels beside their markers, moved down until they overlap no other.
function placeLabels(labels) {
  // Markers are obstacles too: a label must not hide a robot.
  const placed = labels.map((l) => ({ x: l.x - 18, y: l.y - 18, w: 36, h: 36 }));
  fctx.save();
  fctx.font = 'bold 12px system-ui, sans-serif';
  for (const l of labels) {
    const w = Math.max(...l.lines.map((s) => fctx.measureText(s).width)) + 4;
    const h = 14 * l.lines.length;
    let x = l.x + 20 + w > frameCanvas.width ? l.x - 20 - w : l.x + 20;
    let y = Math.max(0, l.y - 22);
    const hits = (y) => placed.some((p) => x < p.x + p.w && p.x < x + w && y < p.y + p.h && p.y < y + h);
    for (let i = 0; i < 40 && hits(y); i++) y += 7;
    placed.push({ x, y, w, h });
    fctx.fillStyle = 'rgba(0,0,0,0.45)';
    fctx.fillRect(x, y, w, h);
    l.lines.forEach((s, i) => {
      fctx.fillStyle = i === 0 ? TL.teamColour[l.team] : '#fff';
      fctx.fillText(s, x + 2, y + 11 + 14 * i);
    });
  }
  fctx.restore();
}

// The pitch in millimetres, x right, y up; 2016 markings.
function drawPitch(t) {
  const [W, H] = t.pitch_size_mm || [3000, 2200];
  const margin = 16;
  const s = Math.min((pitchCanvas.width - 2 * margin) / W, (pitchCanvas.height - 2 * margin) / H);
  const X = (x) => margin + x * s, Y = (y) => pitchCanvas.height - margin - y * s;
  const c = pctx;
  c.fillStyle = '#2c6b3a'; c.fillRect(0, 0, pitchCanvas.width, pitchCanvas.height);
  c.strokeStyle = '#e8e8e8'; c.lineWidth = 2;
  c.strokeRect(X(0), Y(H), W * s, H * s);
  c.beginPath(); c.moveTo(X(W / 2), Y(0)); c.lineTo(X(W / 2), Y(H)); c.stroke();
  const boxD = 750, boxW = 1250, goalW = 600;
  c.strokeRect(X(0), Y(H / 2 + boxW / 2), boxD * s, boxW * s);
  c.strokeRect(X(W - boxD), Y(H / 2 + boxW / 2), boxD * s, boxW * s);
  c.lineWidth = 5;
  c.strokeStyle = TL.teamColour.yellow;
  c.beginPath(); c.moveTo(X(0), Y(H / 2 - goalW / 2)); c.lineTo(X(0), Y(H / 2 + goalW / 2)); c.stroke();
  c.strokeStyle = TL.teamColour.blue;
  c.beginPath(); c.moveTo(X(W), Y(H / 2 - goalW / 2)); c.lineTo(X(W), Y(H / 2 + goalW / 2)); c.stroke();
  if (t.ball) {
    TL.path(c, [t.ball.pitch_mm, ...(t.ball.predicted_mm || [])].map((p) => [X(p[0]), Y(p[1])]), '#ff9f0a');
    TL.ball(c, X(t.ball.pitch_mm[0]), Y(t.ball.pitch_mm[1]));
  } else if (!(t.robots && t.robots.length) && t.detections.ball) {
    // no world model (a still image): the ball as vision saw it
    TL.ball(c, X(t.detections.ball.pitch_mm[0]), Y(t.detections.ball.pitch_mm[1]));
  }
  const robots = (t.robots && t.robots.length) ? t.robots
    : (t.detections.robots || []).map((r) => ({ id: '', team: r.team, role: r.role, pitch_mm: r.pitch_mm, heading_deg: r.heading_deg }));
  for (const r of robots) {
    TL.robot(c, X(r.pitch_mm[0]), Y(r.pitch_mm[1]), r.heading_deg, r.team, r.role, r.id, { radius: 70 * s, alpha: r.lost ? 0.4 : 1 });
  }
  c.fillStyle = '#e8e8e8'; c.font = '11px system-ui';
  c.fillText(`${W} × ${H} mm`, margin, 12);
}

function cell(tr, text, cls) {
  const td = document.createElement('td');
  td.textContent = text === undefined || text === null ? '–' : text;
  if (cls) td.className = cls;
  tr.appendChild(td);
}

function updatePanel(t) {
  $('score-yellow').textContent = t.score.yellow;
  $('score-blue').textContent = t.score.blue;
  $('clock').textContent = t.clock
    ? `${t.clock.half ? 'H' + t.clock.half + ' ' : ''}${TL.fmtClock(t.clock.elapsed_s)}${t.clock.duration_s ? ' / ' + TL.fmtClock(t.clock.duration_s) : ''}`
    : TL.fmtClock(t.time_ms / 1000);
  $('frame-no').textContent = `frame ${t.frame}`;
  if (document.activeElement !== $('seek')) $('seek').value = t.frame;

  const tbody = $('robots').querySelector('tbody');
  tbody.replaceChildren();
  const rows = (t.robots && t.robots.length) ? t.robots
    : (t.detections.robots || []).map((r) => ({ id: '(seen)', team: r.team, role: r.role }));
  for (const r of rows) {
    const tr = document.createElement('tr');
    tr.dataset.team = r.team; tr.dataset.role = r.role; tr.dataset.id = r.id;
    cell(tr, r.id); cell(tr, r.team, 'team-' + r.team); cell(tr, r.role);
    cell(tr, r.goal); cell(tr, r.action); cell(tr, r.program, 'program');
    tbody.appendChild(tr);
  }

  const stats = $('stats').querySelector('tbody');
  stats.replaceChildren();
  const row = (k, v) => { const tr = document.createElement('tr'); tr.dataset.key = k; cell(tr, k); cell(tr, v); stats.appendChild(tr); };
  row('frame rate', t.stats.fps ? `${t.stats.fps.toFixed(1)} fps` : '–');
  row('shown', t.stats.display_fps ? `${t.stats.display_fps.toFixed(1)} fps` : '–');
  for (const [k, v] of Object.entries(t.stats.stages_us || {})) row(k, v >= 1000 ? `${(v / 1000).toFixed(2)} ms` : `${Math.round(v)} µs`);
  if (t.events && t.events.length) $('events').textContent = `frame ${t.frame}: ${t.events.join('; ')}`;
}

$('play').onclick = () => send({ cmd: state.status && (state.status.paused || state.status.ended) ? 'play' : 'pause' });
$('step').onclick = () => send({ cmd: 'step' });
$('speed').onchange = () => send({ cmd: 'speed', value: Number($('speed').value) });
$('seek').onchange = () => send({ cmd: 'seek', frame: Number($('seek').value) });
$('show-detections').onchange = draw;
$('show-decisions').onchange = draw;
connect();
