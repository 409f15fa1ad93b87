/* granfrag viewer: the run's data.  The description (meta) is JSON in the page; the blobs (the
   grain ids, the radii, each frame) are base64 in the page or, for a served page, fetched from
   data/NAME.  A frame's fields sit at the byte offsets of meta.layout (viz/viewer/encode.py). */
"use strict";

GF.readMeta = () => JSON.parse(document.getElementById("gf-meta").textContent);

GF.base64Bytes = function (text) {
  const s = atob(text.trim()), out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out;
};

GF.ARRAYS = { "<u2": Uint16Array, "<u4": Uint32Array, "u1": Uint8Array, "<f4": Float32Array };

/* Blobs by name, embedded or fetched, each read once (the frames kept: at most `keep`). */
GF.Blobs = class {
  constructor(served, keep) {
    this.served = served;
    this.keep = keep;
    this.cache = new Map();
  }
  async get(name) {
    if (this.cache.has(name)) {
      const hit = this.cache.get(name);
      this.cache.delete(name);
      this.cache.set(name, hit);
      return hit;
    }
    let bytes;
    const tag = document.getElementById("gf-blob-" + name);
    if (tag) bytes = GF.base64Bytes(tag.textContent);
    else if (this.served) {
      const r = await fetch("data/" + name);
      if (!r.ok) throw new Error(`data/${name}: HTTP ${r.status}`);
      bytes = new Uint8Array(await r.arrayBuffer());
    } else return null;
    this.cache.set(name, bytes);
    while (this.cache.size > this.keep) this.cache.delete(this.cache.keys().next().value);
    return bytes;
  }
};

GF.decodeFrame = function (bytes, layout) {
  const out = {};
  for (const name of ["fragment", "position", "damage", "speed"]) {
    const [offset, dtype, count] = layout[name];
    out[name] = new GF.ARRAYS[dtype](bytes.buffer, bytes.byteOffset + offset, count);
  }
  return out;
};

/* A distinct colour for each id (grains, fragments): hues a golden angle apart, in three
   lightness steps, so neighbouring ids never look alike. */
GF.categorical = function (id) {
  const h = (id * 0.618033988749895) % 1, l = [0.50, 0.64, 0.40][id % 3], s = 0.62;
  const k = (n) => (n + h * 12) % 12, a = s * Math.min(l, 1 - l);
  const f = (n) => l - a * Math.max(-1, Math.min(k(n) - 3, 9 - k(n), 1));
  return [f(0) * 255, f(8) * 255, f(4) * 255];
};

GF.NO_GRAIN = [150, 150, 150];
GF.DETACHED = [205, 205, 210];

/* The RGB (0-255) of every element in colour `mode` (damage, fragment, grain, speed). */
GF.colours = function (mode, frame, grain, meta, out) {
  const n = meta.elements;
  out = out || new Uint8Array(3 * n);
  const put = (i, c) => { out[3 * i] = c[0]; out[3 * i + 1] = c[1]; out[3 * i + 2] = c[2]; };
  if (mode === "damage" || mode === "speed") {
    const lut = mode === "damage" ? meta.damage_lut : meta.speed_lut, v = frame[mode];
    for (let i = 0; i < n; i++) {
      const j = 3 * v[i];
      out[3 * i] = lut[j]; out[3 * i + 1] = lut[j + 1]; out[3 * i + 2] = lut[j + 2];
    }
  } else if (mode === "grain") {
    for (let i = 0; i < n; i++) put(i, GF.categorical(grain[i]));
  } else {
    const f = frame.fragment, size = GF.fragmentSizes(f);
    for (let i = 0; i < n; i++)
      put(i, f[i] === 0 ? GF.NO_GRAIN : size[f[i]] === 1 ? GF.DETACHED : GF.categorical(f[i]));
  }
  return out;
};

/* Elements per fragment id (index 0: elements of no grain). */
GF.fragmentSizes = function (fragment) {
  let top = 0;
  for (let i = 0; i < fragment.length; i++) if (fragment[i] > top) top = fragment[i];
  const size = new Uint32Array(top + 1);
  for (let i = 0; i < fragment.length; i++) size[fragment[i]]++;
  return size;
};
