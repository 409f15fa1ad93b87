/* granfrag viewer: the camera, orbiting a target (drag), panning (shift- or right-drag) and
   zooming (wheel); its horizontal direction to the viewer is the cut's normal. */
"use strict";

/* An orbiting camera around a target: azimuth from +x towards +y and elevation [rad], distance
   [m]; `scale` [m] is the scene's size (it sets the near and far planes). */
GF.Camera = class {
  constructor(target, distance, scale) {
    this.home = { target: target.slice(), distance };
    this.scale = scale;
    this.fov = (30 * Math.PI) / 180;
    this.reset();
  }
  reset() {
    this.target = this.home.target.slice();
    this.distance = this.home.distance;
    this.azimuth = (-60 * Math.PI) / 180;
    this.elevation = (20 * Math.PI) / 180;
  }
  direction() {
    const a = this.azimuth, e = this.elevation;
    return [Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e)];
  }
  eye() { return GF.v3.add(this.target, GF.v3.scale(this.direction(), this.distance)); }
  near() { return Math.max(this.distance - 2 * this.scale, this.scale * 0.01); }
  far() { return this.distance + 2 * this.scale; }
  orbit(dAzimuth, dElevation) {
    this.azimuth += dAzimuth;
    this.elevation = Math.max(-1.55, Math.min(1.55, this.elevation + dElevation));
  }
  zoom(factor) { this.distance = Math.max(this.scale * 0.05, Math.min(this.scale * 20, this.distance * factor)); }
  /* Move the target by (dx, dy) pixels of a view `height` pixels tall. */
  pan(dx, dy, height) {
    const v = GF.v3, d = this.direction(), right = v.norm(v.cross([0, 0, 1], d)), up = v.cross(d, right);
    const perPixel = (2 * this.distance * Math.tan(this.fov / 2)) / height;
    this.target = v.add(this.target, v.add(v.scale(right, -dx * perPixel), v.scale(up, dy * perPixel)));
  }
  /* The cut's normal: the horizontal direction towards the viewer (the front half is hidden). */
  cutNormal() { return [Math.cos(this.azimuth), Math.sin(this.azimuth)]; }
};
