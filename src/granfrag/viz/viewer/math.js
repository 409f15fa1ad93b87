/* granfrag viewer: 4x4 matrices (column-major, as WebGL takes them) and 3-vectors. */
"use strict";
const GF = (window.GF = window.GF || {});

GF.v3 = {
  add: (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
  sub: (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]],
  scale: (a, s) => [a[0] * s, a[1] * s, a[2] * s],
  dot: (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2],
  cross: (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
  norm: (a) => {
    const l = Math.hypot(a[0], a[1], a[2]) || 1;
    return [a[0] / l, a[1] / l, a[2] / l];
  },
};

GF.m4 = {
  /* Perspective projection: vertical field of view fovy [rad], near and far planes [m]. */
  perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
    return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1,
      0, 0, 2 * far * near * nf, 0]);
  },
  /* The view matrix of a camera at eye looking at target, up the given direction. */
  lookAt(eye, target, up) {
    const v = GF.v3, z = v.norm(v.sub(eye, target)), x = v.norm(v.cross(up, z)), y = v.cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -v.dot(x, eye), -v.dot(y, eye), -v.dot(z, eye), 1]);
  },
  mul(a, b) {
    const out = new Float32Array(16);
    for (let c = 0; c < 4; c++)
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        out[c * 4 + r] = s;
      }
    return out;
  },
  apply(m, p) {
    const out = [0, 0, 0, 0];
    for (let r = 0; r < 4; r++)
      out[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r] * p[3];
    return out;
  },
};
