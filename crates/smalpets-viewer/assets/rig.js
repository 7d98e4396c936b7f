// The skinning worker of the smalpets viewer: the payload's body posed by LBS, the
// posed mesh's face frames, and each Gaussian carried through its K faces exactly as
// smalpets-rig's FaceSkinning does (paper §3); then every Gaussian's covariance for the
// renderer and a back-to-front order for blending. Runs in a Web Worker (or, with
// ?worker=0, on the page itself: the same functions).
'use strict';

const Rig = (() => {
  function parse(buffer) {
    const bytes = new Uint8Array(buffer);
    const magic = String.fromCharCode(bytes[0], bytes[1], bytes[2], bytes[3]);
    if (magic !== 'SPV1') throw new Error('not a smalpets viewer payload');
    const len = new DataView(buffer).getUint32(4, true);
    const header = JSON.parse(new TextDecoder().decode(bytes.subarray(8, 8 + len)));
    const base = Math.ceil((8 + len) / 4) * 4;
    const arrays = {};
    for (const [name, a] of Object.entries(header.arrays)) {
      const at = base + a.offset;
      const kind = { f32: Float32Array, u32: Uint32Array, u16: Uint16Array, u8: Uint8Array }[a.type];
      arrays[name] = new kind(buffer, at, a.length);
    }
    return { header, arrays };
  }

  function rodrigues(x, y, z, out, o) {
    const t = Math.hypot(x, y, z);
    if (t < 1e-12) {
      out.set([1, -z, y, z, 1, -x, -y, x, 1], o); // I + [v]x, rows
      return;
    }
    const kx = x / t, ky = y / t, kz = z / t, c = Math.cos(t), s = Math.sin(t), v = 1 - c;
    out[o] = c + kx * kx * v; out[o + 1] = kx * ky * v - kz * s; out[o + 2] = kx * kz * v + ky * s;
    out[o + 3] = ky * kx * v + kz * s; out[o + 4] = c + ky * ky * v; out[o + 5] = ky * kz * v - kx * s;
    out[o + 6] = kz * kx * v - ky * s; out[o + 7] = kz * ky * v + kx * s; out[o + 8] = c + kz * kz * v;
  }

  // Quaternions are [w, x, y, z].
  function qmul(a, b) {
    return [
      a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ];
  }

  function qaxis(x, y, z) {
    const t = Math.hypot(x, y, z);
    if (t < 1e-12) return [1, 0, 0, 0];
    const s = Math.sin(t / 2) / t;
    return [Math.cos(t / 2), x * s, y * s, z * s];
  }

  function qtoaxis(q) {
    let [w, x, y, z] = q;
    if (w < 0) { w = -w; x = -x; y = -y; z = -z; }
    const s = Math.hypot(x, y, z);
    if (s < 1e-12) return [2 * x, 2 * y, 2 * z];
    const t = 2 * Math.atan2(s, w) / s;
    return [x * t, y * t, z * t];
  }

  // A unit quaternion of a rotation matrix given by rows (m00, m01, ... m22).
  function qfrom(m00, m01, m02, m10, m11, m12, m20, m21, m22, out, o) {
    let w, x, y, z;
    const tr = m00 + m11 + m22;
    if (tr > 0) {
      const s = Math.sqrt(tr + 1) * 2;
      w = 0.25 * s; x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s;
    } else if (m00 > m11 && m00 > m22) {
      const s = Math.sqrt(1 + m00 - m11 - m22) * 2;
      w = (m21 - m12) / s; x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s;
    } else if (m11 > m22) {
      const s = Math.sqrt(1 + m11 - m00 - m22) * 2;
      w = (m02 - m20) / s; x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s;
    } else {
      const s = Math.sqrt(1 + m22 - m00 - m11) * 2;
      w = (m10 - m01) / s; x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s;
    }
    const n = Math.hypot(w, x, y, z);
    out[o] = w / n; out[o + 1] = x / n; out[o + 2] = y / n; out[o + 3] = z / n;
  }

  // Centroids, frames (matrices by rows: columns x, y, z of the face frame), their
  // quaternions and edge-length sums of every face, as FaceFrames::update computes them.
  function faceFrames(verts, faces, out) {
    const F = faces.length / 3;
    for (let f = 0; f < F; f++) {
      const a = 3 * faces[3 * f], b = 3 * faces[3 * f + 1], c = 3 * faces[3 * f + 2];
      const ax = verts[a], ay = verts[a + 1], az = verts[a + 2];
      const bx = verts[b], by = verts[b + 1], bz = verts[b + 2];
      const cx = verts[c], cy = verts[c + 1], cz = verts[c + 2];
      out.c[3 * f] = (ax + bx + cx) / 3; out.c[3 * f + 1] = (ay + by + cy) / 3; out.c[3 * f + 2] = (az + bz + cz) / 3;
      out.l[f] = Math.hypot(bx - ax, by - ay, bz - az) + Math.hypot(cx - bx, cy - by, cz - bz) + Math.hypot(ax - cx, ay - cy, az - cz);
      const e1x = bx - ax, e1y = by - ay, e1z = bz - az, e2x = cx - ax, e2y = cy - ay, e2z = cz - az;
      const nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
      const le = Math.hypot(e1x, e1y, e1z), ln = Math.hypot(nx, ny, nz);
      const m = out.m, o = 9 * f;
      if (le * le > 1e-24 && ln * ln > 1e-24) {
        const xx = e1x / le, xy = e1y / le, xz = e1z / le, zx = nx / ln, zy = ny / ln, zz = nz / ln;
        const yx = zy * xz - zz * xy, yy = zz * xx - zx * xz, yz = zx * xy - zy * xx;
        m[o] = xx; m[o + 1] = yx; m[o + 2] = zx;
        m[o + 3] = xy; m[o + 4] = yy; m[o + 5] = zy;
        m[o + 6] = xz; m[o + 7] = yz; m[o + 8] = zz;
      } else {
        m.set([1, 0, 0, 0, 1, 0, 0, 0, 1], o);
      }
      qfrom(m[o], m[o + 1], m[o + 2], m[o + 3], m[o + 4], m[o + 5], m[o + 6], m[o + 7], m[o + 8], out.q, 4 * f);
    }
  }

  function frameStore(F) {
    return { c: new Float64Array(3 * F), l: new Float64Array(F), m: new Float64Array(9 * F), q: new Float64Array(4 * F) };
  }

  // Everything posing needs, set up once per avatar: the binding of each Gaussian to its
  // K faces in the rest mesh's frames, as FaceSkinning::bake leaves it.
  function prepare(buffer) {
    const { header: h, arrays: a } = parse(buffer);
    const N = h.gaussians, K = h.k, F = a.faces.length / 3, V = h.verts, J = h.joints;
    const rest = frameStore(F);
    faceFrames(a.rest_verts, a.faces, rest);
    const w = new Float64Array(N * K), lp = new Float64Array(N * K * 3), lq = new Float64Array(N * K * 4);
    for (let g = 0; g < N; g++) {
      const px = a.means[3 * g], py = a.means[3 * g + 1], pz = a.means[3 * g + 2];
      const q = [a.quats[4 * g], a.quats[4 * g + 1], a.quats[4 * g + 2], a.quats[4 * g + 3]];
      const qn = Math.hypot(q[0], q[1], q[2], q[3]);
      for (let i = 0; i < 4; i++) q[i] /= qn;
      let total = 0;
      for (let j = 0; j < K; j++) {
        const f = a.skin_faces[g * K + j];
        const dx = px - rest.c[3 * f], dy = py - rest.c[3 * f + 1], dz = pz - rest.c[3 * f + 2];
        const inv = 1 / Math.max(Math.hypot(dx, dy, dz), 1e-6);
        w[g * K + j] = inv; total += inv;
        const m = rest.m, o = 9 * f, l = 3 * (g * K + j);
        lp[l] = m[o] * dx + m[o + 3] * dy + m[o + 6] * dz;
        lp[l + 1] = m[o + 1] * dx + m[o + 4] * dy + m[o + 7] * dz;
        lp[l + 2] = m[o + 2] * dx + m[o + 5] * dy + m[o + 8] * dz;
        const fq = rest.q.subarray(4 * f, 4 * f + 4);
        const ql = qmul([fq[0], -fq[1], -fq[2], -fq[3]], q);
        const n = Math.hypot(ql[0], ql[1], ql[2], ql[3]);
        lq.set([ql[0] / n, ql[1] / n, ql[2] / n, ql[3] / n], 4 * (g * K + j));
      }
      for (let j = 0; j < K; j++) w[g * K + j] /= total;
    }
    const scales = new Float32Array(3 * N);
    for (let i = 0; i < 3 * N; i++) scales[i] = Math.exp(a.log_scales[i]);
    const tex = new Float32Array(12 * N);
    for (let g = 0; g < N; g++) {
      tex[12 * g + 3] = a.opacity[g] / 255;
      tex[12 * g + 10] = a.rgb[3 * g] + 256 * a.rgb[3 * g + 1] + 65536 * a.rgb[3 * g + 2];
    }
    return {
      h, a, N, K, F, V, J, rest, w, lp, lq, scales, tex,
      posed: frameStore(F),
      verts: new Float64Array(3 * V),
      means: new Float32Array(3 * N),
      rot: new Float64Array(9 * J), wrot: new Float64Array(9 * J), wpos: new Float64Array(3 * J), skt: new Float64Array(3 * J),
      depth: new Float32Array(N), order: new Uint32Array(N), counts: new Uint32Array(65536),
      lastKey: null,
    };
  }

  // The joint rotations of `params` (a baked frame: 3J pose, 3 global, 3 translation,
  // 1 scale) with the slider deltas (3J axis-angle, radians) applied on top, R = Δ·R_base,
  // as pose::apply does.
  function poseRotations(s, params, deltas) {
    const J = s.J;
    for (let j = 0; j < J; j++) {
      let x = params[3 * j], y = params[3 * j + 1], z = params[3 * j + 2];
      if (deltas && (deltas[3 * j] || deltas[3 * j + 1] || deltas[3 * j + 2])) {
        const q = qmul(qaxis(deltas[3 * j], deltas[3 * j + 1], deltas[3 * j + 2]), qaxis(x, y, z));
        [x, y, z] = qtoaxis(q);
      }
      rodrigues(x, y, z, s.rot, 9 * j);
    }
  }

  function mul3(a, ao, b, bo, out, oo) {
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) {
      out[oo + 3 * r + c] = a[ao + 3 * r] * b[bo + c] + a[ao + 3 * r + 1] * b[bo + 3 + c] + a[ao + 3 * r + 2] * b[bo + 6 + c];
    }
  }

  // LBS of the shaped body (smalpets-smal's forward pass without pose blend shapes).
  function lbs(s, params) {
    const { a, h, J, V } = s, rj = a.rest_joints, P = h.parents;
    for (const j of h.order) {
      const p = P[j];
      if (p < 0) {
        s.wrot.set(s.rot.subarray(9 * j, 9 * j + 9), 9 * j);
        s.wpos.set(rj.subarray(3 * j, 3 * j + 3), 3 * j);
      } else {
        mul3(s.wrot, 9 * p, s.rot, 9 * j, s.wrot, 9 * j);
        const bx = rj[3 * j] - rj[3 * p], by = rj[3 * j + 1] - rj[3 * p + 1], bz = rj[3 * j + 2] - rj[3 * p + 2];
        const m = s.wrot, o = 9 * p;
        s.wpos[3 * j] = m[o] * bx + m[o + 1] * by + m[o + 2] * bz + s.wpos[3 * p];
        s.wpos[3 * j + 1] = m[o + 3] * bx + m[o + 4] * by + m[o + 5] * bz + s.wpos[3 * p + 1];
        s.wpos[3 * j + 2] = m[o + 6] * bx + m[o + 7] * by + m[o + 8] * bz + s.wpos[3 * p + 2];
      }
    }
    for (let j = 0; j < J; j++) {
      const m = s.wrot, o = 9 * j, x = rj[3 * j], y = rj[3 * j + 1], z = rj[3 * j + 2];
      s.skt[3 * j] = s.wpos[3 * j] - (m[o] * x + m[o + 1] * y + m[o + 2] * z);
      s.skt[3 * j + 1] = s.wpos[3 * j + 1] - (m[o + 3] * x + m[o + 4] * y + m[o + 5] * z);
      s.skt[3 * j + 2] = s.wpos[3 * j + 2] - (m[o + 6] * x + m[o + 7] * y + m[o + 8] * z);
    }
    const g = new Float64Array(9);
    const b = 3 * J;
    rodrigues(params[b], params[b + 1], params[b + 2], g, 0);
    const tx = params[b + 3], ty = params[b + 4], tz = params[b + 5], sc = params[b + 6];
    const vs = a.v_shaped, off = a.w_offsets, wj = a.w_joints, wv = a.w_values, out = s.verts;
    for (let i = 0; i < V; i++) {
      const px = vs[3 * i], py = vs[3 * i + 1], pz = vs[3 * i + 2];
      let ux = 0, uy = 0, uz = 0;
      for (let e = off[i]; e < off[i + 1]; e++) {
        const j = wj[e], wt = wv[e], m = s.wrot, o = 9 * j;
        ux += wt * (m[o] * px + m[o + 1] * py + m[o + 2] * pz + s.skt[3 * j]);
        uy += wt * (m[o + 3] * px + m[o + 4] * py + m[o + 5] * pz + s.skt[3 * j + 1]);
        uz += wt * (m[o + 6] * px + m[o + 7] * py + m[o + 8] * pz + s.skt[3 * j + 2]);
      }
      out[3 * i] = sc * (g[0] * ux + g[1] * uy + g[2] * uz) + tx;
      out[3 * i + 1] = sc * (g[3] * ux + g[4] * uy + g[5] * uz) + ty;
      out[3 * i + 2] = sc * (g[6] * ux + g[7] * uy + g[8] * uz) + tz;
    }
  }

  // Each Gaussian carried through its K posed faces (FaceSkinning::deform), and its
  // covariance Σ = R S² Rᵀ written into the renderer's texture rows.
  function carry(s) {
    const { N, K, w, lp, lq, posed: P, tex, scales, means } = s;
    const c = P.c, m = P.m, q = P.q, L = P.l, RL = s.rest.l, faces = s.a.skin_faces;
    for (let g = 0; g < N; g++) {
      let px = 0, py = 0, pz = 0, qw = 0, qx = 0, qy = 0, qz = 0, st = 0, q0w = 0, q0x = 0, q0y = 0, q0z = 0;
      for (let j = 0; j < K; j++) {
        const r = g * K + j, f = faces[r], wt = w[r], o = 9 * f;
        const lx = lp[3 * r], ly = lp[3 * r + 1], lz = lp[3 * r + 2];
        px += wt * (c[3 * f] + m[o] * lx + m[o + 1] * ly + m[o + 2] * lz);
        py += wt * (c[3 * f + 1] + m[o + 3] * lx + m[o + 4] * ly + m[o + 5] * lz);
        pz += wt * (c[3 * f + 2] + m[o + 6] * lx + m[o + 7] * ly + m[o + 8] * lz);
        const aw = q[4 * f], ax = q[4 * f + 1], ay = q[4 * f + 2], az = q[4 * f + 3];
        const bw = lq[4 * r], bx = lq[4 * r + 1], by = lq[4 * r + 2], bz = lq[4 * r + 3];
        let gw = aw * bw - ax * bx - ay * by - az * bz;
        let gx = aw * bx + ax * bw + ay * bz - az * by;
        let gy = aw * by - ax * bz + ay * bw + az * bx;
        let gz = aw * bz + ax * by - ay * bx + az * bw;
        if (j === 0) { q0w = gw; q0x = gx; q0y = gy; q0z = gz; } else if (q0w * gw + q0x * gx + q0y * gy + q0z * gz < 0) {
          gw = -gw; gx = -gx; gy = -gy; gz = -gz;
        }
        qw += wt * gw; qx += wt * gx; qy += wt * gy; qz += wt * gz;
        st += wt * Math.sqrt(L[f] / Math.max(RL[f], 1e-12));
      }
      means[3 * g] = px; means[3 * g + 1] = py; means[3 * g + 2] = pz;
      const n = Math.hypot(qw, qx, qy, qz) || 1;
      const W = qw / n, X = qx / n, Y = qy / n, Z = qz / n;
      const r00 = 1 - 2 * (Y * Y + Z * Z), r01 = 2 * (X * Y - W * Z), r02 = 2 * (X * Z + W * Y);
      const r10 = 2 * (X * Y + W * Z), r11 = 1 - 2 * (X * X + Z * Z), r12 = 2 * (Y * Z - W * X);
      const r20 = 2 * (X * Z - W * Y), r21 = 2 * (Y * Z + W * X), r22 = 1 - 2 * (X * X + Y * Y);
      const sx = scales[3 * g] * st, sy = scales[3 * g + 1] * st, sz = scales[3 * g + 2] * st;
      const a2 = sx * sx, b2 = sy * sy, c2 = sz * sz, t = 12 * g;
      tex[t] = px; tex[t + 1] = py; tex[t + 2] = pz;
      tex[t + 4] = r00 * r00 * a2 + r01 * r01 * b2 + r02 * r02 * c2;
      tex[t + 5] = r00 * r10 * a2 + r01 * r11 * b2 + r02 * r12 * c2;
      tex[t + 6] = r00 * r20 * a2 + r01 * r21 * b2 + r02 * r22 * c2;
      tex[t + 7] = r10 * r10 * a2 + r11 * r11 * b2 + r12 * r12 * c2;
      tex[t + 8] = r10 * r20 * a2 + r11 * r21 * b2 + r12 * r22 * c2;
      tex[t + 9] = r20 * r20 * a2 + r21 * r21 * b2 + r22 * r22 * c2;
    }
  }

  // Back-to-front order along the view direction: a 16-bit counting sort of the depths.
  function sort(s, eye, dir) {
    const { N, means, depth, order, counts } = s;
    let lo = Infinity, hi = -Infinity;
    for (let g = 0; g < N; g++) {
      const d = (means[3 * g] - eye[0]) * dir[0] + (means[3 * g + 1] - eye[1]) * dir[1] + (means[3 * g + 2] - eye[2]) * dir[2];
      depth[g] = d;
      if (d < lo) lo = d;
      if (d > hi) hi = d;
    }
    const scale = 65535 / Math.max(hi - lo, 1e-9);
    counts.fill(0);
    for (let g = 0; g < N; g++) counts[65535 - ((depth[g] - lo) * scale) | 0]++;
    for (let i = 1; i < 65536; i++) counts[i] += counts[i - 1];
    for (let g = N - 1; g >= 0; g--) order[--counts[65535 - ((depth[g] - lo) * scale) | 0]] = g;
  }

  // One frame: posed when the parameters changed, sorted for the camera. Returns what
  // the renderer uploads and how long each part took (ms).
  function frame(s, params, deltas, eye, dir) {
    const t0 = performance.now();
    const key = Array.prototype.join.call(params, ',') + '|' + (deltas ? Array.prototype.join.call(deltas, ',') : '');
    let skinned = false;
    if (key !== s.lastKey) {
      poseRotations(s, params, deltas);
      lbs(s, params);
      faceFrames(s.verts, s.a.faces, s.posed);
      carry(s);
      s.lastKey = key;
      skinned = true;
    }
    const t1 = performance.now();
    sort(s, eye, dir);
    const t2 = performance.now();
    let cx = 0, cy = 0, cz = 0;
    for (let i = 0; i < s.V; i++) { cx += s.verts[3 * i]; cy += s.verts[3 * i + 1]; cz += s.verts[3 * i + 2]; }
    return { skinned, centre: [cx / s.V, cy / s.V, cz / s.V], skin_ms: t1 - t0, sort_ms: t2 - t1 };
  }

  return { parse, prepare, frame, qaxis, qmul, qtoaxis };
})();

// As a worker: 'load' a payload, then 'frame' requests, each answered with copies of
// the texture rows and the order (the worker keeps its own for the next frame).
if (typeof WorkerGlobalScope !== 'undefined' && self instanceof WorkerGlobalScope) {
  let state = null;
  self.onmessage = (e) => {
    const msg = e.data;
    try {
      if (msg.type === 'load') {
        state = Rig.prepare(msg.buffer);
        self.postMessage({ type: 'ready' });
      } else if (msg.type === 'frame') {
        const r = Rig.frame(state, msg.params, msg.deltas, msg.eye, msg.dir);
        const tex = r.skinned || msg.wantTex ? state.tex.slice() : null;
        const order = state.order.slice();
        const reply = { type: 'frame', id: msg.id, tex, order, centre: r.centre, skin_ms: r.skin_ms, sort_ms: r.sort_ms };
        if (msg.probe) reply.means = state.means.slice();
        self.postMessage(reply, [order.buffer].concat(tex ? [tex.buffer] : []));
      }
    } catch (err) {
      self.postMessage({ type: 'error', message: String(err && err.message || err) });
    }
  };
}
