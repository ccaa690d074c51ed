/* mvfactor report: draws the charts of report.html from the data in #mvf-data.
 *
 * Needs Plotly (inlined before this script). Everything is local: no request leaves the
 * page. The page keeps its own state in #mvf-state (JSON: errors caught, charts drawn,
 * frames the player advanced), which the test suite reads from a headless browser.
 * Open the page with #play at the end of its address to start the player at once.
 */
(function () {
  "use strict";
  var state = window.__mvf;
  var D = JSON.parse(document.getElementById("mvf-data").textContent);
  var V = D.views.length, T = D.frames.length, P = D.points.length;
  var CONFIG = { displaylogo: false, responsive: true, scrollZoom: true };
  var VIEW_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                      "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
  var BONE = "#1f5fbf", JOINT = "#d0342c", OBSERVED = "#7c8595";

  function writeState() {
    document.getElementById("mvf-state").textContent = JSON.stringify(state);
  }
  function drawn(name, promise) {
    return Promise.resolve(promise).then(function () {
      state.drawn[name] = true;
      var el = document.getElementById(name);
      if (el) {
        var r = el.getBoundingClientRect();
        state.rects[name] = [r.left + window.scrollX, r.top + window.scrollY, r.width, r.height];
      }
      writeState();
    }, function (err) {
      state.errors.push(name + ": " + (err && err.message ? err.message : String(err)));
      writeState();
    });
  }
  function colour(v) { return VIEW_COLOURS[v % VIEW_COLOURS.length]; }
  function frameText(i) {
    var f = D.frames[i];
    return D.fps ? "frame " + f + "  (t = " + (f / D.fps).toFixed(2) + " s)" : "frame " + f;
  }
  function axisId(prefix, n) { return prefix + (n === 0 ? "" : String(n + 1)); }

  /* ---------------------------------------------------------------- 3-D player */
  function pose3d(t) {
    var jx = [], jy = [], jz = [], bx = [], by = [], bz = [], base = t * P * 3;
    for (var p = 0; p < P; p++) {
      jx.push(D.xyz[base + 3 * p]); jy.push(D.xyz[base + 3 * p + 1]); jz.push(D.xyz[base + 3 * p + 2]);
    }
    D.bones.forEach(function (b) {
      bx.push(jx[b[0]], jx[b[1]], null); by.push(jy[b[0]], jy[b[1]], null); bz.push(jz[b[0]], jz[b[1]], null);
    });
    return { bones: [bx, by, bz], joints: [jx, jy, jz] };
  }
  function sceneRanges(which) {
    var r = D.ranges[which];
    var span = [r[0][1] - r[0][0], r[1][1] - r[1][0], r[2][1] - r[2][0]];
    var m = Math.max(span[0], span[1], span[2]) || 1;
    return {
      "scene.xaxis.range": r[0], "scene.yaxis.range": r[1], "scene.zaxis.range": r[2],
      "scene.aspectratio": { x: span[0] / m, y: span[1] / m, z: span[2] / m }
    };
  }
  /* Several people: each point's colour, and each bone vertex's person (for a colour scale). */
  function pointColours(single) {
    if (!D.people) { return single; }
    return D.person_of.map(function (k) { return D.person_colours[k]; });
  }
  function boneLine(width) {
    if (!D.people) { return { color: BONE, width: width }; }
    var values = [], n = D.people.length, scale = [];
    D.bones.forEach(function (b) { var k = D.person_of[b[0]]; values.push(k, k, k); });
    D.person_colours.forEach(function (c, k) { scale.push([n > 1 ? k / (n - 1) : 0, c]); });
    if (n === 1) { scale.push([1, D.person_colours[0]]); }
    return { color: values, colorscale: scale, cmin: 0, cmax: Math.max(n - 1, 1), width: width };
  }
  function drawPlayer() {
    var first = pose3d(0);
    var traces = [
      { type: "scatter3d", mode: "lines", name: "bones", x: first.bones[0], y: first.bones[1],
        z: first.bones[2], line: boneLine(6), hoverinfo: "skip" },
      { type: "scatter3d", mode: "markers", name: "keypoints", x: first.joints[0],
        y: first.joints[1], z: first.joints[2], text: D.points,
        marker: { color: pointColours(JOINT), size: 3.5 }, hovertemplate: "%{text}<extra></extra>" }
    ];
    D.cameras3d.forEach(function (c, v) {
      traces.push({ type: "scatter3d", mode: "lines", name: c.name, x: c.lines[0], y: c.lines[1],
                    z: c.lines[2], line: { color: colour(v), width: 3 }, hoverinfo: "skip",
                    legendgroup: c.name });
      traces.push({ type: "scatter3d", mode: "text", x: [c.label[0]], y: [c.label[1]], z: [c.label[2]],
                    text: [c.name], textfont: { color: colour(v), size: 13 }, showlegend: false,
                    hovertext: [c.note], hoverinfo: "text", legendgroup: c.name });
    });
    (D.people || []).forEach(function (name, k) {  // a legend entry per person
      traces.push({ type: "scatter3d", mode: "markers", name: name, x: [null], y: [null],
                    z: [null], marker: { color: D.person_colours[k], size: 6 }, hoverinfo: "skip" });
    });
    var ranges = sceneRanges(D.cameras3d.length ? "all" : "body");
    var scene = {
      xaxis: { title: { text: "x" }, range: ranges["scene.xaxis.range"] },
      yaxis: { title: { text: "y" }, range: ranges["scene.yaxis.range"] },
      zaxis: { title: { text: "z" }, range: ranges["scene.zaxis.range"] },
      aspectmode: "manual", aspectratio: ranges["scene.aspectratio"],
      camera: { up: D.up, eye: D.eye }, dragmode: "orbit"
    };
    var layout = { scene: scene, margin: { l: 0, r: 0, t: 0, b: 0 }, uirevision: "keep",
                   legend: { x: 0.01, y: 0.99 }, showlegend: true };
    return Plotly.newPlot("player3d", traces, layout, CONFIG);
  }

  /* ---------------------------------------------------------- 2-D image views */
  function xyAt(source, v, t, p) {
    var k = 2 * (t * P + p);
    return [source[v][k], source[v][k + 1]];
  }
  function imageTraces(t) {
    var out = [];
    for (var v = 0; v < V; v++) {
      var ox = [], oy = [], rx = [], ry = [], bx = [], by = [];
      for (var p = 0; p < P; p++) {
        if (D.obs) { var o = xyAt(D.obs, v, t, p); ox.push(o[0]); oy.push(o[1]); }
        var r = xyAt(D.rep, v, t, p); rx.push(r[0]); ry.push(r[1]);
      }
      D.bones.forEach(function (b) { bx.push(rx[b[0]], rx[b[1]], null); by.push(ry[b[0]], ry[b[1]], null); });
      out.push({ bx: bx, by: by, rx: rx, ry: ry, ox: ox, oy: oy });
    }
    return out;
  }
  function drawImages() {
    var pieces = imageTraces(0), traces = [], cols = Math.min(V, 4), rows = Math.ceil(V / cols);
    var layout = { grid: { rows: rows, columns: cols, pattern: "independent" }, showlegend: true,
                   // the top margin keeps the toolbar (top right, ~30 px) above the titles
                   margin: { l: 40, r: 10, t: 64, b: 30 }, legend: { orientation: "h", y: -0.04 },
                   annotations: [] , height: rows * 430 };
    pieces.forEach(function (piece, v) {
      var xa = axisId("x", v), ya = axisId("y", v);
      traces.push({ type: "scatter", mode: "lines", x: piece.bx, y: piece.by, xaxis: xa, yaxis: ya,
                    line: { color: BONE, width: 2 }, name: "reprojected", legendgroup: "rep",
                    showlegend: v === 0, hoverinfo: "skip" });
      traces.push({ type: "scatter", mode: "markers", x: piece.rx, y: piece.ry, xaxis: xa, yaxis: ya,
                    marker: { color: pointColours(BONE), size: 5 }, text: D.points, name: "reprojected keypoint",
                    showlegend: false, legendgroup: "rep",
                    hovertemplate: "%{text} reprojected (%{x:.1f}, %{y:.1f})<extra></extra>" });
      traces.push({ type: "scatter", mode: "markers", x: piece.ox, y: piece.oy, xaxis: xa, yaxis: ya,
                    marker: { color: OBSERVED, symbol: "x-thin", size: 8, line: { width: 1.5, color: OBSERVED } },
                    text: D.points, name: "observed", showlegend: v === 0, legendgroup: "obs",
                    hovertemplate: "%{text} observed (%{x:.1f}, %{y:.1f})<extra></extra>" });
      var b = D.image[v];
      layout[axisId("xaxis", v)] = { range: [b[0], b[1]], constrain: "domain", zeroline: false };
      layout[axisId("yaxis", v)] = { range: [b[3], b[2]], scaleanchor: xa, zeroline: false };
      layout.annotations.push({ text: D.views[v], showarrow: false, xref: xa + " domain",
                                yref: ya + " domain", x: 0.02, y: 1.0, yanchor: "bottom",
                                font: { color: colour(v), size: 13 } });
    });
    return Plotly.newPlot("images2d", traces, layout, CONFIG);
  }
  function updateImages(t) {
    var pieces = imageTraces(t), xs = [], ys = [], idx = [];
    pieces.forEach(function (piece, v) {
      xs.push(piece.bx, piece.rx, piece.ox); ys.push(piece.by, piece.ry, piece.oy);
      idx.push(3 * v, 3 * v + 1, 3 * v + 2);
    });
    return Plotly.restyle("images2d", { x: xs, y: ys }, idx);
  }

  /* --------------------------------------------------------- errors over time */
  function errorAt(v, t, p) {
    if (!D.obs) return null;
    var o = xyAt(D.obs, v, t, p), r = xyAt(D.rep, v, t, p);
    if (o[0] === null || r[0] === null) return null;
    return Math.hypot(o[0] - r[0], o[1] - r[1]);
  }
  function drawSeries(p) {
    var traces = [], layout = { grid: { rows: V, columns: 1, pattern: "independent" },
                                height: 150 * V + 60, margin: { l: 60, r: 10, t: 10, b: 40 },
                                legend: { orientation: "h", y: 1.02, yanchor: "bottom" }, shapes: [],
                                annotations: [] };
    for (var v = 0; v < V; v++) {
      var xa = axisId("x", v), ya = axisId("y", v);
      ["x", "y"].forEach(function (c, k) {
        var obs = [], rep = [];
        for (var t = 0; t < T; t++) {
          obs.push(D.obs ? xyAt(D.obs, v, t, p)[k] : null); rep.push(xyAt(D.rep, v, t, p)[k]);
        }
        var col = k === 0 ? "#1f5fbf" : "#c0392b";
        traces.push({ type: "scatter", mode: "lines", x: D.frames, y: rep, xaxis: xa, yaxis: ya,
                      line: { color: col, width: 1.6 }, name: c + " reprojected",
                      legendgroup: c + "r", showlegend: v === 0 });
        if (D.obs) {
          traces.push({ type: "scatter", mode: "markers", x: D.frames, y: obs, xaxis: xa, yaxis: ya,
                        marker: { color: col, size: 4, opacity: 0.55 }, name: c + " observed",
                        legendgroup: c + "o", showlegend: v === 0 });
        }
      });
      layout[axisId("xaxis", v)] = { matches: v ? "x" : undefined, showticklabels: v === V - 1,
                                     title: v === V - 1 ? { text: "frame" } : undefined };
      layout[axisId("yaxis", v)] = { title: { text: D.views[v] + " (px)" } };
      layout.shapes.push({ type: "line", xref: xa, yref: ya + " domain", x0: D.frames[0],
                           x1: D.frames[0], y0: 0, y1: 1, line: { color: "#888", width: 1, dash: "dot" } });
    }
    return Plotly.react("series2d", traces, layout, CONFIG);
  }
  function drawHeatmaps() {
    var traces = [], all = [];
    var layout = { grid: { rows: V, columns: 1, pattern: "independent" },
                   // 13 px a keypoint row: its 9 px label does not reach the next one's
                   height: V * Math.max(140, 13 * P + 40) + 50, margin: { l: 90, r: 10, t: 10, b: 40 },
                   plot_bgcolor: "#bfbfbf",  // missing cells grey: the scale's 0 px is pale yellow
                   coloraxis: { colorscale: "YlOrRd", reversescale: true, cmin: 0, cmax: D.heat_max,
                                colorbar: { title: { text: "px" } } } };
    for (var v = 0; v < V; v++) {
      var z = [];
      for (var p = 0; p < P; p++) {
        var row = [];
        for (var t = 0; t < T; t++) { var e = errorAt(v, t, p); row.push(e); if (e !== null) all.push(e); }
        z.push(row);
      }
      var xa = axisId("x", v), ya = axisId("y", v);
      traces.push({ type: "heatmap", x: D.frames, y: D.points, z: z, xaxis: xa, yaxis: ya,
                    coloraxis: "coloraxis", name: D.views[v],
                    hovertemplate: D.views[v] + "<br>%{y}, frame %{x}<br>%{z:.1f} px<extra></extra>" });
      layout[axisId("xaxis", v)] = { matches: v ? "x" : undefined, showticklabels: v === V - 1 };
      layout[axisId("yaxis", v)] = { title: { text: D.views[v] }, tickfont: { size: 9 },
                                     autorange: "reversed", dtick: 1 };
    }
    return Plotly.newPlot("heatmaps", traces, layout, CONFIG);
  }
  function drawPerFrame() {
    var traces = [];
    for (var v = 0; v < V; v++) {
      var y = [];
      for (var t = 0; t < T; t++) {
        var s = 0, n = 0;
        for (var p = 0; p < P; p++) { var e = errorAt(v, t, p); if (e !== null) { s += e * e; n++; } }
        y.push(n ? Math.sqrt(s / n) : null);
      }
      traces.push({ type: "scatter", mode: "lines", x: D.frames, y: y, name: D.views[v],
                    line: { color: colour(v), width: 1.5 } });
    }
    var layout = { height: 300, margin: { l: 60, r: 10, t: 10, b: 40 },
                   xaxis: { title: { text: "frame" } },
                   yaxis: { title: { text: "RMS error (px)" }, rangemode: "tozero" } };
    return Plotly.newPlot("perframe", traces, layout, CONFIG);
  }
  function drawPerPoint() {
    var traces = [];
    for (var v = 0; v < V; v++) {
      var y = [];
      for (var p = 0; p < P; p++) {
        var s = 0, n = 0;
        for (var t = 0; t < T; t++) { var e = errorAt(v, t, p); if (e !== null) { s += e * e; n++; } }
        y.push(n ? Math.sqrt(s / n) : null);
      }
      traces.push({ type: "bar", x: D.points, y: y, name: D.views[v], marker: { color: colour(v) } });
    }
    var layout = { height: 320, barmode: "group", margin: { l: 60, r: 10, t: 10, b: 90 },
                   yaxis: { title: { text: "RMS error (px)" } } };
    return Plotly.newPlot("perpoint", traces, layout, CONFIG);
  }
  function drawRecoveryError() {
    var x = [], y = [], text = [];
    for (var t = 0; t < T; t++) {
      for (var p = 0; p < P; p++) {
        x.push(t * P + p); y.push(D.ep[t * P + p]); text.push(D.points[p] + ", frame " + D.frames[t]);
      }
    }
    var traces = [{ type: "scatter", mode: "lines", x: x, y: y, text: text, line: { width: 0.8, color: BONE },
                    hovertemplate: "%{text}<br>e = %{y:.4f}<extra></extra>", name: "e_p(t)" }];
    var layout = { height: 300, margin: { l: 60, r: 10, t: 10, b: 40 },
                   xaxis: { title: { text: "feature point t\u00b7P + p" } },
                   yaxis: { title: { text: "e_p(t) in " + D.ep_view }, rangemode: "tozero" } };
    return Plotly.newPlot("recovery", traces, layout, CONFIG);
  }
  function drawSingularValues() {
    var n = D.sv.length, x = [], colours = [];
    for (var k = 0; k < n; k++) { x.push("\u03c3" + (k + 1)); colours.push(k < 3 ? BONE : "#9aa3b2"); }
    var traces = [{ type: "bar", x: x, y: D.sv, marker: { color: colours },
                    hovertemplate: "%{x} = %{y:.4g}<extra></extra>" }];
    // a label per decade (10^3, 10^4): the minor digits 2-9 ran into each other
    var low = Math.min.apply(null, D.sv.filter(function (v) { return v > 0; }));
    var decades = Math.log10(Math.max.apply(null, D.sv) / low);
    var layout = { height: 300, margin: { l: 60, r: 10, t: 10, b: 40 },
                   yaxis: { type: "log", title: { text: D.sv_label }, exponentformat: "power",
                            dtick: decades >= 1 ? 1 : "D2" } };
    return Plotly.newPlot("singular", traces, layout, CONFIG);
  }
  function drawCounts() {
    var names = Object.keys(D.counts), traces = [];
    var palette = ["#1e7a3c", "#7fb069", "#b3261e", "#b35c00", "#7c8595"];
    names.forEach(function (name, k) {
      traces.push({ type: "bar", orientation: "h", y: ["observations"], x: [D.counts[name]], name: name,
                    marker: { color: palette[k % palette.length] },
                    hovertemplate: name + ": %{x}<extra></extra>" });
    });
    var layout = { barmode: "stack", height: 170, margin: { l: 100, r: 10, t: 10, b: 30 },
                   legend: { orientation: "h", y: -0.35 } };
    return Plotly.newPlot("counts", traces, layout, CONFIG);
  }

  function drawSync() {
    var traces = [], S = D.sync;
    [["before", "x", "y"], ["after", "x2", "y2"]].forEach(function (pair) {
      var rows = S[pair[0]] || [];
      rows.forEach(function (row, v) {
        var x = [];
        for (var t = 0; t < row.length; t++) x.push(t);
        traces.push({ type: "scatter", mode: "lines", x: x, y: row, xaxis: pair[1], yaxis: pair[2],
                      name: S.views[v] + " (" + pair[0] + ")", legendgroup: S.views[v] });
      });
    });
    var layout = { height: 420, margin: { l: 60, r: 10, t: 10, b: 40 },
                   grid: { rows: 2, columns: 1, pattern: "independent" },
                   yaxis: { title: { text: "as read" } }, yaxis2: { title: { text: "after sync" } },
                   xaxis2: { title: { text: "row (frame index)" } } };
    return Plotly.newPlot("sync", traces, layout, CONFIG);
  }

  /* ------------------------------------------------------------ the controls */
  var current = 0, playing = false, startIndex = 0, startTime = 0, lastImages = 0, lastCursor = 0;
  var slider = document.getElementById("frame-slider"), playButton = document.getElementById("play");
  var speedSelect = document.getElementById("speed"), label = document.getElementById("frame-label");
  var keypointSelect = document.getElementById("keypoint");
  slider.max = String(T - 1);

  function show(i, force) {
    i = Math.max(0, Math.min(T - 1, i));
    if (i !== current) { state.advanced += 1; }
    current = i;
    state.frame = D.frames[i];
    slider.value = String(i);
    label.textContent = frameText(i);
    var pose = pose3d(i);
    Plotly.restyle("player3d", { x: [pose.bones[0], pose.joints[0]], y: [pose.bones[1], pose.joints[1]],
                                 z: [pose.bones[2], pose.joints[2]] }, [0, 1]);
    var now = performance.now();
    if (force || !playing || now - lastImages > 150) { lastImages = now; updateImages(i); }
    var series = document.getElementById("series2d");  // absent without the detections
    if (series && series.data && (force || !playing || now - lastCursor > 300)) {
      lastCursor = now;
      var update = {};
      for (var v = 0; v < V; v++) {
        update["shapes[" + v + "].x0"] = D.frames[i]; update["shapes[" + v + "].x1"] = D.frames[i];
      }
      Plotly.relayout("series2d", update);
    }
    var gd = document.getElementById("player3d");
    state.shown = { frame: D.frames[i], first_point: [gd.data[1].x[0], gd.data[1].y[0], gd.data[1].z[0]] };
    writeState();
  }
  function speed() { return parseFloat(speedSelect.value) || 1; }
  function play() {
    playing = true; playButton.textContent = "\u275a\u275a pause";
    startIndex = current >= T - 1 ? 0 : current; startTime = performance.now();
  }
  function pause() { playing = false; playButton.textContent = "\u25b6 play"; show(current, true); }
  function tick() {
    if (!playing) return;
    var rate = (D.fps || 30) * speed() / D.stride;  // player frames per second
    var i = startIndex + Math.floor((performance.now() - startTime) / 1000 * rate);
    if (i >= T) { startIndex = 0; startTime = performance.now(); i = 0; }
    if (i !== current) show(i, false);
  }
  playButton.addEventListener("click", function () { if (playing) { pause(); } else { play(); } });
  slider.addEventListener("input", function () { show(parseInt(slider.value, 10), true); if (playing) play(); });
  speedSelect.addEventListener("change", function () { if (playing) play(); });
  document.getElementById("view-body").addEventListener("click", function () {
    Plotly.relayout("player3d", sceneRanges("body"));
  });
  document.getElementById("view-all").addEventListener("click", function () {
    Plotly.relayout("player3d", sceneRanges("all"));
  });
  document.addEventListener("keydown", function (event) {
    if (event.target && event.target.tagName === "SELECT") return;
    if (event.key === " ") { event.preventDefault(); if (playing) { pause(); } else { play(); } }
    if (event.key === "ArrowRight") { show(current + 1, true); }
    if (event.key === "ArrowLeft") { show(current - 1, true); }
  });

  /* ------------------------------------------------------- layout self-check */
  /* What overlaps on the page as drawn: a chart's toolbar (modebar) over a panel's title,
   * or two tick labels of one axis over each other. The test suite reads state.overlaps. */
  function boxesOf(el, selector) {
    return Array.prototype.map.call(el.querySelectorAll(selector), function (node) {
      return { node: node, r: node.getBoundingClientRect() };
    }).filter(function (b) { return b.r.width > 0 && b.r.height > 0; });
  }
  function meet(a, b) {
    return a.left < b.right - 0.5 && b.left < a.right - 0.5 && a.top < b.bottom - 0.5 &&
           b.top < a.bottom - 0.5;
  }
  function overlaps() {
    var found = [];
    Array.prototype.forEach.call(document.querySelectorAll(".js-plotly-plot"), function (el) {
      var bar = el.querySelector(".modebar");
      var barBox = bar ? bar.getBoundingClientRect() : null;
      boxesOf(el, "g.annotation, .g-gtitle, .g-xtitle, .g-ytitle, [class^='g-y'][class$='title']")
        .forEach(function (title) {
          if (barBox && barBox.width > 0 && meet(barBox, title.r)) {
            found.push(el.id + ": the toolbar covers '" + title.node.textContent + "'");
          }
        });
      ["xtick", "ytick"].forEach(function (kind) {
        Array.prototype.forEach.call(el.querySelectorAll(".xaxislayer-above, .yaxislayer-above"),
          function (layer) {
            // rotated labels have boxes that meet when the glyphs do not: left out
            var ticks = boxesOf(layer, "g." + kind + " text").filter(function (b) {
              return !/rotate\((?!0[,)])/.test(b.node.getAttribute("transform") || "");
            });
            for (var i = 0; i < ticks.length; i++) {
              for (var j = i + 1; j < ticks.length; j++) {
                if (meet(ticks[i].r, ticks[j].r)) {
                  found.push(el.id + ": tick labels '" + ticks[i].node.textContent + "' and '" +
                             ticks[j].node.textContent + "' overlap");
                }
              }
            }
          });
      });
    });
    return found;
  }

  /* ------------------------------------------------------------------ start */
  var jobs = [drawn("player3d", drawPlayer()), drawn("images2d", drawImages())];
  if (D.obs) {
    D.points.forEach(function (name, p) {
      var option = document.createElement("option");
      option.value = String(p); option.textContent = name; keypointSelect.appendChild(option);
    });
    keypointSelect.value = String(D.worst_point);
    keypointSelect.addEventListener("change", function () {
      drawSeries(parseInt(keypointSelect.value, 10)).then(function () { show(current, true); });
    });
    var heat = drawHeatmaps().then(function (gd) {
      gd.on("plotly_click", function (event) {  // a cell: its keypoint and frame
        var point = event.points[0], t = D.frames.indexOf(point.x), p = D.points.indexOf(point.y);
        if (p >= 0) { keypointSelect.value = String(p); drawSeries(p); }
        if (t >= 0) { if (playing) pause(); show(t, true); }
      });
    });
    jobs.push(drawn("series2d", drawSeries(D.worst_point)), drawn("heatmaps", heat),
              drawn("perframe", drawPerFrame()), drawn("perpoint", drawPerPoint()));
  }
  if (D.ep) jobs.push(drawn("recovery", drawRecoveryError()));
  if (D.sv) jobs.push(drawn("singular", drawSingularValues()));
  if (D.counts) jobs.push(drawn("counts", drawCounts()));
  if (D.sync) jobs.push(drawn("sync", drawSync()));
  Promise.all(jobs).then(function () {
    state.ready = true;
    state.overlaps = overlaps();
    state.resources = performance.getEntriesByType("resource").map(function (e) { return e.name; });
    show(0, true);
    setInterval(tick, 30);
    if (/(^|[#&])play\b/.test(window.location.hash.slice(1))) play();
    writeState();
  });
})();
