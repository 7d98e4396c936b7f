// The smalpets viewer page: WebGL2 splatting of the Gaussians the skinning worker
// (rig.js) poses, an orbit camera that follows the body, joint sliders by body part,
// motions with play, pause, scrub and speed, and the downloads the server offers.
// The URL holds the view (?motion=walk&t=0.5&paused=1&az=30&el=15&pose=head:0,0,20),
// so the same URL always draws the same frame.
'use strict';

(() => {
  const $ = (id) => document.getElementById(id);
  const query = new URLSearchParams(location.search);
  const num = (k, d) => (query.has(k) && isFinite(parseFloat(query.get(k))) ? parseFloat(query.get(k)) : d);
  const server = !window.SMALPETS_EMBEDDED;
  const status = (text) => { $('status').textContent = text; };

  // ---- WebGL2 splatting (the 3DGS projection: EWA footprint plus a 0.3 px low-pass) ----
  const VS = `#version 300 es
precision highp float; precision highp int;
uniform highp sampler2D u_tex; uniform mat4 u_view; uniform vec2 u_focal; uniform vec2 u_viewport;
layout(location = 0) in uint a_index;
out vec4 v_colour; out vec2 v_pos;
void main() {
  int i = int(a_index); ivec2 at = ivec2((i & 1023) * 3, i >> 10);
  vec4 t0 = texelFetch(u_tex, at, 0), t1 = texelFetch(u_tex, at + ivec2(1, 0), 0), t2 = texelFetch(u_tex, at + ivec2(2, 0), 0);
  vec4 cam = u_view * vec4(t0.xyz, 1.0);
  float tz = -cam.z;
  if (tz < 0.01) { gl_Position = vec4(0.0, 0.0, 2.0, 1.0); return; }
  mat3 S = mat3(t1.x, t1.y, t1.z, t1.y, t1.w, t2.x, t1.z, t2.x, t2.y);
  mat3 W = mat3(u_view);
  mat3 Jm = mat3(u_focal.x / tz, 0.0, 0.0, 0.0, u_focal.y / tz, 0.0, u_focal.x * cam.x / (tz * tz), u_focal.y * cam.y / (tz * tz), 0.0);
  mat3 T = Jm * W;
  mat3 C = T * S * transpose(T);
  float a = C[0][0] + 0.3, b = C[0][1], c = C[1][1] + 0.3;
  float mid = 0.5 * (a + c), rad = length(vec2(0.5 * (a - c), b));
  float l1 = mid + rad, l2 = max(mid - rad, 0.1);
  vec2 d1 = abs(b) > 1e-9 ? normalize(vec2(b, l1 - a)) : (a >= c ? vec2(1.0, 0.0) : vec2(0.0, 1.0));
  vec2 major = min(3.0 * sqrt(l1), 1024.0) * d1, minor = min(3.0 * sqrt(l2), 1024.0) * vec2(d1.y, -d1.x);
  vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
  vec2 centre = vec2(u_focal.x * cam.x / tz, u_focal.y * cam.y / tz);
  vec2 px = centre + corner.x * major + corner.y * minor;
  gl_Position = vec4(2.0 * px / u_viewport, 0.0, 1.0);
  float rgb = t2.z;
  float r = mod(rgb, 256.0), g = mod(floor(rgb / 256.0), 256.0), bl = floor(rgb / 65536.0);
  v_colour = vec4(vec3(r, g, bl) / 255.0, t0.w);
  v_pos = 3.0 * corner;
}`;
  const FS = `#version 300 es
precision highp float;
in vec4 v_colour; in vec2 v_pos; out vec4 frag;
void main() {
  float alpha = v_colour.a * exp(-0.5 * dot(v_pos, v_pos));
  if (alpha < 1.0 / 255.0) discard;
  frag = vec4(v_colour.rgb * alpha, alpha);
}`;

  const canvas = $('view');
  const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true, premultipliedAlpha: true });
  if (!gl) {
    status('This browser has no WebGL2: the viewer cannot draw here.');
    return;
  }
  function shader(type, src) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }
  const prog = gl.createProgram();
  gl.attachShader(prog, shader(gl.VERTEX_SHADER, VS));
  gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, FS));
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
  const U = (n) => gl.getUniformLocation(prog, n);
  const uTex = U('u_tex'), uView = U('u_view'), uFocal = U('u_focal'), uViewport = U('u_viewport');
  const texture = gl.createTexture();
  const orderBuf = gl.createBuffer();
  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  gl.bindBuffer(gl.ARRAY_BUFFER, orderBuf);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribIPointer(0, 1, gl.UNSIGNED_INT, 0, 0);
  gl.vertexAttribDivisor(0, 1);

  function upload(tex, n) {
    const rows = Math.ceil(n / 1024), data = new Float32Array(rows * 1024 * 12);
    data.set(tex);
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, 3072, rows, 0, gl.RGBA, gl.FLOAT, data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  }

  // ---- camera: an orbit about the body (azimuth 0 looks at its left side, 90 at its face) ----
  const cam = { az: num('az', 30), el: num('el', 12), zoom: num('zoom', 1), pan: [0, 0], fov: 40 };
  function basis(h) {
    const up = norm(h.up), fwd = norm(h.forward), left = cross(up, fwd);
    return { up, fwd, left };
  }
  const norm = (v) => { const l = Math.hypot(v[0], v[1], v[2]) || 1; return [v[0] / l, v[1] / l, v[2] / l]; };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const add = (a, b, s = 1) => [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  function camera(h, centre) {
    const B = basis(h), az = cam.az * Math.PI / 180, el = Math.max(-89, Math.min(89, cam.el)) * Math.PI / 180;
    const toEye = add(add([0, 0, 0], B.left, Math.cos(el) * Math.cos(az)), add(B.fwd, B.up, 0), Math.cos(el) * Math.sin(az));
    const out = add(toEye, B.up, Math.sin(el));
    const dist = 0.75 * h.body_length / Math.tan(cam.fov * Math.PI / 360) / cam.zoom;
    const z = norm(out), x = norm(cross(B.up, z)), y = cross(z, x);
    const target = add(add(centre, x, cam.pan[0] * h.body_length), y, cam.pan[1] * h.body_length);
    const eye = add(target, z, dist);
    const view = new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
    return { eye, dir: z.map((v) => -v), view };
  }

  // ---- state ----
  const S = {
    avatars: [], index: 0, header: null, worker: null, local: null,
    motion: -1, t: num('t', 0), playing: query.get('paused') !== '1', speed: num('speed', 1),
    sliders: {}, tex: null, order: null, n: 0, centre: [0, 0, 0],
    busy: false, dirty: true, id: 0, pixel: new Uint8Array(4), probe: query.get('probe') === '1', drawn: 0, bench: null,
    timings: { skin: [], sort: [], draw: [], frame: [] },
  };
  const bg = query.get('bg') ? '#' + query.get('bg').replace(/^#/, '') : '#20242b';
  $('bg').value = /^#[0-9a-fA-F]{6}$/.test(bg) ? bg : '#20242b';

  function motionFrame() {
    const h = S.header;
    if (S.motion < 0) return S.fitted;
    const m = h.motions[S.motion], fw = 3 * h.joints + 7;
    let f = Math.floor(S.t * h.fps + 1e-6);
    f = m.loop ? ((f % m.frames) + m.frames) % m.frames : Math.min(Math.max(f, 0), m.frames - 1);
    return S.motionData[S.motion].subarray(f * fw, (f + 1) * fw);
  }

  // The sliders' rotations per joint (axis-angle, radians): each word's degrees shared
  // over its joints as `pose --set` shares them, composed in the words' order.
  function deltas() {
    const h = S.header, q = Array.from({ length: h.joints }, () => [1, 0, 0, 0]);
    let any = false;
    for (const w of h.words) {
      const v = S.sliders[w.word];
      if (!v || (!v[0] && !v[1] && !v[2])) continue;
      any = true;
      for (const [j, fx, fy, fz] of w.joints) {
        const r = [v[0] * fx, v[1] * fy, v[2] * fz].map((d) => d * Math.PI / 180);
        q[j] = Rig.qmul(Rig.qaxis(r[0], r[1], r[2]), q[j]);
      }
    }
    if (!any) return null;
    const out = new Float32Array(3 * h.joints);
    q.forEach((qq, j) => out.set(Rig.qtoaxis(qq), 3 * j));
    return out;
  }

  function request() {
    if (S.busy || !S.header) return;
    const c = camera(S.header, S.centre);
    const msg = { type: 'frame', id: ++S.id, params: Float32Array.from(motionFrame()), deltas: deltas(), eye: c.eye, dir: c.dir, probe: S.probe };
    S.busy = true;
    S.dirty = false;
    S.sent = performance.now();
    if (S.worker) S.worker.postMessage(msg);
    else {
      const r = Rig.frame(S.local, msg.params, msg.deltas, msg.eye, msg.dir);
      received({ tex: r.skinned ? S.local.tex : null, order: S.local.order, centre: r.centre, skin_ms: r.skin_ms, sort_ms: r.sort_ms, means: S.local.means });
    }
  }

  function received(r) {
    S.busy = false;
    if (r.tex) upload(r.tex, S.n);
    S.order = r.order;
    gl.bindBuffer(gl.ARRAY_BUFFER, orderBuf);
    gl.bufferData(gl.ARRAY_BUFFER, r.order, gl.DYNAMIC_DRAW);
    const moved = Math.hypot(r.centre[0] - S.centre[0], r.centre[1] - S.centre[1], r.centre[2] - S.centre[2]);
    S.centre = r.centre;
    if (moved > 1e-3 * S.header.body_length) S.dirty = true; // re-sort for the followed camera
    const t0 = performance.now();
    draw();
    // Benchmarking waits for the pixels (a one-pixel read), so the draw time is the GPU's.
    if (S.bench) gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, S.pixel);
    const drawMs = performance.now() - t0;
    S.drawn++;
    document.body.dataset.drawn = String(S.drawn);
    if (S.bench) {
      S.timings.skin.push(r.skin_ms); S.timings.sort.push(r.sort_ms); S.timings.draw.push(drawMs);
      S.timings.frame.push(performance.now() - S.sent);
    }
    if (S.probe && r.means && !S.dirty) {
      const step = Math.max(1, Math.floor(S.n / 500)), out = [];
      for (let g = 0; g < S.n; g += step) out.push([g, r.means[3 * g], r.means[3 * g + 1], r.means[3 * g + 2]]);
      $('probe').textContent = JSON.stringify({ step, means: out });
    }
    if (!S.dirty && !S.playing) document.body.dataset.ready = '1';
    status(`${S.header.name}: ${S.n.toLocaleString()} Gaussians · skin ${r.skin_ms.toFixed(1)} ms · sort ${r.sort_ms.toFixed(1)} ms · draw ${drawMs.toFixed(1)} ms`);
  }

  function draw() {
    const w = canvas.width, h = canvas.height;
    gl.viewport(0, 0, w, h);
    const c = $('bg').value, rgb = [1, 3, 5].map((i) => parseInt(c.substr(i, 2), 16) / 255);
    gl.clearColor(rgb[0], rgb[1], rgb[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
    if (!S.order) return;
    const cm = camera(S.header, S.centre), f = 0.5 * h / Math.tan(cam.fov * Math.PI / 360);
    gl.useProgram(prog);
    gl.uniformMatrix4fv(uView, false, cm.view);
    gl.uniform2f(uFocal, f, f);
    gl.uniform2f(uViewport, w, h);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.uniform1i(uTex, 0);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.bindVertexArray(vao);
    gl.drawArraysInstanced(gl.TRIANGLE_STRIP, 0, 4, S.n);
  }

  // ---- the loop: a motion advances by the wall clock times the speed ----
  let last = performance.now();
  function tick(now) {
    const dt = (now - last) / 1000;
    last = now;
    if (S.header && S.playing && S.motion >= 0) {
      S.t += dt * S.speed;
      const m = S.header.motions[S.motion], len = m.frames / S.header.fps;
      if (!m.loop && S.t > len) { S.t = len; S.playing = false; syncControls(); }
      $('scrub').value = String(Math.floor(S.t * S.header.fps) % m.frames);
      S.dirty = true;
    }
    if (S.bench && S.timings.frame.length >= S.bench) finishBench();
    if (S.dirty) request();
    requestAnimationFrame(tick);
  }

  function finishBench() {
    const med = (a) => { const s = a.slice().sort((x, y) => x - y); return s[s.length >> 1]; };
    const t = S.timings;
    $('bench').textContent = JSON.stringify({
      frames: t.frame.length, width: canvas.width, height: canvas.height, gaussians: S.n,
      frame_ms: med(t.frame), skin_ms: med(t.skin), sort_ms: med(t.sort), draw_ms: med(t.draw),
      fps: 1000 / med(t.frame), renderer: gl.getParameter(gl.RENDERER),
    });
    S.bench = null;
  }

  // ---- controls ----
  function syncControls() {
    $('play').textContent = S.playing && S.motion >= 0 ? 'Pause' : 'Play';
    $('play').disabled = S.motion < 0;
  }

  function buildControls() {
    const h = S.header;
    const ms = $('motion');
    ms.innerHTML = '<option value="-1">fitted pose</option>' + h.motions.map((m, i) => `<option value="${i}" title="${escapeHtml(m.description)}">${escapeHtml(m.name)}</option>`).join('');
    const want = query.get('motion');
    S.motion = want ? h.motions.findIndex((m) => m.name === want) : -1;
    ms.value = String(S.motion);
    setScrub();
    const box = $('sliders');
    box.innerHTML = '';
    const parts = [...new Set(h.words.map((w) => w.part))];
    for (const part of parts) {
      const d = document.createElement('details');
      d.innerHTML = `<summary>${escapeHtml(part)}</summary>`;
      for (const w of h.words.filter((x) => x.part === part)) {
        const row = document.createElement('div');
        row.className = 'word';
        row.innerHTML = `<span>${escapeHtml(w.word.replace(/_/g, ' '))}</span>`;
        for (let axis = 0; axis < 3; axis++) {
          const r = document.createElement('input');
          r.type = 'range'; r.min = '-90'; r.max = '90'; r.step = '1';
          r.value = String((S.sliders[w.word] || [0, 0, 0])[axis]);
          r.title = `${w.word} ${'xyz'[axis]} (degrees)`;
          r.dataset.word = w.word; r.dataset.axis = String(axis);
          r.addEventListener('input', () => {
            const v = S.sliders[w.word] || [0, 0, 0];
            v[axis] = parseFloat(r.value);
            S.sliders[w.word] = v;
            S.dirty = true;
          });
          row.appendChild(r);
        }
        d.appendChild(row);
      }
      box.appendChild(d);
    }
    links();
  }

  function setScrub() {
    const m = S.header.motions[S.motion];
    $('scrub').max = m ? String(m.frames - 1) : '0';
    $('scrub').disabled = !m;
    $('scrub').value = m ? String(Math.floor(S.t * S.header.fps) % m.frames) : '0';
  }

  function links() {
    if (!server) { $('downloads').style.display = 'none'; return; }
    const base = `/api/avatars/${S.index}`;
    const m = S.header.motions[S.motion];
    $('dl-ply').href = `${base}/avatar.ply`;
    $('dl-glb').href = `${base}/avatar.glb` + (m ? `?motion=${encodeURIComponent(m.name)}` : '');
    $('dl-gif').href = `${base}/motion.gif?motion=${encodeURIComponent(m ? m.name : 'walk')}`;
  }

  function escapeHtml(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
  }

  // ?pose=head:0,0,20;left_front_leg:0,-40,0 (degrees, words or joint names).
  function readPose(h) {
    if (!query.get('pose')) return;
    for (const item of query.get('pose').split(';')) {
      const [name, v] = item.split(':');
      const vals = (v || '').split(',').map(parseFloat);
      if (!name || vals.length !== 3 || vals.some((x) => !isFinite(x))) continue;
      const key = name.trim().toLowerCase().replace(/[- ]/g, '_');
      let w = h.words.find((x) => x.word === key);
      if (!w) {
        const j = h.joint_names.findIndex((n) => n.toLowerCase() === key);
        if (j < 0) continue;
        w = { word: h.joint_names[j], part: 'joints', joints: [[j, 1, 1, 1]] };
        h.words.push(w);
      }
      S.sliders[w.word] = vals;
    }
  }

  $('motion').addEventListener('change', () => {
    S.motion = parseInt($('motion').value, 10);
    S.t = 0; S.playing = S.motion >= 0; S.dirty = true;
    setScrub(); syncControls(); links();
  });
  $('play').addEventListener('click', () => {
    if (S.motion < 0) return;
    S.playing = !S.playing; last = performance.now(); syncControls();
  });
  $('scrub').addEventListener('input', () => {
    S.t = parseInt($('scrub').value, 10) / S.header.fps; S.playing = false; S.dirty = true; syncControls();
  });
  $('speed').value = String(S.speed);
  $('speed').addEventListener('change', () => { S.speed = parseFloat($('speed').value); });
  $('bg').addEventListener('input', () => { S.dirty = true; });
  $('reset').addEventListener('click', () => { S.sliders = {}; buildControls(); S.dirty = true; });
  $('avatar').addEventListener('change', () => load(parseInt($('avatar').value, 10)));

  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.button !== 0 || e.shiftKey }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { cam.pan[0] -= dx / canvas.height / cam.zoom; cam.pan[1] += dy / canvas.height / cam.zoom; } else { cam.az -= dx * 0.4; cam.el = Math.max(-85, Math.min(85, cam.el + dy * 0.4)); }
    S.dirty = true;
  });
  canvas.addEventListener('wheel', (e) => { e.preventDefault(); cam.zoom = Math.max(0.2, Math.min(8, cam.zoom * Math.exp(-e.deltaY * 0.001))); S.dirty = true; }, { passive: false });
  function resize() {
    canvas.width = Math.max(1, Math.floor(canvas.clientWidth * (window.devicePixelRatio || 1)));
    canvas.height = Math.max(1, Math.floor(canvas.clientHeight * (window.devicePixelRatio || 1)));
    S.dirty = true;
  }
  window.addEventListener('resize', resize);

  // ---- loading ----
  function fromBase64(text) {
    const bin = atob(text.trim()), out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }

  async function payload(i) {
    if (!server) return fromBase64($('payload').textContent);
    const r = await fetch(`/api/avatars/${i}/payload`);
    if (!r.ok) throw new Error(`the server answered ${r.status} for avatar ${i}`);
    return r.arrayBuffer();
  }

  async function load(i) {
    S.index = i;
    status('loading the avatar…');
    const buffer = await payload(i);
    const { header, arrays } = Rig.parse(buffer);
    S.header = header;
    S.n = header.gaussians;
    S.fitted = arrays.fitted;
    S.motionData = header.motions.map((m) => arrays[m.array]);
    S.sliders = {};
    readPose(header);
    S.order = null;
    const useWorker = query.get('worker') !== '0';
    if (useWorker) {
      if (!S.worker) {
        S.worker = new Worker(URL.createObjectURL(new Blob([$('rig-src').textContent], { type: 'text/javascript' })));
        S.worker.onmessage = (e) => {
          if (e.data.type === 'frame') received(e.data);
          else if (e.data.type === 'ready') { S.busy = false; S.dirty = true; }
          else if (e.data.type === 'error') status('the skinning worker failed: ' + e.data.message);
        };
      }
      S.busy = true;
      S.worker.postMessage({ type: 'load', buffer: buffer.slice(0) });
    } else {
      S.local = Rig.prepare(buffer);
      S.dirty = true;
    }
    // The body's centre at the first frame, so the first sort already follows it.
    const v = arrays.rest_verts;
    let c = [0, 0, 0];
    for (let k = 0; k < v.length; k += 3) c = [c[0] + v[k], c[1] + v[k + 1], c[2] + v[k + 2]];
    S.centre = c.map((x) => x / (v.length / 3));
    buildControls();
    syncControls();
    if (query.has('bench')) {
      S.bench = Math.max(1, parseInt(query.get('bench'), 10) || 60);
      S.playing = S.motion >= 0;
    }
  }

  // ---- fitting an upload (served with --allow-fit) ----
  async function fitUpload(file) {
    const say = (t) => { $('fitmsg').textContent = t; };
    $('upload').disabled = true;
    try {
      const r = await fetch(`/api/fits?name=${encodeURIComponent(file.name)}`, { method: 'POST', body: file });
      if (!r.ok) throw new Error((await r.text()).trim());
      const { job } = await r.json();
      for (;;) {
        await new Promise((ok) => setTimeout(ok, 500));
        const j = await (await fetch(`/api/fits/${job}`)).json();
        $('fitbar').value = j.total ? j.iter / j.total : 0;
        say([j.step, j.stage, j.total ? `${j.iter}/${j.total}` : ''].filter(Boolean).join(' · '));
        if (j.state === 'failed') throw new Error(j.message);
        if (j.state === 'done') {
          S.avatars = await (await fetch('/api/avatars')).json();
          fillPicker(j.avatar);
          say('done');
          await load(j.avatar);
          break;
        }
      }
    } catch (err) {
      say('the fit failed: ' + err.message);
    } finally {
      $('upload').disabled = false;
    }
  }
  $('upload').addEventListener('change', () => { if ($('upload').files[0]) fitUpload($('upload').files[0]); });

  function fillPicker(i) {
    $('avatar').innerHTML = S.avatars.map((a, k) => `<option value="${k}">${escapeHtml(a.name)}</option>`).join('');
    $('avatar').parentElement.style.display = S.avatars.length > 1 ? '' : 'none';
    $('avatar').value = String(i);
  }

  async function start() {
    resize();
    try {
      if (server) {
        S.avatars = await (await fetch('/api/avatars')).json();
        const config = await (await fetch('/api/config')).json();
        $('fitbox').style.display = config.allow_fit ? '' : 'none';
      } else {
        S.avatars = [{ id: 0, name: document.title }];
      }
      const want = query.get('avatar');
      const i = Math.max(0, S.avatars.findIndex((a, k) => a.name === want || String(k) === want));
      fillPicker(i);
      requestAnimationFrame(tick);
      if (S.avatars.length) await load(i);
      else status('no avatar yet: upload a photo or an asset to fit one');
    } catch (err) {
      status('cannot show the avatar: ' + err.message);
    }
  }
  start();
})();
