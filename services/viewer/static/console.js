// pfoa-soccer field console: draws what the server pushes on /ws (plain JS, one canvas).
"use strict";

const $ = (id) => document.getElementById(id);
const canvas = $("field");
const ctx = canvas.getContext("2d");
const hist = $("hist");
const hctx = hist.getContext("2d");

let scenario = null;
let state = null;
let ws = null;
let selected = null;
let view = { s: 50, ox: 0, oy: 0 }; // px per metre and the screen position of (0, 0)

const TEAM_HUES = { blue: 215, yellow: 45, red: 0, green: 130 };
let palette = {}; // robot id → colour, from the scenario (the same on every page of a match)

function makePalette(sc) {
  const out = {};
  const robots = (sc && sc.robots) || [];
  robots.forEach((r, all) => {
    const mates = robots.filter((x) => x.team === r.team && x.navigated !== false);
    const k = Math.max(0, mates.findIndex((x) => x.id === r.id));
    const n = Math.max(1, mates.length);
    if (r.navigated === false) {
      out[r.id] = "hsl(0, 0%, 45%)"; // scripted movers: grey
    } else if (r.team in TEAM_HUES) {
      const light = n === 1 ? 45 : 32 + (30 * k) / (n - 1); // shades of the team's colour
      out[r.id] = `hsl(${TEAM_HUES[r.team] + ((k * 7) % 21) - 10}, 75%, ${light}%)`;
    } else {
      out[r.id] = `hsl(${(all * 137.5) % 360}, 65%, 42%)`;
    }
  });
  return out;
}

function robotColour(r) {
  if (palette[r.id]) return palette[r.id];
  if (r.navigated === false) return "hsl(0, 0%, 45%)";
  let h = 0; // a robot the scenario does not list (a real robot): a colour from its id
  for (const ch of r.id) h = (h * 31 + ch.charCodeAt(0)) % 360;
  return `hsl(${h}, 65%, 42%)`;
}

function bounds() {
  const f = scenario && scenario.field;
  if (f) return [f.x_min_m, f.y_min_m, f.x_max_m, f.y_max_m];
  const rs = (state && state.robots) || [];
  if (!rs.length) return [-1, -1, 11, 11];
  const xs = rs.map((r) => r.x_m), ys = rs.map((r) => r.y_m);
  return [Math.min(...xs) - 2, Math.min(...ys) - 2, Math.max(...xs) + 2, Math.max(...ys) + 2];
}

function fit() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== w * devicePixelRatio || canvas.height !== h * devicePixelRatio) {
    canvas.width = w * devicePixelRatio;
    canvas.height = h * devicePixelRatio;
  }
  const [x0, y0, x1, y1] = bounds();
  const m = 36; // margin for the axes
  const s = Math.min((w - 2 * m) / (x1 - x0), (h - 2 * m) / (y1 - y0));
  view = { s, ox: m + ((w - 2 * m) - s * (x1 - x0)) / 2 - s * x0, oy: h - m - ((h - 2 * m) - s * (y1 - y0)) / 2 + s * y0 };
}

function toScreen(x, y) { return [view.ox + view.s * x, view.oy - view.s * y]; }
function toWorld(px, py) { return [(px - view.ox) / view.s, (view.oy - py) / view.s]; }

function radius() {
  return (scenario && scenario.robot_params && scenario.robot_params.radius_m) || 0.2;
}

function drawAxes() {
  const [x0, y0, x1, y1] = bounds();
  ctx.strokeStyle = "#e3e6ea"; ctx.fillStyle = "#667"; ctx.lineWidth = 1;
  ctx.font = "11px system-ui"; ctx.textAlign = "center";
  const step = (x1 - x0) > 25 ? 5 : 1;
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
    const [px, pyTop] = toScreen(x, y1), [, pyBot] = toScreen(x, y0);
    ctx.beginPath(); ctx.moveTo(px, pyTop); ctx.lineTo(px, pyBot); ctx.stroke();
    ctx.fillText(`${x}`, px, pyBot + 13);
  }
  ctx.textAlign = "right";
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
    const [pxL, py] = toScreen(x0, y), [pxR] = toScreen(x1, y);
    ctx.beginPath(); ctx.moveTo(pxL, py); ctx.lineTo(pxR, py); ctx.stroke();
    ctx.fillText(`${y}`, pxL - 4, py + 4);
  }
  const [, pb] = toScreen(x1, y0);
  ctx.textAlign = "right"; ctx.fillText("x (m)", toScreen(x1, y0)[0], pb + 26);
  ctx.save(); ctx.translate(12, toScreen(x0, y1)[1] + 30); ctx.rotate(-Math.PI / 2);
  ctx.fillText("y (m)", 0, 0); ctx.restore();
}

function drawStatic() {
  const f = scenario && scenario.field;
  if (f) {
    const [a, b] = toScreen(f.x_min_m, f.y_max_m), [c, d] = toScreen(f.x_max_m, f.y_min_m);
    ctx.fillStyle = "#eef6ee"; ctx.fillRect(a, b, c - a, d - b);
    if (f.walls) { ctx.strokeStyle = "#334"; ctx.lineWidth = 3; ctx.strokeRect(a, b, c - a, d - b); }
  }
  const sm = scenario && scenario.static_map;
  if (!sm) return;
  ctx.strokeStyle = "#3a3f47"; ctx.lineWidth = Math.max(2, 0.05 * view.s); ctx.lineCap = "round";
  for (const [xa, ya, xb, yb] of sm.segments || []) {
    const [p, q] = toScreen(xa, ya), [r, t] = toScreen(xb, yb);
    ctx.beginPath(); ctx.moveTo(p, q); ctx.lineTo(r, t); ctx.stroke();
  }
  ctx.fillStyle = "#6b717b";
  for (const [x, y, r] of sm.circles || []) {
    const [p, q] = toScreen(x, y);
    ctx.beginPath(); ctx.arc(p, q, r * view.s, 0, 2 * Math.PI); ctx.fill();
  }
}

function drawGrid(dbg) {
  const g = dbg.grid;
  if (!g || !$("show-grid").checked) return;
  const cs = g.cell_size_m * view.s, w = g.window_cells;
  if (g._bytes === undefined) g._bytes = Uint8Array.from(atob(g.cv_u8), (c) => c.charCodeAt(0));
  const b = g._bytes;
  for (let n = 0; n < b.length; n++) {
    if (!b[n]) continue;
    const i = Math.floor(n / w), j = n % w; // row-major: i along x, j along y
    const [px, py] = toScreen(g.origin_m[0] + i * g.cell_size_m, g.origin_m[1] + (j + 1) * g.cell_size_m);
    ctx.fillStyle = `rgba(200, 30, 30, ${Math.min(1, 0.15 + 0.85 * b[n] / 255)})`;
    ctx.fillRect(px, py, cs + 0.5, cs + 0.5);
  }
}

function drawPolarOnField(dbg) {
  const h = dbg.histogram;
  if (!h || !$("show-hist").checked) return;
  const [x, y, yaw] = dbg.pose;
  const [px, py] = toScreen(x, y);
  const w = h.sector_width_deg * Math.PI / 180, max = Math.max(1e-9, ...h.values);
  const r0 = radius() * view.s, r1 = r0 + 1.0 * view.s;
  h.values.forEach((v, k) => {
    const a = yaw + k * w;
    const free = h.threshold != null && v <= h.threshold;
    ctx.fillStyle = k === h.chosen ? "rgba(20,140,60,0.75)" : free ? "rgba(20,140,60,0.12)" : "rgba(160,60,200,0.35)";
    const rr = r0 + (r1 - r0) * (free ? 0.15 : v / max);
    ctx.beginPath(); ctx.moveTo(px, py);
    ctx.arc(px, py, k === h.chosen ? r1 : rr, -(a + w / 2), -(a - w / 2));
    ctx.closePath(); ctx.fill();
  });
}

function drawRoute(dbg) {
  if (!$("show-route").checked) return;
  const pts = dbg.route || (dbg.goal ? [dbg.pose.slice(0, 2), dbg.goal] : null);
  if (!pts || pts.length < 2) return;
  ctx.strokeStyle = "rgba(20,110,200,0.9)"; ctx.lineWidth = 2; ctx.setLineDash(dbg.route ? [] : [6, 4]);
  ctx.beginPath();
  pts.forEach(([x, y], i) => { const [p, q] = toScreen(x, y); i ? ctx.lineTo(p, q) : ctx.moveTo(p, q); });
  ctx.stroke(); ctx.setLineDash([]);
}

function drawRobot(r, now) {
  const c = robotColour(r), R = radius() * view.s;
  const [px, py] = toScreen(r.x_m, r.y_m);
  // fading trail
  const tr = r.trail || [];
  ctx.lineWidth = 2; ctx.strokeStyle = c;
  for (let i = 1; i < tr.length; i++) {
    const age = now == null ? 0 : now - tr[i][2];
    ctx.globalAlpha = Math.max(0.05, 0.8 * (1 - age / 8));
    const [a, b] = toScreen(tr[i - 1][0], tr[i - 1][1]), [d, e] = toScreen(tr[i][0], tr[i][1]);
    ctx.beginPath(); ctx.moveTo(a, b); ctx.lineTo(d, e); ctx.stroke();
  }
  ctx.globalAlpha = 1;
  // IR rays as measured (from the rim; dotted to d_max when nothing is seen)
  const rp = (scenario && scenario.robot_params) || {};
  const n = (r.ir_m || []).length, sp = rp.ir_spacing_rad || (40 * Math.PI / 180), dmax = rp.ir_max_range_m || 2;
  for (let i = 0; i < n; i++) {
    const a = r.yaw_rad + i * sp, d = r.ir_m[i];
    const sx = r.x_m + radius() * Math.cos(a), sy = r.y_m + radius() * Math.sin(a);
    const len = d == null ? dmax : d;
    const [p, q] = toScreen(sx, sy), [u, v] = toScreen(sx + len * Math.cos(a), sy + len * Math.sin(a));
    ctx.strokeStyle = d == null ? "rgba(120,120,120,0.18)" : "rgba(230,110,0,0.85)";
    ctx.lineWidth = d == null ? 1 : 1.5; ctx.setLineDash(d == null ? [2, 4] : []);
    ctx.beginPath(); ctx.moveTo(p, q); ctx.lineTo(u, v); ctx.stroke();
    if (d != null) { ctx.fillStyle = "rgba(230,110,0,0.9)"; ctx.fillRect(u - 2, v - 2, 4, 4); }
  }
  ctx.setLineDash([]);
  // goal, tied to its robot by a thin line in its colour
  if (r.goal) {
    const [gx, gy] = toScreen(r.goal[0], r.goal[1]);
    ctx.strokeStyle = c; ctx.globalAlpha = 0.35; ctx.lineWidth = 1; ctx.setLineDash([3, 5]);
    ctx.beginPath(); ctx.moveTo(px, py); ctx.lineTo(gx, gy); ctx.stroke(); ctx.setLineDash([]);
    ctx.globalAlpha = 1; ctx.lineWidth = 2.5;
    ctx.beginPath(); ctx.moveTo(gx - 6, gy - 6); ctx.lineTo(gx + 6, gy + 6);
    ctx.moveTo(gx - 6, gy + 6); ctx.lineTo(gx + 6, gy - 6); ctx.stroke();
    ctx.fillStyle = c; ctx.font = "10px system-ui"; ctx.textAlign = "left";
    ctx.fillText(r.id, gx + 7, gy - 5);
  }
  // footprint and heading
  ctx.fillStyle = c; ctx.globalAlpha = r.navigated === false ? 0.6 : 0.85;
  ctx.beginPath(); ctx.arc(px, py, R, 0, 2 * Math.PI); ctx.fill(); ctx.globalAlpha = 1;
  ctx.strokeStyle = r.id === selected ? "#111" : "#fff"; ctx.lineWidth = r.id === selected ? 3 : 1.5;
  ctx.stroke();
  ctx.beginPath(); ctx.moveTo(px, py);
  ctx.lineTo(px + R * Math.cos(r.yaw_rad), py - R * Math.sin(r.yaw_rad));
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 2.5; ctx.stroke();
  ctx.fillStyle = "#111"; ctx.font = "bold 11px system-ui"; ctx.textAlign = "center";
  ctx.fillText(r.id, px, py - R - 4);
}

function drawContacts(now) {
  for (const c of (state && state.contacts) || []) {
    const age = now == null ? 0 : now - c.time_s;
    const blink = Math.floor(performance.now() / 150) % 2 === 0;
    const [px, py] = toScreen(c.x_m, c.y_m);
    ctx.strokeStyle = `rgba(220,0,0,${Math.max(0.2, 1 - age)})`; ctx.lineWidth = blink ? 4 : 2;
    ctx.beginPath(); ctx.arc(px, py, radius() * view.s * (1.4 + age), 0, 2 * Math.PI); ctx.stroke();
  }
}

function drawHistogramPanel(dbg) {
  hctx.clearRect(0, 0, hist.width, hist.height);
  hctx.font = "11px system-ui"; hctx.fillStyle = "#667";
  const h = dbg && dbg.histogram;
  if (!h) {
    const why = !selected ? "select a robot" : dbg ? "this planner has no polar histogram"
      : `waiting for ${selected}'s nav/debug…`;
    hctx.fillText(why, 8, 16);
    return;
  }
  const n = h.values.length, max = Math.max(1e-9, ...h.values, h.threshold || 0);
  const W = hist.width - 30, H = hist.height - 34, x0 = 26, y0 = 8;
  hctx.strokeStyle = "#ccd"; hctx.strokeRect(x0, y0, W, H);
  h.values.forEach((v, k) => {
    const bw = W / n, bh = (H * v) / max;
    hctx.fillStyle = k === h.chosen ? "#148c3c" : (h.threshold != null && v <= h.threshold) ? "#9fd3ae" : "#a25ec8";
    hctx.fillRect(x0 + k * bw, y0 + H - bh, Math.max(1, bw - 0.5), bh);
  });
  if (h.threshold != null) {
    const ty = y0 + H - (H * h.threshold) / max;
    hctx.strokeStyle = "#148c3c"; hctx.setLineDash([4, 3]);
    hctx.beginPath(); hctx.moveTo(x0, ty); hctx.lineTo(x0 + W, ty); hctx.stroke(); hctx.setLineDash([]);
  }
  hctx.fillStyle = "#445"; hctx.textAlign = "center";
  for (const deg of [0, 90, 180, 270]) hctx.fillText(`${deg}°`, x0 + (W * deg) / 360, y0 + H + 12);
  hctx.fillText("sector angle from the heading (°); h' (eq. 12)", x0 + W / 2, y0 + H + 24);
  hctx.textAlign = "left";
}

function draw() {
  fit();
  ctx.setTransform(devicePixelRatio, 0, 0, devicePixelRatio, 0, 0);
  ctx.clearRect(0, 0, canvas.clientWidth, canvas.clientHeight);
  drawAxes();
  drawStatic();
  if (!state) return;
  const now = state.clock ? state.clock.time_s : null;
  const dbg = state.debug && state.debug.robot === selected ? state.debug : null;
  if (dbg) { drawGrid(dbg); drawPolarOnField(dbg); drawRoute(dbg); }
  for (const r of state.robots) drawRobot(r, now);
  drawContacts(now);
  drawHistogramPanel(dbg);
}

function fmt(x, d = 2) { return x == null ? "—" : Number(x).toFixed(d); }

function renderPanel() {
  const s = state;
  $("scenario-name").textContent = scenario ? scenario.name : "—";
  const c = s.clock;
  const dur = (c && c.duration_s) || (scenario && scenario.duration_s);
  $("clock").textContent = c ? `t = ${fmt(c.time_s, 2)} s${dur ? ` / ${dur} s` : ""}` : "t = —";
  $("rtf").textContent = s.rtf == null ? "RTF —" : `RTF ×${fmt(s.rtf, 2)}`;
  $("mode").textContent = c ? `${c.mode}${c.running === false ? " · ended" : ""}` : "";
  $("match").textContent = c && c.match_id ? `match ${c.match_id}` : "";
  $("robot-count").textContent = `${s.robots.length} robot${s.robots.length === 1 ? "" : "s"}`;
  // score
  const sc = s.score;
  if (sc) {
    const teams = Object.entries(sc.teams || {}).map(([t, p]) => `<tr><td>${t}</td><td>${fmt(p)}</td></tr>`).join("");
    const robots = Object.values(sc.robots || {}).map((r) =>
      `<tr><td><span class="swatch" style="background:${robotColour({ id: r.robot })}"></span>${r.robot}</td>` +
      `<td>${r.arrived ? "✔ " + fmt(r.arrival_time_s, 1) + " s" : "—"}</td><td>${r.fouls}</td><td>${r.collisions}</td><td>${fmt(r.points)}</td></tr>`).join("");
    $("score").innerHTML = `<table id="score-teams"><tr><th>team</th><th>points</th></tr>${teams}</table>` +
      `<table id="score-robots"><tr><th>robot</th><th>arrived</th><th>fouls</th><th>coll.</th><th>points</th></tr>${robots}</table>` +
      `<div>${sc.events} events${sc.finished ? " · finished" : ""}</div>`;
  }
  $("events").innerHTML = s.events.slice().reverse().map((e) =>
    `<li>${fmt(e.time_s, 1)} s <b>${e.kind}</b> ${e.robots.join(", ")}</li>`).join("");
  // robots list
  const ids = s.robots.map((r) => r.id).join(",");
  const ul = $("robots");
  if (ul.dataset.ids !== ids) {
    ul.dataset.ids = ids;
    ul.innerHTML = s.robots.map((r) => `<li data-id="${r.id}"><span class="swatch" style="background:${robotColour(r)}"></span>${r.id}</li>`).join("");
  }
  for (const li of ul.children) li.classList.toggle("sel", li.dataset.id === selected);
  $("sel-id").textContent = selected || "—";
  const st = s.status, dbg = s.debug;
  $("sel-status").textContent = selected && (st || dbg)
    ? `${(st && st.planner) || (dbg && dbg.planner)} · mode ${(st && st.mode) || (dbg && dbg.mode)}` +
      (st ? ` · CV_risk ${fmt(st.cv_risk)} · |F| ${fmt(st.f_total)}` : "")
    : "";
  // playback
  const pb = s.playback;
  $("playback").hidden = !pb;
  if (pb) {
    $("play").textContent = pb.playing ? "pause" : "play";
    if (!sliding) $("slider").value = pb.duration_s ? Math.round((1000 * pb.position_s) / pb.duration_s) : 0;
    $("pos").textContent = `${fmt(pb.position_s, 1)} / ${fmt(pb.duration_s, 1)} s`;
  }
  $("link").textContent = s.live ? `live · ${s.field}` : `recording · ${pb ? pb.name.split("/").slice(-2).join("/") : ""}`;
}

function send(msg) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(msg)); }

function select(id) {
  selected = id;
  send({ type: "select", robot: id });
}

function robotAt(x, y) {
  let best = null, bd = Infinity;
  for (const r of (state && state.robots) || []) {
    const d = Math.hypot(r.x_m - x, r.y_m - y);
    if (d < bd) { bd = d; best = r; }
  }
  return best && bd <= Math.max(radius() * 1.5, 12 / view.s) ? best : null;
}

canvas.addEventListener("click", (ev) => {
  const rect = canvas.getBoundingClientRect();
  const [x, y] = toWorld(ev.clientX - rect.left, ev.clientY - rect.top);
  const hit = robotAt(x, y);
  if (hit) { select(hit.id); return; }
  if (!selected) { setGoalStatus("click a robot first", ""); return; }
  setGoalStatus(`goal for ${selected} at (${fmt(x)}, ${fmt(y)}) sent…`, "");
  send({ type: "goal", robot: selected, x_m: Math.round(x * 1000) / 1000, y_m: Math.round(y * 1000) / 1000 });
});

$("robots").addEventListener("click", (ev) => {
  const li = ev.target.closest("li");
  if (li) select(li.dataset.id);
});

function setGoalStatus(text, cls) {
  const el = $("goal-status");
  el.textContent = text;
  el.className = cls;
}

let sliding = false;
$("slider").addEventListener("input", () => { sliding = true; });
$("slider").addEventListener("change", () => {
  sliding = false;
  const pb = state && state.playback;
  if (pb) send({ type: "seek", t_s: (pb.duration_s * $("slider").value) / 1000 });
});
$("play").addEventListener("click", () => {
  const pb = state && state.playback;
  send({ type: pb && pb.playing ? "pause" : "play" });
});
$("speed").addEventListener("change", () => send({ type: "speed", x: Number($("speed").value) }));

function connect() {
  ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  ws.onopen = () => { if (selected) send({ type: "select", robot: selected }); };
  ws.onmessage = (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === "scenario") {
      scenario = msg.scenario;
      palette = makePalette(scenario);
    } else if (msg.type === "state") {
      state = msg;
      renderPanel();
    } else if (msg.type === "goal_result") {
      setGoalStatus(msg.message, msg.ok ? "ok" : "refused");
    }
  };
  ws.onclose = () => { $("link").textContent = "disconnected — retrying"; setTimeout(connect, 1000); };
}

function frame() { draw(); requestAnimationFrame(frame); }

// for scripts and tests: where a field point is on the page, and what is shown
window.fieldConsole = {
  worldToPage(x, y) {
    const rect = canvas.getBoundingClientRect();
    const [px, py] = toScreen(x, y);
    return [rect.left + px, rect.top + py];
  },
  state: () => state,
  scenario: () => scenario,
  selected: () => selected,
};

connect();
requestAnimationFrame(frame);
