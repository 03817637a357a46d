// The dashboard's page: one WebSocket message per update (the latest payload of every key, the
// last faults, whether the rig is heard), shown as figures, plots over the last seconds and both
// arms drawn by forward kinematics of their URDF models. SI units throughout; mm and degrees
// only where a number is written on the page.
"use strict";

const MM = 1e3;
const DEG = 180 / Math.PI;
// The plots' time span, s.
const WINDOW_S = 20;
// How long before a lost WebSocket is tried again, ms.
const RECONNECT_MS = 1000;

// What a test (or a curious operator, in the console) can read back.
const dashboard = (window.dashboard = { updates: 0, last: {}, tips: {}, links: {}, plots: {}, model: null });

// ---- URDF and forward kinematics -----------------------------------------------------------

const numbers = (el, attr, dflt) => (el && el.getAttribute(attr) ? el.getAttribute(attr).trim().split(/\s+/).map(Number) : dflt);

// The serial chain of a URDF model, from its root link: each joint's type, origin, axis, limits.
function chain(text) {
  const doc = new DOMParser().parseFromString(text, "application/xml");
  if (doc.getElementsByTagName("parsererror").length) throw new Error("a URDF model does not parse");
  const joints = [...doc.getElementsByTagName("joint")].map((j) => {
    const child = (tag) => j.getElementsByTagName(tag)[0];
    return {
      name: j.getAttribute("name"),
      type: j.getAttribute("type"),
      parent: child("parent").getAttribute("link"),
      child: child("child").getAttribute("link"),
      xyz: numbers(child("origin"), "xyz", [0, 0, 0]),
      rpy: numbers(child("origin"), "rpy", [0, 0, 0]),
      // URDF's default axis.
      axis: numbers(child("axis"), "xyz", [1, 0, 0]),
      upper: child("limit") ? Number(child("limit").getAttribute("upper")) : 0,
    };
  });
  const children = new Set(joints.map((j) => j.child));
  let link = joints.find((j) => !children.has(j.parent)).parent;
  const out = [];
  for (let j; (j = joints.find((x) => x.parent === link)); link = j.child) out.push(j);
  return out;
}

// 4x4 homogeneous transforms, row-major arrays of 16.
function mul(a, b) {
  const c = new Array(16).fill(0);
  for (let i = 0; i < 4; i++) for (let k = 0; k < 4; k++) for (let j = 0; j < 4; j++) c[4 * i + j] += a[4 * i + k] * b[4 * k + j];
  return c;
}
const translation = ([x, y, z]) => [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1];
function rotation(r) {
  return [r[0], r[1], r[2], 0, r[3], r[4], r[5], 0, r[6], r[7], r[8], 0, 0, 0, 0, 1];
}
// URDF's fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
function rpy([r, p, y]) {
  const [cr, sr, cp, sp, cy, sy] = [Math.cos(r), Math.sin(r), Math.cos(p), Math.sin(p), Math.cos(y), Math.sin(y)];
  return rotation([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, -sp, cp * sr, cp * cr]);
}
// A rotation by `angle` about the unit vector `axis` (Rodrigues).
function about([x, y, z], angle) {
  const n = Math.hypot(x, y, z);
  [x, y, z] = [x / n, y / n, z / n];
  const [c, s] = [Math.cos(angle), Math.sin(angle)];
  const v = 1 - c;
  return rotation([c + x * x * v, x * y * v - z * s, x * z * v + y * s, y * x * v + z * s, c + y * y * v, y * z * v - x * s, z * x * v - y * s, z * y * v + x * s, c + z * z * v]);
}

// The origins of the chain's frames, base first, tool last, for joint positions q (rad, m).
function forward(joints, q) {
  let t = translation([0, 0, 0]);
  const points = [[0, 0, 0]];
  let i = 0;
  for (const j of joints) {
    t = mul(mul(t, translation(j.xyz)), rpy(j.rpy));
    if (j.type === "revolute" || j.type === "continuous") t = mul(t, about(j.axis, q[i++]));
    else if (j.type === "prismatic") {
      const d = q[i++];
      t = mul(t, translation(j.axis.map((a) => a * d)));
    }
    points.push([t[3], t[7], t[11]]);
  }
  return points;
}

// How far the chain can reach from its base, m: the size of its drawings.
const reach = (joints) => joints.reduce((r, j) => r + Math.hypot(...j.xyz) + (j.type === "prismatic" ? Math.abs(j.upper) : 0), 0);

// ---- the arm views -------------------------------------------------------------------------

const SVG = "http://www.w3.org/2000/svg";
function svg(tag, attrs) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  return e;
}

// A view of an arm: which two coordinates it shows (drawn right and up).
class ArmView {
  constructor(id, axes, size) {
    this.el = document.getElementById(id);
    this.axes = axes;
    const r = 1.15 * size;
    this.el.setAttribute("viewBox", `${-r} ${-r} ${2 * r} ${2 * r}`);
    // A grid every 0.1 m, the base's axes.
    for (let g = -Math.floor(r * 10) / 10; g <= r; g += 0.1) {
      this.el.append(svg("line", { class: "grid", x1: g, y1: -r, x2: g, y2: r }), svg("line", { class: "grid", x1: -r, y1: g, x2: r, y2: g }));
    }
    this.el.append(svg("line", { class: "axis", x1: -r, y1: 0, x2: r, y2: 0 }), svg("line", { class: "axis", x1: 0, y1: -r, x2: 0, y2: r }));
    this.layer = this.el.appendChild(svg("g", {}));
  }
  at(p) {
    return [p[this.axes[0]], -p[this.axes[1]]];
  }
  draw(points, pose, desired) {
    const xy = points.map((p) => this.at(p));
    const parts = [svg("polyline", { class: "link", points: xy.map((p) => p.join(",")).join(" ") })];
    for (const [x, y] of xy) parts.push(svg("circle", { class: "joint", cx: x, cy: y, r: 0.012 }));
    if (desired) {
      const [x, y] = this.at(desired);
      parts.push(svg("circle", { class: "desired", cx: x, cy: y, r: 0.03 }));
    }
    if (pose) {
      const [x, y] = this.at(pose);
      const d = 0.025;
      parts.push(svg("path", { class: "pose", d: `M${x - d},${y - d}L${x + d},${y + d}M${x - d},${y + d}L${x + d},${y - d}` }));
    }
    this.layer.replaceChildren(...parts);
  }
}

// ---- the plots -----------------------------------------------------------------------------

const COLOURS = ["#d32f2f", "#1976d2", "#388e3c", "#f57c00", "#7b1fa2", "#00838f"];

// Lines over the last WINDOW_S seconds of the run's time, scaled to what they show.
class Plot {
  constructor(id, labels, options = {}) {
    this.canvas = document.getElementById(id);
    this.labels = labels;
    this.dashed = options.dashed || [];
    // A dashed line takes the colour of the solid one it goes with (x_des with x).
    this.colour = (i) => COLOURS[(this.dashed.includes(i) ? i - this.dashed.length : i) % COLOURS.length];
    this.t = [];
    this.series = labels.map(() => []);
    dashboard.plots[id.replace("plot-", "")] = this;
  }
  get points() {
    return this.t.length;
  }
  push(t, values) {
    const last = this.t[this.t.length - 1];
    if (last !== undefined && t <= last) {
      if (t < last - 1) this.clear(); // the rig restarted: a new run's time
      else return;
    }
    this.t.push(t);
    values.forEach((v, i) => this.series[i].push(Number.isFinite(v) ? v : NaN));
    while (this.t.length && this.t[0] < t - WINDOW_S) {
      this.t.shift();
      this.series.forEach((s) => s.shift());
    }
  }
  clear() {
    this.t = [];
    this.series = this.labels.map(() => []);
  }
  draw() {
    const c = this.canvas.getContext("2d");
    const [w, h, left, right, top, bottom] = [this.canvas.width, this.canvas.height, 48, 8, 16, 18];
    c.clearRect(0, 0, w, h);
    if (!this.t.length) return;
    const t1 = this.t[this.t.length - 1];
    const t0 = t1 - WINDOW_S;
    const all = this.series.flat().filter(Number.isFinite);
    let [lo, hi] = all.length ? [Math.min(...all), Math.max(...all)] : [0, 1];
    if (hi - lo < 1e-9) [lo, hi] = [lo - 1, hi + 1];
    const pad = 0.08 * (hi - lo);
    [lo, hi] = [lo - pad, hi + pad];
    const X = (t) => left + ((t - t0) / WINDOW_S) * (w - left - right);
    const Y = (v) => top + ((hi - v) / (hi - lo)) * (h - top - bottom);
    c.font = "11px sans-serif";
    c.strokeStyle = "#ddd";
    c.fillStyle = "#666";
    c.lineWidth = 1;
    for (const v of [lo + pad, (lo + hi) / 2, hi - pad]) {
      c.beginPath();
      c.moveTo(left, Y(v));
      c.lineTo(w - right, Y(v));
      c.stroke();
      c.fillText(v.toPrecision(3), 2, Y(v) + 4);
    }
    if (lo < 0 && hi > 0) {
      c.strokeStyle = "#aaa";
      c.beginPath();
      c.moveTo(left, Y(0));
      c.lineTo(w - right, Y(0));
      c.stroke();
    }
    c.fillText(`t = ${t1.toFixed(1)} s`, w - right - 70, h - 4);
    let legend = left;
    this.series.forEach((s, i) => {
      c.strokeStyle = c.fillStyle = this.colour(i);
      c.lineWidth = 1.5;
      c.setLineDash(this.dashed.includes(i) ? [4, 3] : []);
      c.beginPath();
      let pen = false;
      s.forEach((v, k) => {
        if (!Number.isFinite(v)) return (pen = false);
        pen ? c.lineTo(X(this.t[k]), Y(v)) : c.moveTo(X(this.t[k]), Y(v));
        pen = true;
      });
      c.stroke();
      if (this.labels[i]) {
        const text = `${this.labels[i]} ${Number.isFinite(s[s.length - 1]) ? s[s.length - 1].toFixed(2) : "-"}`;
        c.fillText(text, legend, 11);
        legend += c.measureText(text).width + 12;
      }
    });
    c.setLineDash([]);
  }
}

// ---- the figures ---------------------------------------------------------------------------

const $ = (id) => document.getElementById(id);
const fixed = (x, scale, digits) => (Number.isFinite(x) ? (x * scale).toFixed(digits) : "-");
const norm = (v) => (Array.isArray(v) ? Math.hypot(...v) : NaN);

function figures(l, faults) {
  const state = l.state || {};
  const pose = l["slave/pose"] || {};
  const wall = l.wall || {};
  const stats = l.stats || {};
  const latched = state.fault ? state.fault.detail || state.fault.kind || "fault" : null;
  $("state").textContent = state.state || "-";
  $("state").className = state.state || "";
  $("mode").textContent = state.mode || "-";
  $("fault").textContent = latched || "none";
  $("fault").className = latched ? "fault" : "";
  $("err-pos").textContent = `${fixed(pose.err_pos, MM, 2)} mm`;
  $("err-rot").textContent = `${fixed(pose.err_rot, DEG, 2)} deg`;
  $("wall").textContent = `${fixed(norm(wall.F), 1, 2)} N, penetration ${fixed(wall.penetration, MM, 2)} mm${wall.contact ? ", contact" : ""}`;
  const limits = (l.parameters || {}).slave_tau_limit;
  const tau = (l["slave/torque"] || {}).tau;
  $("tau").textContent = tau ? (limits ? `[${tau.map((x, j) => fixed(Math.abs(x) / limits[j], 100, 0)).join(" ")}] % of limit` : `[${tau.map((x) => fixed(x, 1, 2)).join(" ")}] N·m`) : "-";
  const lat = stats.latency_us || {};
  $("latency").textContent = `${fixed(state.latency_us, 1, 0)} µs now, p99 ${fixed(lat.p99, 1, 0)}, max ${fixed(lat.max, 1, 0)} µs`;
  $("loop").textContent = `${fixed(stats.rate_hz, 1, 0)} Hz, misses ${stats.misses_total ?? "-"}, ring drops ${(stats.ring || {}).samples_dropped ?? "-"}`;
  $("faults").replaceChildren(
    ...faults
      .slice()
      .reverse()
      .map((f) => {
        const li = document.createElement("li");
        li.textContent = `t ${fixed(f.t, 1, 2)} s: ${f.detail || f.kind}`;
        return li;
      })
  );
}

// ---- the updates ---------------------------------------------------------------------------

let arms = null;
const plots = [];

function setUp(model) {
  const master = chain(model.master);
  const slave = chain(model.slave);
  // The slave's telemetry has actuator angles; the URDF has the DH joints, which the five-bar
  // couples: q3 = phi3 - q2 - offset.
  const slaveJoints = (a) => [a[0], a[1], a[2] - a[1] - model.phi3_offset, a[3], a[4], a[5]];
  const [rm, rs] = [reach(master), reach(slave)];
  arms = {
    master: { joints: master, q: (l) => (l["master/joint_state"] || {}).q, pose: "master/pose", views: [new ArmView("master-top", [0, 1], rm), new ArmView("master-side", [0, 2], rm)] },
    slave: { joints: slave, q: (l) => ((l["slave/joint_state"] || {}).theta ? slaveJoints(l["slave/joint_state"].theta) : null), pose: "slave/pose", views: [new ArmView("slave-top", [0, 1], rs), new ArmView("slave-side", [0, 2], rs)] },
  };
  dashboard.model = { master: master.map((j) => j.name), slave: slave.map((j) => j.name) };
  plots.push(
    [new Plot("plot-position", ["x", "y", "z", "", "", ""], { dashed: [3, 4, 5] }), (l) => { const p = l["slave/pose"]; return p && [p.t, [...p.x, ...p.x_des].map((v) => v * MM)]; }],
    [new Plot("plot-error", ["err.pos mm", "err.rot deg"]), (l) => { const p = l["slave/pose"]; return p && [p.t, [p.err_pos * MM, p.err_rot * DEG]]; }],
    [new Plot("plot-force", ["Fx", "Fy", "Fz", "|F|"]), (l) => { const w = l.wall; return w && [w.t, [...w.F, norm(w.F)]]; }],
    [new Plot("plot-torque", ["τ1", "τ2", "τ3", "τ4", "τ5", "τ6"]), (l) => {
      const [t, lim] = [l["slave/torque"], (l.parameters || {}).slave_tau_limit];
      return t && lim && [t.t, t.tau.map((x, j) => (100 * x) / lim[j])];
    }]
  );
}

function show(u) {
  dashboard.updates++;
  const l = (dashboard.last = u.latest || {});
  $("rig").textContent = `rig ${u.rig || "?"}`;
  $("messages").textContent = u.messages;
  $("link").textContent = u.silence || `live: teleop/${u.rig || "*"}/** from ${u.connect.join(", ")}`;
  $("link").className = u.silence ? "warn" : "ok";
  figures(l, u.faults || []);
  for (const [plot, values] of plots) {
    const v = values(l);
    if (v) plot.push(...v);
    plot.draw();
  }
  if (!arms) return;
  for (const [name, arm] of Object.entries(arms)) {
    const q = arm.q(l);
    if (!q) continue;
    const points = forward(arm.joints, q);
    // A joint not known (a sensor gone): nothing drawn rather than a broken drawing.
    if (!points.flat().every(Number.isFinite)) continue;
    const pose = l[arm.pose] || {};
    for (const view of arm.views) view.draw(points, pose.x, pose.x_des);
    dashboard.tips[name] = points[points.length - 1];
    dashboard.links[name] = points.length - 1;
  }
}

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onmessage = (e) => show(JSON.parse(e.data));
  ws.onclose = () => {
    $("link").textContent = "the dashboard server is not reachable: trying again";
    $("link").className = "warn";
    setTimeout(connect, RECONNECT_MS);
  };
}

fetch("/model.json")
  .then((r) => r.json())
  .then(setUp)
  .finally(connect);
