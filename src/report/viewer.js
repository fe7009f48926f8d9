// cellc's report viewer: a small WebGL2 view of the cell (instanced cubes
// for the voxel layers, lines for obstacles and sensors' fields), with an
// orbit camera, and the sensors' names over it. It reads the scene from
// <script id="report-scene">, and reports what it drew in <body
// data-frames data-objects data-labels> (and any error in data-error), for
// tests in a headless browser.
(function () {
  "use strict";
  const body = document.body;
  window.addEventListener("error", (e) => body.setAttribute("data-error", String(e.message)));
  const scene = JSON.parse(document.getElementById("report-scene").textContent);
  const canvas = document.getElementById("viewer");
  const gl = canvas.getContext("webgl2", { antialias: true });
  if (!gl) {
    body.setAttribute("data-error", "no WebGL2");
    canvas.replaceWith(document.createTextNode("This browser has no WebGL2: the SVG views below show the cell."));
    return;
  }
  function shader(type, text) {
    const s = gl.createShader(type);
    gl.shaderSource(s, text);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }
  function program(vs, fs) {
    const p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    return p;
  }
  const cubes = program(
    `#version 300 es
     layout(location=0) in vec3 corner;
     layout(location=1) in vec4 cell;
     uniform mat4 view; uniform float side; uniform float threshold;
     out float shade;
     void main() {
       float keep = cell.w >= threshold ? 1.0 : 0.0;
       gl_Position = view * vec4(cell.xyz + corner * side * keep, 1.0);
       shade = 0.75 + 0.25 * corner.z + 0.1 * corner.x;
     }`,
    `#version 300 es
     precision mediump float;
     uniform vec4 colour; in float shade; out vec4 pixel;
     void main() { pixel = vec4(colour.rgb * shade, colour.a); }`
  );
  const lines = program(
    `#version 300 es
     layout(location=0) in vec3 point; uniform mat4 view;
     void main() { gl_Position = view * vec4(point, 1.0); }`,
    `#version 300 es
     precision mediump float; uniform vec4 colour; out vec4 pixel;
     void main() { pixel = colour; }`
  );
  // A unit cube centred at 0, as 12 triangles.
  const c = [];
  const faces = [[0, 1, 2], [1, 2, 0], [2, 0, 1]];
  for (const [a, b, n] of faces) {
    for (const side of [-0.5, 0.5]) {
      const q = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
      for (const [u, v] of q) {
        const p = [0, 0, 0];
        p[a] = u; p[b] = v; p[n] = side;
        c.push(...p);
      }
    }
  }
  const cubeBuffer = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, cubeBuffer);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(c), gl.STATIC_DRAW);
  const layers = scene.layers.map((layer) => {
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, cubeBuffer);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    const cells = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, cells);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(layer.cells), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribPointer(1, 4, gl.FLOAT, false, 0, 0);
    gl.vertexAttribDivisor(1, 1);
    gl.bindVertexArray(null);
    return { ...layer, vao, count: layer.cells.length / 4 };
  });
  function lineSet(points) {
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(points), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    gl.bindVertexArray(null);
    return { vao, count: points.length / 3 };
  }
  function boxEdges(lo, hi) {
    const p = [];
    const corner = (i) => [i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]];
    for (let i = 0; i < 8; i++) {
      for (const bit of [1, 2, 4]) {
        if (!(i & bit)) p.push(...corner(i), ...corner(i | bit));
      }
    }
    return p;
  }
  const cellLines = lineSet(boxEdges(scene.bounds[0], scene.bounds[1]));
  const obstacleLines = lineSet(scene.boxes.flatMap(([lo, hi]) => boxEdges(lo, hi)));
  const sensorLines = lineSet(scene.sensors.flatMap((s) => s.edges.flat(2)));

  // The orbit camera: yaw about z, pitch above the horizontal.
  const lo = scene.bounds[0], hi = scene.bounds[1];
  const centre = [0, 1, 2].map((a) => 0.5 * (lo[a] + hi[a]));
  const size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  const home = { yaw: -0.9, pitch: 0.55, distance: 1.6 * size, target: centre.slice() };
  let cam = { ...home, target: home.target.slice() };
  function matrix() {
    const cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw), cp = Math.cos(cam.pitch), sp = Math.sin(cam.pitch);
    const eye = [cam.target[0] + cam.distance * cp * cy, cam.target[1] + cam.distance * cp * sy, cam.target[2] + cam.distance * sp];
    const f = [cam.target[0] - eye[0], cam.target[1] - eye[1], cam.target[2] - eye[2]];
    const fl = Math.hypot(...f); f[0] /= fl; f[1] /= fl; f[2] /= fl;
    const up = Math.abs(sp) > 0.999 ? [-cy, -sy, 0] : [0, 0, 1];
    let r = [f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0]];
    const rl = Math.hypot(...r); r = r.map((x) => x / rl);
    const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    const aspect = canvas.width / canvas.height, near = 0.05, far = 10 * size, t = 1 / Math.tan(0.4);
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const v = [r, u, f.map((x) => -x)];
    const tr = [-dot(r, eye), -dot(u, eye), dot(f, eye)];
    const P = [t / aspect, t, -(far + near) / (far - near), -2 * far * near / (far - near)];
    // Column-major P * V.
    const m = new Float32Array(16);
    for (let col = 0; col < 4; col++) {
      const vc = col < 3 ? [v[0][col], v[1][col], v[2][col]] : tr;
      m[col * 4 + 0] = P[0] * vc[0];
      m[col * 4 + 1] = P[1] * vc[1];
      m[col * 4 + 2] = P[2] * vc[2] + (col === 3 ? P[3] : 0);
      m[col * 4 + 3] = -vc[2];
    }
    return m;
  }
  // Each sensor's name, over the canvas at its position.
  const stage = canvas.parentElement;
  const labels = scene.sensors.map((s) => {
    const el = document.createElement("div");
    el.className = "sensor-label";
    el.textContent = s.name;
    stage.appendChild(el);
    return { el, p: s.position_m };
  });
  function placeLabels(m) {
    let shown = 0;
    for (const { el, p } of labels) {
      const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
      const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
      const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
      const inside = w > 0 && Math.abs(x / w) <= 1 && Math.abs(y / w) <= 1;
      el.style.display = inside ? "" : "none";
      if (!inside) continue;
      el.style.left = ((x / w + 1) / 2 * canvas.clientWidth).toFixed(1) + "px";
      el.style.top = ((1 - y / w) / 2 * canvas.clientHeight).toFixed(1) + "px";
      shown += 1;
    }
    body.setAttribute("data-labels", String(shown));
  }
  let frames = 0;
  function draw() {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth * dpr, h = canvas.clientHeight * dpr;
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    const m = matrix();
    let objects = 0;
    gl.useProgram(lines);
    gl.uniformMatrix4fv(gl.getUniformLocation(lines, "view"), false, m);
    for (const [set, colour] of [[cellLines, [0.3, 0.3, 0.3, 1]], [obstacleLines, [0.45, 0.45, 0.45, 1]], [sensorLines, [0.75, 0.22, 0.17, 1]]]) {
      gl.uniform4fv(gl.getUniformLocation(lines, "colour"), colour);
      gl.bindVertexArray(set.vao);
      gl.drawArrays(gl.LINES, 0, set.count);
      objects += set.count / 2;
    }
    gl.useProgram(cubes);
    gl.uniformMatrix4fv(gl.getUniformLocation(cubes, "view"), false, m);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    gl.depthMask(false);
    const threshold = Number(document.getElementById("threshold").value);
    for (const layer of layers) {
      if (!document.getElementById("layer-" + layer.name).checked) continue;
      gl.uniform4fv(gl.getUniformLocation(cubes, "colour"), layer.colour);
      gl.uniform1f(gl.getUniformLocation(cubes, "side"), layer.side_m);
      gl.uniform1f(gl.getUniformLocation(cubes, "threshold"), layer.thresholded ? threshold : 0);
      gl.bindVertexArray(layer.vao);
      gl.drawArraysInstanced(gl.TRIANGLES, 0, 36, layer.count);
      objects += layer.count;
    }
    gl.depthMask(true);
    gl.disable(gl.BLEND);
    placeLabels(m);
    frames += 1;
    body.setAttribute("data-frames", String(frames));
    body.setAttribute("data-objects", String(objects));
  }
  let pending = false;
  function redraw() {
    if (!pending) { pending = true; requestAnimationFrame(() => { pending = false; draw(); }); }
  }
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener("pointerup", () => { drag = null; });
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const k = cam.distance / canvas.clientHeight;
      const cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw);
      cam.target[0] += k * (dx * sy);
      cam.target[1] -= k * (dx * cy);
      cam.target[2] += k * dy;
    } else {
      cam.yaw -= 0.01 * dx;
      cam.pitch = Math.max(-1.55, Math.min(1.55, cam.pitch + 0.01 * dy));
    }
    redraw();
  });
  canvas.addEventListener("wheel", (e) => { e.preventDefault(); cam.distance *= Math.exp(0.001 * e.deltaY); redraw(); }, { passive: false });
  const views = {
    top: { yaw: -Math.PI / 2, pitch: 1.5707 },
    front: { yaw: -Math.PI / 2, pitch: 0 },
    side: { yaw: 0, pitch: 0 },
    home: { yaw: home.yaw, pitch: home.pitch },
  };
  for (const name of Object.keys(views)) {
    document.getElementById("view-button-" + name).addEventListener("click", () => {
      cam = { ...home, target: home.target.slice(), ...views[name] };
      body.setAttribute("data-view", name);
      redraw();
    });
  }
  for (const el of document.querySelectorAll(".layer-toggle, #threshold")) el.addEventListener("input", redraw);
  window.addEventListener("resize", redraw);
  const start = new URLSearchParams(location.search).get("view") || location.hash.slice(1);
  if (views[start]) { cam = { ...home, target: home.target.slice(), ...views[start] }; body.setAttribute("data-view", start); }
  draw();
})();
