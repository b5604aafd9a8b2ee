// cmdash view: steps through a log's frames (or follows a live stream) and draws each layer.
// Data comes from the local server's /api/meta and /api/frame/<k> (the log's messages as they are);
// every layer is drawn by one function below, only when its channel is in the log, and a checkbox
// hides or shows it. Field frame: mm, x towards the yellow goal, y left; image: px, v down.
"use strict";

const LAYERS = [
  // [name, label, topics it needs (any one present enables it)]
  ["percepts", "percepts (image)", ["/vision/percepts"]],
  ["truth_percepts", "truth (image)", ["/truth/percepts"]],
  ["field_percepts", "percepts (field)", ["/vision/percepts"]],
  ["estimate", "pose + ellipse", ["/localization/estimate"]],
  ["samples", "samples", ["/localization/samples"]],
  ["truth", "truth pose", ["/truth/pose"]],
  ["odometry", "odometry", ["/odometry"]],
  ["camera_view", "camera view", ["/camera/info"]],
  ["hypotheses", "ball hypotheses", ["/world"]],
  ["players", "teammates, opponents", ["/world"]],
  ["debug", "debug text", ["/debug/text"]],
];
const SOURCE_COLORS = { vision: "#ff8c00", possession: "#e03030", kick: "#b050ff", kick_failed: "#8b5a2b",
                        game_manager: "#aaaaaa", teammate: "#30d0e0" };
const IMG_SCALE = 2;
const CACHE_MAX = 96;

const V = window.cmdashView = {
  meta: null, k: 0, n: 0, playing: false, data: null, ready: false, drawn: {},
  shown: {}, cache: new Map(), lastStepMs: null, anchor: null,
};

function $(id) { return document.getElementById(id); }

async function getJSON(url) {
  const r = await fetch(url, { cache: "no-store" });
  if (!r.ok) throw new Error(`${url}: ${r.status}`);
  return r.json();
}

async function frame(k) {
  if (V.cache.has(k)) return V.cache.get(k);
  const f = await getJSON(`/api/frame/${k}`);
  remember(f);
  return f;
}

function remember(f) {
  V.cache.set(f.index, f);
  while (V.cache.size > CACHE_MAX) V.cache.delete(V.cache.keys().next().value);
}

// --- geometry

function fieldToCanvas(x, y) {
  const f = V.meta.field, c = $("field");
  const L = f.field_length / 2 + f.carpet_margin + 100, W = f.field_width / 2 + f.carpet_margin + 100;
  const s = Math.min(c.width / (2 * L), c.height / (2 * W));
  return [c.width / 2 + x * s, c.height / 2 - y * s, s];
}

function robotToField(pose, p) {  // a robot-frame point [x, y] (mm) through pose [x, y, theta]
  const c = Math.cos(pose[2]), s = Math.sin(pose[2]);
  return [pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]];
}

function relative(a, b) {  // pose b in a's frame
  const c = Math.cos(a[2]), s = Math.sin(a[2]), dx = b[0] - a[0], dy = b[1] - a[1];
  return [c * dx + s * dy, -s * dx + c * dy, Math.atan2(Math.sin(b[2] - a[2]), Math.cos(b[2] - a[2]))];
}

function compose(a, d) { const p = robotToField(a, d); return [p[0], p[1], a[2] + d[2]]; }

// The pose the robot-frame layers (percepts, camera view) are placed at: the estimate, else the truth,
// else odometry anchored at the first frame's truth (or at the origin).
function placement(m) {
  if (m["/localization/estimate"]) return ["estimate", m["/localization/estimate"].pose];
  if (m["/truth/pose"] && m["/truth/pose"].pose) return ["truth", m["/truth/pose"].pose];
  const od = odometryPose(m);
  return od ? ["odometry", od] : [null, null];
}

function odometryPose(m) {
  if (!m["/odometry"] || !V.anchor) return null;
  return compose(V.anchor.pose, relative(V.anchor.odometry, m["/odometry"].odometry));
}

// --- drawing primitives

function line(g, a, b, color, width = 1, dash = []) {
  g.save(); g.strokeStyle = color; g.lineWidth = width; g.setLineDash(dash);
  g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke(); g.restore();
}

function circle(g, p, r, color, fill = false, width = 1) {
  g.save(); g.beginPath(); g.arc(p[0], p[1], r, 0, 2 * Math.PI);
  if (fill) { g.fillStyle = color; g.fill(); } else { g.strokeStyle = color; g.lineWidth = width; g.stroke(); }
  g.restore();
}

function robotMarker(g, pose, color, width = 2) {  // a circle with a heading tick, field frame
  const [u, v, s] = fieldToCanvas(pose[0], pose[1]);
  const r = Math.max(5, 90 * s);
  circle(g, [u, v], r, color, false, width);
  circle(g, [u, v], 3, color, true);  // a solid centre: the drawn position, pixel-exact for readers
  line(g, [u, v], [u + 2 * r * Math.cos(pose[2]), v - 2 * r * Math.sin(pose[2])], color, width);
  return [u, v];
}

function ellipse(g, pose, cov, color) {  // the 2-sigma ellipse of the xy covariance
  const a = cov[0][0], b = cov[0][1], d = cov[1][1];
  const tr = (a + d) / 2, det = Math.sqrt(Math.max(0, ((a - d) / 2) ** 2 + b * b));
  const l1 = tr + det, l2 = Math.max(0, tr - det), ang = 0.5 * Math.atan2(2 * b, a - d);
  const [u, v, s] = fieldToCanvas(pose[0], pose[1]);
  g.save(); g.strokeStyle = color; g.lineWidth = 1.5; g.beginPath();
  g.ellipse(u, v, Math.max(1, 2 * Math.sqrt(l1) * s), Math.max(1, 2 * Math.sqrt(l2) * s), -ang, 0, 2 * Math.PI);
  g.stroke(); g.restore();
}

function drawImage(canvas, msg) {
  return new Promise((resolve) => {
    const g = canvas.getContext("2d");
    if (!msg) { g.fillStyle = "#000"; g.fillRect(0, 0, canvas.width, canvas.height); return resolve(); }
    const im = new Image();
    im.onload = () => { g.imageSmoothingEnabled = false; g.drawImage(im, 0, 0, canvas.width, canvas.height); resolve(); };
    im.onerror = () => resolve();
    im.src = `data:image/${msg.format};base64,${msg.data}`;
  });
}

// --- layers on the images (image px scaled by IMG_SCALE)

function drawPerceptsOnImage(g, p, style) {
  const S = (q) => [q[0] * IMG_SCALE + IMG_SCALE / 2, q[1] * IMG_SCALE + IMG_SCALE / 2];
  const dash = style.dash || [];
  for (const l of p.lines || []) line(g, S(l.image[0]), S(l.image[1]), style.line, 2, dash);
  for (const c of p.corners || []) {
    const q = S(c.image); g.save(); g.fillStyle = style.corner; g.font = "bold 12px sans-serif";
    g.fillRect(q[0] - 3, q[1] - 3, 6, 6); g.fillText(c.type, q[0] + 4, q[1] - 4); g.restore();
  }
  if (p.center_circle) circle(g, S(p.center_circle.image), 7, style.corner, false, 2);
  for (const r of p.robots || []) {
    const a = S([r.bbox[0], r.bbox[1]]), b = S([r.bbox[2], r.bbox[3]]);
    g.save(); g.strokeStyle = r.team === "red" ? "#ff4040" : "#4060ff"; g.lineWidth = 2; g.setLineDash(dash);
    g.strokeRect(a[0] - 1, a[1] - 1, b[0] - a[0] + 2, b[1] - a[1] + 2); g.restore();
  }
  if (p.ball) circle(g, S(p.ball.image), Math.max(3, p.ball.radius_px * IMG_SCALE), style.ball, false, 2);
  for (const go of p.goals || []) for (const post of go.posts || []) if (post.image) circle(g, S(post.image), 5, go.color || "#ff0", false, 2);
  for (const be of p.beacons || []) if (be.image) circle(g, S(be.image), 6, "#f6c", false, 2);
}

const IMAGE_STYLE = { line: "#ff00ff", corner: "#00ffff", ball: "#ffff00" };
const TRUTH_IMAGE_STYLE = { line: "#00ff00", corner: "#00ff00", ball: "#00ff00", dash: [4, 3] };

// --- layers on the top-down field

function drawField(g) {
  const f = V.meta.field, c = $("field");
  g.fillStyle = "#1d6b2e"; g.fillRect(0, 0, c.width, c.height);
  const cl = f.field_length / 2 + f.carpet_margin, cw = f.field_width / 2 + f.carpet_margin;
  const a = fieldToCanvas(-cl, cw), b = fieldToCanvas(cl, -cw);
  g.fillStyle = "#2a8a3e"; g.fillRect(a[0], a[1], b[0] - a[0], b[1] - a[1]);
  for (const l of f.lines) line(g, fieldToCanvas(...l.start), fieldToCanvas(...l.end), "#fff", 1.5);
  for (const arc of f.arcs) {
    const [u, v, s] = fieldToCanvas(...arc.center);
    g.save(); g.strokeStyle = "#fff"; g.lineWidth = 1.5; g.beginPath();
    g.arc(u, v, arc.radius * s, -arc.end_angle, -arc.start_angle); g.stroke(); g.restore();
  }
  for (const go of f.goals) {
    const m = go.mouth_center, hw = f.goal.width / 2, d = f.goal.depth * go.inward[0];
    const p = fieldToCanvas(m[0], m[1] + hw), q = fieldToCanvas(m[0] + d, m[1] - hw);
    g.fillStyle = go.color === "yellow" ? "#f0e020" : "#5abefa";
    g.fillRect(Math.min(p[0], q[0]), p[1], Math.abs(q[0] - p[0]), q[1] - p[1]);
  }
  for (const be of f.beacons) {
    const [u, v] = fieldToCanvas(...be.position);
    circle(g, [u, v], 5, be.bands[0] === "pink" ? "#f6c" : (be.bands[0] === "yellow" ? "#f0e020" : "#5abefa"), true);
    circle(g, [u, v], 3, be.bands[1] === "pink" ? "#f6c" : (be.bands[1] === "yellow" ? "#f0e020" : "#5abefa"), true);
  }
}

function drawCameraView(g, m, pose) {
  const cam = m["/camera/info"];
  if (!cam || !pose || !cam.footprint.length) return;
  const t = [cam.T_robot_camera[0][3], cam.T_robot_camera[1][3]];
  const pts = [t, ...cam.footprint].map((p) => fieldToCanvas(...robotToField(pose, p)));
  g.save(); g.fillStyle = "rgba(255,255,160,0.18)"; g.strokeStyle = "rgba(255,255,160,0.7)"; g.beginPath();
  g.moveTo(pts[0][0], pts[0][1]); for (const p of pts.slice(1)) g.lineTo(p[0], p[1]); g.closePath();
  g.fill(); g.stroke(); g.restore();
}

function drawPerceptsOnField(g, p, pose) {
  if (!pose) return;
  const F = (q) => fieldToCanvas(...robotToField(pose, q));
  for (const l of p.lines || []) if (l.robot) line(g, F(l.robot[0]), F(l.robot[1]), "#ff00ff", 2);
  for (const c of p.corners || []) if (c.robot) { const q = F(c.robot); g.fillStyle = "#00ffff"; g.fillRect(q[0] - 3, q[1] - 3, 6, 6); }
  if (p.center_circle && p.center_circle.robot) circle(g, F(p.center_circle.robot), 5, "#00ffff", false, 2);
  for (const r of p.robots || []) if (r.robot) circle(g, F(r.robot), 6, r.team === "red" ? "#ff4040" : "#4060ff", true);
  if (p.ball && p.ball.robot) circle(g, F(p.ball.robot), 4, "#ffff00", true);
}

function drawSamples(g, s) {
  for (const q of s.samples) {
    const [u, v] = fieldToCanvas(q[0], q[1]);
    line(g, [u, v], [u + 6 * Math.cos(q[2]), v - 6 * Math.sin(q[2])], "rgba(255,255,255,0.6)", 1);
  }
}

function drawHypotheses(g, w) {
  for (const h of w.hypotheses || []) {
    const [u, v] = fieldToCanvas(h.state[0], h.state[1]);
    const chosen = w.ball && w.ball.hypothesis === h.id;
    circle(g, [u, v], chosen ? 6 : 4, SOURCE_COLORS[h.source] || "#fff", true);
    if (chosen) circle(g, [u, v], 9, "#fff", false, 1.5);
  }
}

function drawPlayers(g, w) {
  for (const o of w.opponents || []) { const [u, v] = fieldToCanvas(...o.field); circle(g, [u, v], 7, "#4060ff", false, 2); }
  for (const t of w.teammates || []) if (t.pose) robotMarker(g, t.pose, "#ff8080", 1.5);
}

// --- one frame

function on(name) { return V.shown[name] !== false && V.present[name]; }

async function render(f) {
  const t0 = performance.now();
  const m = f.messages;
  V.ready = false;
  const raw = $("img-raw"), seg = $("img-seg");
  await Promise.all([drawImage(raw, m["/camera/image"]), drawImage(seg, m["/camera/segmented"])]);
  for (const c of [raw, seg]) {
    const g = c.getContext("2d");
    if (on("truth_percepts") && m["/truth/percepts"]) drawPerceptsOnImage(g, m["/truth/percepts"], TRUTH_IMAGE_STYLE);
    if (on("percepts") && m["/vision/percepts"]) drawPerceptsOnImage(g, m["/vision/percepts"], IMAGE_STYLE);
  }
  const g = $("field").getContext("2d");
  drawField(g);
  const [placedBy, pose] = placement(m);
  const drawn = { frame: f.index, placed_by: placedBy };
  // Back to front: the camera's footprint, samples, percepts and the world model, then the poses on top.
  if (on("camera_view")) drawCameraView(g, m, pose);
  if (on("samples") && m["/localization/samples"]) drawSamples(g, m["/localization/samples"]);
  if (on("field_percepts") && m["/vision/percepts"]) drawPerceptsOnField(g, m["/vision/percepts"], pose);
  if (on("hypotheses") && m["/world"]) drawHypotheses(g, m["/world"]);
  if (on("players") && m["/world"]) drawPlayers(g, m["/world"]);
  if (on("odometry")) { const od = odometryPose(m); if (od) { robotMarker(g, od, "#c0c0c0", 1.5); drawn.odometry = od; } }
  if (on("truth") && m["/truth/pose"] && m["/truth/pose"].pose) {
    drawn.truth = m["/truth/pose"].pose; drawn.truth_px = robotMarker(g, drawn.truth, "#00ff00", 2);
  }
  if (on("estimate") && m["/localization/estimate"]) {
    const e = m["/localization/estimate"];
    ellipse(g, e.pose, e.cov, "#ff60ff"); drawn.estimate = e.pose; drawn.estimate_px = robotMarker(g, e.pose, "#ff60ff", 2.5);
  }
  $("debug").textContent = on("debug") && m["/debug/text"] ? m["/debug/text"].lines.join("\n") : "";
  const fmt = (p) => p ? `${p[0].toFixed(0)} mm, ${p[1].toFixed(0)} mm, ${(p[2] * 180 / Math.PI).toFixed(1)} deg` : "-";
  $("pose-readout").textContent = `estimate ${fmt(drawn.estimate)}\ntruth    ${fmt(drawn.truth)}\n` +
    `odometry ${fmt(drawn.odometry)}\npercepts placed at: ${placedBy || "nothing (no pose)"}`;
  $("frame-index").textContent = `frame ${f.index + 1} / ${V.n}`;
  $("frame-time").textContent = `t = ${f.t.toFixed(3)} s`;
  $("timeline").value = f.index;
  V.data = f; V.drawn = drawn; V.k = f.index;
  document.body.dataset.frame = String(f.index);
  V.renderMs = performance.now() - t0;
  V.ready = true;
}

let pending = null;
async function show(k) {
  k = Math.max(0, Math.min(V.n - 1, k));
  const t0 = performance.now();
  const token = pending = {};
  const f = await frame(k);
  if (token !== pending) return;  // a later step superseded this one
  await render(f);
  V.lastStepMs = performance.now() - t0;
  if (V.playing || !V.meta.live) frame(Math.min(V.n - 1, k + 1)).catch(() => {});  // prefetch
}

function step(d) { V.playing = false; $("play").textContent = "play"; setFollow(false); return show(V.k + d); }

function setFollow(v) { if (V.meta && V.meta.live) $("follow").checked = v; }

async function playLoop() {
  while (V.playing && V.k < V.n - 1) {
    const t0 = performance.now(), k = V.k;
    await show(k + 1);
    const times = V.meta.times, dt = (times[k + 1] - times[k]) * 1000 || 33;
    await new Promise((r) => setTimeout(r, Math.max(0, dt - (performance.now() - t0))));
  }
  V.playing = false; $("play").textContent = "play";
}

function togglePlay() {
  V.playing = !V.playing; $("play").textContent = V.playing ? "pause" : "play";
  if (V.playing) { setFollow(false); if (V.k >= V.n - 1) V.k = -1; playLoop(); }
}

function buildLayerFilters() {
  const box = $("layers");
  V.present = {};
  for (const [name, label, topics] of LAYERS) {
    const present = topics.some((t) => t in V.meta.topics);
    V.present[name] = present;
    if (!(name in V.shown)) V.shown[name] = true;
    let el = box.querySelector(`input[data-layer="${name}"]`);
    if (!el) {
      const lab = document.createElement("label");
      el = document.createElement("input"); el.type = "checkbox"; el.dataset.layer = name; el.checked = true;
      el.addEventListener("change", () => { V.shown[name] = el.checked; if (V.data) render(V.data); });
      lab.append(el, " " + label); box.append(lab);
    }
    el.disabled = !present; el.parentElement.className = present ? "" : "absent";
    el.parentElement.title = present ? topics.join(", ") : `not in this log (${topics.join(", ")})`;
  }
}

async function setAnchor() {  // odometry is drawn from the first frame's truth pose (or the origin)
  try {
    const m = (await frame(V.meta.first_kept || 0)).messages;
    if (m["/odometry"]) V.anchor = { odometry: m["/odometry"].odometry,
                                     pose: m["/truth/pose"] && m["/truth/pose"].pose ? m["/truth/pose"].pose : [0, 0, 0] };
  } catch (e) { /* no frame yet */ }
}

function onMeta(meta) {
  V.meta = meta; V.n = meta.frames;
  $("timeline").max = Math.max(0, V.n - 1);
  $("source").textContent = meta.source + (meta.log && meta.log.run ? ` · run: ${meta.log.run}` : "");
  $("live-badge").hidden = !(meta.live && !meta.done);
  $("follow-label").hidden = !meta.live;
  buildLayerFilters();
}

function followLive() {
  const es = new EventSource("/api/events");
  es.addEventListener("frame", async (e) => {
    const f = JSON.parse(e.data);
    remember(f);
    V.n = Math.max(V.n, f.index + 1); V.meta.times[f.index] = f.t;
    $("timeline").max = V.n - 1;
    for (const t in f.messages) if (!(t in V.meta.topics)) { V.meta.topics[t] = "?"; buildLayerFilters(); }
    if (!V.anchor) await setAnchor();
    if ($("follow").checked) { pending = null; await render(f); }
  });
  es.addEventListener("done", async () => { es.close(); onMeta(await getJSON("/api/meta")); });
}

document.addEventListener("keydown", (e) => {
  if (e.target.tagName === "INPUT" && e.target.type !== "checkbox" && e.target.type !== "range") return;
  if (e.key === "ArrowRight") { e.preventDefault(); step(1); }
  else if (e.key === "ArrowLeft") { e.preventDefault(); step(-1); }
  else if (e.key === " ") { e.preventDefault(); togglePlay(); }
  else if (e.key === "Home") { e.preventDefault(); step(-V.k); }
  else if (e.key === "End") { e.preventDefault(); step(V.n - 1 - V.k); }
});

async function main() {
  onMeta(await getJSON("/api/meta"));
  $("prev").onclick = () => step(-1);
  $("next").onclick = () => step(1);
  $("play").onclick = togglePlay;
  $("timeline").addEventListener("input", (e) => { V.playing = false; setFollow(false); show(+e.target.value); });
  if (V.n > 0) { await setAnchor(); await show(V.meta.live ? V.n - 1 : 0); }
  if (V.meta.live && !V.meta.done) followLive();
  V.started = true;
}

main().catch((e) => { $("debug").textContent = "viewer error: " + e; });
