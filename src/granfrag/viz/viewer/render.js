/* granfrag viewer: the WebGL 2 renderer.  Each element is one camera-facing quad whose fragment
   shader intersects the eye's ray with the element's sphere (an impostor: a lit, shaded sphere
   to scale, its true depth written, at the cost of two triangles whatever the sphere's size on
   screen); the floor, the see-through cylinder and the piston are small meshes drawn after them.
   A second pass draws each element's index into an off-screen buffer to find what is under a
   pixel (pick). */
"use strict";

GF.SHADE = `
vec3 shade(vec3 n, vec3 v, vec3 base) {
  vec3 key = normalize(vec3(-0.45, 0.6, 0.65)), fill = normalize(vec3(0.6, -0.25, 0.5));
  float diffuse = max(dot(n, key), 0.0), soft = max(dot(n, fill), 0.0);
  float spec = pow(max(dot(n, normalize(key + v)), 0.0), 48.0);
  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);
  vec3 c = base * (0.30 + 0.62 * diffuse + 0.18 * soft) + vec3(0.22 * spec);
  return c * (1.0 - 0.25 * rim);
}`;

GF.SPHERE_VS = `#version 300 es
precision highp float;
layout(location = 0) in vec2 corner;
layout(location = 1) in vec3 qpos;
layout(location = 2) in vec3 colour;
layout(location = 3) in float radius;
uniform mat4 view, proj;
uniform vec3 boxLo, boxSpan;
uniform vec2 cutNormal;
uniform float cutOn;
out vec3 vCentre, vPoint, vColour;
out float vRadius;
flat out int vId;
void main() {
  vec3 world = boxLo + qpos * boxSpan;
  vId = gl_InstanceID;
  if (cutOn > 0.5 && dot(world.xy, cutNormal) > 0.0) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }
  vec3 c = (view * vec4(world, 1.0)).xyz;
  float d2 = dot(c, c);
  float grow = 1.15 * sqrt(d2 / max(d2 - radius * radius, 1e-30));
  vec3 p = c + vec3(corner * radius * grow, 0.0);
  vCentre = c; vPoint = p; vColour = colour; vRadius = radius;
  gl_Position = proj * vec4(p, 1.0);
}`;

GF.SPHERE_FS = `#version 300 es
precision highp float;
in vec3 vCentre, vPoint, vColour;
in float vRadius;
flat in int vId;
uniform mat4 proj;
uniform int pickMode, selected;
out vec4 outColour;
${GF.SHADE}
void main() {
  vec3 d = normalize(vPoint);
  float b = dot(d, vCentre);
  float miss = sqrt(max(dot(vCentre, vCentre) - b * b, 0.0));  // the ray's distance to the centre
  float aa = pickMode == 1 ? 0.0 : fwidth(miss);  // one pixel there [m]
  if (miss > vRadius + 0.5 * aa) discard;
  float edge = aa > 0.0 ? clamp((vRadius - miss) / aa + 0.5, 0.0, 1.0) : 1.0;
  vec3 p = d * (b - sqrt(max(vRadius * vRadius - miss * miss, 0.0)));
  vec3 n = (p - vCentre) / vRadius;
  vec4 clip = proj * vec4(p, 1.0);
  gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;
  if (pickMode == 1) {
    int id = vId + 1;
    outColour = vec4(float(id & 255), float((id >> 8) & 255), float((id >> 16) & 255), 255.0) / 255.0;
    return;
  }
  vec3 c = shade(n, -d, vColour);
  if (vId == selected) c = miss > 0.72 * vRadius ? vec3(0.84, 0.0, 0.47) : mix(c, vec3(1.0), 0.35);
  outColour = vec4(c, edge);  // edge: the sample coverage (alpha to coverage)
}`;

GF.MESH_VS = `#version 300 es
precision highp float;
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 view, proj;
uniform vec3 offset;
out vec3 vNormal, vView, vWorld;
void main() {
  vWorld = position + offset;
  vec4 p = view * vec4(vWorld, 1.0);
  vView = p.xyz;
  vNormal = mat3(view) * normal;
  gl_Position = proj * p;
}`;

GF.MESH_FS = `#version 300 es
precision highp float;
in vec3 vNormal, vView, vWorld;
uniform vec4 colour;
uniform float glass, lit, cutOn;
uniform vec2 cutNormal;
out vec4 outColour;
${GF.SHADE}
void main() {
  if (cutOn > 0.5 && dot(vWorld.xy, cutNormal) > 1e-9) discard;
  vec3 n = normalize(vNormal), v = normalize(-vView);
  if (!gl_FrontFacing) n = -n;
  vec3 c = lit > 0.5 ? shade(n, v, colour.rgb) : colour.rgb;
  float edge = pow(1.0 - abs(dot(n, v)), 2.5);
  outColour = vec4(c, glass > 0.5 ? mix(colour.a, 0.55, edge) : colour.a);
}`;

/* Mesh of a closed vertical cylinder (a tube from z0 to z1 of radius r, with its two caps when
   asked): positions, normals (Float32Array) and triangle indices. */
GF.cylinderMesh = function (r, z0, z1, caps, segments = 96) {
  const p = [], nrm = [], idx = [];
  const ring = (z, nz, side) => {
    const start = p.length / 3;
    for (let k = 0; k <= segments; k++) {
      const a = (2 * Math.PI * k) / segments, c = Math.cos(a), s = Math.sin(a);
      p.push(r * c, r * s, z);
      nrm.push(side ? c : 0, side ? s : 0, side ? 0 : nz);
    }
    return start;
  };
  const b = ring(z0, 0, true), t = ring(z1, 0, true);
  for (let k = 0; k < segments; k++) idx.push(b + k, b + k + 1, t + k + 1, b + k, t + k + 1, t + k);
  if (caps)
    for (const [z, nz] of [[z0, -1], [z1, 1]]) {
      const centre = p.length / 3;
      p.push(0, 0, z); nrm.push(0, 0, nz);
      const rim = ring(z, nz, false);
      for (let k = 0; k < segments; k++) idx.push(centre, rim + k, rim + k + 1);
    }
  return { position: new Float32Array(p), normal: new Float32Array(nrm), index: new Uint32Array(idx) };
};

GF.Renderer = class {
  constructor(canvas, meta, radius) {
    const gl = canvas.getContext("webgl2", { antialias: true, alpha: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL 2 (turn on its hardware acceleration, or open the page in a current Firefox, Chrome, Edge or Safari)");
    this.gl = gl; this.canvas = canvas; this.meta = meta; this.n = meta.elements;
    this.sphere = this.program(GF.SPHERE_VS, GF.SPHERE_FS);
    this.mesh = this.program(GF.MESH_VS, GF.MESH_FS);
    const lo = meta.box.lo, hi = meta.box.hi;
    this.boxLo = lo; this.boxSpan = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    this.vao = gl.createVertexArray();
    gl.bindVertexArray(this.vao);
    this.buffer(0, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), 2, gl.FLOAT, false, 0);
    this.positions = this.buffer(1, new Uint16Array(3 * this.n), 3, gl.UNSIGNED_SHORT, true, 1);
    this.colourBuffer = this.buffer(2, new Uint8Array(3 * this.n), 3, gl.UNSIGNED_BYTE, true, 1);
    if (radius) this.buffer(3, radius, 1, gl.FLOAT, false, 1);
    else gl.vertexAttrib1f(3, meta.radius);
    gl.bindVertexArray(null);
    const big = meta.cylinder_radius, top = this.top = meta.piston_start * 1.2;
    this.pistonThickness = 0.06 * big;
    this.meshes = {
      wall: this.meshVao(GF.cylinderMesh(big, 0, top, false)),
      floor: this.meshVao(GF.cylinderMesh(1.12 * big, -0.05 * big, 0, true)),
      piston: this.meshVao(GF.cylinderMesh(0.995 * big, 0, this.pistonThickness, true)),
    };
    this.rims = this.lineVao(big, [0, top]);
  }

  program(vs, fs) {
    const gl = this.gl, p = gl.createProgram();
    for (const [type, text] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, text);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const u = {};
    for (let k = 0; k < gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS); k++) {
      const name = gl.getActiveUniform(p, k).name;
      u[name] = gl.getUniformLocation(p, name);
    }
    return { p, u };
  }

  buffer(location, data, size, type, normalised, divisor) {
    const gl = this.gl, b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, divisor ? gl.DYNAMIC_DRAW : gl.STATIC_DRAW);
    gl.enableVertexAttribArray(location);
    gl.vertexAttribPointer(location, size, type, normalised, 0, 0);
    gl.vertexAttribDivisor(location, divisor);
    return b;
  }

  meshVao(m) {
    const gl = this.gl, vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    this.buffer(0, m.position, 3, gl.FLOAT, false, 0);
    this.buffer(1, m.normal, 3, gl.FLOAT, false, 0);
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, gl.createBuffer());
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, m.index, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    return { vao, count: m.index.length };
  }

  lineVao(r, heights, segments = 180) {
    const gl = this.gl, p = [];
    for (const z of heights)
      for (let k = 0; k < segments; k++)
        for (const j of [k, k + 1]) {
          const a = (2 * Math.PI * j) / segments;
          p.push(r * Math.cos(a), r * Math.sin(a), z);
        }
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    this.buffer(0, new Float32Array(p), 3, gl.FLOAT, false, 0);
    gl.vertexAttrib3f(1, 0, 0, 1);
    gl.bindVertexArray(null);
    return { vao, count: p.length / 3 };
  }

  setElements(position, colour) {
    const gl = this.gl;
    if (position) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.positions);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, position);
    }
    if (colour) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.colourBuffer);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, colour);
    }
  }

  /* The camera's matrices for the canvas's current size. */
  matrices(camera) {
    const w = this.canvas.width, h = this.canvas.height;
    const view = GF.m4.lookAt(camera.eye(), camera.target, [0, 0, 1]);
    const proj = GF.m4.perspective(camera.fov, w / Math.max(h, 1), camera.near(), camera.far());
    return { view, proj, viewProj: GF.m4.mul(proj, view) };
  }

  sceneUniforms(prog, m, scene) {
    const gl = this.gl;
    gl.useProgram(prog.p);
    gl.uniformMatrix4fv(prog.u.view, false, m.view);
    gl.uniformMatrix4fv(prog.u.proj, false, m.proj);
    gl.uniform2fv(prog.u.cutNormal, scene.cutNormal);
    gl.uniform1f(prog.u.cutOn, scene.cut ? 1 : 0);
  }

  drawSpheres(m, scene, pick) {
    const gl = this.gl, s = this.sphere;
    this.sceneUniforms(s, m, scene);
    gl.uniform3fv(s.u.boxLo, this.boxLo);
    gl.uniform3fv(s.u.boxSpan, this.boxSpan);
    gl.uniform1i(s.u.pickMode, pick ? 1 : 0);
    gl.uniform1i(s.u.selected, scene.selected === undefined ? -1 : scene.selected);
    gl.bindVertexArray(this.vao);
    if (!pick) gl.enable(gl.SAMPLE_ALPHA_TO_COVERAGE);
    gl.drawArraysInstanced(gl.TRIANGLE_STRIP, 0, 4, this.n);
    gl.disable(gl.SAMPLE_ALPHA_TO_COVERAGE);
  }

  drawMesh(mesh, m, scene, colour, opts) {
    const gl = this.gl, s = this.mesh;
    this.sceneUniforms(s, m, scene);
    gl.uniform3fv(s.u.offset, [0, 0, opts.z || 0]);
    gl.uniform4fv(s.u.colour, colour);
    gl.uniform1f(s.u.glass, opts.glass ? 1 : 0);
    gl.uniform1f(s.u.lit, opts.lines ? 0 : 1);
    gl.bindVertexArray(mesh.vao);
    if (opts.lines) gl.drawArrays(gl.LINES, 0, mesh.count);
    else if (!opts.transparent) gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
    else {  // back faces first, then the front ones
      gl.enable(gl.CULL_FACE);
      for (const face of [gl.BACK, gl.FRONT]) {
        gl.cullFace(face === gl.BACK ? gl.FRONT : gl.BACK);
        gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
      }
      gl.disable(gl.CULL_FACE);
    }
  }

  /* Draw the scene: scene = {pistonZ [m], cut, walls (bools), cutNormal [x, y]}. */
  draw(camera, scene) {
    const gl = this.gl, m = this.matrices(camera);
    this.last = m;
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.clearColor(0.955, 0.96, 0.97, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    if (scene.walls) this.drawMesh(this.meshes.floor, m, { ...scene, cut: false }, [0.60, 0.62, 0.66, 1], {});
    this.drawSpheres(m, scene, false);
    if (!scene.walls) return;
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    this.drawMesh(this.rims, m, scene, [0.35, 0.40, 0.48, 0.9], { lines: true });
    this.drawMesh(this.meshes.piston, m, scene, [0.45, 0.50, 0.58, 0.5],
      { z: scene.pistonZ, transparent: true });
    this.drawMesh(this.meshes.wall, m, scene, [0.62, 0.74, 0.86, 0.07],
      { glass: true, transparent: true });
    gl.depthMask(true);
    gl.disable(gl.BLEND);
  }

  /* The index of the element drawn at canvas pixel (x, y) (device pixels from the top left), or
     -1 where none is. */
  pick(camera, scene, x, y) {
    const px = this.pickPixels(camera, scene, Math.round(x), this.canvas.height - 1 - Math.round(y), 1, 1);
    return px[0] + 256 * px[1] + 65536 * px[2] - 1;
  }

  /* Every element drawn somewhere on the canvas (their indices, ascending). */
  drawn(camera, scene) {
    const w = this.canvas.width, h = this.canvas.height, px = this.pickPixels(camera, scene, 0, 0, w, h);
    const seen = new Uint8Array(this.n);
    for (let k = 0; k < px.length; k += 4) {
      const id = px[k] + 256 * px[k + 1] + 65536 * px[k + 2] - 1;
      if (id >= 0) seen[id] = 1;
    }
    const out = [];
    seen.forEach((s, i) => s && out.push(i));
    return out;
  }

  /* The pick buffer's RGBA bytes in the rectangle (x, y, w, h) (device pixels, from the bottom
     left): each element's index + 1 in its red, green and blue bytes. */
  pickPixels(camera, scene, x, y, rw, rh) {
    const gl = this.gl, w = this.canvas.width, h = this.canvas.height;
    if (!this.fbo || this.fboSize !== `${w}x${h}`) {
      this.fbo = gl.createFramebuffer();
      gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
      const tex = gl.createRenderbuffer(), depth = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, tex);
      gl.renderbufferStorage(gl.RENDERBUFFER, gl.RGBA8, w, h);
      gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, tex);
      gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
      gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, w, h);
      gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
      this.fboSize = `${w}x${h}`;
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    gl.viewport(0, 0, w, h);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.BLEND);
    this.drawSpheres(this.matrices(camera), scene, true);
    const px = new Uint8Array(4 * rw * rh);
    gl.readPixels(x, y, rw, rh, gl.RGBA, gl.UNSIGNED_BYTE, px);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return px;
  }
};
