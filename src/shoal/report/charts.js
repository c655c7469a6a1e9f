// Shoal's comparison and sweep reports: each figure of the JSON block #shoal-data is a plotly figure whose
// trace fields may be {"$a": key}, an array sent as base64 (P.arrays[key]), decoded here.
// Sets document.body.dataset.ready = "1" when every plot is drawn, "error" (and data-error) if one failed.
(function () {
  "use strict";
  var P = JSON.parse(document.getElementById("shoal-data").textContent);
  var TYPES = { f4: Float32Array, f8: Float64Array, u2: Uint16Array, u4: Uint32Array };
  var CONFIG = { responsive: true, displaylogo: false };

  function arr(key) {
    var spec = P.arrays[key];
    var bin = atob(spec.b64);
    var bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return Array.prototype.slice.call(new TYPES[spec.dtype](bytes.buffer));
  }

  function resolve(value) {
    if (Array.isArray(value)) return value.map(resolve);
    if (value !== null && typeof value === "object") {
      if ("$a" in value) return arr(value.$a);
      var out = {};
      for (var k in value) out[k] = resolve(value[k]);
      return out;
    }
    return value;
  }

  var done = P.figures.map(function (fig) {
    return Plotly.newPlot(document.getElementById(fig.id), resolve(fig.data), fig.layout, CONFIG);
  });
  Promise.all(done).then(function () {
    document.body.dataset.ready = "1";
  }, function (err) {
    document.body.dataset.ready = "error";
    document.body.dataset.error = String(err);
    console.error("Shoal report: " + err);
  });
})();
