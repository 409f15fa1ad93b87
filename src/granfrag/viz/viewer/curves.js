/* granfrag viewer: the run's curves beside the view (forces, broken bonds, piston displacement
   against time), drawn on one 2-D canvas, with a cursor at the frame shown; a click or a drag on
   them picks the frame nearest that time. */
"use strict";

GF.CURSOR = "rgb(214, 0, 120)";
GF.CURVE_COLOURS = { load: "#1f5fa8", reaction: "#e07b00", floor: "#2a9d4b",
  broken_bonds: "#b3261e", piston_displacement: "#5b4a9e" };

/* About five round tick values covering [lo, hi]. */
GF.ticks = function (lo, hi) {
  if (!(hi > lo)) hi = lo + 1;
  const raw = (hi - lo) / 5, p = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
  const out = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) out.push(Math.abs(t) < 1e-12 * step ? 0 : t);
  return out;
};

GF.Curves = class {
  constructor(canvas, meta, onSeek) {
    this.canvas = canvas; this.meta = meta; this.onSeek = onSeek;
    const c = meta.curves, cols = Object.fromEntries(c.columns.map((k) => [k.key, k]));
    const forces = ["load", "reaction", "floor"].filter((k) => cols[k]).map((k) => cols[k]);
    this.panels = [];
    if (forces.length) this.panels.push({ title: "forces on the bed [N]", series: forces, scale: 1 });
    if (cols.broken_bonds) this.panels.push({ title: "broken bonds", series: [cols.broken_bonds], scale: 1 });
    if (cols.piston_displacement)
      this.panels.push({ title: "piston displacement [mm]", series: [cols.piston_displacement], scale: 1e3 });
    this.time = c.time.map((t) => t * 1e3);  // [ms]
    const tt = this.time.concat(meta.times.map((t) => t * 1e3)).filter((t) => t !== null);
    this.t0 = Math.min(...tt); this.t1 = Math.max(...tt);
    if (!(this.t1 > this.t0)) this.t1 = this.t0 + 1;
    this.cursor = 0;
    let dragging = false;
    const seek = (e) => {
      const r = canvas.getBoundingClientRect(), x = e.clientX - r.left;
      const t = this.t0 + ((x - this.left) / (this.width - this.left - this.right)) * (this.t1 - this.t0);
      this.onSeek(t / 1e3);
    };
    canvas.addEventListener("pointerdown", (e) => { dragging = true; canvas.setPointerCapture(e.pointerId); seek(e); });
    canvas.addEventListener("pointermove", (e) => dragging && seek(e));
    canvas.addEventListener("pointerup", () => (dragging = false));
  }

  /* The cursor's x on the canvas [CSS px] at time t [s]. */
  cursorX(t) {
    return this.left + ((t * 1e3 - this.t0) / (this.t1 - this.t0)) * (this.width - this.left - this.right);
  }

  draw(t) {
    this.cursor = t;
    const cv = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = (this.width = cv.clientWidth), h = cv.clientHeight;
    if (cv.width !== Math.round(w * dpr) || cv.height !== Math.round(h * dpr)) {
      cv.width = Math.round(w * dpr); cv.height = Math.round(h * dpr);
    }
    const g = cv.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.font = "11px system-ui, sans-serif";
    this.left = 52; this.right = 10;
    const count = Math.max(this.panels.length, 1), gap = 10, bottom = 30;
    const ph = (h - bottom - gap * count) / count;
    this.panels.forEach((panel, k) => this.drawPanel(g, panel, gap + k * (ph + gap), ph, k === count - 1));
    const x = this.cursorX(t);
    g.strokeStyle = GF.CURSOR; g.lineWidth = 2;
    g.beginPath(); g.moveTo(x, gap + 17); g.lineTo(x, h - bottom); g.stroke();
    g.fillStyle = "#333"; g.textAlign = "center";
    g.fillText("time [ms]", (this.left + w - this.right) / 2, h - 4);
  }

  drawPanel(g, panel, top, height, last) {
    const x0 = this.left, x1 = this.width - this.right, t = this.time, head = 17;
    const y0 = top + head, ph = height - head;
    // the header: the panel's title, and a key of its curves when it has several
    g.fillStyle = "#1d2430"; g.textAlign = "left"; g.font = "600 11px system-ui, sans-serif";
    g.fillText(panel.title, x0 - 44, top + 11);
    g.font = "11px system-ui, sans-serif";
    if (panel.series.length > 1) {
      let x = x1;
      for (const s of panel.series.slice().reverse()) {
        const label = s.label;
        x -= g.measureText(label).width;
        g.fillStyle = "#333"; g.fillText(label, x, top + 11);
        x -= 18;
        g.strokeStyle = GF.CURVE_COLOURS[s.key] || "#333"; g.lineWidth = 2.5;
        g.beginPath(); g.moveTo(x, top + 7); g.lineTo(x + 14, top + 7); g.stroke();
        x -= 10;
      }
    }
    let lo = Infinity, hi = -Infinity;
    for (const s of panel.series)
      for (const v of s.values) if (v !== null) { lo = Math.min(lo, v * panel.scale); hi = Math.max(hi, v * panel.scale); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    lo = Math.min(lo, 0);
    if (!(hi > lo)) hi = lo + 1;
    hi += 0.05 * (hi - lo);
    const X = (v) => x0 + ((v - this.t0) / (this.t1 - this.t0)) * (x1 - x0);
    const Y = (v) => y0 + ph - ((v - lo) / (hi - lo)) * ph;
    g.strokeStyle = "#d9dde3"; g.lineWidth = 1; g.fillStyle = "#555"; g.textAlign = "right";
    for (const v of GF.ticks(lo, hi)) {
      if (v > hi) continue;
      g.beginPath(); g.moveTo(x0, Y(v)); g.lineTo(x1, Y(v)); g.stroke();
      g.fillText(GF.fmt(v), x0 - 4, Y(v) + 4);
    }
    g.textAlign = "center";
    for (const v of GF.ticks(this.t0, this.t1)) {
      g.beginPath(); g.moveTo(X(v), y0); g.lineTo(X(v), y0 + ph); g.stroke();
      if (last) g.fillText(GF.fmt(v), X(v), y0 + ph + 13);
    }
    g.strokeStyle = "#9aa1ab"; g.strokeRect(x0, y0, x1 - x0, ph);
    panel.series.forEach((s) => {
      g.strokeStyle = GF.CURVE_COLOURS[s.key] || "#333"; g.lineWidth = 1.6;
      g.beginPath();
      let pen = false;
      s.values.forEach((v, i) => {
        if (v === null || t[i] === null) { pen = false; return; }
        const px = X(t[i]), py = Y(v * panel.scale);
        pen ? g.lineTo(px, py) : g.moveTo(px, py);
        pen = true;
      });
      g.stroke();
    });
  }
};

/* A number as a short label (3 significant digits at most). */
GF.fmt = function (v) {
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(1);
  return String(Number(v.toPrecision(3)));
};
