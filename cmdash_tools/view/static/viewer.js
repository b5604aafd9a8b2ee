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
