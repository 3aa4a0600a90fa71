// Shared by the live view and the calibration page. Plain JS, no build step.
'use strict';

const TL = {
  teamColour: { yellow: '#ffd83d', blue: '#49a6ff' },
  roleColour: { pink: '#ff5fd2', green: '#3ddc6a' },
  colourSwatch: { red: '#e0302a', yellow: '#ffd83d', blue: '#3a7bff', pink: '#ff5fd2', green: '#3ddc6a' },

  // fetch wrapper: JSON in, JSON out; a failed request throws Error(server's message).
  async api(method, url, body) {
    const opts = { method, headers: {} };
    if (body !== undefined) {
      opts.headers['content-type'] = 'application/json';
      opts.body = JSON.stringify(body);
    }
    const resp = await fetch(url, opts);
    const text = await resp.text();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch (_) { data = { error: text }; }
    if (!resp.ok) throw new Error((data && data.error) || `${resp.status} ${resp.statusText}`);
    return data;
  },

  showMessage(el, text, kind) {
    el.textContent = text;
    el.className = 'message' + (kind ? ' ' + kind : '');
  },

  // Heading arrow from (x, y), screen convention (counter-clockwise from +x, up = 90).
  arrow(ctx, x, y, deg, len, colour) {
    const r = deg * Math.PI / 180;
    const ex = x + len * Math.cos(r), ey = y - len * Math.sin(r);
    ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(ex, ey); ctx.stroke();
    const a = Math.atan2(ey - y, ex - x), h = 6;
    ctx.beginPath();
    ctx.moveTo(ex, ey);
    ctx.lineTo(ex - h * Math.cos(a - 0.5), ey - h * Math.sin(a - 0.5));
    ctx.lineTo(ex - h * Math.cos(a + 0.5), ey - h * Math.sin(a + 0.5));
    ctx.closePath(); ctx.fill();
  },

  // A robot marker: team ring, role dot, heading arrow, label.
  robot(ctx, x, y, deg, team, role, label, opts = {}) {
    const radius = opts.radius || 16;
    ctx.save();
    ctx.globalAlpha = opts.alpha || 1;
    ctx.lineWidth = 3;
    ctx.strokeStyle = TL.teamColour[team] || '#fff';
    ctx.setLineDash(opts.dashed ? [4, 3] : []);
    ctx.beginPath(); ctx.arc(x, y, radius, 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = TL.roleColour[role] || '#fff';
    ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fill();
    if (deg !== null && deg !== undefined) TL.arrow(ctx, x, y, deg, radius + 12, TL.teamColour[team] || '#fff');
    if (label) TL.label(ctx, label, x, y, radius);
    ctx.restore();
  },

  // A text label beside a marker of `radius` at (x, y).
  label(ctx, text, x, y, radius) {
    ctx.save();
    ctx.font = 'bold 12px system-ui, sans-serif';
    ctx.lineWidth = 3; ctx.strokeStyle = '#000'; ctx.fillStyle = '#fff';
    // Right of the marker, or left of it near the right edge.
    const w = ctx.measureText(text).width;
    const lx = x + radius + 2 + w > ctx.canvas.width ? x - radius - 2 - w : x + radius + 2;
    const ly = Math.max(12, y - radius + 2);
    ctx.strokeText(text, lx, ly);
    ctx.fillText(text, lx, ly);
    ctx.restore();
  },

  ball(ctx, x, y, colour = '#ff3b30') {
    ctx.save();
    ctx.strokeStyle = '#fff'; ctx.lineWidth = 2; ctx.fillStyle = colour;
    ctx.beginPath(); ctx.arc(x, y, 6, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    ctx.restore();
  },

  path(ctx, points, colour) {
    if (!points || points.length === 0) return;
    ctx.save();
    ctx.strokeStyle = colour; ctx.lineWidth = 2; ctx.setLineDash([5, 4]);
    ctx.beginPath();
    points.forEach((p, i) => (i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1])));
    ctx.stroke();
    ctx.restore();
  },

  fmtClock(s) {
    if (s === null || s === undefined || !isFinite(s)) return '–';
    const m = Math.floor(s / 60), r = s - 60 * m;
    return `${m}:${r.toFixed(1).padStart(4, '0')}`;
  },
};
