// cmdash view, drawing: geometry (field frame mm -> canvas px) and one function per layer.
// Loaded before viewer.js; reads the viewer's state (V: the log's field, the odometry anchor) when called.
"use strict";

const SOURCE_COLORS = { vision: "#ff8c00", possession: "#e03030", kick: "#b050ff", kick_failed: "#8b5a2b",
                        game_manager: "#aaaaaa", teammate: "#30d0e0" };
const IMG_SCALE = 2;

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

