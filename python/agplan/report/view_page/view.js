// agplan view: draws the data of agplan.report.page.view_data with plotly.js.
// The page knows vehicles only as the entries of D.vehicles (name, kind, escorts, arrays),
// so a fleet is more entries, not more code.
(function () {
  "use strict";
  const startMs = performance.now();
  const D = JSON.parse(document.getElementById("view-data").textContent);
  const T = D.t, NSTEP = T.length;
  const V = D.vehicles, L = D.links, W = D.world;
  const byName = {};
  V.forEach(function (v) { byName[v.name] = v; });
  const sceneDiv = document.getElementById("view3d");
  const seriesDiv = document.getElementById("charts");
  const slider = document.getElementById("time");
  const readout = document.getElementById("readout");
  const playButton = document.getElementById("play");
  const speedSelect = document.getElementById("speed");
  const BAD = "#c92a2a";

  function label(v) {
    return v.name === v.kind ? v.kind.toUpperCase() : v.name + " (" + v.kind.toUpperCase() + ")";
  }
  function drawnZ(v) {   // a UGV is drawn a little above the downsampled ground
    if (!v._z) v._z = v.kind === "ugv" ? v.z.map(function (z) { return z + D.draw_lift_m; }) : v.z;
    return v._z;
  }
  function fmt(x, d) { return (x === null || x === undefined || isNaN(x)) ? "–" : Number(x).toFixed(d); }
  function escortOf(ugv) { return V.find(function (u) { return u.kind === "uav" && u.escorts === ugv.name; }); }
  function linkOf(v) { return L.find(function (l) { return l.a === v.name || l.b === v.name; }); }
  // Link colour: green up to half the limit, through amber at 3/4, red at and above it
  // (rgb() strings: plotly's WebGL traces read no hsl()).
  const GREEN = [43, 138, 62], AMBER = [240, 160, 0], RED = [201, 42, 42];
  function mix(a, b, f) { return a.map(function (x, i) { return Math.round(x + (b[i] - x) * f); }); }
  function linkColour(d, limit) {
    const r = limit === null ? 0 : d / limit;
    const c = r >= 1 ? RED : r <= 0.5 ? GREEN : r <= 0.75 ? mix(GREEN, AMBER, (r - 0.5) / 0.25)
                                                          : mix(AMBER, RED, (r - 0.75) / 0.25);
    return "rgb(" + c.join(",") + ")";
  }

  // ------------------------------------------------------------------ header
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
      box.innerHTML = '<p class="note">' + (vd.feasible ? "No violations: every constraint holds at the steps and along the segments." : "") + "</p>";
      return;
    }
    const kinds = Array.from(new Set(vd.violations.map(function (x) { return x.constraint; })));
    const note = document.createElement("p");
    note.className = "note";
    note.textContent = vd.violations.length + " violation(s) listed, of " + kinds.join(", ") +
                       "; a row moves the time control to its step.";
    box.appendChild(note);
    const table = document.createElement("table");
    table.innerHTML = "<tr><th>constraint</th><th>vehicle</th><th>t (s)</th><th>step</th><th>steps in all</th><th>what</th></tr>";
    vd.violations.forEach(function (x) {
      const tr = document.createElement("tr");
      tr.className = "violation";
      const cells = [x.constraint, x.vehicles.join(", ") || "–", x.step >= 0 ? fmt(T[x.step], 1) : "–",
                     x.step >= 0 ? String(x.step) : "–", String(x.count), x.message];
      cells.forEach(function (c, i) {
        const td = document.createElement("td");
        td.textContent = c;
        if (i === 0) td.className = "constraint";
        tr.appendChild(td);
      });
      if (x.step >= 0) tr.addEventListener("click", function () { setStep(x.step); });
      table.appendChild(tr);
    });
    box.appendChild(table);
  })();

  // ------------------------------------------------------------------ 3-D scene
  const traces = [{
    type: "surface", x: W.x, y: W.y, z: W.z, surfacecolor: W.colour, colorscale: W.colourscale,
    cmin: 0, cmax: 1, showscale: false, name: "terrain (roads grey)", hoverinfo: "skip",
    lighting: { ambient: 0.75, diffuse: 0.6, specular: 0.05 }, showlegend: true,
  }];
  function column(c, name, colour, opacity, group, first) {
    return { type: "mesh3d", x: c.x, y: c.y, z: c.z, i: c.i, j: c.j, k: c.k, color: colour,
             opacity: opacity, flatshading: true, name: name, legendgroup: group, showlegend: first,
             hoverinfo: "name" };
  }
  W.nofly.forEach(function (c, n) {
    traces.push(column(c, "no-fly zone (to the UAV ceiling, " + fmt(W.ceiling, 0) + " m)", "#ff7b00", 0.55, "nofly", n === 0));
  });
  V.forEach(function (v) {
    let extra, custom;
    if (v.kind === "uav") {
      const l = linkOf(v);
      custom = T.map(function (t, k) { return [t, v.v[k], v.hog[k], l ? l.d[k] : NaN]; });
      extra = "height over ground (under " + v.escorts + ") = %{customdata[2]:.2f} m<br>link = %{customdata[3]:.2f} m";
    } else {
      const u = escortOf(v), l = linkOf(v);
      custom = T.map(function (t, k) { return [t, v.v[k], v.clearance[k], l ? l.d[k] : NaN, u ? u.hog[k] : NaN]; });
      extra = "clearance = %{customdata[2]:.2f} m<br>link = %{customdata[3]:.2f} m" +
              (u ? "<br>" + u.name + " height over ground = %{customdata[4]:.2f} m" : "");
    }
    traces.push({ type: "scatter3d", mode: "lines", x: v.x, y: v.y, z: drawnZ(v), name: label(v),
                  legendgroup: v.name, line: { color: v.color, width: 6 }, customdata: custom,
                  hovertemplate: "<b>" + label(v) + "</b><br>t = %{customdata[0]:.1f} s<br>speed = %{customdata[1]:.2f} m/s<br>" + extra + "<extra></extra>" });
  });
  function endpoints(k, name, symbol, fill) {
    return { type: "scatter3d", mode: "markers", name: name,
             x: V.map(function (v) { return v.x[k]; }), y: V.map(function (v) { return v.y[k]; }),
             z: V.map(function (v) { return drawnZ(v)[k]; }), text: V.map(label),
             hovertemplate: "%{text} " + name + "<extra></extra>",
             marker: { symbol: symbol, size: 5, color: fill, line: { color: "#000", width: 1 } } };
  }
  traces.push(endpoints(0, "start", "circle", "#ffffff"));
  traces.push(endpoints(NSTEP - 1, "end", "square", "#2ca02c"));
  const marked = D.verdict.violations.filter(function (x) { return x.step >= 0 && x.step < NSTEP && x.vehicles.length; });
  if (marked.length) {
    traces.push({ type: "scatter3d", mode: "markers", name: "violation",
                  x: marked.map(function (x) { return byName[x.vehicles[0]].x[x.step]; }),
                  y: marked.map(function (x) { return byName[x.vehicles[0]].y[x.step]; }),
                  z: marked.map(function (x) { return drawnZ(byName[x.vehicles[0]])[x.step]; }),
                  text: marked.map(function (x) { return x.constraint + " at t = " + fmt(T[x.step], 1) + " s: " + x.message; }),
                  hovertemplate: "%{text}<extra></extra>",
                  marker: { symbol: "x", size: 7, color: BAD } });
  }
  const eventTraces = [];
  D.events.forEach(function (e, n) {
    if (!e.column) return;
    eventTraces.push({ index: traces.length, t: e.t });
    traces.push(column(e.column, e.kind + " from t = " + fmt(e.t, 1) + " s", e.kind === "block" ? BAD : "#ff8c00",
                       0.5, "event" + n, true));
  });
  const pathCount = V.length;
  const firstPath = 1 + W.nofly.length;
  const dynamic = [];
  V.forEach(function (v) {
    dynamic.push(traces.length);
    traces.push({ type: "scatter3d", mode: "markers", x: [v.x[0]], y: [v.y[0]], z: [drawnZ(v)[0]],
                  name: label(v) + " now", showlegend: false, hoverinfo: "name", line: { color: v.color },
                  marker: { symbol: v.kind === "uav" ? "diamond" : "square", size: 8, color: v.color,
                            line: { color: "#000", width: 2 } } });
  });
  L.forEach(function (l) {
    const a = byName[l.a], b = byName[l.b];
    dynamic.push(traces.length);
    traces.push({ type: "scatter3d", mode: "lines", name: "link " + l.a + "–" + l.b, showlegend: false,
                  hoverinfo: "name", x: [a.x[0], b.x[0]], y: [a.y[0], b.y[0]],
                  z: [drawnZ(a)[0], drawnZ(b)[0]], line: { color: linkColour(l.d[0], l.limit), width: 7 } });
  });
  const bx = W.bounds[1] - W.bounds[0], by = W.bounds[3] - W.bounds[2], m = Math.max(bx, by);
  const sceneLayout = {
    margin: { l: 0, r: 0, t: 0, b: 0 }, showlegend: true, uirevision: "keep",
    legend: { x: 0.01, y: 0.99, bgcolor: "rgba(255,255,255,0.8)" },
    scene: { aspectmode: "manual", aspectratio: { x: bx / m, y: by / m, z: 0.3 },
             xaxis: { title: { text: "x (m)" } }, yaxis: { title: { text: "y (m)" } },
             zaxis: { title: { text: "z (m)" } },
             camera: { eye: { x: -0.45, y: -1.0, z: 1.25 } } },
  };

  // ------------------------------------------------------------------ time series
  const panels = [
    { axis: "y", title: "speed (m/s)", domain: [0.78, 1] },
    { axis: "y2", title: "UAV height over ground (m)", domain: [0.53, 0.75] },
    { axis: "y3", title: "link (m)", domain: [0.28, 0.50] },
    { axis: "y4", title: "UGV clearance (m)", domain: [0, 0.25] },
  ];
  const series = [], shapes = [{ type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1,
                                  line: { color: "#222", width: 1.5 } }];
  function hline(axis, y, text) {
    if (y === null || y === undefined) return;
    shapes.push({ type: "line", xref: "paper", x0: 0, x1: 1, yref: axis, y0: y, y1: y,
                  line: { color: BAD, width: 1, dash: "dash" }, label: { text: text, textposition: "end", yanchor: "top", font: { size: 10, color: BAD } } });
  }
  function line(axis, y, v, name) {
    series.push({ type: "scatter", mode: "lines", x: T, y: y, name: name, yaxis: axis, xaxis: "x",
                  line: { color: v.color, width: 1.8 }, hovertemplate: name + " %{y:.2f}<extra></extra>" });
  }
  const vmax = {};
  V.forEach(function (v) {
    line("y", v.v, v, label(v) + " speed");
    if (v.limits.v_max !== null) vmax[v.limits.v_max] = (vmax[v.limits.v_max] || []).concat([v.kind.toUpperCase()]);
    if (v.kind === "uav") line("y2", v.hog, v, label(v));
    else line("y4", v.clearance, v, label(v));
  });
  Object.keys(vmax).forEach(function (k) { hline("y", Number(k), "v max " + vmax[k].join("/")); });
  const bandOf = V.find(function (v) { return v.kind === "uav" && v.limits.h_min !== null && v.limits.h_max !== null; });
  if (bandOf) {
    shapes.push({ type: "rect", xref: "paper", x0: 0, x1: 1, yref: "y2", y0: bandOf.limits.h_min, y1: bandOf.limits.h_max,
                  fillcolor: "rgba(43,138,62,0.12)", line: { width: 0 }, layer: "below" });
    hline("y2", bandOf.limits.h_min, bandOf.limits.h_min + " m");
    hline("y2", bandOf.limits.h_max, bandOf.limits.h_max + " m");
  }
  L.forEach(function (l) {
    series.push({ type: "scatter", mode: "lines", x: T, y: l.d, yaxis: "y3", xaxis: "x",
                  name: "link " + l.a + "–" + l.b, line: { color: byName[l.a].color, width: 1.8 },
                  hovertemplate: "link " + l.a + "–" + l.b + " %{y:.2f} m<extra></extra>" });
  });
  if (L.length) hline("y3", L[0].limit, L[0].limit + " m");
  const ugvLim = V.find(function (v) { return v.kind === "ugv" && v.limits.clearance_min !== null; });
  if (ugvLim) hline("y4", ugvLim.limits.clearance_min, ugvLim.limits.clearance_min + " m");
  // Violations where a series shows the constrained quantity.
  const onSeries = { uav_speed: ["y", "v"], ugv_speed: ["y", "v"], uav_travel_speed: ["y", "v"],
                     ugv_travel_speed: ["y", "v"], band: ["y2", "hog"], ugv_clearance: ["y4", "clearance"] };
  const vx = { y: [], y2: [], y3: [], y4: [] }, vy = { y: [], y2: [], y3: [], y4: [] }, vt = { y: [], y2: [], y3: [], y4: [] };
  marked.forEach(function (x) {
    const veh = byName[x.vehicles[0]];
    let where = onSeries[x.constraint], value;
    if (x.constraint === "link") { const l = linkOf(veh); if (l) { where = ["y3"]; value = l.d[x.step]; } }
    else if (where && veh[where[1]]) value = veh[where[1]][x.step];
    if (value === undefined) return;
    vx[where[0]].push(T[x.step]); vy[where[0]].push(value); vt[where[0]].push(x.constraint + ": " + x.message);
  });
  Object.keys(vx).forEach(function (axis) {
    if (!vx[axis].length) return;
    series.push({ type: "scatter", mode: "markers", x: vx[axis], y: vy[axis], text: vt[axis], yaxis: axis, xaxis: "x",
                  name: "violation", marker: { symbol: "x", size: 9, color: BAD }, hovertemplate: "%{text}<extra></extra>" });
  });
  D.events.forEach(function (e) {
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: e.t, x1: e.t, y0: 0, y1: 1,
                  line: { color: "#ff8c00", width: 1, dash: "dot" },
                  label: { text: e.kind, textposition: "start", font: { size: 10 } } });
  });
  const seriesLayout = { margin: { l: 62, r: 14, t: 10, b: 38 }, showlegend: false, hovermode: "x",
                         shapes: shapes, uirevision: "keep",
                         xaxis: { anchor: "y4", title: { text: "t (s)" }, range: [T[0], T[NSTEP - 1]] } };
  panels.forEach(function (p, n) {
    const key = n === 0 ? "yaxis" : "yaxis" + (n + 1);
    seriesLayout[key] = { domain: p.domain, title: { text: p.title, font: { size: 11 } }, zeroline: false };
  });

  // ------------------------------------------------------------------ time control
  let step = 0, playing = false, lastFrame = null, carry = 0, shownEvents = null;
  slider.max = String(NSTEP - 1);
  function setStep(k) {
    k = Math.max(0, Math.min(NSTEP - 1, Math.round(k)));
    step = k;
    if (Number(slider.value) !== k) slider.value = String(k);
    const upd = { x: [], y: [], z: [], "line.color": [] };
    V.forEach(function (v) {
      upd.x.push([v.x[k]]); upd.y.push([v.y[k]]); upd.z.push([drawnZ(v)[k]]); upd["line.color"].push(v.color);
    });
    const parts = ["t = " + fmt(T[k], 1).padStart(6) + " s   step " + k + "/" + (NSTEP - 1)];
    L.forEach(function (l) {
      const a = byName[l.a], b = byName[l.b];
      upd.x.push([a.x[k], b.x[k]]); upd.y.push([a.y[k], b.y[k]]); upd.z.push([drawnZ(a)[k], drawnZ(b)[k]]);
      upd["line.color"].push(linkColour(l.d[k], l.limit));
      parts.push("link " + l.a + "–" + l.b + " " + fmt(l.d[k], 1) + " m" + (l.limit !== null && l.d[k] > l.limit ? " > " + l.limit : ""));
    });
    V.forEach(function (v) { if (v.kind === "uav") parts.push(v.name + " h " + fmt(v.hog[k], 1) + " m"); });
    readout.textContent = parts.join("   ");
    Plotly.restyle(sceneDiv, upd, dynamic);
    const visible = eventTraces.map(function (e) { return T[k] >= e.t; });
    if (eventTraces.length && String(visible) !== shownEvents) {
      shownEvents = String(visible);
      Plotly.restyle(sceneDiv, { visible: visible }, eventTraces.map(function (e) { return e.index; }));
    }
    Plotly.relayout(seriesDiv, { "shapes[0].x0": T[k], "shapes[0].x1": T[k] });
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

  // WebGL at the screen's own pixel ratio (plotly's default, 2, draws four times the
  // pixels on an ordinary screen: a quarter of the time per frame where WebGL is software).
  const config = { responsive: true, displaylogo: false,
                   plotGlPixelRatio: Math.max(1, Math.min(2, window.devicePixelRatio || 1)) };
  Promise.all([Plotly.newPlot(sceneDiv, traces, sceneLayout, config),
               Plotly.newPlot(seriesDiv, series, seriesLayout, config)]).then(function () {
    seriesDiv.on("plotly_click", function (ev) {
      if (ev.points && ev.points.length) setStep(ev.points[0].x / D.dt);
    });
    sceneDiv.on("plotly_click", function (ev) {
      const p = ev.points && ev.points[0];
      if (p && p.curveNumber >= firstPath && p.curveNumber < firstPath + pathCount) setStep(p.pointNumber);
    });
    setStep(0);
    window.agplanView.readyMs = performance.now();   // since navigation started
    document.body.dataset.ready = "1";
  });
  window.agplanView = { data: D, setStep: setStep, step: function () { return step; }, startMs: startMs };
})();
