// agplan view: draws the data of agplan.report.page.view_data with WebGL (the 3-D scene)
// and a 2-D canvas (the time series), no library. The page knows vehicles only as the
// entries of D.vehicles (name, kind, escorts, arrays), so a fleet is more entries, not
// more code. Timing marks (performance.mark "agplan:*") are read by benchmarks/view_load.py.
(function () {
  "use strict";
  performance.mark("agplan:script");
  const D = JSON.parse(document.getElementById("view-data").textContent);
  performance.mark("agplan:data");
  const T = D.t, NSTEP = T.length;
  const V = D.vehicles, L = D.links, W = D.world, EV = D.events || [], RP = D.replans || [];
  const byName = {};
  V.forEach(function (v) { byName[v.name] = v; });
  const sceneDiv = document.getElementById("view3d");
  const glCanvas = document.getElementById("gl");
  const labelCanvas = document.getElementById("labels");
  const seriesCanvas = document.getElementById("series");
  const tip = document.getElementById("tip");
  const slider = document.getElementById("time");
  const readout = document.getElementById("readout");
  const playButton = document.getElementById("play");
  const speedSelect = document.getElementById("speed");
  const BAD = "#c92a2a", EVENT = "#ff8c00", RISE_S = 2.0;   // a new zone rises over 2 s
  const DPR = Math.max(1, Math.min(2, window.devicePixelRatio || 1));

  function label(v) {
    return v.name === v.kind ? v.kind.toUpperCase() : v.name + " (" + v.kind.toUpperCase() + ")";
  }
  function drawnZ(v) {   // a UGV is drawn a little above the downsampled ground
    if (!v._z) v._z = v.kind === "ugv" ? v.z.map(function (z) { return z + D.draw_lift_m; }) : v.z;
    return v._z;
  }
  function fmt(x, d) { return (x === null || x === undefined || isNaN(x)) ? "–" : Number(x).toFixed(d); }
  function esc(s) { return String(s).replace(/&/g, "&amp;").replace(/</g, "&lt;"); }
  function escortOf(ugv) { return V.find(function (u) { return u.kind === "uav" && u.escorts === ugv.name; }); }
  function linkOf(v) { return L.find(function (l) { return l.a === v.name || l.b === v.name; }); }
  function rgb(c) {   // "#rrggbb" or "rgb(r,g,b)" -> [r, g, b] in 0..1
    if (c[0] === "#") return [1, 3, 5].map(function (i) { return parseInt(c.substr(i, 2), 16) / 255; });
    return c.replace(/[^\d,.]/g, "").split(",").slice(0, 3).map(function (x) { return Number(x) / 255; });
  }
  function css(c) { return "rgb(" + c.map(function (x) { return Math.round(x * 255); }).join(",") + ")"; }
  // Link colour: green up to half the limit, through amber at 3/4, red at and above it.
  const GREEN = [43, 138, 62], AMBER = [240, 160, 0], RED = [201, 42, 42];
  function mix(a, b, f) { return a.map(function (x, i) { return Math.round(x + (b[i] - x) * f); }); }
  function linkColour(d, limit) {
    const r = limit === null ? 0 : d / limit;
    const c = r >= 1 ? RED : r <= 0.5 ? GREEN : r <= 0.75 ? mix(GREEN, AMBER, (r - 0.5) / 0.25)
                                                          : mix(AMBER, RED, (r - 0.75) / 0.25);
    return "rgb(" + c.join(",") + ")";
  }
  function stepAt(t) {   // the step whose time is nearest t
    let lo = 0, hi = NSTEP - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (T[mid] <= t) lo = mid; else hi = mid; }
    return Math.abs(T[hi] - t) < Math.abs(T[lo] - t) ? hi : lo;
  }

  // ------------------------------------------------------------------ header
  function table(box, head, rows, onRow) {
    const tab = document.createElement("table");
    tab.innerHTML = "<tr>" + head.map(function (h) { return "<th>" + h + "</th>"; }).join("") + "</tr>";
    rows.forEach(function (cells, n) {
      const tr = document.createElement("tr");
      cells.forEach(function (c, i) {
        const td = document.createElement("td");
        td.textContent = c;
        if (i === 0) td.className = "constraint";
        tr.appendChild(td);
      });
      if (onRow) onRow(tr, n);
      tab.appendChild(tr);
    });
    box.appendChild(tab);
  }
  function note(box, text) {
    const p = document.createElement("p");
    p.className = "note";
    p.textContent = text;
    box.appendChild(p);
  }
  (function header() {
    const vd = D.verdict;
    const badge = document.getElementById("verdict");
    if (vd.feasible === true) { badge.textContent = "FEASIBLE"; badge.className = "badge ok"; }
    else if (vd.feasible === false) { badge.textContent = "INFEASIBLE"; badge.className = "badge bad"; }
    else { badge.textContent = "NOT VERIFIED"; badge.className = "badge unknown"; }
    document.getElementById("title").textContent = D.title;
    const facts = ["status " + (D.status || "?"), "F " + fmt(D.F, 1),
                   (NSTEP - 1) + " steps of " + D.dt + " s",
                   vd.source === "verifier" ? "verified from the saved states" : "verdict as result.json records it"];
    if (vd.source === "verifier" && vd.recorded_feasible !== null && vd.recorded_feasible !== vd.feasible)
      facts.push("result.json says feasible: " + vd.recorded_feasible);
    document.getElementById("facts").textContent = facts.join(" · ");
    const box = document.getElementById("violations");
    if (!vd.violations.length) {
      note(box, vd.feasible ? "No violations: every constraint holds at the steps and along the segments." : "");
    } else {
      const kinds = Array.from(new Set(vd.violations.map(function (x) { return x.constraint; })));
      note(box, vd.violations.length + " violation(s) listed, of " + kinds.join(", ") +
                "; a row moves the time control to its step.");
      table(box, ["constraint", "vehicle", "t (s)", "step", "steps in all", "what"],
            vd.violations.map(function (x) {
              return [x.constraint, x.vehicles.join(", ") || "–", x.step >= 0 ? fmt(T[x.step], 1) : "–",
                      x.step >= 0 ? String(x.step) : "–", String(x.count), x.message];
            }), function (tr, n) {
              tr.className = "violation";
              const x = vd.violations[n];
              if (x.step >= 0) tr.addEventListener("click", function () { setStep(x.step); });
            });
    }
    if (!EV.length && !RP.length) return;
    const rbox = document.getElementById("replans");
    note(rbox, EV.length + " event(s) and " + RP.length + " replan(s); a row moves the time control to its time.");
    table(rbox, ["replan", "t (s)", "event", "status", "feasible", "F before → after", "wall / budget (s)"],
          RP.map(function (r, n) {
            return ["plan " + n, fmt(r.t, 1), r.event, r.status || "?", String(r.feasible),
                    fmt(r.F_before, 1) + " → " + fmt(r.F_after, 1), fmt(r.wall_s, 3) + " / " + fmt(r.budget_s, 3)];
          }).concat(EV.filter(function (e) { return e.kind === "delay"; }).map(function (e) {
            return ["delay", fmt(e.t, 1), e.vehicle + " stands " + fmt(e.s, 1) + " s", "", "", "", ""];
          })), function (tr, n) {
            tr.className = "violation";
            const t = n < RP.length ? RP[n].t : EV.filter(function (e) { return e.kind === "delay"; })[n - RP.length].t;
            tr.addEventListener("click", function () { setStep(stepAt(t)); });
          });
  })();

  // ------------------------------------------------------------------ model space
  // The scene box: x and y in proportion, z stretched to 0.3 of the longer side.
  const B = W.bounds, span = Math.max(B[1] - B[0], B[3] - B[2]);
  let zlo = W.z_range[0], zhi = Math.max(W.z_range[1], W.ceiling);
  V.forEach(function (v) { drawnZ(v).forEach(function (z) { if (z > zhi) zhi = z; if (z < zlo) zlo = z; }); });
  const cx = (B[0] + B[1]) / 2, cy = (B[2] + B[3]) / 2, cz = (zlo + zhi) / 2;
  const zs = 0.3 / Math.max(zhi - zlo, 1e-9);
  function mx(x) { return (x - cx) / span; }
  function my(y) { return (y - cy) / span; }
  function mz(z) { return (z - cz) * zs; }
  const BOX = [mx(B[0]), mx(B[1]), my(B[2]), my(B[3]), mz(zlo), mz(zhi)];

  // ------------------------------------------------------------------ WebGL
  // Opaque: the translucent columns blend over the scene, never over the page behind it.
  const GL_OPTIONS = { alpha: false, antialias: false, preserveDrawingBuffer: false };
  const gl = glCanvas.getContext("webgl", GL_OPTIONS) || glCanvas.getContext("experimental-webgl", GL_OPTIONS);
  if (!gl) document.getElementById("nogl").hidden = false;
  const uintIndex = gl && gl.getExtension("OES_element_index_uint");
  function program(vs, fs) {
    function shader(type, src) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    }
    const p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const n = gl.getProgramParameter(p, gl.ACTIVE_ATTRIBUTES), m = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    const out = { p: p, a: {}, u: {} };
    for (let i = 0; i < n; i++) { const a = gl.getActiveAttrib(p, i).name; out.a[a] = gl.getAttribLocation(p, a); }
    for (let i = 0; i < m; i++) { const u = gl.getActiveUniform(p, i).name; out.u[u] = gl.getUniformLocation(p, u); }
    return out;
  }
  // A buffer set: attribute name -> [Float32Array, size], and indices.
  function mesh(attrs, index) {
    const m = { attrs: {}, count: index.length, type: gl.UNSIGNED_SHORT };
    Object.keys(attrs).forEach(function (k) {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, attrs[k][0], gl.STATIC_DRAW);
      m.attrs[k] = [b, attrs[k][1]];
    });
    const vertices = attrs.pos[0].length / 3, big = vertices > 65536;
    if (big && !uintIndex) throw new Error("too many vertices for this WebGL: " + vertices);
    m.ibuf = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ibuf);
    const typed = big ? (index instanceof Uint32Array ? index : new Uint32Array(index))
                      : (index instanceof Uint16Array ? index : new Uint16Array(index));
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, typed, gl.STATIC_DRAW);
    if (big) m.type = gl.UNSIGNED_INT;
    return m;
  }
  function update(m, name, data) {
    gl.bindBuffer(gl.ARRAY_BUFFER, m.attrs[name][0]);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
  }
  function bind(prog, m) {
    gl.useProgram(prog.p);
    Object.keys(prog.a).forEach(function (k) {
      const loc = prog.a[k], b = m.attrs[k];
      gl.bindBuffer(gl.ARRAY_BUFFER, b[0]);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, b[1], gl.FLOAT, false, 0, 0);
    });
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ibuf);
  }

  const SURFACE_VS = "attribute vec3 pos; attribute vec3 nrm; attribute vec3 col; uniform mat4 mvp;" +
    "uniform vec2 rise; uniform vec3 light; uniform vec2 shade; varying vec3 c;" +
    "void main() { vec3 p = pos; p.z = rise.x + (p.z - rise.x) * rise.y;" +
    " float d = abs(dot(normalize(nrm), light)); c = col * (shade.x + shade.y * d);" +
    " gl_Position = mvp * vec4(p, 1.0); }";
  const SURFACE_FS = "precision mediump float; varying vec3 c; uniform float alpha;" +
    "void main() { gl_FragColor = vec4(min(c, vec3(1.0)), alpha); }";
  // A line of some pixels' width: each segment a quad pushed out across its screen direction.
  const LINE_VS = "attribute vec3 pos; attribute vec3 other; attribute float side; uniform mat4 mvp;" +
    "uniform vec2 viewport; uniform float width; uniform float bias;" +
    "void main() { vec4 a = mvp * vec4(pos, 1.0); vec4 b = mvp * vec4(other, 1.0);" +
    " vec2 d = b.xy / b.w * viewport - a.xy / a.w * viewport;" +
    " d = length(d) > 1e-6 ? normalize(d) : vec2(1.0, 0.0);" +
    " a.xy += vec2(-d.y, d.x) * side * width / viewport * a.w; a.z -= bias * a.w; gl_Position = a; }";
  const LINE_FS = "precision mediump float; uniform vec4 colour; void main() { gl_FragColor = colour; }";
  // Markers: 0 circle, 1 square, 2 diamond, 3 cross; filled, with a dark outline.
  const POINT_VS = "attribute vec3 pos; attribute vec3 col; attribute float size; attribute float shape;" +
    "uniform mat4 mvp; uniform float dpr; varying vec3 c; varying float s;" +
    "void main() { gl_Position = mvp * vec4(pos, 1.0); gl_PointSize = size * dpr; c = col; s = shape; }";
  const POINT_FS = "precision mediump float; varying vec3 c; varying float s;" +
    "void main() { vec2 q = abs(gl_PointCoord * 2.0 - 1.0); float d;" +
    " if (s < 0.5) d = length(q); else if (s < 1.5) d = max(q.x, q.y); else if (s < 2.5) d = q.x + q.y;" +
    " else { if (abs(q.x - q.y) > 0.3) discard; gl_FragColor = vec4(c, 1.0); return; }" +
    " if (d > 1.0) discard; gl_FragColor = vec4(d > 0.72 ? vec3(0.0) : c, 1.0); }";

  let P_SURF, P_LINE, P_POINT;
  // Layers: what the legend and the time control switch; each is drawn by its draw().
  const layers = [];
  function layer(name, opts) {
    const l = Object.assign({ name: name, visible: true, from: null, legend: true, swatch: null }, opts);
    layers.push(l);
    return l;
  }
  function active(l) { return l.visible && (l.from === null || T[step] >= l.from); }

  function surfaceMesh(pos, nrm, col, index) {
    return mesh({ pos: [pos, 3], nrm: [nrm, 3], col: [col, 3] }, index);
  }
  function terrain() {
    const nx = W.x.length, ny = W.y.length;
    const pos = new Float32Array(nx * ny * 3), nrm = new Float32Array(nx * ny * 3), col = new Float32Array(nx * ny * 3);
    const stops = W.colourscale.map(function (s) { return [s[0], rgb(s[1])]; });
    function colour(f) {
      let k = 1;
      while (k < stops.length - 1 && stops[k][0] < f) k++;
      const a = stops[k - 1], b = stops[k], g = b[0] > a[0] ? Math.min(1, Math.max(0, (f - a[0]) / (b[0] - a[0]))) : 0;
      return [0, 1, 2].map(function (i) { return a[1][i] + (b[1][i] - a[1][i]) * g; });
    }
    for (let j = 0; j < ny; j++) for (let i = 0; i < nx; i++) {
      const n = j * nx + i, z = W.z[j][i];
      pos[3 * n] = mx(W.x[i]); pos[3 * n + 1] = my(W.y[j]); pos[3 * n + 2] = mz(z);
      const zx = (W.z[j][Math.min(nx - 1, i + 1)] - W.z[j][Math.max(0, i - 1)]) * zs /
                 (mx(W.x[Math.min(nx - 1, i + 1)]) - mx(W.x[Math.max(0, i - 1)]) || 1);
      const zy = (W.z[Math.min(ny - 1, j + 1)][i] - W.z[Math.max(0, j - 1)][i]) * zs /
                 (my(W.y[Math.min(ny - 1, j + 1)]) - my(W.y[Math.max(0, j - 1)]) || 1);
      nrm[3 * n] = -zx; nrm[3 * n + 1] = -zy; nrm[3 * n + 2] = 1;
      const c = colour(W.colour[j][i]);
      col[3 * n] = c[0]; col[3 * n + 1] = c[1]; col[3 * n + 2] = c[2];
    }
    const index = new (nx * ny > 65535 ? Uint32Array : Uint16Array)((nx - 1) * (ny - 1) * 6);
    let q = 0;
    for (let j = 0; j + 1 < ny; j++) for (let i = 0; i + 1 < nx; i++) {
      const a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      index[q++] = a; index[q++] = b; index[q++] = d; index[q++] = a; index[q++] = d; index[q++] = c;
    }
    const m = surfaceMesh(pos, nrm, col, index);
    layer("terrain (roads grey)", { swatch: css(colour(0.6)), draw: function () { drawSurface(m, 1, [0, 1]); } });
  }
  // A column (page.py's _column: x, y, z and triangles i, j, k), flat-shaded.
  function columnMesh(c, colour) {
    const n = c.i.length, pos = new Float32Array(9 * n), nrm = new Float32Array(9 * n), col = new Float32Array(9 * n);
    const rgbc = rgb(colour), index = [];
    let bottom = Infinity;
    for (let t = 0; t < n; t++) {
      const ids = [c.i[t], c.j[t], c.k[t]];
      const p = ids.map(function (q) { return [mx(c.x[q]), my(c.y[q]), mz(c.z[q])]; });
      const u = [0, 1, 2].map(function (i) { return p[1][i] - p[0][i]; }), w = [0, 1, 2].map(function (i) { return p[2][i] - p[0][i]; });
      const nn = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
      for (let v = 0; v < 3; v++) {
        pos.set(p[v], 9 * t + 3 * v); nrm.set(nn, 9 * t + 3 * v); col.set(rgbc, 9 * t + 3 * v);
        bottom = Math.min(bottom, p[v][2]);
        index.push(3 * t + v);
      }
    }
    const m = surfaceMesh(pos, nrm, col, index);
    m.bottom = bottom;
    return m;
  }
  function lineMesh(xs, ys, zs_) {
    const n = xs.length, seg = Math.max(n - 1, 0);
    const pos = new Float32Array(seg * 12), other = new Float32Array(seg * 12), side = new Float32Array(seg * 4), index = [];
    for (let s = 0; s < seg; s++) {
      const p0 = [mx(xs[s]), my(ys[s]), mz(zs_[s])], p1 = [mx(xs[s + 1]), my(ys[s + 1]), mz(zs_[s + 1])];
      pos.set(p0, 12 * s); pos.set(p0, 12 * s + 3); pos.set(p1, 12 * s + 6); pos.set(p1, 12 * s + 9);
      other.set(p1, 12 * s); other.set(p1, 12 * s + 3); other.set(p0, 12 * s + 6); other.set(p0, 12 * s + 9);
      side.set([1, -1, -1, 1], 4 * s);
      const b = 4 * s;
      index.push(b, b + 1, b + 2, b + 1, b + 3, b + 2);
    }
    return mesh({ pos: [pos, 3], other: [other, 3], side: [side, 1] }, index);
  }
  function pointMesh(pts) {   // pts: [x, y, z, colour, size, shape] in world units
    const pos = new Float32Array(pts.length * 3), col = new Float32Array(pts.length * 3);
    pts.forEach(function (p, i) { pos.set([mx(p[0]), my(p[1]), mz(p[2])], 3 * i); col.set(rgb(p[3]), 3 * i); });
    const m = mesh({ pos: [pos, 3], col: [col, 3], size: [new Float32Array(pts.map(function (p) { return p[4]; })), 1],
                     shape: [new Float32Array(pts.map(function (p) { return p[5]; })), 1] },
                   pts.map(function (_, i) { return i; }));
    m.points = pts;
    return m;
  }

  // ------------------------------------------------------------------ camera
  const HOME = { az: Math.atan2(-1.0, -0.45), el: Math.atan2(1.25, Math.hypot(0.45, 1.0)), dist: 1.85, target: [0, 0, 0] };
  const cam = JSON.parse(JSON.stringify(HOME));
  let MVP = null, VW = 1, VH = 1;   // the scene's matrix and its canvas size in CSS pixels
  function mul(a, b) {   // column-major 4x4
    const o = new Float32Array(16);
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
    return o;
  }
  function matrix() {
    const e = [cam.target[0] + cam.dist * Math.cos(cam.el) * Math.cos(cam.az),
               cam.target[1] + cam.dist * Math.cos(cam.el) * Math.sin(cam.az),
               cam.target[2] + cam.dist * Math.sin(cam.el)];
    const f = norm(sub(cam.target, e)), s = norm(cross(f, [0, 0, 1])), u = cross(s, f);
    const view = new Float32Array([s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0,
                                   -dot(s, e), -dot(u, e), dot(f, e), 1]);
    const near = cam.dist * 0.05, far = cam.dist * 10, t = 1 / Math.tan(Math.PI / 8), aspect = VW / VH;
    const proj = new Float32Array([t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1,
                                   0, 0, 2 * far * near / (near - far), 0]);
    return mul(proj, view);
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { const n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
  function project(x, y, z) {   // world point -> CSS pixels in the scene (null behind the eye)
    const m = MVP, p = [mx(x), my(y), mz(z)];
    const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
    if (w <= 1e-6) return null;
    return [((m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12]) / w + 1) / 2 * VW,
            (1 - (m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13]) / w) / 2 * VH];
  }

  // ------------------------------------------------------------------ the scene's layers
  let step = 0;
  const pathLayers = {}, markerLayers = {};
  let dynamicPoints = null, linkMeshes = [];
  function drawSurface(m, alpha, rise) {
    bind(P_SURF, m);
    gl.uniformMatrix4fv(P_SURF.u.mvp, false, MVP);
    gl.uniform2f(P_SURF.u.rise, rise[0], rise[1]);
    gl.uniform3f(P_SURF.u.light, 0.35, -0.45, 0.82);
    gl.uniform1f(P_SURF.u.alpha, alpha);
    if (alpha < 1) gl.uniform2f(P_SURF.u.shade, 0.8, 0.25); else gl.uniform2f(P_SURF.u.shade, 0.62, 0.42);
    gl.drawElements(gl.TRIANGLES, m.count, m.type, 0);
  }
  function drawLine(m, colour, width, alpha, bias) {
    bind(P_LINE, m);
    const c = rgb(colour);
    gl.uniformMatrix4fv(P_LINE.u.mvp, false, MVP);
    gl.uniform2f(P_LINE.u.viewport, glCanvas.width / 2, glCanvas.height / 2);
    gl.uniform1f(P_LINE.u.width, width * DPR);
    gl.uniform1f(P_LINE.u.bias, bias === undefined ? 0.002 : bias);   // lines before the ground
    gl.uniform4f(P_LINE.u.colour, c[0], c[1], c[2], alpha === undefined ? 1 : alpha);
    gl.drawElements(gl.TRIANGLES, m.count, m.type, 0);
  }
  function drawPoints(m) {
    bind(P_POINT, m);
    gl.uniformMatrix4fv(P_POINT.u.mvp, false, MVP);
    gl.uniform1f(P_POINT.u.dpr, DPR);
    gl.drawElements(gl.POINTS, m.count, m.type, 0);
  }
  const marked = D.verdict.violations.filter(function (x) { return x.step >= 0 && x.step < NSTEP && x.vehicles.length; });
  function buildScene() {
    P_SURF = program(SURFACE_VS, SURFACE_FS);
    P_LINE = program(LINE_VS, LINE_FS);
    P_POINT = program(POINT_VS, POINT_FS);
    terrain();
    const edges = [];
    // The box: its bottom rectangle and the four uprights (model coordinates straight).
    [[0, 2], [1, 2], [1, 3], [0, 3]].forEach(function (c, i, all) {
      const n = all[(i + 1) % 4];
      edges.push([[c[0], c[1], 4], [n[0], n[1], 4]], [[c[0], c[1], 4], [c[0], c[1], 5]]);
    });
    const boxMeshes = edges.map(function (e) {
      const w = e.map(function (p) { return [cx + BOX[p[0]] * span, cy + BOX[p[1]] * span, cz + BOX[p[2]] / zs]; });
      return lineMesh([w[0][0], w[1][0]], [w[0][1], w[1][1]], [w[0][2], w[1][2]]);
    });
    layer("box", { legend: false, draw: function () { boxMeshes.forEach(function (m) { drawLine(m, "#9a9a9a", 1); }); } });
    const zones = W.nofly.map(function (c) { return columnMesh(c, "#ff7b00"); });
    if (zones.length) {
      layer("no-fly zone (to the UAV ceiling, " + fmt(W.ceiling, 0) + " m)", { swatch: "#ff7b00", blend: true,
            draw: function () { zones.forEach(function (m) { drawSurface(m, 0.62, [0, 1]); }); } });
    }
    EV.forEach(function (e) {
      if (!e.column) return;
      const colour = e.kind === "block" ? BAD : EVENT, m = columnMesh(e.column, colour);
      layer(e.kind + " from t = " + fmt(e.t, 1) + " s", { swatch: colour, from: e.t, blend: true, event: e,
        draw: function () {   // a zone rises over RISE_S of mission time from its t
          const f = e.kind === "nofly" ? Math.max(0.05, Math.min(1, (T[step] - e.t) / RISE_S)) : 1;
          drawSurface(m, 0.62, [m.bottom, f]);
        } });
    });
    V.forEach(function (v) {
      const m = lineMesh(v.x, v.y, drawnZ(v));
      pathLayers[v.name] = layer(label(v), { swatch: v.color, vehicle: v.name, path: true,
                                             draw: function () { drawLine(m, v.color, 4); } });
    });
    RP.forEach(function (r, n) {
      // A replan's plan: thinner, in its vehicle's colour half-way to white; hidden
      // under the executed path where the vehicles went as it planned.
      const ms = r.paths.map(function (p) {
        const c = rgb(byName[p.name] ? byName[p.name].color : "#555555");
        return [lineMesh(p.x, p.y, p.z), css(c.map(function (x) { return x + (1 - x) * 0.5; }))];
      });
      layer("plan " + n + " from t = " + fmt(r.t, 1) + " s (" + r.event + ")", { swatch: ms.length ? ms[0][1] : "#555555",
        from: r.t, replan: n,
        draw: function () { ms.forEach(function (m) { drawLine(m[0], m[1], 2.5, 1, 0.0005); }); } });
    });
    function ends(k, name, shape, fill, size) {
      const m = pointMesh(V.map(function (v) { return [v.x[k], v.y[k], drawnZ(v)[k], fill, size, shape]; }));
      m.points.forEach(function (p, i) { p.text = label(V[i]) + " " + name; });
      return layer(name, { swatch: fill, points: m, draw: function () { drawPoints(m); } });
    }
    ends(0, "start", 0, "#ffffff", 9);
    ends(NSTEP - 1, "end", 1, "#2ca02c", 9);
    if (marked.length) {
      const m = pointMesh(marked.map(function (x) {
        const v = byName[x.vehicles[0]];
        return [v.x[x.step], v.y[x.step], drawnZ(v)[x.step], BAD, 13, 3];
      }));
      m.points.forEach(function (p, i) {
        const x = marked[i];
        p.text = x.constraint + " at t = " + fmt(T[x.step], 1) + " s: " + x.message;
        p.step = x.step;
      });
      layer("violation", { swatch: BAD, points: m, draw: function () { drawPoints(m); } });
    }
    // What the time control moves: a marker per vehicle and a line per link.
    dynamicPoints = pointMesh(V.map(function (v) {
      return [v.x[0], v.y[0], drawnZ(v)[0], v.color, 14, v.kind === "uav" ? 2 : 1];
    }));
    markerLayers.all = layer("vehicles now", { legend: false, draw: function () { drawPoints(dynamicPoints); } });
    linkMeshes = L.map(function (l) {
      const m = lineMesh([0, 0], [0, 0], [0, 0]);
      m.link = l;
      return m;
    });
    markerLayers.links = layer("links now", { legend: false,
      draw: function () { linkMeshes.forEach(function (m) { drawLine(m, m.colour, 4); }); } });
  }
  function moveDynamic(k) {
    const pos = new Float32Array(V.length * 3);
    V.forEach(function (v, i) { pos.set([mx(v.x[k]), my(v.y[k]), mz(drawnZ(v)[k])], 3 * i); });
    dynamicPoints.points.forEach(function (p, i) { p[0] = V[i].x[k]; p[1] = V[i].y[k]; p[2] = drawnZ(V[i])[k]; });
    update(dynamicPoints, "pos", pos);
    linkMeshes.forEach(function (m) {
      const a = byName[m.link.a], b = byName[m.link.b];
      const p0 = [mx(a.x[k]), my(a.y[k]), mz(drawnZ(a)[k])], p1 = [mx(b.x[k]), my(b.y[k]), mz(drawnZ(b)[k])];
      update(m, "pos", new Float32Array(p0.concat(p0, p1, p1)));
      update(m, "other", new Float32Array(p1.concat(p1, p0, p0)));
      m.colour = linkColour(m.link.d[k], m.link.limit);
    });
  }

  function resizeCanvas(c) {
    const r = c.parentNode.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * DPR)), h = Math.max(1, Math.round(r.height * DPR));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    return [Math.max(1, r.width), Math.max(1, r.height)];
  }
  function render() {
    const size = resizeCanvas(glCanvas);
    resizeCanvas(labelCanvas);
    VW = size[0]; VH = size[1];
    MVP = matrix();
    if (!gl) return;
    gl.viewport(0, 0, glCanvas.width, glCanvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.BLEND);
    gl.depthMask(true);
    const blended = [], onTop = [];
    layers.forEach(function (l) {
      if (!active(l)) return;
      if (l.blend) blended.push(l); else if (l.points || l === markerLayers.all) onTop.push(l); else l.draw();
    });
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    blended.forEach(function (l) { l.draw(); });
    gl.disable(gl.DEPTH_TEST);
    onTop.forEach(function (l) { l.draw(); });
    gl.depthMask(true);
    axisLabels();
  }
  function niceTicks(lo, hi, n) {
    const raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw || 1))), f = raw / mag;
    const st = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag, out = [];
    for (let x = Math.ceil(lo / st) * st; x <= hi + 1e-9 * (hi - lo); x += st) out.push(Math.round(x / st) * st);
    return out;
  }
  function axisLabels() {
    const ctx = ctx2d(labelCanvas);
    ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
    ctx.clearRect(0, 0, VW, VH);
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillStyle = "#444";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    function text(s, x, y, z) { const p = project(x, y, z); if (p) ctx.fillText(s, p[0], p[1]); }
    const gx = B[2] - 0.04 * span, gy = B[0] - 0.04 * span;
    niceTicks(B[0], B[1], 5).forEach(function (x) { text(String(x), x, gx, zlo); });
    niceTicks(B[2], B[3], 5).forEach(function (y) { text(String(y), gy, y, zlo); });
    niceTicks(zlo, zhi, 4).forEach(function (z) { text(String(z), B[1] + 0.03 * span, B[2] - 0.03 * span, z); });
    ctx.font = "600 12px system-ui, sans-serif";
    text("x (m)", (B[0] + B[1]) / 2, B[2] - 0.1 * span, zlo);
    text("y (m)", B[0] - 0.1 * span, (B[2] + B[3]) / 2, zlo);
    text("z (m)", B[1] + 0.03 * span, B[2] - 0.03 * span, zhi + 0.12 * (zhi - zlo));
  }
  // Until the GPU has drawn what was asked: reading a pixel back has to wait for it
  // (gl.finish does not: SwiftShader, software WebGL, returns from it at once).
  function rasterised() { if (gl) gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4)); }
  // The 2-D canvases in software (willReadFrequently): drawn here, in parallel with the
  // GPU process's WebGL, not queued behind it (in software WebGL the two share it).
  function ctx2d(c) { return c.getContext("2d", { willReadFrequently: true }); }
  let renderQueued = false;
  function requestRender() {
    if (renderQueued) return;
    renderQueued = true;
    requestAnimationFrame(function () { renderQueued = false; render(); });
  }

  // ------------------------------------------------------------------ legend, mouse
  function legend() {
    const box = document.getElementById("legend");
    box.innerHTML = "";
    layers.forEach(function (l) {
      if (!l.legend) return;
      const row = document.createElement("div");
      row.innerHTML = '<i style="background:' + l.swatch + '"></i>' + esc(l.name);
      row.className = l.visible ? "" : "off";
      row.title = "show / hide";
      row.addEventListener("click", function () { setVisible(l.name, !l.visible); });
      l.row = row;
      box.appendChild(row);
    });
  }
  function setVisible(name, on) {
    layers.forEach(function (l) {
      if (l.name !== name) return;
      l.visible = !!on;
      if (l.row) l.row.className = l.visible ? "" : "off";
    });
    requestRender();
  }
  function showTip(html, ev) {
    tip.innerHTML = html;
    tip.hidden = false;
    const w = tip.offsetWidth, h = tip.offsetHeight;
    tip.style.left = Math.min(ev.clientX + 14, window.innerWidth - w - 4) + "px";
    tip.style.top = Math.max(4, Math.min(ev.clientY + 14, window.innerHeight - h - 4)) + "px";
  }
  function hideTip() { tip.hidden = true; }
  function pathTip(v, k) {
    const l = linkOf(v);
    let s = "<b>" + esc(label(v)) + "</b> step " + k + "<br>t = " + fmt(T[k], 1) + " s<br>speed = " + fmt(v.v[k], 2) + " m/s<br>";
    if (v.kind === "uav") {
      s += "height over ground (under " + esc(v.escorts) + ") = " + fmt(v.hog[k], 2) + " m";
    } else {
      const u = escortOf(v);
      s += "clearance = " + fmt(v.clearance[k], 2) + " m" +
           (u ? "<br>" + esc(u.name) + " height over ground = " + fmt(u.hog[k], 2) + " m" : "");
    }
    return s + "<br>link = " + fmt(l ? l.d[k] : NaN, 2) + " m";
  }
  function pick(px, py) {   // the nearest marker or path point within reach of (px, py)
    let best = null, bestD = 10 * 10;
    layers.forEach(function (l) {
      if (!active(l) || !l.points) return;
      l.points.points.forEach(function (p) {
        const q = project(p[0], p[1], p[2]);
        if (!q) return;
        const d = (q[0] - px) * (q[0] - px) + (q[1] - py) * (q[1] - py);
        if (d < bestD) { bestD = d; best = { text: esc(p.text), step: p.step }; }
      });
    });
    if (best) return best;
    bestD = 12 * 12;
    V.forEach(function (v) {
      if (!active(pathLayers[v.name])) return;
      const z = drawnZ(v);
      for (let k = 0; k < NSTEP; k++) {
        const q = project(v.x[k], v.y[k], z[k]);
        if (!q) continue;
        const d = (q[0] - px) * (q[0] - px) + (q[1] - py) * (q[1] - py);
        if (d < bestD) { bestD = d; best = { vehicle: v, step: k }; }
      }
    });
    return best && { text: pathTip(best.vehicle, best.step), step: best.step };
  }
  let drag = null;
  function local(ev) { const r = glCanvas.getBoundingClientRect(); return [ev.clientX - r.left, ev.clientY - r.top]; }
  sceneDiv.addEventListener("contextmenu", function (ev) { ev.preventDefault(); });
  sceneDiv.addEventListener("pointerdown", function (ev) {
    if (ev.target.closest && ev.target.closest("#legend")) return;
    drag = { x: ev.clientX, y: ev.clientY, moved: false, pan: ev.button === 2 || ev.shiftKey };
    sceneDiv.setPointerCapture(ev.pointerId);
  });
  sceneDiv.addEventListener("pointermove", function (ev) {
    if (drag) {
      const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
      drag.x = ev.clientX; drag.y = ev.clientY;
      if (drag.pan) {   // move the target in the view's plane
        const f = [-Math.cos(cam.el) * Math.cos(cam.az), -Math.cos(cam.el) * Math.sin(cam.az), -Math.sin(cam.el)];
        const r = norm(cross(f, [0, 0, 1])), u = cross(r, f), k = cam.dist / VH;
        for (let i = 0; i < 3; i++) cam.target[i] += (-dx * r[i] + dy * u[i]) * k;
      } else {
        cam.az -= dx * 0.008;
        cam.el = Math.max(0.02, Math.min(1.55, cam.el + dy * 0.008));
      }
      hideTip();
      requestRender();
      return;
    }
    const p = local(ev), hit = pick(p[0], p[1]);
    if (hit) showTip(hit.text, ev); else hideTip();
  });
  sceneDiv.addEventListener("pointerup", function (ev) {
    const was = drag;
    drag = null;
    if (was && !was.moved) {
      const p = local(ev), hit = pick(p[0], p[1]);
      if (hit && hit.step !== undefined) setStep(hit.step);
    }
  });
  sceneDiv.addEventListener("pointerleave", hideTip);
  sceneDiv.addEventListener("wheel", function (ev) {
    ev.preventDefault();
    cam.dist = Math.max(0.1, Math.min(8, cam.dist * Math.exp(ev.deltaY * 0.0012)));
    requestRender();
  }, { passive: false });
  sceneDiv.addEventListener("dblclick", function () {
    Object.assign(cam, JSON.parse(JSON.stringify(HOME)));
    requestRender();
  });

  // ------------------------------------------------------------------ time series
  const panels = [
    { title: "speed (m/s)", domain: [0.78, 1], lines: [], hl: [], marks: [] },
    { title: "UAV height over ground (m)", domain: [0.53, 0.75], lines: [], hl: [], marks: [] },
    { title: "link (m)", domain: [0.28, 0.50], lines: [], hl: [], marks: [] },
    { title: "UGV clearance (m)", domain: [0, 0.25], lines: [], hl: [], marks: [] },
  ];
  const M = { l: 62, r: 14, t: 10, b: 38 };
  (function seriesData() {
    const vmax = {};
    V.forEach(function (v) {
      panels[0].lines.push({ y: v.v, colour: v.color, name: label(v) + " speed" });
      if (v.limits.v_max !== null) vmax[v.limits.v_max] = (vmax[v.limits.v_max] || []).concat([v.kind.toUpperCase()]);
      if (v.kind === "uav") panels[1].lines.push({ y: v.hog, colour: v.color, name: label(v) });
      else panels[3].lines.push({ y: v.clearance, colour: v.color, name: label(v) });
    });
    Object.keys(vmax).forEach(function (k) { panels[0].hl.push([Number(k), "v max " + vmax[k].join("/")]); });
    const bandOf = V.find(function (v) { return v.kind === "uav" && v.limits.h_min !== null && v.limits.h_max !== null; });
    if (bandOf) {
      panels[1].band = [bandOf.limits.h_min, bandOf.limits.h_max];
      panels[1].hl.push([bandOf.limits.h_min, bandOf.limits.h_min + " m"], [bandOf.limits.h_max, bandOf.limits.h_max + " m"]);
    }
    L.forEach(function (l) { panels[2].lines.push({ y: l.d, colour: byName[l.a].color, name: "link " + l.a + "–" + l.b }); });
    if (L.length && L[0].limit !== null) panels[2].hl.push([L[0].limit, L[0].limit + " m"]);
    const ugvLim = V.find(function (v) { return v.kind === "ugv" && v.limits.clearance_min !== null; });
    if (ugvLim) panels[3].hl.push([ugvLim.limits.clearance_min, ugvLim.limits.clearance_min + " m"]);
    // Violations where a series shows the constrained quantity.
    const onSeries = { uav_speed: [0, "v"], ugv_speed: [0, "v"], uav_travel_speed: [0, "v"],
                       ugv_travel_speed: [0, "v"], band: [1, "hog"], ugv_clearance: [3, "clearance"] };
    marked.forEach(function (x) {
      const veh = byName[x.vehicles[0]];
      let where = onSeries[x.constraint], value;
      if (x.constraint === "link") { const l = linkOf(veh); if (l) { where = [2]; value = l.d[x.step]; } }
      else if (where && veh[where[1]]) value = veh[where[1]][x.step];
      if (value === undefined) return;
      panels[where[0]].marks.push([T[x.step], value]);
    });
    panels.forEach(function (p) {
      let lo = Infinity, hi = -Infinity;
      function see(y) { if (y !== null && isFinite(y)) { lo = Math.min(lo, y); hi = Math.max(hi, y); } }
      p.lines.forEach(function (s) { s.y.forEach(see); });
      p.hl.forEach(function (h) { see(h[0]); });
      p.marks.forEach(function (m) { see(m[1]); });
      if (!isFinite(lo)) { lo = 0; hi = 1; }
      const pad = Math.max((hi - lo) * 0.06, 1e-6);
      p.range = [lo - pad, hi + pad];
    });
  })();
  let staticSeries = null, SW = 1, SH = 1;
  function panelBox(p) {
    const h = SH - M.t - M.b;
    return [M.l, M.t + (1 - p.domain[1]) * h, SW - M.l - M.r, (p.domain[1] - p.domain[0]) * h];
  }
  function tx(t) { return M.l + (t - T[0]) / Math.max(T[NSTEP - 1] - T[0], 1e-9) * (SW - M.l - M.r); }
  function ty(p, y) { const b = panelBox(p); return b[1] + b[3] * (1 - (y - p.range[0]) / (p.range[1] - p.range[0])); }
  function drawSeries() {
    const size = resizeCanvas(seriesCanvas);
    SW = size[0]; SH = size[1];
    staticSeries = document.createElement("canvas");
    staticSeries.width = seriesCanvas.width; staticSeries.height = seriesCanvas.height;
    const ctx = ctx2d(staticSeries);
    ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, SW, SH);
    ctx.font = "10px system-ui, sans-serif";
    const xt = niceTicks(T[0], T[NSTEP - 1], 6);
    panels.forEach(function (p, n) {
      const b = panelBox(p);
      ctx.save();
      ctx.beginPath(); ctx.rect(b[0], b[1], b[2], b[3]); ctx.clip();
      ctx.fillStyle = "#f4f6f9"; ctx.fillRect(b[0], b[1], b[2], b[3]);
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 1;
      niceTicks(p.range[0], p.range[1], 3).forEach(function (y) { ctx.beginPath(); ctx.moveTo(b[0], ty(p, y)); ctx.lineTo(b[0] + b[2], ty(p, y)); ctx.stroke(); });
      xt.forEach(function (t) { ctx.beginPath(); ctx.moveTo(tx(t), b[1]); ctx.lineTo(tx(t), b[1] + b[3]); ctx.stroke(); });
      if (p.band) {
        ctx.fillStyle = "rgba(43,138,62,0.12)";
        ctx.fillRect(b[0], ty(p, p.band[1]), b[2], ty(p, p.band[0]) - ty(p, p.band[1]));
      }
      EV.forEach(function (e) {
        ctx.strokeStyle = EVENT; ctx.setLineDash([2, 3]);
        ctx.beginPath(); ctx.moveTo(tx(e.t), b[1]); ctx.lineTo(tx(e.t), b[1] + b[3]); ctx.stroke();
        ctx.setLineDash([]);
        if (n === 0) { ctx.fillStyle = EVENT; ctx.textAlign = "left"; ctx.fillText(e.kind, tx(e.t) + 2, b[1] + 10); }
      });
      p.lines.forEach(function (s) {
        ctx.strokeStyle = s.colour; ctx.lineWidth = 1.6; ctx.beginPath();
        s.y.forEach(function (y, k) { if (k === 0) ctx.moveTo(tx(T[k]), ty(p, y)); else ctx.lineTo(tx(T[k]), ty(p, y)); });
        ctx.stroke();
      });
      p.hl.forEach(function (h) {
        ctx.strokeStyle = BAD; ctx.lineWidth = 1; ctx.setLineDash([5, 4]);
        ctx.beginPath(); ctx.moveTo(b[0], ty(p, h[0])); ctx.lineTo(b[0] + b[2], ty(p, h[0])); ctx.stroke();
        ctx.setLineDash([]);
        const below = ty(p, h[0]) - 12 < b[1];   // the label inside the panel
        ctx.fillStyle = BAD; ctx.textAlign = "right";
        ctx.fillText(h[1], b[0] + b[2] - 3, ty(p, h[0]) + (below ? 9 : -7));
      });
      ctx.strokeStyle = BAD; ctx.lineWidth = 2;
      p.marks.forEach(function (m) {
        const x = tx(m[0]), y = ty(p, m[1]);
        ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x - 4, y + 4); ctx.lineTo(x + 4, y - 4); ctx.stroke();
      });
      ctx.restore();
      ctx.fillStyle = "#444"; ctx.textAlign = "right"; ctx.textBaseline = "middle";
      niceTicks(p.range[0], p.range[1], 3).forEach(function (y) { ctx.fillText(String(+y.toPrecision(6)), b[0] - 4, ty(p, y)); });
      ctx.save();
      ctx.translate(12, b[1] + b[3] / 2); ctx.rotate(-Math.PI / 2);
      ctx.textAlign = "center"; ctx.font = "11px system-ui, sans-serif"; ctx.fillText(p.title, 0, 0);
      ctx.restore();
      ctx.font = "10px system-ui, sans-serif";
      if (n === panels.length - 1) {
        ctx.textAlign = "center"; ctx.textBaseline = "top";
        xt.forEach(function (t) { ctx.fillText(String(t), tx(t), b[1] + b[3] + 4); });
        ctx.font = "11px system-ui, sans-serif";
        ctx.fillText("t (s)", M.l + b[2] / 2, b[1] + b[3] + 18);
      }
    });
    drawCursor();
  }
  function drawCursor() {
    const ctx = ctx2d(seriesCanvas);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(staticSeries, 0, 0);
    ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
    const x = tx(T[step]);
    ctx.strokeStyle = "#222"; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(x, M.t); ctx.lineTo(x, SH - M.b); ctx.stroke();
    panels.forEach(function (p) {
      p.lines.forEach(function (s) {
        ctx.fillStyle = s.colour;
        ctx.beginPath(); ctx.arc(x, ty(p, s.y[step]), 3, 0, 2 * Math.PI); ctx.fill();
      });
    });
  }
  seriesCanvas.addEventListener("pointermove", function (ev) {
    const r = seriesCanvas.getBoundingClientRect(), px = ev.clientX - r.left, py = ev.clientY - r.top;
    const p = panels.find(function (q) { const b = panelBox(q); return py >= b[1] && py <= b[1] + b[3]; });
    if (!p || px < M.l || px > SW - M.r) { hideTip(); return; }
    const k = stepAt(T[0] + (px - M.l) / (SW - M.l - M.r) * (T[NSTEP - 1] - T[0]));
    showTip("t = " + fmt(T[k], 1) + " s" + p.lines.map(function (s) {
      return "<br>" + esc(s.name) + " " + fmt(s.y[k], 2);
    }).join(""), ev);
  });
  seriesCanvas.addEventListener("pointerleave", hideTip);
  seriesCanvas.addEventListener("click", function (ev) {
    const r = seriesCanvas.getBoundingClientRect(), px = ev.clientX - r.left;
    if (px >= M.l && px <= SW - M.r) setStep(stepAt(T[0] + (px - M.l) / (SW - M.l - M.r) * (T[NSTEP - 1] - T[0])));
  });

  // ------------------------------------------------------------------ time control
  let playing = false, lastFrame = null, carry = 0;
  slider.max = String(NSTEP - 1);
  function setStep(k) {
    k = Math.max(0, Math.min(NSTEP - 1, Math.round(k)));
    step = k;
    if (Number(slider.value) !== k) slider.value = String(k);
    const parts = ["t = " + fmt(T[k], 1).padStart(6) + " s   step " + k + "/" + (NSTEP - 1)];
    L.forEach(function (l) {
      parts.push("link " + l.a + "–" + l.b + " " + fmt(l.d[k], 1) + " m" + (l.limit !== null && l.d[k] > l.limit ? " > " + l.limit : ""));
    });
    V.forEach(function (v) { if (v.kind === "uav") parts.push(v.name + " h " + fmt(v.hog[k], 1) + " m"); });
    readout.textContent = parts.join("   ");
    if (gl) moveDynamic(k);
    requestRender();
    if (staticSeries) drawCursor();
  }
  function frame(ts) {
    if (!playing) return;
    if (lastFrame !== null) {
      carry += (ts - lastFrame) / 1000 * Number(speedSelect.value) / D.dt;
      const advance = Math.floor(carry);
      if (advance > 0) {
        carry -= advance;
        if (step + advance >= NSTEP - 1) { setStep(NSTEP - 1); pause(); return; }
        setStep(step + advance);
      }
    }
    lastFrame = ts;
    requestAnimationFrame(frame);
  }
  function play() {
    if (step >= NSTEP - 1) setStep(0);
    playing = true; lastFrame = null; carry = 0;
    playButton.innerHTML = "&#10074;&#10074; pause";
    requestAnimationFrame(frame);
  }
  function pause() { playing = false; playButton.innerHTML = "&#9654; play"; }
  playButton.addEventListener("click", function () { if (playing) pause(); else play(); });
  slider.addEventListener("input", function () { setStep(Number(slider.value)); });
  document.addEventListener("keydown", function (e) {
    if (e.key === " " && e.target.tagName !== "INPUT" && e.target.tagName !== "SELECT") {
      e.preventDefault(); if (playing) pause(); else play();
    }
  });
  window.addEventListener("resize", function () { drawSeries(); requestRender(); });

  // ------------------------------------------------------------------ start
  // What tests and benchmarks read: the layers as drawn, the markers where they stand,
  // where a vehicle's step is on the screen.
  window.agplanView = {
    data: D, setStep: setStep, step: function () { return step; }, setVisible: setVisible,
    layers: function () {
      return layers.map(function (l) { return { name: l.name, visible: l.visible, shown: active(l), legend: l.legend }; });
    },
    markers: function () {
      return dynamicPoints ? dynamicPoints.points.map(function (p, i) { return { name: V[i].name, x: p[0], y: p[1], z: p[2] }; }) : [];
    },
    frameMs: function () {   // one whole frame drawn and rasterised now, in ms
      const t0 = performance.now();
      render();
      rasterised();
      return performance.now() - t0;
    },
    project: function (name, k) {   // page coordinates of a vehicle's step
      const v = byName[name], q = project(v.x[k], v.y[k], drawnZ(v)[k]), r = glCanvas.getBoundingClientRect();
      return q && [r.left + q[0], r.top + q[1]];
    },
  };
  if (gl) buildScene();
  legend();
  performance.mark("agplan:built");
  setStep(0);
  render();   // the GPU process rasterises while this process draws the series
  drawSeries();
  performance.mark("agplan:series");
  rasterised();   // the first frame on the canvas, not only asked for
  performance.mark("agplan:3d");
  requestAnimationFrame(function () {
    window.agplanView.readyMs = performance.now();   // since navigation started
    performance.mark("agplan:ready");
    document.body.dataset.ready = "1";
  });
})();
