// The report page's script: reads the run's data from the JSON block, draws the person and the
// robot side by side (the robot by forward kinematics of its model, as the library computes it),
// the joint, error and timing plots, and the summary. No dependencies; Canvas 2D only, so the
// page opens offline in any browser. Written for retarget's `run --report`.
'use strict';

const data = JSON.parse(document.getElementById('data').textContent);
const frames = data.time.length;
const dof = data.robot.joints.length;
const linkCount = data.robot.links.length;
const segmentCount = data.human.segments.length;
const $ = (id) => document.getElementById(id);

// ------------------------------------------------------------------ small vector algebra
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
const unit = (a) => { const n = norm(a) || 1; return scale(a, 1 / n); };
// 3×3 rotations, row-major arrays of 9.
const mulRR = (A, B) => {
  const C = new Array(9);
  for (let i = 0; i < 3; ++i)
    for (let j = 0; j < 3; ++j)
      C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
  return C;
};
const mulRv = (R, v) => [R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
                         R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
                         R[6] * v[0] + R[7] * v[1] + R[8] * v[2]];
const axisAngle = (k, q) => {  // Rodrigues, k unit
  const c = Math.cos(q), s = Math.sin(q), t = 1 - c, [x, y, z] = k;
  return [t * x * x + c, t * x * y - s * z, t * x * z + s * y,
          t * x * y + s * z, t * y * y + c, t * y * z - s * x,
          t * x * z - s * y, t * y * z + s * x, t * z * z + c];
};
const fromQuaternion = (w, x, y, z) => [
  1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)];
const I3 = [1, 0, 0, 0, 1, 0, 0, 0, 1];

// ------------------------------------------------------------------ the two figures
const bodies = data.robot.bodies;

/// World origins of every body and of every mapped link's frame at frame k (the library's FK:
/// oMb = oMparent · parent_M_joint · joint motion).
function robotPoints(k) {
  const p = new Array(bodies.length), R = new Array(bodies.length);
  if (data.robot.floating) {
    const b = data.base.slice(7 * k, 7 * k + 7);
    p[0] = [b[0], b[1], b[2]];
    R[0] = fromQuaternion(b[3], b[4], b[5], b[6]);
  } else {
    p[0] = [0, 0, 0];
    R[0] = I3;
  }
  for (let i = 1; i < bodies.length; ++i) {
    const body = bodies[i], parent = body.parent;
    p[i] = add(p[parent], mulRv(R[parent], body.p));
    let Ri = mulRR(R[parent], body.R);
    const q = body.multiplier * data.joints[dof * k + body.variable] + body.offset;
    if (body.type === 'prismatic') p[i] = add(p[i], scale(mulRv(Ri, body.axis), q));
    else Ri = mulRR(Ri, axisAngle(body.axis, q));
    R[i] = Ri;
  }
  const links = data.robot.links.map((l) => add(p[l.body], mulRv(R[l.body], l.p)));
  const soles = (data.robot.soles || []).map((s) => s.corners.map((q) => add(p[s.body], mulRv(R[s.body], q))));
  return { bodies: p, links, soles };
}

function humanPoints(k) {
  const out = new Array(segmentCount);
  const P = data.humanPositions;
  if (!P.length) return null;
  for (let i = 0; i < segmentCount; ++i) {
    const j = 3 * (segmentCount * k + i);
    out[i] = mulRv(data.human.R, [P[j], P[j + 1], P[j + 2]]);
  }
  return out;
}

// Placement: both figures stand on z = 0 (their lowest point over the recording), side by side
// across the robot's forward direction, the human on the robot's left.
const placement = (() => {
  const sample = [];
  for (let k = 0; k < frames; k += Math.max(1, Math.floor(frames / 200))) sample.push(k);
  const lowest = (pointsAt) => {
    let z = Infinity, top = -Infinity;
    for (const k of sample) for (const q of pointsAt(k)) { z = Math.min(z, q[2]); top = Math.max(top, q[2]); }
    return { z, height: top - z };
  };
  const robot = lowest((k) => { const r = robotPoints(k); return r.bodies.concat(r.links); });
  const hasHuman = data.humanPositions.length > 0;
  const human = hasHuman ? lowest(humanPoints) : { z: 0, height: 0 };
  const forward = unit([data.robot.forward[0], data.robot.forward[1], 0]);
  const left = cross([0, 0, 1], forward);
  const r0 = robotPoints(0).bodies[0], h0 = hasHuman ? humanPoints(0)[0] : r0;
  // The person drawn at the robot's height (about the ground under the first frame's pelvis),
  // so that the two read at one size; the caption states the scale.
  const humanScale = hasHuman && human.height > 0 ? robot.height / human.height : 1;
  const gap = 0.9 * robot.height + 0.2;
  return {
    robot: [-r0[0], -r0[1], -robot.z],
    humanAnchor: [h0[0], h0[1], human.z],
    human: scale(left, gap),
    humanScale, robotHeight: robot.height, humanHeight: human.height,
    height: robot.height,
    extent: Math.max(robot.height, gap) + 0.5,
    forward, left, hasHuman,
  };
})();

/// The person's points at frame k as drawn: scaled to the robot's height, beside the robot.
function humanDrawn(k) {
  const h = humanPoints(k);
  if (!h) return null;
  const a = placement.humanAnchor, s = placement.humanScale;
  return h.map((q) => add(scale(sub(q, a), s), placement.human));
}

/// What the camera looks at on frame k: between the robot's base and the person's pelvis as
/// drawn (with `follow` on), else the first frame's.
function viewCenter(k) {
  const at = (j) => {
    const r = add(robotPoints(j).bodies[0], placement.robot);
    const h = placement.hasHuman ? humanDrawn(j)[0] : r;
    return [(r[0] + h[0]) / 2, (r[1] + h[1]) / 2, 0.45 * placement.height];
  };
  return $('follow').checked ? at(k) : at(0);
}

// ------------------------------------------------------------------ camera and 3D view
const view = $('view');
const ctx = view.getContext('2d');
const camera = {
  yaw: Math.atan2(placement.forward[1], placement.forward[0]) + 0.5,
  pitch: 0.25,
  distance: 1.6 * placement.extent,
};
const kMaxPitch = 1.55;  // the top view: just short of straight down (the image's up stays defined)
/// Front (the camera ahead of the robot, looking back at it), side (from the robot's left) or
/// top.
function setView(name) {
  const heading = Math.atan2(placement.forward[1], placement.forward[0]);
  if (name === 'front') { camera.yaw = heading; camera.pitch = 0.08; }
  if (name === 'side') { camera.yaw = heading + Math.PI / 2; camera.pitch = 0.08; }
  if (name === 'top') { camera.yaw = heading; camera.pitch = kMaxPitch; }
  render();
}

function project(point, eye, r, u, f, focal, cx, cy) {
  const v = sub(point, eye);
  const z = dot(v, f);
  if (z < 0.05) return null;
  return { x: cx + focal * dot(v, r) / z, y: cy - focal * dot(v, u) / z, z };
}

function errorColour(deg) {
  const stops = [[0, [42, 157, 58]], [10, [224, 192, 32]], [30, [208, 48, 32]]];
  if (!(deg >= 0)) return 'rgb(150,150,150)';
  for (let i = 1; i < stops.length; ++i) {
    if (deg <= stops[i][0]) {
      const [a, ca] = stops[i - 1], [b, cb] = stops[i], t = (deg - a) / (b - a);
      const c = ca.map((x, j) => Math.round(x + t * (cb[j] - x)));
      return `rgb(${c[0]},${c[1]},${c[2]})`;
    }
  }
  return 'rgb(208,48,32)';
}

// The mapped link (if any) that colours each body's sticks.
const linkOfBody = new Array(bodies.length).fill(-1);
data.robot.links.forEach((l, i) => { if (linkOfBody[l.body] < 0) linkOfBody[l.body] = i; });

function drawView(k) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.round(view.clientWidth * dpr), h = Math.round(view.clientHeight * dpr);
  if (view.width !== w || view.height !== h) { view.width = w; view.height = h; }
  ctx.fillStyle = '#fbfcfd';
  ctx.fillRect(0, 0, w, h);
  const c = viewCenter(k);
  const dir = [Math.cos(camera.pitch) * Math.cos(camera.yaw), Math.cos(camera.pitch) * Math.sin(camera.yaw), Math.sin(camera.pitch)];
  const eye = add(c, scale(dir, camera.distance));
  const f = unit(sub(c, eye)), r = unit(cross(f, [0, 0, 1])), u = cross(r, f);
  const focal = 0.9 * Math.min(w, h) * 1.4;
  const P = (q) => project(q, eye, r, u, f, focal, w / 2, h / 2);
  const lines = [];  // [a, b, colour, width]
  // Ground grid, 0.25 m.
  const half = Math.ceil(placement.extent * 1.2 * 4) / 4;
  for (let x = -half; x <= half + 1e-9; x += 0.25) {
    lines.push([add(c, [x, -half, -c[2]]), add(c, [x, half, -c[2]]), '#e4e7ee', 1]);
    lines.push([add(c, [-half, x, -c[2]]), add(c, [half, x, -c[2]]), '#e4e7ee', 1]);
  }
  const grid = lines.length;
  const robot = robotPoints(k), shift = placement.robot;
  const errorAt = (i) => data.errors[linkCount * k + i];
  for (let b = 1; b < bodies.length; ++b) {
    const link = linkOfBody[bodies[b].parent];
    lines.push([add(robot.bodies[bodies[b].parent], shift), add(robot.bodies[b], shift),
                link >= 0 ? errorColour(errorAt(link)) : 'rgb(150,150,150)', 5]);
  }
  data.robot.links.forEach((l, i) => {
    lines.push([add(robot.bodies[l.body], shift), add(robot.links[i], shift), errorColour(errorAt(i)), 5]);
  });
  // The soles' outlines: dark where every corner is within 2 mm of the ground (the quality's
  // band), light otherwise.
  for (const corners of robot.soles) {
    const down = corners.every((q) => q[2] + shift[2] <= 0.002);
    for (let c = 0; c < 4; ++c)
      lines.push([add(corners[c], shift), add(corners[(c + 1) % 4], shift), down ? '#303846' : '#9aa3b5', 2]);
  }
  const human = humanDrawn(k);
  if (human) {
    const parents = data.human.parents;
    for (let i = 0; i < segmentCount; ++i)
      if (parents[i] >= 0) lines.push([human[parents[i]], human[i], '#4a6fa5', 4]);
  }
  // Painter's order: the grid first, then far sticks before near ones.
  const drawn = lines.map(([a, b, colour, width], i) => ({ a: P(a), b: P(b), colour, width, grid: i < grid }))
    .filter((l) => l.a && l.b);
  drawn.sort((x, y) => (x.grid !== y.grid ? (x.grid ? -1 : 1) : (y.a.z + y.b.z) - (x.a.z + x.b.z)));
  ctx.lineCap = 'round';
  for (const l of drawn) {
    ctx.strokeStyle = l.colour;
    ctx.lineWidth = l.grid ? dpr : Math.max(1.5, l.width * dpr * focal / ((l.a.z + l.b.z) / 2) / 400);
    ctx.beginPath();
    ctx.moveTo(l.a.x, l.a.y);
    ctx.lineTo(l.b.x, l.b.y);
    ctx.stroke();
  }
  const dots = robot.bodies.map((q) => P(add(q, shift)));
  ctx.fillStyle = '#222';
  for (const d of dots) if (d) { ctx.beginPath(); ctx.arc(d.x, d.y, 2 * dpr, 0, 2 * Math.PI); ctx.fill(); }
  ctx.fillStyle = '#5c6477';
  ctx.font = `${12 * dpr}px system-ui, sans-serif`;
  const label = (q, text) => { const s = P(q); if (s) ctx.fillText(text, s.x - 20 * dpr, s.y - 10 * dpr); };
  const robotTop = robot.bodies.reduce((a, q) => (q[2] > a[2] ? q : a));
  label(add(robotTop, add(shift, [0, 0, 0.15])), data.robot.name);
  if (human) {
    const top = human.reduce((a, q) => (q[2] > a[2] ? q : a));
    label(add(top, [0, 0, 0.15]), 'human');
  }
}

let dragging = null;
view.addEventListener('pointerdown', (e) => { dragging = { x: e.clientX, y: e.clientY }; view.setPointerCapture(e.pointerId); });
view.addEventListener('pointerup', () => { dragging = null; });
view.addEventListener('pointermove', (e) => {
  if (!dragging) return;
  camera.yaw -= (e.clientX - dragging.x) * 0.01;
  camera.pitch = Math.max(-0.2, Math.min(kMaxPitch, camera.pitch + (e.clientY - dragging.y) * 0.01));
  dragging = { x: e.clientX, y: e.clientY };
  render();
});
view.addEventListener('wheel', (e) => {
  e.preventDefault();
  camera.distance = Math.max(0.5, Math.min(50, camera.distance * Math.exp(e.deltaY * 0.001)));
  render();
}, { passive: false });

// ------------------------------------------------------------------ plots
const tip = $('tip');
const plots = [];  // { canvas, base (offscreen), draw(k) }

function frameAtTime(t) {  // nearest frame, by bisection
  let lo = 0, hi = frames - 1;
  while (hi - lo > 1) { const m = (lo + hi) >> 1; if (data.time[m] <= t) lo = m; else hi = m; }
  return t - data.time[lo] < data.time[hi] - t ? lo : hi;
}

/// A time-series plot: `series` is a list of { values(k), colour }; `limits` optional [lo, hi].
function timePlot(container, series, options) {
  const canvas = document.createElement('canvas');
  container.appendChild(canvas);
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(200, Math.round(canvas.clientWidth * dpr));
  canvas.height = Math.round(canvas.clientHeight * dpr);
  const W = canvas.width, H = canvas.height, pad = { l: 42 * dpr, r: 6 * dpr, t: 6 * dpr, b: 16 * dpr };
  let lo = Infinity, hi = -Infinity;
  for (const s of series) for (let k = 0; k < frames; ++k) { const v = s.values(k); if (v < lo) lo = v; if (v > hi) hi = v; }
  if (options.limits) {  // show a limit unless it is far outside the motion (placeholder limits)
    const span = Math.max(hi - lo, 0.2);
    for (const L of options.limits) if (L !== null && L > lo - 2 * span && L < hi + 2 * span) { lo = Math.min(lo, L); hi = Math.max(hi, L); }
  }
  if (options.zero) lo = Math.min(lo, 0);
  if (!(hi > lo)) { hi = lo + 1; lo -= 1; }
  const margin = 0.06 * (hi - lo);
  lo -= margin; hi += margin;
  const t0 = data.time[0], t1 = data.time[frames - 1] > t0 ? data.time[frames - 1] : t0 + 1;
  const X = (t) => pad.l + (W - pad.l - pad.r) * (t - t0) / (t1 - t0);
  const Y = (v) => pad.t + (H - pad.t - pad.b) * (hi - v) / (hi - lo);
  const base = document.createElement('canvas');
  base.width = W; base.height = H;
  const g = base.getContext('2d');
  g.fillStyle = '#ffffff'; g.fillRect(pad.l, pad.t, W - pad.l - pad.r, H - pad.t - pad.b);
  g.font = `${10 * dpr}px system-ui, sans-serif`; g.fillStyle = '#5c6477';
  g.fillText(hi.toPrecision(3), 2, pad.t + 8 * dpr);
  g.fillText(lo.toPrecision(3), 2, H - pad.b);
  g.fillText(`${t0.toFixed(1)} s`, pad.l, H - 3 * dpr);
  g.fillText(`${t1.toFixed(1)} s`, W - pad.r - 34 * dpr, H - 3 * dpr);
  if (options.contacts) {  // frames on a limit: red ticks along the bottom
    g.fillStyle = 'rgba(208,48,32,0.55)';
    for (const [a, b] of options.contacts) g.fillRect(X(data.time[a]), H - pad.b - 4 * dpr, Math.max(1, X(data.time[b]) - X(data.time[a])), 4 * dpr);
  }
  if (options.limits) {
    g.strokeStyle = '#d03020'; g.setLineDash([5 * dpr, 4 * dpr]); g.lineWidth = dpr;
    for (const L of options.limits) if (L !== null && L >= lo && L <= hi) { g.beginPath(); g.moveTo(pad.l, Y(L)); g.lineTo(W - pad.r, Y(L)); g.stroke(); }
    g.setLineDash([]);
  }
  // Each series as min–max columns per pixel: 3000 frames draw as fast as 300.
  const columns = Math.max(1, Math.round(W - pad.l - pad.r));
  for (const s of series) {
    g.strokeStyle = s.colour; g.lineWidth = 1.2 * dpr; g.beginPath();
    let column = -1, mn = 0, mx = 0, first = true;
    const flush = () => {
      if (column < 0) return;
      const x = pad.l + column;
      if (first) { g.moveTo(x, Y(mn)); first = false; } else g.lineTo(x, Y(mn));
      g.lineTo(x, Y(mx));
    };
    for (let k = 0; k < frames; ++k) {
      const c = Math.min(columns - 1, Math.floor((X(data.time[k]) - pad.l)));
      const v = s.values(k);
      if (c !== column) { flush(); column = c; mn = mx = v; } else { mn = Math.min(mn, v); mx = Math.max(mx, v); }
    }
    flush();
    g.stroke();
  }
  const context = canvas.getContext('2d');
  const plot = {
    canvas,
    draw(k) {
      context.drawImage(base, 0, 0);
      context.strokeStyle = '#1d2330'; context.lineWidth = dpr;
      const x = X(data.time[k]);
      context.beginPath(); context.moveTo(x, pad.t); context.lineTo(x, H - pad.b); context.stroke();
    },
  };
  const frameAt = (e) => {
    const box = canvas.getBoundingClientRect();
    const t = t0 + (t1 - t0) * ((e.clientX - box.left) * dpr - pad.l) / (W - pad.l - pad.r);
    return frameAtTime(Math.max(t0, Math.min(t1, t)));
  };
  canvas.addEventListener('mousemove', (e) => {
    const k = frameAt(e);
    tip.hidden = false;
    tip.style.left = `${e.clientX + 12}px`; tip.style.top = `${e.clientY + 12}px`;
    tip.textContent = options.describe(k, e, canvas);
  });
  canvas.addEventListener('mouseleave', () => { tip.hidden = true; });
  canvas.addEventListener('click', (e) => setFrame(frameAt(e)));
  plots.push(plot);
  return plot;
}

function jointPlots() {
  const root = $('joints');
  data.robot.joints.forEach((joint, j) => {
    const div = document.createElement('div');
    div.className = 'plot joint-plot';
    div.dataset.joint = joint.name;
    const name = document.createElement('div');
    name.className = 'name';
    const contactFrames = data.contacts[j].reduce((n, [a, b]) => n + b - a + 1, 0);
    name.textContent = `${joint.name}  [${fmt(joint.lower)}, ${fmt(joint.upper)}] rad` + (contactFrames ? `  · ${contactFrames} frames on a limit` : '');
    div.appendChild(name);
    root.appendChild(div);
    timePlot(div, [{ values: (k) => data.joints[dof * k + j], colour: '#1d5fa8' }], {
      limits: [joint.lower, joint.upper],
      contacts: data.contacts[j],
      describe: (k) => `${joint.name}  t = ${data.time[k].toFixed(3)} s  ${data.joints[dof * k + j].toFixed(4)} rad`,
    });
  });
}
const fmt = (v) => (v === null ? '∞' : v.toFixed(3));

function errorPlot() {
  const root = $('errors');
  const colour = (i) => `hsl(${Math.round(360 * i / Math.max(1, linkCount))}, 62%, 42%)`;
  const series = data.robot.links.map((l, i) => ({ values: (k) => data.errors[linkCount * k + i], colour: colour(i) }));
  let lo = 0, hi = -Infinity;  // the curves' range, once (the pointer is mapped back onto it)
  for (const v of data.errors) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  timePlot(root, series, {
    zero: true,
    describe: (k, e, canvas) => {
      // The link whose curve is nearest the pointer, and its value.
      const box = canvas.getBoundingClientRect();
      const frac = (e.clientY - box.top) / box.height;
      let best = 0, bestValue = 0, bestGap = Infinity;
      for (let i = 0; i < linkCount; ++i) {
        const v = data.errors[linkCount * k + i], y = 1 - (v - lo) / ((hi - lo) || 1);
        if (Math.abs(y - frac) < bestGap) { bestGap = Math.abs(y - frac); best = i; bestValue = v; }
      }
      return `${data.robot.links[best].name}  t = ${data.time[k].toFixed(3)} s  ${bestValue.toFixed(2)} deg`;
    },
  });
  const legend = document.createElement('div');
  legend.className = 'legend';
  data.robot.links.forEach((l, i) => {
    const s = document.createElement('span');
    s.innerHTML = `<span class="swatch" style="background:${colour(i)}"></span> `;
    s.appendChild(document.createTextNode(l.name));
    legend.appendChild(s);
  });
  root.appendChild(legend);
}

function timingHistogram() {
  const root = $('timing');
  const canvas = document.createElement('canvas');
  root.appendChild(canvas);
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(canvas.clientWidth * dpr); canvas.height = Math.round(canvas.clientHeight * dpr);
  const W = canvas.width, H = canvas.height, pad = { l: 42 * dpr, r: 10 * dpr, t: 16 * dpr, b: 18 * dpr };
  const times = data.stepMicros.filter((t) => t > 0);
  const budget = 5000;  // µs: one tick at 200 Hz
  const lo = Math.floor(Math.log10(Math.max(0.1, Math.min(...times, budget))));
  const hi = Math.ceil(Math.log10(Math.max(...times, budget) * 1.5));
  const binsPerDecade = 20, bins = (hi - lo) * binsPerDecade;
  const counts = new Array(bins).fill(0);
  for (const t of times) counts[Math.min(bins - 1, Math.max(0, Math.floor((Math.log10(t) - lo) * binsPerDecade)))]++;
  const top = Math.max(1, ...counts);
  const X = (logT) => pad.l + (W - pad.l - pad.r) * (logT - lo) / (hi - lo);
  const g = canvas.getContext('2d');
  g.fillStyle = '#ffffff'; g.fillRect(pad.l, pad.t, W - pad.l - pad.r, H - pad.t - pad.b);
  g.fillStyle = '#1d5fa8';
  counts.forEach((c, i) => {
    const h = (H - pad.t - pad.b) * c / top;
    g.fillRect(X(lo + i / binsPerDecade) + 0.5, H - pad.b - h, Math.max(1, X(lo + (i + 1) / binsPerDecade) - X(lo + i / binsPerDecade) - 1), h);
  });
  g.font = `${10 * dpr}px system-ui, sans-serif`; g.fillStyle = '#5c6477';
  const unitLabel = (e) => (e < 3 ? `${10 ** e >= 1 ? 10 ** e : (10 ** e).toFixed(1)} µs` : `${10 ** (e - 3)} ms`);
  for (let e = lo; e <= hi; ++e) {
    const text = unitLabel(e), width = g.measureText(text).width;
    g.fillText(text, Math.min(W - width - 2, Math.max(2, X(e) - width / 2)), H - 4 * dpr);
  }
  g.fillText(`${top} steps`, 2, pad.t + 8 * dpr);
  g.strokeStyle = '#d03020'; g.lineWidth = 2 * dpr;
  g.beginPath(); g.moveTo(X(Math.log10(budget)), pad.t); g.lineTo(X(Math.log10(budget)), H - pad.b); g.stroke();
  g.fillStyle = '#d03020';
  g.fillText('5 ms: the 200 Hz budget', X(Math.log10(budget)) - 130 * dpr, pad.t - 4 * dpr);
  canvas.addEventListener('mousemove', (e) => {
    const box = canvas.getBoundingClientRect();
    const logT = lo + (hi - lo) * ((e.clientX - box.left) * dpr - pad.l) / (W - pad.l - pad.r);
    const i = Math.floor((logT - lo) * binsPerDecade);
    if (i < 0 || i >= bins) { tip.hidden = true; return; }
    tip.hidden = false;
    tip.style.left = `${e.clientX + 12}px`; tip.style.top = `${e.clientY + 12}px`;
    tip.textContent = `${(10 ** (lo + i / binsPerDecade)).toPrecision(3)}–${(10 ** (lo + (i + 1) / binsPerDecade)).toPrecision(3)} µs: ${counts[i]} steps`;
  });
  canvas.addEventListener('mouseleave', () => { tip.hidden = true; });
}

function summaryTable() {
  const s = data.summary;
  const rows = [
    ['robot', `${data.robot.name} (${data.robot.urdf})`],
    ['degrees of freedom', `${dof} joints, ${data.robot.floating ? 'floating' : 'fixed'} base`],
    ['input', `${data.input.file} (${data.input.format})`],
    ['frames', `${s.frames}`],
    ['error map', data.input.errorMap],
    ['mean error over links', `${s.meanOverLinks} deg`],
    ['joint-limit contacts', `${s.contacts} joint-frames` + (s.top.length ? ': ' + s.top.map(([n, c]) => `${n} (${c})`).join(', ') : '')],
    ['step time', `median ${s.median} us, p99 ${s.p99} us, max ${s.max} us over ${s.steps} steps`],
    ['steps not ok', `${s.notOk}`],
  ];
  const table = $('summary');
  for (const [k, v] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = k;
    const td = tr.insertCell();
    td.textContent = v;
    td.dataset.key = k;
  }
  const body = $('links').tBodies[0];
  for (const l of s.links) {
    const tr = body.insertRow();
    for (const v of [l.robot, l.human, l.mean, l.max]) tr.insertCell().textContent = v;
  }
}

// ------------------------------------------------------------------ marks on the timeline
// What the command did or measured on each frame (recovered jumps, the person's flights bridged
// on the landing foot, and the artefacts of docs/quality.md), as runs of frames over the
// slider; a click jumps to a run's first frame.
const markColours = {
  'recovered jump': '#6a3fb5', 'flight bridged': '#2e7d32', 'CoM off the soles': '#d03020',
  'skating': '#e07b00',
  'sole tilted': '#b08a00', 'feet crossed': '#c2185b', 'hands crossed': '#8e44ad',
  'faster than a limit': '#00838f',
};
const markRuns = [];  // {kind, from, to}
function buildMarks() {
  const strip = $('marks'), legend = $('marks-legend');
  const kinds = Object.keys(data.marks || {});
  kinds.forEach((kind, row) => {
    const list = data.marks[kind];
    if (!list.length) return;
    for (let i = 0; i < list.length;) {
      let j = i;
      while (j + 1 < list.length && list[j + 1] === list[j] + 1) ++j;
      markRuns.push({ kind, from: list[i], to: list[j], row });
      i = j + 1;
    }
    const item = document.createElement('span');
    item.className = 'mark-key';
    item.innerHTML = `<span class="swatch" style="background:${markColours[kind] || '#555'}"></span>${kind} (${list.length} frames)`;
    legend.appendChild(item);
  });
  const rows = Math.max(1, kinds.length), span = Math.max(1, frames - 1);
  strip.style.height = `${6 * rows}px`;
  for (const run of markRuns) {
    const m = document.createElement('span');
    m.className = 'mark';
    m.dataset.kind = run.kind;
    m.dataset.frame = String(run.from);
    m.style.left = `${(100 * run.from) / span}%`;
    m.style.width = `max(3px, ${(100 * (run.to - run.from)) / span}%)`;
    m.style.top = `${6 * run.row}px`;
    m.style.background = markColours[run.kind] || '#555';
    m.title = `${run.kind}: frame${run.to > run.from ? `s ${run.from + 1}–${run.to + 1}` : ` ${run.from + 1}`}`;
    m.addEventListener('click', () => setFrame(run.from));
    strip.appendChild(m);
  }
  if (!markRuns.length) legend.textContent = 'no artefact measured on any frame';
}

// ------------------------------------------------------------------ playback
const slider = $('slider');
let current = 0, playing = false, last = 0, clock = 0;
slider.max = String(frames - 1);

function render() {
  drawView(current);
}

function setFrame(k) {
  current = Math.max(0, Math.min(frames - 1, k | 0));
  slider.value = String(current);
  clock = data.time[current];
  $('clock').textContent = `t = ${data.time[current].toFixed(3)} s  · frame ${current + 1} / ${frames}`;
  render();
  for (const p of plots) p.draw(current);
}

function tick(now) {
  if (!playing) return;
  const speed = Number($('speed').value);
  clock += (now - last) / 1000 * speed;
  last = now;
  if ($('orbit').checked) camera.yaw += 0.004;
  if (clock > data.time[frames - 1]) clock = data.time[0];
  const k = frameAtTime(clock);
  const keep = clock;
  setFrame(k);
  clock = keep;
  requestAnimationFrame(tick);
}

$('play').addEventListener('click', () => {
  playing = !playing;
  $('play').textContent = playing ? 'Pause' : 'Play';
  if (playing) { last = performance.now(); requestAnimationFrame(tick); }
});
slider.addEventListener('input', () => setFrame(Number(slider.value)));
window.addEventListener('resize', render);

$('title').textContent = `· ${data.robot.name} ← ${data.input.file.split('/').pop()}`;
$('subtitle').textContent = `${frames} frames at ${data.input.rate.toFixed(1)} Hz · ${dof} joints · ${linkCount} mapped links · made by retarget ${data.version}`;
if (placement.hasHuman)
  $('scale').textContent = `The person is drawn at ${placement.humanScale.toFixed(2)}× life size: ` +
    `the height the person spans over the recording, ${placement.humanHeight.toFixed(2)} m, drawn as ` +
    `the robot's, ${placement.robotHeight.toFixed(2)} m.`;
for (const name of ['front', 'side', 'top']) $(`view-${name}`).addEventListener('click', () => setView(name));
$('follow').addEventListener('change', render);
buildMarks();
summaryTable();
errorPlot();
timingHistogram();
jointPlots();
setFrame(0);

// For tests and for the console: the page's state.
window.retargetReport = {
  frames, joints: dof, setFrame, frame: () => current, ready: true,
  robotPoints: (k) => robotPoints(k).bodies, libraryBodyOrigins: data.robot.bodyOriginsAtFirstFrame,
  soleCorners: (k) => robotPoints(k).soles.flat(), librarySoleCorners: data.robot.soleCornersAtFirstFrame || [],
  camera, setView, viewCenter, markRuns, placement,
  humanPoints: (k) => humanDrawn(k),
};
