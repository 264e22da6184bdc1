// The operator console: draws what the hub pushes over the WebSocket (/ws) and sends the
// operator's requests back. No framework and nothing fetched from elsewhere.
"use strict";

const $ = (id) => document.getElementById(id);
const fleet = {
  objects: new Map(),   // id → world-model object
  robots: new Map(),    // name → robot state (+ alive, link, last_seen_ms)
  trees: new Map(),     // name → mission tree message
  cameras: new Map(),   // name → camera message
};
let me = null;          // signed-in operator
let selected = null;    // robot shown in the robot panel and addressed by default
let question = null;    // my pending question: {robot, candidates}
const goals = new Map();  // command_id → {robot, ids: Set, points: [[x, y]]}
let socket = null;

// ---------- connection ----------

function connect(delay = 500) {
  const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  ws.onopen = () => { socket = ws; setLink(true); if (me) signIn(me.operator, me.password); };
  ws.onclose = () => {
    socket = null; setLink(false);
    setTimeout(() => connect(Math.min(delay * 2, 5000)), delay);
  };
  ws.onmessage = (e) => { try { handle(JSON.parse(e.data)); } catch (err) { console.error(err); } };
}

function send(msg) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(msg));
  else note("error", "not connected to the hub; retrying");
}

function setLink(up) {
  const b = $("link-state");
  b.textContent = up ? "connected" : "disconnected";
  b.className = "badge " + (up ? "online" : "offline");
}

function handle(m) {
  switch (m.type) {
    case "hello":
      $("fleet").textContent = m.fleet;
      $("password").style.display = m.sign_in_needs_password ? "" : "none";
      break;
    case "snapshot":
      fleet.objects.clear(); fleet.robots.clear(); fleet.trees.clear(); fleet.cameras.clear();
      m.objects.forEach((o) => fleet.objects.set(o.id, o));
      m.robots.forEach((r) => fleet.robots.set(r.robot, r));
      m.trees.forEach((t) => fleet.trees.set(t.robot, t));
      m.cameras.forEach((c) => fleet.cameras.set(c.robot, c));
      $("log").replaceChildren();
      m.log.forEach(logLine);
      fit();
      if (!selected && fleet.robots.size) select([...fleet.robots.keys()][0]);
      refresh();
      break;
    case "objects":
      m.objects.forEach((o) => fleet.objects.set(o.id, o));
      m.removed.forEach((id) => fleet.objects.delete(id));
      fit();
      drawMap();
      break;
    case "robot":
      fleet.robots.set(m.robot, m);
      if (!selected) select(m.robot);
      scheduleRoster();
      drawMap();
      break;
    case "tree":
      fleet.trees.set(m.robot, m);
      if (m.robot === selected) drawTree();
      break;
    case "camera":
      fleet.cameras.set(m.robot, m);
      if (m.robot === selected) drawCamera();
      break;
    case "said":
    case "event":
      logLine(m);
      drawMap();
      break;
    case "signed_in":
      $("me").textContent = `signed in as ${m.operator}`;
      $("utterance").disabled = false; $("send").disabled = false;
      $("utterance").placeholder = 'type a command, e.g. "drive to the cone"';
      $("utterance").focus();
      break;
    case "error":
      note("error", m.text);
      break;
  }
}

// ---------- conversation ----------

function li(cls, who, text) {
  const item = document.createElement("li");
  item.className = cls;
  if (who) { const w = document.createElement("span"); w.className = "who"; w.textContent = who; item.append(w); }
  item.append(document.createTextNode(text));
  return item;
}

function append(item) {
  const log = $("log");
  const atEnd = log.scrollTop + log.clientHeight >= log.scrollHeight - 4;
  log.append(item);
  if (atEnd) log.scrollTop = log.scrollHeight;
}

function note(cls, text) { append(li(`reply ${cls}`, "", text)); }

function goalOf(action) {
  const body = Object.values(action || {})[0];
  return body && body.goal ? body.goal : null;
}

function logLine(m) {
  const mine = me && m.operator === me.operator;
  if (m.type === "said") {
    const to = m.robot ? ` → ${m.robot}` : "";
    append(li(`said${mine ? " mine" : ""}`, `${m.operator}${to}:`, ` ${m.text}`));
    const r = m.reply || {};
    switch (r.type) {
      case "dispatched": {
        const g = { robot: r.robot, ids: new Set(), points: [] };
        (r.actions || []).map(goalOf).filter(Boolean).forEach((goal) => {
          g.ids.add(goal.object);
          if (goal.position) g.points.push([goal.position.x, goal.position.y]);
        });
        goals.set(r.command_id, g);
        append(li("reply dispatched", `${r.robot}:`, ` understood: ${r.summary}`));
        if (mine) setQuestion(null);
        break;
      }
      case "question":
        append(li("reply question", `${r.robot}:`, ` ${r.text}`));
        if (mine) setQuestion({ robot: r.robot, candidates: r.candidates });
        break;
      case "not_understood":
        append(li("reply not_understood", "hub:", ` ${r.text}`));
        break;
      default:
        append(li(`reply ${r.type}`, "hub:", ` ${r.text || ""}`));
        if (mine && r.type === "refused") setQuestion(null);
    }
  } else if (m.type === "event") {
    append(li(`event ${m.status}${mine ? " mine" : ""}`, `${m.robot}:`, ` ${m.text}`));
    if (m.final) goals.delete(m.command_id);
  }
}

function setQuestion(q) {
  question = q;
  const box = $("choices");
  box.replaceChildren();
  if (!q) { drawMap(); return; }
  q.candidates.forEach((c, i) => {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = `${i + 1}. ${c.phrase}`;
    b.dataset.object = c.object;
    b.onclick = () => answer(c);
    box.append(b);
  });
  drawMap();
}

function answer(candidate) {
  const q = question;
  setQuestion(null);
  send({ type: "say", text: candidate.phrase, robot: q ? q.robot : selected });
}

function signIn(operator, password) {
  me = { operator, password };
  send({ type: "sign_in", operator, password });
}

$("sign-in").addEventListener("submit", (e) => {
  e.preventDefault();
  signIn($("operator").value.trim(), $("password").value);
});

$("say").addEventListener("submit", (e) => {
  e.preventDefault();
  const text = $("utterance").value.trim();
  if (!text) return;
  send({ type: "say", text, robot: $("addressee").value || null });
  $("utterance").value = "";
});

$("stop-all").onclick = () => send({ type: "stop_all" });

// ---------- roster ----------

let rosterPending = false;
function scheduleRoster() {
  if (rosterPending) return;
  rosterPending = true;
  requestAnimationFrame(() => { rosterPending = false; drawRoster(); });
}

function bar(fraction, low) {
  const b = document.createElement("span");
  b.className = "bar" + (fraction < low ? " low" : "");
  const i = document.createElement("i");
  i.style.width = `${Math.round(Math.max(0, Math.min(1, fraction)) * 100)}%`;
  b.append(i);
  return b;
}

function stale(r) { return !r.alive || r.last_seen_ms == null || r.last_seen_ms > 2000; }

function drawRoster() {
  const body = $("roster").tBodies[0];
  body.replaceChildren();
  const addressee = $("addressee");
  const chosen = addressee.value;
  addressee.replaceChildren(new Option("(by name)", ""));
  for (const [name, r] of [...fleet.robots.entries()].sort()) {
    const tr = document.createElement("tr");
    tr.dataset.robot = name;
    if (name === selected) tr.classList.add("selected");
    if (stale(r)) tr.classList.add("stale");
    const cells = [
      () => `${name}${r.platform && r.platform !== name ? ` (${r.platform})` : ""}`,
      () => { const s = document.createElement("span"); if (r.battery != null) { s.append(bar(r.battery, 0.2), `${Math.round(r.battery * 100)}%`); } return s; },
      () => { const s = document.createElement("span"); s.append(bar(r.link ?? 0, 0.5), `${Math.round((r.link ?? 0) * 100)}%`); return s; },
      () => !r.alive ? "lost" : r.last_seen_ms == null ? "—" : r.last_seen_ms < 1000 ? "now" : `${(r.last_seen_ms / 1000).toFixed(0)} s ago`,
      () => r.mission ? r.mission.status : "idle",
    ];
    for (const c of cells) {
      const td = document.createElement("td");
      const v = c();
      if (typeof v === "string") td.textContent = v; else td.append(v);
      tr.append(td);
    }
    const td = document.createElement("td");
    const stop = document.createElement("button");
    stop.className = "stop"; stop.textContent = "Stop"; stop.title = `stop ${name} now`;
    stop.onclick = (e) => { e.stopPropagation(); send({ type: "stop", robot: name }); };
    td.append(stop); tr.append(td);
    tr.onclick = () => select(name);
    body.append(tr);
    addressee.append(new Option(name, name));
  }
  addressee.value = chosen && fleet.robots.has(chosen) ? chosen : (selected || "");
}

function select(name) {
  selected = name;
  $("selected-name").textContent = name;
  $("addressee").value = name;
  refresh();
}

function refresh() { drawRoster(); drawMap(); drawTree(); drawCamera(); }

// ---------- behavior tree ----------

function treeNode(n) {
  const item = document.createElement("li");
  const st = document.createElement("span");
  st.className = `st ${n.status}`;
  st.textContent = n.status;
  const label = n.name.toLowerCase() === n.kind.toLowerCase() ? n.kind : `${n.kind} ${n.name}`;
  item.append(st, document.createTextNode(label));
  if (n.message) { const w = document.createElement("span"); w.className = "why"; w.textContent = ` — ${n.message}`; item.append(w); }
  if (n.children && n.children.length) {
    const ul = document.createElement("ul");
    n.children.forEach((c) => ul.append(treeNode(c)));
    item.append(ul);
  }
  return item;
}

function drawTree() {
  const box = $("tree");
  box.replaceChildren();
  const t = selected && fleet.trees.get(selected);
  if (!t) { box.textContent = "no mission yet"; return; }
  const head = document.createElement("div");
  head.textContent = `mission ${t.tree.status} · mode ${t.tree.mode} · ${t.tree.ticks} ticks`;
  const ul = document.createElement("ul");
  ul.append(treeNode(t.tree.tree));
  box.append(head, ul);
}

// ---------- camera (first-person view of the detections) ----------

const FOV = Math.PI / 3;  // the simulated camera's field of view (sim-fleet's sensors.rs)
function drawCamera() {
  const c = $("camera"), g = c.getContext("2d");
  const w = c.width, h = c.height, horizon = h * 0.45;
  g.fillStyle = "#a9c7e8"; g.fillRect(0, 0, w, horizon);
  g.fillStyle = "#7d8c6a"; g.fillRect(0, horizon, w, h - horizon);
  const cam = selected && fleet.cameras.get(selected);
  g.font = "12px system-ui"; g.textAlign = "center";
  if (!cam) { g.fillStyle = "#1d232a"; g.fillText("no camera frames yet", w / 2, horizon - 10); return; }
  const p = cam.pose;
  const seen = cam.detections.map((d) => {
    const dx = d.x - p.x, dy = d.y - p.y;
    const forward = dx * Math.cos(p.yaw) + dy * Math.sin(p.yaw);
    const left = -dx * Math.sin(p.yaw) + dy * Math.cos(p.yaw);
    return { d, forward, left };
  }).filter((s) => s.forward > 0.2).sort((a, b) => b.forward - a.forward);
  const focal = (w / 2) / Math.tan(FOV / 2);
  for (const { d, forward, left } of seen) {
    const x = w / 2 - (left / forward) * focal;
    const height = d.person ? 1.7 : d.type === "barrier" ? 1.0 : d.type === "cone" ? 0.7 : 0.9;
    const width = d.size ? Math.max(d.size[0], d.size[1]) : d.person ? 0.5 : 0.5;
    // Close up an object fills the view; keep it a box with its label readable.
    const px = Math.min(w * 0.3, Math.max(4, (width / forward) * focal));
    const ph = Math.min(h * 0.6, Math.max(6, (height / forward) * focal));
    const base = Math.min(h - 4, horizon + (1.0 / forward) * focal * 0.35);
    g.fillStyle = colour(d.color, d.person ? "#f2c14e" : "#8899aa");
    g.strokeStyle = "#1d232a";
    g.fillRect(x - px / 2, base - ph, px, ph); g.strokeRect(x - px / 2, base - ph, px, ph);
    g.fillStyle = "#10151a";
    g.fillText(`${d.person ? "person" : d.type} ${forward.toFixed(1)} m`, x, base - ph - 4);
  }
  g.textAlign = "left"; g.fillStyle = "#10151a";
  g.fillText(`${selected}: ${seen.length} in view`, 6, 14);
}

function colour(name, fallback) {
  const known = { orange: "#f28c28", blue: "#2f6fd0", red: "#d64545", black: "#2b2b2b", gray: "#8a8f96", grey: "#8a8f96", green: "#3f9b4b", yellow: "#e8c547", white: "#f4f4f4", brown: "#8b5a2b" };
  return (name && known[name]) || fallback;
}

// ---------- map ----------

const canvas = $("map"), ctx = canvas.getContext("2d");
let view = { x: 10, y: 0, scale: 20 };  // world point at the canvas centre, px per metre
let userMoved = false;   // the operator panned or zoomed: leave the view alone

function fit() {
  if (userMoved) return;
  const pts = [];
  for (const o of fleet.objects.values()) {
    if (o.category === "region" || o.category === "person") continue;
    pts.push([o.x, o.y]);
  }
  for (const r of fleet.robots.values()) if (r.pose) pts.push([r.pose.x, r.pose.y]);
  if (pts.length < 2) return;
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
  const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const r = canvas.getBoundingClientRect();
  view.x = (x0 + x1) / 2; view.y = (y0 + y1) / 2;
  view.scale = Math.max(4, Math.min(80, 0.85 * Math.min(r.width / Math.max(4, x1 - x0 + 4), r.height / Math.max(4, y1 - y0 + 4))));
}

function toScreen(x, y) {
  return [canvas.width / devicePixelRatio / 2 + (x - view.x) * view.scale,
          canvas.height / devicePixelRatio / 2 - (y - view.y) * view.scale];
}
function toWorld(sx, sy) {
  return [view.x + (sx - canvas.width / devicePixelRatio / 2) / view.scale,
          view.y - (sy - canvas.height / devicePixelRatio / 2) / view.scale];
}

const REGION_FILL = { road: "#c5c8cc", grass: "#cfe6bf", building: "#b8a58f", sidewalk: "#dedbd2", parking: "#d4d6d9", water: "#b3d4f0" };

function objectStale(o) {
  return o.source.startsWith("robot") && Date.now() - o.updated_unix_ms > 15000;
}

let drawPending = false;
function drawMap() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => { drawPending = false; paint(); });
}

function paint() {
  const r = canvas.getBoundingClientRect();
  const dpr = devicePixelRatio || 1;
  if (canvas.width !== Math.round(r.width * dpr) || canvas.height !== Math.round(r.height * dpr)) {
    canvas.width = Math.round(r.width * dpr); canvas.height = Math.round(r.height * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#e9ecdf"; ctx.fillRect(0, 0, r.width, r.height);
  const objects = [...fleet.objects.values()];
  // Regions first, then everything on them.
  for (const o of objects.filter((o) => o.category === "region")) {
    const poly = o.geometry && o.geometry.polygon;
    if (!poly) continue;
    ctx.beginPath();
    poly.forEach(([x, y], i) => { const [sx, sy] = toScreen(x, y); i ? ctx.lineTo(sx, sy) : ctx.moveTo(sx, sy); });
    ctx.closePath();
    ctx.fillStyle = REGION_FILL[o.object_type] || "#dfe3e8"; ctx.fill();
    ctx.strokeStyle = "rgba(0,0,0,.15)"; ctx.stroke();
    if (o.label || o.object_type === "building") {
      const [sx, sy] = toScreen(o.x, o.y);
      ctx.fillStyle = "rgba(30,35,40,.55)"; ctx.font = "11px system-ui"; ctx.textAlign = "center";
      ctx.fillText(o.label || o.object_type, sx, sy);
    }
  }
  drawGrid(r);
  // Planned paths under the robots.
  for (const rb of fleet.robots.values()) {
    if (!rb.path || rb.path.length < 2) continue;
    ctx.beginPath();
    rb.path.forEach(([x, y], i) => { const [sx, sy] = toScreen(x, y); i ? ctx.lineTo(sx, sy) : ctx.moveTo(sx, sy); });
    ctx.strokeStyle = stale(rb) ? "rgba(120,120,120,.5)" : "rgba(11,107,203,.8)";
    ctx.lineWidth = 2; ctx.setLineDash([6, 4]); ctx.stroke(); ctx.setLineDash([]); ctx.lineWidth = 1;
  }
  const goalIds = new Set(), goalPoints = [];
  for (const g of goals.values()) { g.ids.forEach((id) => goalIds.add(id)); goalPoints.push(...g.points); }
  const candidateIndex = new Map();
  if (question) question.candidates.forEach((c, i) => candidateIndex.set(c.object, i + 1));
  for (const o of objects.filter((o) => o.category !== "region")) {
    const [sx, sy] = toScreen(o.x, o.y);
    ctx.globalAlpha = objectStale(o) ? 0.35 : 1;
    drawObject(o, sx, sy);
    ctx.globalAlpha = 1;
    if (goalIds.has(o.id)) ring(sx, sy, "#1e9e5a", "");
    if (candidateIndex.has(o.id)) ring(sx, sy, "#e0a100", String(candidateIndex.get(o.id)));
  }
  for (const [x, y] of goalPoints) { const [sx, sy] = toScreen(x, y); cross(sx, sy, "#1e9e5a"); }
  for (const [name, rb] of fleet.robots) if (rb.pose) drawRobot(name, rb);
  drawLegend();
}

function drawGrid(r) {
  // A scale bar: 5 or 10 m, whichever fits.
  const metres = view.scale > 25 ? 5 : view.scale > 8 ? 10 : 50;
  const px = metres * view.scale;
  ctx.strokeStyle = "#1d232a"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(12, r.height - 24); ctx.lineTo(12 + px, r.height - 24); ctx.stroke();
  ctx.lineWidth = 1; ctx.fillStyle = "#1d232a"; ctx.font = "11px system-ui"; ctx.textAlign = "left";
  ctx.fillText(`${metres} m`, 14, r.height - 28);
  ctx.fillText("N ↑", r.width - 34, r.height - 12);
}

function drawObject(o, x, y) {
  const s = view.scale;
  const size = o.geometry && o.geometry.box ? o.geometry.box : [0.5, 0.5];
  const len = Math.max(6, size[0] * s), wid = Math.max(6, size[1] * s);
  ctx.save(); ctx.translate(x, y);
  ctx.strokeStyle = "#1d232a"; ctx.lineWidth = 1;
  const fill = colour(o.color, "#7b8794");
  switch (o.category === "person" ? "person" : o.category === "waypoint" ? "waypoint" : o.object_type) {
    case "waypoint":
      ctx.fillStyle = "#6c3fc7";
      ctx.beginPath(); ctx.moveTo(0, -7); ctx.lineTo(7, 0); ctx.lineTo(0, 7); ctx.lineTo(-7, 0); ctx.closePath(); ctx.fill();
      break;
    case "person":
      ctx.fillStyle = "#f2c14e"; ctx.beginPath(); ctx.arc(0, 0, Math.max(5, 0.3 * s), 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = "#1d232a"; ctx.beginPath(); ctx.arc(0, -1, 2, 0, 2 * Math.PI); ctx.fill();
      break;
    case "cone":
      ctx.fillStyle = colour(o.color, "#f28c28");
      ctx.beginPath(); ctx.moveTo(0, -wid * 0.7); ctx.lineTo(len * 0.6, wid * 0.5); ctx.lineTo(-len * 0.6, wid * 0.5); ctx.closePath(); ctx.fill(); ctx.stroke();
      break;
    case "barrel": case "drum":
      ctx.fillStyle = fill; ctx.beginPath(); ctx.arc(0, 0, len / 2, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.beginPath(); ctx.arc(0, 0, len / 4, 0, 2 * Math.PI); ctx.stroke();
      break;
    case "doorway":
      ctx.rotate(-o.yaw); ctx.fillStyle = "#5d4037"; ctx.fillRect(-len / 2, -3, len, 6);
      break;
    default:
      ctx.rotate(-o.yaw); ctx.fillStyle = fill; ctx.fillRect(-len / 2, -wid / 2, len, wid); ctx.strokeRect(-len / 2, -wid / 2, len, wid);
  }
  ctx.restore();
  const name = o.label || (o.category === "person" ? "person" : o.object_type.replaceAll("-", " "));
  ctx.fillStyle = "#1d232a"; ctx.font = "11px system-ui"; ctx.textAlign = "center";
  ctx.fillText(name, x, y - Math.max(9, wid / 2 + 4));
}

function drawRobot(name, rb) {
  const [x, y] = toScreen(rb.pose.x, rb.pose.y);
  const s = Math.max(10, 0.9 * view.scale);
  ctx.save(); ctx.translate(x, y); ctx.rotate(-rb.pose.yaw);
  ctx.fillStyle = stale(rb) ? "#9aa5b1" : name === selected ? "#0b6bcb" : "#2d3a4a";
  ctx.strokeStyle = "white"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(s * 0.7, 0); ctx.lineTo(-s * 0.5, s * 0.45); ctx.lineTo(-s * 0.3, 0); ctx.lineTo(-s * 0.5, -s * 0.45); ctx.closePath();
  ctx.fill(); ctx.stroke(); ctx.restore();
  ctx.fillStyle = stale(rb) ? "#7b8794" : "#0b3d73"; ctx.font = "bold 12px system-ui"; ctx.textAlign = "left";
  ctx.fillText(stale(rb) ? `${name} (lost)` : name, x + s * 0.7, y + s * 0.7);
}

function ring(x, y, colourName, label) {
  ctx.strokeStyle = colourName; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.arc(x, y, Math.max(12, 0.8 * view.scale), 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = 1;
  if (label) {
    ctx.fillStyle = colourName; ctx.beginPath(); ctx.arc(x + 12, y - 12, 8, 0, 2 * Math.PI); ctx.fill();
    ctx.fillStyle = "white"; ctx.font = "bold 11px system-ui"; ctx.textAlign = "center"; ctx.fillText(label, x + 12, y - 8);
  }
}

function cross(x, y, c) {
  ctx.strokeStyle = c; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(x - 6, y - 6); ctx.lineTo(x + 6, y + 6); ctx.moveTo(x + 6, y - 6); ctx.lineTo(x - 6, y + 6); ctx.stroke(); ctx.lineWidth = 1;
}

function drawLegend() {
  const robots = fleet.robots.size, objects = [...fleet.objects.values()].filter((o) => o.category === "object").length;
  $("legend").textContent = `${robots} robots · ${objects} objects · ${[...fleet.objects.values()].filter((o) => o.category === "person").length} people`;
}

// Pan, zoom, click.
let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.offsetX, y: e.offsetY, moved: false }; });
canvas.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
  if (drag.moved) { userMoved = true; view.x -= dx / view.scale; view.y += dy / view.scale; drag.x = e.offsetX; drag.y = e.offsetY; drawMap(); }
});
canvas.addEventListener("mouseup", (e) => {
  const d = drag; drag = null;
  if (d && !d.moved) click(e.offsetX, e.offsetY);
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  userMoved = true;
  const [wx, wy] = toWorld(e.offsetX, e.offsetY);
  view.scale = Math.max(2, Math.min(200, view.scale * Math.exp(-e.deltaY * 0.0015)));
  const [nx, ny] = toWorld(e.offsetX, e.offsetY);
  view.x += wx - nx; view.y += wy - ny;
  drawMap();
}, { passive: false });
window.addEventListener("resize", drawMap);

function nearest(sx, sy, within) {
  let best = null, bestD = within;
  for (const o of fleet.objects.values()) {
    if (o.category === "region") continue;
    const [x, y] = toScreen(o.x, o.y);
    const d = Math.hypot(x - sx, y - sy);
    if (d < bestD) { best = { kind: "object", o }; bestD = d; }
  }
  for (const [name, rb] of fleet.robots) {
    if (!rb.pose) continue;
    const [x, y] = toScreen(rb.pose.x, rb.pose.y);
    const d = Math.hypot(x - sx, y - sy);
    if (d < bestD) { best = { kind: "robot", name }; bestD = d; }
  }
  return best;
}

function click(sx, sy) {
  const hit = nearest(sx, sy, 16);
  if (!hit) return;
  if (hit.kind === "robot") { select(hit.name); return; }
  const o = hit.o;
  if (question) {
    const c = question.candidates.find((c) => c.object === o.id);
    if (c) { answer(c); return; }
  }
  // Fill in a reference: what the object is called, for the operator to build on.
  const name = o.label || `the ${o.color && o.category === "object" ? o.color + " " : ""}${o.object_type.replaceAll("-", " ")}`;
  const input = $("utterance");
  input.value = input.value ? `${input.value.replace(/\s+$/, "")} ${name}` : name;
  input.focus();
}

// Stale greying and "last seen" move with time even when nothing arrives.
setInterval(() => {
  for (const rb of fleet.robots.values()) if (rb.last_seen_ms != null) rb.last_seen_ms += 1000;
  scheduleRoster(); drawMap();
}, 1000);

connect();
