// Shoal's report page: turns the JSON block #shoal-data (arrays as base64 typed arrays) into plotly plots.
// Sets document.body.dataset.ready = "1" when every plot is drawn, "error" (and data-error) if one failed.
(function () {
  "use strict";
  var P = JSON.parse(document.getElementById("shoal-data").textContent);
  var TYPES = { f4: Float32Array, f8: Float64Array, u2: Uint16Array, u4: Uint32Array };
  var decoded = {};
  var COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                 "#bcbd22", "#17becf"];
  var CONFIG = { responsive: true, displaylogo: false };

  function arr(key) {
    if (!(key in decoded)) {
      var spec = P.arrays[key];
      var bin = atob(spec.b64);
      var bytes = new Uint8Array(bin.length);
      for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
      decoded[key] = new TYPES[spec.dtype](bytes.buffer);
    }
    return decoded[key];
  }

  function fmt(v, digits) {
    return (Math.abs(v) >= 1e5 || (Math.abs(v) < 1e-3 && v !== 0)) ? v.toExponential(digits - 1) : v.toFixed(digits);
  }

  // --- the 3-D view -------------------------------------------------------------------------------------
  function view(V) {
    var N = V.vehicles.length, F = V.frames, E = V.edges.length;
    var S = arr(V.state), T = arr(V.frame_time), ERR = arr(V.edge_error), REF = arr(V.reference);
    var R = V.reference_samples, L = V.heading_length;
    var DEG = 180 / Math.PI;
    function s(f, n, k) { return S[(f * N + n) * 12 + k]; }

    var ref = { x: [], y: [], z: [] };
    for (var n = 0; n < N; n++) {
      for (var r = 0; r < R; r++) {
        var o = (n * R + r) * 3;
        ref.x.push(REF[o]); ref.y.push(REF[o + 1]); ref.z.push(REF[o + 2]);
      }
      ref.x.push(NaN); ref.y.push(NaN); ref.z.push(NaN);
    }

    function frameData(f) {
      var px = [], py = [], pz = [], text = [], hx = [], hy = [], hz = [], tx = [], ty = [], tz = [];
      var ex = [], ey = [], ez = [], ec = [];
      var first = Math.max(0, f - V.trail_frames);
      for (var n = 0; n < N; n++) {
        var x = s(f, n, 0), y = s(f, n, 1), z = s(f, n, 2), th = s(f, n, 4), ps = s(f, n, 5);
        px.push(x); py.push(y); pz.push(z);
        var lines = ["<b>" + V.vehicles[n] + "</b>  t = " + fmt(T[f], 4) + " s"];
        var pose = [], vel = [];
        for (var d = 0; d < V.dofs.length; d++) {
          var i = V.dofs[d];
          pose.push(V.eta_dofs[d] + " = " + (i < 3 ? fmt(s(f, n, i), 3) + " m" : fmt(s(f, n, i) * DEG, 2) + "°"));
          vel.push(V.nu_dofs[d] + " = " + fmt(s(f, n, 6 + i), 3) + (i < 3 ? " m/s" : " rad/s"));
        }
        lines.push(pose.join(", "));
        lines.push(vel.join(", "));
        text.push(lines.join("<br>"));
        // the heading: the body x axis in the earth frame (NED)
        hx.push(x, x + L * Math.cos(ps) * Math.cos(th), NaN);
        hy.push(y, y + L * Math.sin(ps) * Math.cos(th), NaN);
        hz.push(z, z - L * Math.sin(th), NaN);
        for (var g = first; g <= f; g++) { tx.push(s(g, n, 0)); ty.push(s(g, n, 1)); tz.push(s(g, n, 2)); }
        tx.push(NaN); ty.push(NaN); tz.push(NaN);
      }
      for (var k = 0; k < E; k++) {
        var a = V.edges[k][0], b = V.edges[k][1], err = ERR[f * E + k];
        ex.push(s(f, a, 0), s(f, b, 0), NaN); ey.push(s(f, a, 1), s(f, b, 1), NaN);
        ez.push(s(f, a, 2), s(f, b, 2), NaN); ec.push(err, err, err);
      }
      return [
        { x: tx, y: ty, z: tz },
        { x: ex, y: ey, z: ez, "line.color": ec },
        { x: hx, y: hy, z: hz },
        { x: px, y: py, z: pz, hovertext: text },
      ];
    }

    var scale = V.error_scale > 0 ? V.error_scale : 1;
    var f0 = frameData(0);
    var colours = [];
    for (var m = 0; m < N; m++) colours.push(COLOURS[m % COLOURS.length]);
    var data = [
      { type: "scatter3d", mode: "lines", name: "reference paths", x: ref.x, y: ref.y, z: ref.z,
        line: { color: "#999", width: 2, dash: "dash" }, hoverinfo: "skip" },
      { type: "scatter3d", mode: "lines", name: "trails", x: f0[0].x, y: f0[0].y, z: f0[0].z,
        line: { color: "#1f77b4", width: 3 }, opacity: 0.6, hoverinfo: "skip" },
      { type: "scatter3d", mode: "lines", name: "formation edges (colour: d - d*, m)", x: f0[1].x, y: f0[1].y,
        z: f0[1].z, hoverinfo: "skip",
        line: { width: 6, color: f0[1]["line.color"], colorscale: "RdBu", reversescale: true, cmin: -scale,
                cmax: scale, showscale: E > 0, colorbar: { title: { text: "d - d* (m)" }, x: 1.02, len: 0.6 } } },
      { type: "scatter3d", mode: "lines", name: "headings", x: f0[2].x, y: f0[2].y, z: f0[2].z,
        line: { color: "#222", width: 5 }, hoverinfo: "skip" },
      { type: "scatter3d", mode: "markers", name: "vehicles", x: f0[3].x, y: f0[3].y, z: f0[3].z,
        hovertext: f0[3].hovertext, hoverinfo: "text", marker: { size: 5, color: colours } },
    ];
    var frames = [], steps = [];
    for (var f = 0; f < F; f++) {
      var fd = frameData(f), name = "f" + f;
      frames.push({
        name: name, traces: [1, 2, 3, 4],
        data: [
          { x: fd[0].x, y: fd[0].y, z: fd[0].z },
          { x: fd[1].x, y: fd[1].y, z: fd[1].z, line: { width: 6, color: fd[1]["line.color"], colorscale: "RdBu",
            reversescale: true, cmin: -scale, cmax: scale, showscale: E > 0,
            colorbar: { title: { text: "d - d* (m)" }, x: 1.02, len: 0.6 } } },
          { x: fd[2].x, y: fd[2].y, z: fd[2].z },
          { x: fd[3].x, y: fd[3].y, z: fd[3].z, hovertext: fd[3].hovertext },
        ],
      });
      steps.push({ method: "animate", label: fmt(T[f], 4), value: name,
                   args: [[name], { mode: "immediate", frame: { duration: 0, redraw: true }, transition: { duration: 0 } }] });
    }
    var rg = V.range;
    var layout = {
      title: { text: "The fleet: trails, headings (black), reference paths (dashed), formation edges" },
      height: 640, margin: { l: 0, r: 0, t: 50, b: 0 }, showlegend: true, legend: { x: 0, y: 1 },
      scene: {
        aspectmode: "manual", aspectratio: { x: V.aspect[0], y: V.aspect[1], z: V.aspect[2] },
        camera: { eye: { x: 1.3, y: -1.3, z: 0.9 } },
        xaxis: { title: { text: "x (m)" }, range: rg[0] },
        yaxis: { title: { text: "y (m)" }, range: rg[1] },
        zaxis: { title: { text: "z (m, down)" }, range: [rg[2][1], rg[2][0]] },
      },
      updatemenus: [{
        type: "buttons", showactive: false, x: 0.05, y: 0.02, xanchor: "right", yanchor: "top", direction: "left",
        buttons: [
          { label: "Play", method: "animate",
            args: [null, { mode: "immediate", fromcurrent: true, frame: { duration: 60, redraw: true },
                           transition: { duration: 0 } }] },
          { label: "Pause", method: "animate",
            args: [[null], { mode: "immediate", frame: { duration: 0, redraw: true }, transition: { duration: 0 } }] },
        ],
      }],
      sliders: [{
        active: 0, steps: steps, x: 0.08, len: 0.9, y: 0.02, yanchor: "top", pad: { t: 10 },
        currentvalue: { prefix: "t = ", suffix: " s", visible: true }, font: { color: "rgba(0,0,0,0)" },
        ticklen: 0, minorticklen: 0,
      }],
    };
    var div = document.getElementById("view3d");
    return Plotly.newPlot(div, { data: data, layout: layout, frames: frames, config: CONFIG });
  }

  // --- the figures -----------------------------------------------------------------------------------------
  var TIME = arr(P.time);
  var figureDivs = [];

  function series(fig) {
    var rows = fig.rows, nRows = rows.length, gap = 0.12 / Math.max(nRows, 1);
    var height = (1 - gap * (nRows - 1)) / nRows;
    var colourOf = {}, next = 0, data = [], shown = {};
    var layout = {
      title: { text: fig.title }, height: 170 * nRows + 130, margin: { l: 80, r: 20, t: 70, b: 50 },
      hovermode: "closest", legend: { orientation: "h", x: 0, y: -0.12 / Math.max(nRows, 1) - 0.02 },
      xaxis: { title: { text: "time (s)" }, anchor: nRows > 1 ? "y" + nRows : "y", showspikes: true },
    };
    rows.forEach(function (row, r) {
      var axis = r === 0 ? "y" : "y" + (r + 1);
      var top = 1 - r * (height + gap);
      layout[r === 0 ? "yaxis" : "yaxis" + (r + 1)] = { title: { text: row.ylabel }, domain: [top - height, top] };
      row.curves.forEach(function (c) {
        var group = c.vehicle === null ? (c.name || "") : c.vehicle;
        if (!(group in colourOf)) colourOf[group] = COLOURS[next++ % COLOURS.length];
        var y = arr(c.y), x = TIME;
        if (c.x) {
          var idx = arr(c.x);
          x = new Float64Array(idx.length);
          for (var i = 0; i < idx.length; i++) x[i] = TIME[idx[i]];
        }
        var name = c.name || (c.vehicle + (c.kind === "actual" || c.kind === "error" ? "" : " " + c.kind));
        var key = name;
        var dashed = c.kind === "reference" || c.kind === "demanded";
        data.push({
          type: "scatter", mode: "lines", x: x, y: y, xaxis: "x", yaxis: axis, name: name,
          legendgroup: c.vehicle === null ? name : c.vehicle, showlegend: !shown[key],
          line: { color: colourOf[group], width: dashed ? 1.6 : 1.2, dash: dashed ? "dash" : "solid" },
        });
        shown[key] = true;
      });
    });
    var div = document.getElementById(fig.id);
    figureDivs.push(div);
    return Plotly.newPlot(div, data, layout, CONFIG);
  }

  // One time axis: a zoom or pan of one figure's time axis is applied to every other figure.
  var syncing = false;
  function linkTimeAxes() {
    figureDivs.forEach(function (div) {
      div.on("plotly_relayout", function (ev) {
        if (syncing) return;
        var update = null;
        if ("xaxis.range[0]" in ev) update = { "xaxis.range": [ev["xaxis.range[0]"], ev["xaxis.range[1]"]] };
        else if (ev["xaxis.range"]) update = { "xaxis.range": ev["xaxis.range"] };
        else if (ev["xaxis.autorange"]) update = { "xaxis.autorange": true };
        if (!update) return;
        syncing = true;
        Promise.all(figureDivs.filter(function (d) { return d !== div; }).map(function (d) {
          return Plotly.relayout(d, update);
        })).then(function () { syncing = false; }, function () { syncing = false; });
      });
    });
  }

  var t0 = performance.now();
  window.shoalTimings = {};
  function timed(name, f) { var a = performance.now(); var r = f(); window.shoalTimings[name] = performance.now() - a; r.then(function () { window.shoalTimings[name + " done"] = performance.now() - t0; }); return r; }
  var done = [timed("view3d", function () { return view(P.view); })].concat(P.figures.map(function (f) {
    return timed(f.id, function () { return series(f); });
  }));
  Promise.all(done).then(function () {
    linkTimeAxes();
    window.shoalTimings.total = performance.now() - t0;
    document.body.dataset.ready = "1";
  }, function (err) {
    document.body.dataset.ready = "error";
    document.body.dataset.error = String(err);
    console.error("Shoal report: " + err);
  });
})();
