// The run report's signal viewer: pick recorded signals, one panel per unit, hover for values,
// a cursor that follows the animation (and a click that moves it there). Data: #signal-data.
(function () {
  const data = JSON.parse(document.getElementById("signal-data").textContent);
  const picker = document.getElementById("signal-picker");
  const panels = document.getElementById("signal-panels");
  const readout = document.getElementById("signal-readout");
  const video = document.querySelector("video");
  const colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                   "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
  const time = data.time;
  let cursor = null;
  for (const [index, signal] of data.signals.entries()) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.value = index;
    box.checked = data.shown.includes(signal.name);
    box.addEventListener("change", draw);
    label.append(box, " " + signal.name + (signal.unit ? " [" + signal.unit + "]" : ""));
    picker.append(label);
  }
  function chosen() {
    return [...picker.querySelectorAll("input:checked")].map(b => data.signals[+b.value]);
  }
  function draw() {
    panels.replaceChildren();
    const byUnit = new Map();
    for (const signal of chosen()) {
      const unit = signal.unit || "1";
      if (!byUnit.has(unit)) byUnit.set(unit, []);
      byUnit.get(unit).push(signal);
    }
    for (const [unit, signals] of byUnit) panels.append(panel(unit, signals));
  }
  function panel(unit, signals) {
    const canvas = document.createElement("canvas");
    canvas.width = 1000;
    canvas.height = 230;
    canvas.className = "signal-panel";
    const g = { left: 70, right: 10, top: 10, bottom: 34 };
    const t0 = time[0], t1 = time[time.length - 1] > t0 ? time[time.length - 1] : t0 + 1;
    let lo = Infinity, hi = -Infinity;
    for (const s of signals) for (const v of s.values) if (Number.isFinite(v)) {
      lo = Math.min(lo, v); hi = Math.max(hi, v);
    }
    if (!(hi > lo)) { lo = (Number.isFinite(lo) ? lo : 0) - 1; hi = lo + 2; }
    const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
    const x = t => g.left + (t - t0) / (t1 - t0) * (canvas.width - g.left - g.right);
    const y = v => canvas.height - g.bottom - (v - lo) / (hi - lo) * (canvas.height - g.top - g.bottom);
    const ctx = canvas.getContext("2d");
    function paint() {
      ctx.clearRect(0, 0, canvas.width, canvas.height);
      ctx.strokeStyle = "#999"; ctx.fillStyle = "#333"; ctx.font = "12px sans-serif";
      ctx.strokeRect(g.left, g.top, canvas.width - g.left - g.right, canvas.height - g.top - g.bottom);
      for (let k = 0; k <= 4; k++) {
        const v = lo + k * (hi - lo) / 4, t = t0 + k * (t1 - t0) / 4;
        ctx.textAlign = "left";
        ctx.fillText(v.toPrecision(3), 4, y(v) + 4);
        ctx.textAlign = k === 0 ? "left" : k === 4 ? "right" : "center";
        ctx.fillText(t.toFixed(2), x(t), canvas.height - g.bottom + 16);
      }
      ctx.textAlign = "right";
      ctx.fillText("t [s]", canvas.width - g.right, canvas.height - 4);
      ctx.textAlign = "left";
      ctx.save(); ctx.translate(12, canvas.height / 2 + 20); ctx.rotate(-Math.PI / 2);
      ctx.fillText("[" + unit + "]", 0, 0); ctx.restore();
      signals.forEach((s, i) => {
        ctx.strokeStyle = colours[data.signals.indexOf(s) % colours.length];
        ctx.beginPath();
        s.values.forEach((v, k) => k ? ctx.lineTo(x(time[k]), y(v)) : ctx.moveTo(x(time[k]), y(v)));
        ctx.stroke();
        ctx.fillStyle = ctx.strokeStyle;
        ctx.fillText(s.name, g.left + 8 + 190 * (i % 4), g.top + 14 + 14 * Math.floor(i / 4));
      });
      if (cursor !== null) {
        ctx.strokeStyle = "#000"; ctx.beginPath();
        ctx.moveTo(x(cursor), g.top); ctx.lineTo(x(cursor), canvas.height - g.bottom); ctx.stroke();
      }
    }
    canvas.paint = paint;
    const timeAt = event => {
      const box = canvas.getBoundingClientRect();
      const px = (event.clientX - box.left) * canvas.width / box.width;
      return t0 + (px - g.left) / (canvas.width - g.left - g.right) * (t1 - t0);
    };
    canvas.addEventListener("mousemove", event => {
      const k = nearest(timeAt(event));
      readout.textContent = "t = " + time[k].toFixed(4) + " s: " + signals.map(
        s => s.name + " = " + s.values[k].toPrecision(5) + " " + (s.unit || "")).join(", ");
    });
    canvas.addEventListener("click", event => {
      if (video && data.animation) {
        video.currentTime = Math.max(0, (timeAt(event) - data.animation.start_s) / data.animation.speed);
      } else {
        moveCursor(timeAt(event));
      }
    });
    paint();
    return canvas;
  }
  function nearest(t) {
    let lo = 0, hi = time.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (time[mid] <= t) lo = mid; else hi = mid; }
    return Math.abs(time[hi] - t) < Math.abs(time[lo] - t) ? hi : lo;
  }
  function moveCursor(t) {
    cursor = t;
    for (const canvas of panels.children) canvas.paint();
  }
  if (video && data.animation) {
    video.addEventListener("timeupdate", () =>
      moveCursor(data.animation.start_s + video.currentTime * data.animation.speed));
  }
  draw();
})();
