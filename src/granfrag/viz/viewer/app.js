/* granfrag viewer: the page's controls (time slider, play, colour, cut, camera) tied to the data,
   the renderer, the curves and the legend; window.viewer is what a test (or a user's console) can
   drive and read. */
"use strict";

GF.LABELS = {
  damage: ["damage", "the share of an element's bonds broken"],
  speed: ["speed [m/s]", "each element's speed"],
  fragment: ["fragment", "each fragment its own colour"],
  grain: ["grain", "each grain its own colour"],
};

GF.legend = function (box, mode, meta, frame) {
  const [title, note] = GF.LABELS[mode];
  let html = `<div class="title">${title}</div>`;
  if (mode === "damage" || mode === "speed") {
    const top = mode === "damage" ? "1" : `\u2265 ${GF.fmt(meta.speed_scale)}`;
    const mid = mode === "damage" ? "0.5" : GF.fmt(meta.speed_scale / 2);
    html += `<canvas width="256" height="1"></canvas><div class="ticks"><span>0</span><span>${mid}</span><span>${top}</span></div>`;
    html += `<div class="note">${note}</div>`;
    box.innerHTML = html;
    const lut = mode === "damage" ? meta.damage_lut : meta.speed_lut, g = box.querySelector("canvas").getContext("2d");
    const img = g.createImageData(256, 1);
    for (let k = 0; k < 256; k++) img.data.set([lut[3 * k], lut[3 * k + 1], lut[3 * k + 2], 255], 4 * k);
    g.putImageData(img, 0, 0);
    return;
  }
  const ids = Array.from({ length: 12 }, (_, k) => k + 1);
  html += `<div class="swatches">${ids.map((k) => { const c = GF.categorical(k).map(Math.round); return `<span style="background:rgb(${c})"></span>`; }).join("")}</div>`;
  if (mode === "fragment" && frame) {
    const size = GF.fragmentSizes(frame.fragment);
    let count = 0, single = 0;
    for (let k = 1; k < size.length; k++) if (size[k]) { count++; if (size[k] === 1) single++; }
    html += `<div class="note">${note}: ${count} fragments, of which ${single} single elements (pale grey)</div>`;
  } else html += `<div class="note">${note}: ${meta.grains} grains</div>`;
  box.innerHTML = html;
};

GF.ms = (t) => `${(t * 1e3).toFixed(3)} ms`;

/* A line on the frame: its broken bonds (the series' sample nearest its time) and fragments. */
GF.frameStats = function (meta, frame, t) {
  const out = [], c = meta.curves, bonds = c.columns.find((s) => s.key === "broken_bonds");
  if (bonds && c.time.length) {
    let best = 0;
    c.time.forEach((s, k) => { if (Math.abs(s - t) < Math.abs(c.time[best] - t)) best = k; });
    if (bonds.values[best] !== null)
      out.push(`${bonds.values[best].toLocaleString("en")} of ${meta.bonds.toLocaleString("en")} bonds broken`);
  }
  const size = GF.fragmentSizes(frame.fragment);
  let count = 0;
  for (let k = 1; k < size.length; k++) if (size[k]) count++;
  out.push(`${count.toLocaleString("en")} fragments`);
  return out.join(" \u00b7 ");
};

GF.start = async function () {
  const meta = GF.readMeta(), $ = (id) => document.getElementById(id);
  const keep = meta.elements > 200000 ? 6 : meta.times.length + 2;
  const blobs = new GF.Blobs(meta.served, keep + 2);
  const grainBytes = await blobs.get("grain");
  const radiusBytes = meta.radius === null ? await blobs.get("radius") : null;  // null: one radius
  const fdt = meta.layout.fragment[1];
  const grain = new GF.ARRAYS[fdt](grainBytes.buffer, grainBytes.byteOffset, meta.elements);
  const radius = radiusBytes && new Float32Array(radiusBytes.buffer, radiusBytes.byteOffset, meta.elements);
  const canvas = $("gl"), renderer = new GF.Renderer(canvas, meta, radius);
  const big = meta.cylinder_radius, top = renderer.top;
  const scale = Math.hypot(1.12 * big, top / 2);
  const camera = new GF.Camera([0, 0, top * 0.45], (0.98 * scale) / Math.sin(15 * Math.PI / 180), scale);
  const state = { frame: -1, colour: meta.colour, cut: false, walls: true, playing: false, data: null, selected: -1 };
  let colours = new Uint8Array(3 * meta.elements), dirty = true, loading = null;

  const summary = [`${meta.elements.toLocaleString("en")} elements`, `${meta.grains} grains`,
    `${meta.bonds.toLocaleString("en")} bonds`, `${meta.times.length} frames`];
  if (meta.status !== "finished") summary.push(`run ${meta.status}`);
  summary.push(`granfrag ${meta.version}`);
  $("summary").textContent = summary.join(" \u00b7 ");
  const slider = $("frame");
  slider.max = String(meta.times.length - 1);
  $("colour").value = state.colour;

  const curves = new GF.Curves($("curves"), meta, (t) => {
    let best = 0;
    meta.times.forEach((s, k) => { if (Math.abs(s - t) < Math.abs(meta.times[best] - t)) best = k; });
    setFrame(best);
  });

  const scene = () => ({ pistonZ: meta.piston_z[Math.max(state.frame, 0)], cut: state.cut, walls: state.walls, cutNormal: camera.cutNormal(), selected: state.selected });
  const resize = () => {
    const dpr = window.devicePixelRatio || 1, w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  };
  const render = () => {
    if (!dirty || !state.data) return;  // nothing to draw before the first frame is in
    dirty = false;
    resize();
    renderer.draw(camera, scene());
    curves.draw(meta.times[Math.max(state.frame, 0)]);
    viewer.renders++;
  };
  const redraw = () => { if (!dirty) { dirty = true; requestAnimationFrame(render); } };
  new ResizeObserver(() => { dirty = false; redraw(); }).observe(canvas);
  new ResizeObserver(() => { dirty = false; redraw(); }).observe($("curves"));

  const recolour = () => {
    colours = GF.colours(state.colour, state.data, grain, meta, colours);
    renderer.setElements(null, colours);
    GF.legend($("legend"), state.colour, meta, state.data);
  };

  async function setFrame(k) {
    k = Math.max(0, Math.min(meta.times.length - 1, k | 0));
    if (k === state.frame && state.data) return;
    const job = (loading = (async () => {
      const bytes = await blobs.get(`frame-${k}`);
      if (loading !== job) return;
      state.data = GF.decodeFrame(bytes, meta.layout);
      state.frame = k;
      renderer.setElements(state.data.position, null);
      recolour();
      slider.value = String(k);
      $("time").textContent = `t = ${GF.ms(meta.times[k])}  (frame ${k + 1} of ${meta.times.length})`;
      $("stats").textContent = GF.frameStats(meta, state.data, meta.times[k]);
      if (state.selected >= 0) inspect(null, null, state.selected);  // the same element, now
      dirty = false; redraw();
      if (meta.served && k + 1 < meta.times.length) blobs.get(`frame-${k + 1}`);  // ahead of play
    })());
    await job;
  }

  slider.addEventListener("input", () => setFrame(+slider.value));
  $("colour").addEventListener("change", () => { state.colour = $("colour").value; recolour(); redraw(); });
  $("cut").addEventListener("change", () => { state.cut = $("cut").checked; redraw(); });
  $("walls").addEventListener("change", () => { state.walls = $("walls").checked; redraw(); });
  $("reset").addEventListener("click", () => { camera.reset(); redraw(); });
  $("save").addEventListener("click", () => {
    render();
    canvas.toBlob((b) => {
      const a = document.createElement("a");
      a.href = URL.createObjectURL(b);
      a.download = `granfrag_${(meta.times[state.frame] * 1e3).toFixed(3)}ms_${state.colour}.png`;
      a.click();
      setTimeout(() => URL.revokeObjectURL(a.href), 1000);
    });
  });
  let timer = null;
  const play = (on) => {
    state.playing = on;
    $("play").innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
    clearTimeout(timer);
    if (!on) return;
    if (state.frame >= meta.times.length - 1) setFrame(0);
    const tick = async () => {
      if (!state.playing) return;
      if (state.frame >= meta.times.length - 1) return play(false);
      await setFrame(state.frame + 1);
      timer = setTimeout(tick, 1000 / +$("fps").value);
    };
    timer = setTimeout(tick, 1000 / +$("fps").value);
  };
  $("play").addEventListener("click", () => play(!state.playing));
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT" || e.target === slider) return;
    if (e.key === " ") { e.preventDefault(); play(!state.playing); }
    else if (e.key === "ArrowRight") setFrame(state.frame + 1);
    else if (e.key === "ArrowLeft") setFrame(state.frame - 1);
    else if (e.key === "c") { $("cut").checked = !$("cut").checked; $("cut").dispatchEvent(new Event("change")); }
    else if (e.key === "w") { $("walls").checked = !$("walls").checked; $("walls").dispatchEvent(new Event("change")); }
    else if (e.key === "r") { camera.reset(); redraw(); }
    else if (e.key === "Escape") inspect(null, null, -1);
  });

  // orbit (drag), pan (shift- or right-drag), zoom (wheel), inspect (click)
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, moved: 0, pan: e.shiftKey || e.button === 2 };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY; drag.moved += Math.abs(dx) + Math.abs(dy);
    if (drag.pan) camera.pan(dx, dy, canvas.clientHeight);
    else camera.orbit(-dx * 0.008, dy * 0.008);
    redraw();
  });
  canvas.addEventListener("pointerup", (e) => {
    if (drag && drag.moved < 4) inspect(e.offsetX, e.offsetY);
    drag = null;
  });
  canvas.addEventListener("wheel", (e) => { e.preventDefault(); camera.zoom(Math.exp(e.deltaY * 0.0012)); redraw(); }, { passive: false });

  const pickAt = (x, y) => {
    const dpr = canvas.width / canvas.clientWidth;
    return renderer.pick(camera, scene(), x * dpr, y * dpr);
  };
  function inspect(x, y, known) {
    const i = known === undefined ? pickAt(x, y) : known, box = $("info");
    state.selected = i;
    redraw();
    if (i < 0 || !state.data) { box.hidden = true; return; }
    const d = state.data, lo = meta.box.lo, hi = meta.box.hi;
    const p = [0, 1, 2].map((a) => lo[a] + (d.position[3 * i + a] / 65535) * (hi[a] - lo[a]));
    const size = GF.fragmentSizes(d.fragment)[d.fragment[i]];
    box.innerHTML = `element ${i} &middot; grain ${meta.grain_ids[grain[i]]} &middot; fragment ${d.fragment[i] - 1} (${size} elements)<br>` +
      `damage ${(d.damage[i] / 255).toFixed(2)} &middot; speed ${GF.fmt((d.speed[i] / 255) * meta.speed_scale)} m/s` +
      `${d.speed[i] === 255 ? " or more" : ""} &middot; (x, y, z) = (${p.map((v) => (v * 1e3).toFixed(2)).join(", ")}) mm`;
    box.hidden = false;
  }

  const viewer = (window.viewer = {
    meta, state, camera, renders: 0,
    setFrame, render: () => { dirty = true; render(); },
    /* The CSS pixel (page coordinates) where the world point (x, y, z) [m] is drawn, and its
       depth in [0, 1]. */
    project(x, y, z) {
      render();
      const c = GF.m4.apply(renderer.last.viewProj, [x, y, z, 1]), r = canvas.getBoundingClientRect();
      return { x: r.left + (0.5 + (0.5 * c[0]) / c[3]) * r.width, y: r.top + (0.5 - (0.5 * c[1]) / c[3]) * r.height, depth: 0.5 + (0.5 * c[2]) / c[3] };
    },
    /* The element drawn at page pixel (x, y), or -1. */
    pick(x, y) { render(); const r = canvas.getBoundingClientRect(); return pickAt(x - r.left, y - r.top); },
    /* Every element drawn (their indices): what the cut leaves, say. */
    drawn() { render(); return renderer.drawn(camera, scene()); },
    /* The curves' cursor: its x in page pixels. */
    cursorX() { render(); return curves.canvas.getBoundingClientRect().left + curves.cursorX(meta.times[state.frame]); },
  });
  await setFrame(0);
  render();
  viewer.ready = true;
};

GF.start().catch((err) => {
  const box = document.getElementById("error");
  box.textContent = `The viewer could not start: ${err.message}`;
  box.hidden = false;
  console.error(err);
});
