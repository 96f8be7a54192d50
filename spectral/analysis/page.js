// The comparison page of `spectral view` (spectral/analysis/page.py writes the data).
// Display steps mirror spectral/io/png.py display_linear + to_display_srgb exactly.
"use strict";
(function () {
  const started = performance.now();
  const data = JSON.parse(document.getElementById("view-data").textContent);
  const W = data.width, H = data.height, SPACE = data.space;
  const ZOOMS = [1 / 32, 1 / 16, 1 / 8, 1 / 4, 1 / 3, 1 / 2, 2 / 3, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128];
  const EV_LIMIT = 300; // as spectral.scene.camera.MAX_EXPOSURE_EV
  const arrays = {};
  const api = { data: data, arrays: arrays, timings: {} };
  window.spectralView = api;

  // --- small helpers --------------------------------------------------------------------
  function el(tag, attrs, children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined || v === false) continue;
      if (k === "text") node.textContent = v;
      else if (k === "dataset") Object.assign(node.dataset, v);
      else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
      else node.setAttribute(k, v === true ? "" : v);
    }
    for (const c of children || []) node.append(c);
    return node;
  }
  const SVG = "http://www.w3.org/2000/svg";
  function svg(tag, attrs, children) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "text") node.textContent = v;
      else node.setAttribute(k, v);
    }
    for (const c of children || []) node.append(c);
    return node;
  }

  // A float32 value as the shortest text that reads back to it; NaN and ±inf said as such.
  function formatValue(v) {
    if (Number.isNaN(v)) return "NaN (not a number)";
    if (v === Infinity) return "+inf (infinite)";
    if (v === -Infinity) return "−inf (infinite)";
    const f = Math.fround(v);
    for (let p = 1; p <= 9; p++) {
      const text = f.toPrecision(p);
      if (Math.fround(Number(text)) === f) return String(Number(text));
    }
    return String(f);
  }
  function formatStat(v, digits) {
    if (typeof v !== "number") return "–";
    if (!Number.isFinite(v)) return formatValue(v);
    return v.toFixed(digits === undefined ? 3 : digits);
  }
  api.formatValue = formatValue;

  // --- the arrays: base64 → inflate → byte planes → typed array --------------------------
  function base64Bytes(text) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text);
    const s = atob(text);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  async function inflate(bytes) {
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }
  function joinPlanes(bytes, size) {
    if (size === 1) return bytes;
    const n = bytes.length / size;
    const out = new Uint8Array(bytes.length);
    for (let p = 0; p < size; p++) {
      const plane = bytes.subarray(p * n, (p + 1) * n);
      for (let i = 0, j = p; i < n; i++, j += size) out[j] = plane[i];
    }
    return out;
  }
  const TYPES = { float32: Float32Array, int32: Int32Array, uint8: Uint8Array, float64: Float64Array };
  async function decode(key) {
    const about = data.blobs[key];
    const node = document.getElementById(key);
    const bytes = joinPlanes(await inflate(base64Bytes(node.textContent)), about.planes);
    node.textContent = ""; // the text is not needed again
    return new TYPES[about.dtype](bytes.buffer);
  }

  // --- display: mirrors display_linear and to_display_srgb of spectral/io/png.py ---------
  function rint(v) { // numpy's rint: round half to even
    const f = Math.floor(v), d = v - f;
    if (d > 0.5) return f + 1;
    if (d < 0.5) return f;
    return f % 2 === 0 ? f : f + 1;
  }
  function encodeDirect(v) { // colour-science eotf_inverse_sRGB on [0, 1], then 8 bits
    const e = v <= 0.0031308 ? v * 12.92 : 1.055 * Math.pow(v, 1 / 2.4) - 0.055;
    return rint(Math.min(Math.max(e, 0), 1) * 255);
  }
  // The same, fast: the code of each of 65536 equal steps of [0, 1] where it is one code
  // at both ends (the curve rises), else -1 (computed then). v·65536 is exact.
  const LUT_SIZE = 65536, LUT = new Int16Array(LUT_SIZE);
  for (let i = 0, low = encodeDirect(0); i < LUT_SIZE; i++) {
    const high = encodeDirect((i + 1) / LUT_SIZE);
    LUT[i] = low === high ? low : -1;
    low = high;
  }
  function encodeSrgb(v) {
    const i = Math.floor(v * LUT_SIZE);
    if (i >= LUT_SIZE) return encodeDirect(v);
    const code = LUT[i];
    return code >= 0 ? code : encodeDirect(v);
  }
  function finite(v) { // np.nan_to_num(nan=0, posinf=1e30, neginf=-1e30)
    if (Number.isNaN(v)) return 0;
    if (v === Infinity) return 1e30;
    if (v === -Infinity) return -1e30;
    return v;
  }
  // One linear colour of the page's space → 8-bit sRGB in out[o..o+2].
  function displayPixel(r0, g0, b0, factor, reinhard, out, o) {
    let r = finite(r0) * factor, g = finite(g0) * factor, b = finite(b0) * factor;
    const M = SPACE.toSrgb, L = SPACE.luma;
    if (M) {
      const r1 = M[0] * r + M[1] * g + M[2] * b;
      const g1 = M[3] * r + M[4] * g + M[5] * b;
      const b1 = M[6] * r + M[7] * g + M[8] * b;
      r = r1; g = g1; b = b1;
    }
    let y = r * L[0] + g * L[1] + b * L[2];
    const lowest = Math.min(r, g, b);
    if (lowest < 0) { // mix with the grey of the same luminance until the lowest is 0
      const level = Math.max(y, 0);
      const grey = level / SPACE.lumaSum;
      const mix = grey > 0 ? grey / (grey - lowest) : 0;
      r = grey + mix * (r - grey); g = grey + mix * (g - grey); b = grey + mix * (b - grey);
      y = level;
    }
    if (reinhard) {
      const d = 1 + Math.max(y, 0);
      r /= d; g /= d; b /= d;
    }
    const top = Math.max(r, g, b, 1); // over range: divide by the largest channel
    r /= top; g /= top; b /= top;
    out[o] = encodeSrgb(Math.min(Math.max(r, 0), 1));
    out[o + 1] = encodeSrgb(Math.min(Math.max(g, 0), 1));
    out[o + 2] = encodeSrgb(Math.min(Math.max(b, 0), 1));
  }
  function exposureFactor(ev) { return Math.pow(2, ev); }
  api.displayPixel = function (r, g, b, ev, tone) {
    const out = [0, 0, 0];
    displayPixel(r, g, b, exposureFactor(ev), tone === "reinhard", out, 0);
    return out;
  };

  function mapColour(table, t, out, o) { // matplotlib: index floor(t·N), clipped
    const i = Math.min(255, Math.max(0, Math.floor(t * 256)));
    out[o] = table[3 * i]; out[o + 1] = table[3 * i + 1]; out[o + 2] = table[3 * i + 2];
  }
  const MAGMA = data.colourMaps.magma, VIRIDIS = data.colourMaps.viridis;
  function falseColourPixel(lin, p, factor, out, o) {
    const T = SPACE.toXyz;
    const y = (T[3] * finite(lin[p]) + T[4] * finite(lin[p + 1]) + T[5] * finite(lin[p + 2])) * factor;
    if (!(y > 0)) { out[o] = out[o + 1] = out[o + 2] = 0; return; }
    const [lo, hi] = data.falseColour;
    mapColour(VIRIDIS, (Math.log2(y) - lo) / (hi - lo), out, o);
  }

  // --- the page's images: linear images, ΔE maps; each drawn into its own canvas ---------
  const sources = {}; // key → {label, kind: "image" | "difference", ...}
  for (const image of data.images) sources[image.key] = { kind: "image", about: image, label: image.label };
  for (const d of data.differences) sources[d.key] = { kind: "difference", about: d, label: d.label };
  const layers = {};
  function layerSignature(key) {
    if (sources[key].kind === "difference") return "map";
    return state.falseColour ? `false ${state.ev}` : `${state.ev} ${state.tone}`;
  }
  function layer(key) {
    let found = layers[key];
    if (!found) {
      const canvas = document.createElement("canvas");
      canvas.width = W; canvas.height = H;
      const ctx = canvas.getContext("2d", { willReadFrequently: true });
      found = layers[key] = { canvas, ctx, signature: null, image: ctx.createImageData(W, H) };
    }
    const signature = layerSignature(key);
    if (found.signature !== signature) {
      fillLayer(key, found.image.data);
      found.ctx.putImageData(found.image, 0, 0);
      found.signature = signature;
    }
    return found;
  }
  function fillLayer(key, out) {
    const source = sources[key];
    const n = W * H;
    if (source.kind === "difference") {
      const values = arrays[source.about.blob], vmax = source.about.vmax;
      for (let i = 0, o = 0; i < n; i++, o += 4) {
        const v = values[i];
        if (Number.isNaN(v)) { out[o] = out[o + 1] = out[o + 2] = 128; } else mapColour(MAGMA, v / vmax, out, o);
        out[o + 3] = 255;
      }
      return;
    }
    const lin = arrays[source.about.blob], factor = exposureFactor(state.ev);
    const reinhard = state.tone === "reinhard";
    for (let i = 0, p = 0, o = 0; i < n; i++, p += 3, o += 4) {
      if (state.falseColour) falseColourPixel(lin, p, factor, out, o);
      else displayPixel(lin[p], lin[p + 1], lin[p + 2], factor, reinhard, out, o);
      out[o + 3] = 255;
    }
  }
  // The display bytes of an image (RGB, row by row) as the canvas holds them.
  api.imageBytes = function (key) {
    const found = layer(key);
    const rgba = found.ctx.getImageData(0, 0, W, H).data;
    const rgb = new Array(W * H * 3);
    for (let i = 0, j = 0; i < rgba.length; i += 4) { rgb[j++] = rgba[i]; rgb[j++] = rgba[i + 1]; rgb[j++] = rgba[i + 2]; }
    return rgb;
  };

  // --- state ----------------------------------------------------------------------------
  const keys = Object.keys(sources);
  const state = {
    a: data.images[0].key,
    b: data.images.length > 1 ? data.images[1].key : (data.differences.length ? data.differences[0].key : data.images[0].key),
    mode: "wipe", divider: 0.5, ev: data.display.ev, tone: data.display.tone, falseColour: false,
    scale: 1, ox: 0, oy: 0, probe: null, pinned: false,
  };
  api.state = state;

  // --- relighting: each light's spectrum changed, both models and the ΔE map recomputed --
  // A direct render's image is the rendered one plus, for each light given another spectrum,
  // its factors (per pixel and material: D̄, S̄, or an ambient light's share w) times the
  // change of its products with each material (computed by spectral's own tables in Python,
  // spectral/renderer/relight.py). Only sums happen here; ΔE 2000 and compare's statistics
  // are ported from colour-science and spectral/analysis/compare.py.
  const pristine = {}; // blob key → the rendered values of an image or ΔE map
  async function ensure(keys) {
    for (const k of keys) if (!(k in arrays)) arrays[k] = await decode(k);
  }
  function relitImage(R, g, base, choice) {
    const F = R.factors, E = F.entries, M = R.materials, G = R.images.length;
    const count = arrays[F.count], material = arrays[F.material], weight = arrays[F.weight];
    const D = arrays[F.diffuse], S = arrays[F.specular];
    const out = new Float64Array(base);
    R.lights.forEach((L, i) => {
      const k = choice[i];
      if (k < 0 || k === L.rendered) return;
      const P = L.products, own = arrays[L.own], under = arrays[L.under], n = M * P * 3;
      const delta = new Float64Array(n);
      for (let j = 0; j < n; j++) delta[j] = under[(k * G + g) * n + j] - own[g * n + j];
      const ambient = L.column < 0, row = L.column * E;
      for (let p = 0, e = 0, o = 0; p < W * H; p++, o += 3) {
        for (let end = e + count[p]; e < end; e++) {
          const b = material[e] * P * 3;
          if (ambient) {
            const w = weight[e];
            out[o] += w * delta[b]; out[o + 1] += w * delta[b + 1]; out[o + 2] += w * delta[b + 2];
          } else {
            const d = D[row + e], s = S[row + e];
            out[o] += d * delta[b] + s * delta[b + 3];
            out[o + 1] += d * delta[b + 1] + s * delta[b + 4];
            out[o + 2] += d * delta[b + 2] + s * delta[b + 5];
          }
        }
      }
    });
    return new Float32Array(out); // rounded as a render's float32 film holds it
  }

  // CIE L*a*b* under the space's white (colour-science XYZ_to_Lab) and ΔE 2000
  // (colour-science delta_E_CIE2000), as spectral.colorimetry.difference.delta_e.
  const FLOAT32_MAX = 3.4028234663852886e38;
  const WHITE = [SPACE.white[0] / SPACE.white[1], 1, (1 - SPACE.white[0] - SPACE.white[1]) / SPACE.white[1]];
  function labF(t) { return t > (24 / 116) ** 3 ? Math.sign(t) * Math.pow(Math.abs(t), 1 / 3) : (841 / 108) * t + 16 / 116; }
  function lab(r, g, b, out) {
    const T = SPACE.toXyz;
    const fx = labF((T[0] * r + T[1] * g + T[2] * b) / WHITE[0]);
    const fy = labF((T[3] * r + T[4] * g + T[5] * b) / WHITE[1]);
    const fz = labF((T[6] * r + T[7] * g + T[8] * b) / WHITE[2]);
    out[0] = 116 * fy - 16; out[1] = 500 * (fx - fy); out[2] = 200 * (fy - fz);
  }
  const RAD = Math.PI / 180, P25 = 25 ** 7;
  function mod360(v) { const m = v % 360; return m < 0 ? m + 360 : m; }
  function deltaE2000(L1, a1, b1, L2, a2, b2) {
    const C1 = Math.hypot(a1, b1), C2 = Math.hypot(a2, b2);
    const Cb7 = ((C1 + C2) / 2) ** 7;
    const G = 0.5 * (1 - Math.sqrt(Cb7 / (Cb7 + P25)));
    const ap1 = (1 + G) * a1, ap2 = (1 + G) * a2;
    const Cp1 = Math.hypot(ap1, b1), Cp2 = Math.hypot(ap2, b2);
    const hp1 = b1 === 0 && ap1 === 0 ? 0 : mod360(Math.atan2(b1, ap1) / RAD);
    const hp2 = b2 === 0 && ap2 === 0 ? 0 : mod360(Math.atan2(b2, ap2) / RAD);
    const dL = L2 - L1, dC = Cp2 - Cp1, diff = hp2 - hp1, Cpp = Cp1 * Cp2;
    const dh = Cpp === 0 ? 0 : Math.abs(diff) <= 180 ? diff : diff > 180 ? diff - 360 : diff + 360;
    const dH = 2 * Math.sqrt(Cpp) * Math.sin((dh / 2) * RAD);
    const Lb = (L1 + L2) / 2, Cb = (Cp1 + Cp2) / 2;
    const gap = Math.abs(hp1 - hp2), sum = hp1 + hp2;
    const hb = Cpp === 0 ? sum : gap <= 180 ? sum / 2 : sum < 360 ? (sum + 360) / 2 : (sum - 360) / 2;
    const T = 1 - 0.17 * Math.cos((hb - 30) * RAD) + 0.24 * Math.cos(2 * hb * RAD)
      + 0.32 * Math.cos((3 * hb + 6) * RAD) - 0.2 * Math.cos((4 * hb - 63) * RAD);
    const theta = 30 * Math.exp(-(((hb - 275) / 25) ** 2));
    const Cb7p = Cb ** 7, RC = 2 * Math.sqrt(Cb7p / (Cb7p + P25));
    const Lb2 = (Lb - 50) ** 2;
    const SL = 1 + (0.015 * Lb2) / Math.sqrt(20 + Lb2), SC = 1 + 0.045 * Cb, SH = 1 + 0.015 * Cb * T;
    const RT = -Math.sin(2 * theta * RAD) * RC;
    const l = dL / SL, c = dC / SC, h = dH / SH;
    return Math.sqrt(l * l + c * c + h * h + RT * c * h);
  }
  function deltaEMap(A, B, scale) {
    const out = new Float64Array(W * H), la = [0, 0, 0], lb = [0, 0, 0];
    for (let i = 0, p = 0; i < W * H; i++, p += 3) {
      const a0 = A[p], a1 = A[p + 1], a2 = A[p + 2], b0 = B[p], b1 = B[p + 1], b2 = B[p + 2];
      const usable = Math.abs(a0) <= FLOAT32_MAX && Math.abs(a1) <= FLOAT32_MAX && Math.abs(a2) <= FLOAT32_MAX
        && Math.abs(b0) <= FLOAT32_MAX && Math.abs(b1) <= FLOAT32_MAX && Math.abs(b2) <= FLOAT32_MAX;
      if (!usable) { out[i] = NaN; continue; }
      if (a0 === b0 && a1 === b1 && a2 === b2) { out[i] = 0; continue; }
      lab(a0 * scale, a1 * scale, a2 * scale, la);
      lab(b0 * scale, b1 * scale, b2 * scale, lb);
      out[i] = deltaE2000(la[0], la[1], la[2], lb[0], lb[1], lb[2]);
    }
    return out;
  }
  api.deltaE2000 = (labA, labB) => deltaE2000(...labA, ...labB);

  // numpy's percentile (linear) of sorted values, its median, and spectral's DeltaEStats.
  function percentile(sorted, q) {
    const n = sorted.length, h = (q / 100) * (n - 1), lo = Math.floor(h), hi = Math.min(lo + 1, n - 1), t = h - lo;
    const a = sorted[lo], b = sorted[hi];
    return t >= 0.5 ? b - (b - a) * (1 - t) : a + (b - a) * t;
  }
  function deStats(values) { // values: a Float64Array
    const n = values.length, sorted = new Float64Array(values).sort();
    let sum = 0, above1 = 0, above2 = 0, above5 = 0;
    for (let j = 0; j < n; j++) {
      const v = values[j];
      sum += v; if (v > 1) above1++; if (v > 2) above2++; if (v > 5) above5++;
    }
    const median = n % 2 ? sorted[(n - 1) / 2] : (sorted[n / 2 - 1] + sorted[n / 2]) / 2;
    return { count: n, mean: sum / n, median, p95: percentile(sorted, 95), max: sorted[n - 1],
      share_above_1: above1 / n, share_above_2: above2 / n, share_above_5: above5 / n };
  }
  function deScale(A, where) { // compare's delta_e_scale: the 99th percentile of Y is 1
    const T = SPACE.toXyz, ys = [];
    for (let i = 0, p = 0; i < W * H; i++, p += 3) {
      if (where && !where[i]) continue;
      const y = A[p] * T[3] + A[p + 1] * T[4] + A[p + 2] * T[5];
      if (Number.isFinite(y)) ys.push(y);
    }
    if (!ys.length) return 1;
    const level = percentile(new Float64Array(ys).sort(), data.scalePercentile);
    const scale = level > 0 ? 1 / level : 1;
    return Number.isFinite(scale) ? scale : 1;
  }
  function formatG6(v) { // Python's format(v, ".6g")
    if (v === 0 || !Number.isFinite(v)) return String(v);
    const [mantissa, exponent] = v.toExponential(5).split("e"), e = Number(exponent);
    if (e < -4 || e >= 6) return `${mantissa.replace(/\.?0+$/, "")}e${e < 0 ? "-" : "+"}${String(Math.abs(e)).padStart(2, "0")}`;
    return String(Number(v.toPrecision(6)));
  }
  function recomputeDifference(d, R, ids) {
    if (!d.rendered) d.rendered = { stats: d.stats, regions: d.regions, histogram: d.histogram, scale: d.scale, scaleRule: d.scaleRule };
    if (!(d.blob in pristine)) pristine[d.blob] = arrays[d.blob];
    const A = arrays[sources[d.a].about.blob], B = arrays[sources[d.b].about.blob];
    const scale = d.rendered.scale === null ? 1 : deScale(A, d.scaleWhere ? arrays[d.scaleWhere] : null);
    const values = deltaEMap(A, B, scale);
    arrays[d.blob] = new Float32Array(values);
    // The pixels of each object, grouped (ids from −1, the background), and the headline's.
    const n = W * H, objects = data.renders[sources[d.a].about.render].objectNames.length;
    let top = objects;
    if (ids) for (let i = 0; i < n; i++) if (ids[i] > top) top = ids[i];
    const starts = new Int32Array(top + 3);
    for (let i = 0; i < n; i++) starts[(ids ? ids[i] : -1) + 2]++;
    for (let j = 1; j < starts.length; j++) starts[j] += starts[j - 1];
    const grouped = new Float64Array(n), at = starts.slice();
    for (let i = 0; i < n; i++) grouped[at[(ids ? ids[i] : -1) + 1]++] = values[i];
    const chosen = d.headlineIds ? new Set(d.headlineIds) : null;
    let counted = values;
    if (chosen) {
      const parts = [...chosen].filter((id) => id >= -1 && id <= top).map((id) => grouped.subarray(starts[id + 1], starts[id + 2]));
      counted = new Float64Array(parts.reduce((t, part) => t + part.length, 0));
      let o = 0;
      for (const part of parts) { counted.set(part, o); o += part.length; }
    }
    const byId = (id) => (id >= -1 && id <= top ? grouped.subarray(starts[id + 1], starts[id + 2]) : new Float64Array(0));
    d.stats = deStats(counted);
    d.regions = d.rendered.regions.map((row) => ({ ...row, ...deStats(byId(row.id)) }));
    const high = Math.max(d.stats.max, 1e-9), bins = d.rendered.histogram.counts.length;
    const counts = new Array(bins).fill(0);
    for (let j = 0; j < counted.length; j++) {
      const v = counted[j];
      if (v >= 0 && v <= high) counts[Math.min(bins - 1, Math.floor((v / high) * bins))]++;
    }
    d.histogram = { edges: Array.from({ length: bins + 1 }, (_, j) => (high * j) / bins), counts };
    d.scale = d.rendered.scale === null ? null : scale;
    d.scaleRule = d.scale === null ? d.rendered.scaleRule : data.scaleRuleTemplate.replace("{scale}", formatG6(scale));
  }
  function restoreDifference(d) {
    if (!d.rendered) return;
    Object.assign(d, d.rendered);
    arrays[d.blob] = pristine[d.blob];
  }

  const relitKeys = new Set(); // the images and maps now shown relit
  const staleKeys = new Set(); // those of a relit render shown as rendered (the camera's)
  function relabel() {
    for (const [key, source] of Object.entries(sources)) {
      if (source.baseLabel === undefined) source.baseLabel = source.label;
      source.label = source.baseLabel + (relitKeys.has(key) ? " · relit" : staleKeys.has(key) ? " (as rendered, not relit)" : "");
      for (const id of ["a-select", "b-select"]) {
        const option = document.querySelector(`#${id} option[value="${key}"]`);
        if (option) option.textContent = source.label;
      }
    }
  }
  const LIGHT_COLOURS = ["#c0392b", "#2471a3", "#1e8449", "#7d3c98", "#b9770e", "#555"];
  function spectraPlot(R, choice) {
    const wl = R.wavelengths, n = wl.length, spectra = arrays[R.spectra];
    const w = 260, h = 64, l = 8, b = 16, t = 4, rr = 10;
    const sx = (v) => l + (v - wl[0]) / (wl[n - 1] - wl[0] || 1) * (w - l - rr), sy = (v) => t + (1 - v) * (h - t - b);
    const parts = [svg("rect", { x: l, y: t, width: w - l - rr, height: h - t - b, fill: "#fff", stroke: "#999" })];
    for (let v = Math.ceil(wl[0] / 50) * 50; v <= wl[n - 1]; v += 50) parts.push(svg("text", { x: sx(v), y: h - 6, "text-anchor": "middle", text: String(v) }));
    choice.forEach((k, i) => {
      const shown = k >= 0 ? k : R.lights[i].rendered;
      if (shown < 0) return;
      const line = Array.from(spectra.subarray(shown * n, (shown + 1) * n)).map((v, j) => `${sx(wl[j]).toFixed(1)},${sy(v).toFixed(1)}`).join(" ");
      parts.push(svg("polyline", { points: line, fill: "none", stroke: LIGHT_COLOURS[i % LIGHT_COLOURS.length], "stroke-width": 1.5 },
        [svg("title", { text: `${R.lights[i].label}: ${R.names[shown]}` })]));
    });
    return svg("svg", { width: w, height: h, role: "img", class: "relight-spectra", "aria-label": "the lights' spectra (each scaled to its peak), nm" }, parts);
  }
  const relightBusy = {};
  let relightPending = 0;
  // Relights run one after another; the page says "busy" from a change until all are done.
  function queueRelight(r) {
    relightPending++;
    document.body.dataset.relight = "busy";
    relightBusy[r] = (relightBusy[r] || Promise.resolve()).then(() => applyRelight(r)).catch((error) => {
      api.error = String(error);
      document.getElementById(`relight-status-${r}`).textContent = "relighting failed: " + error;
    }).finally(() => {
      if (--relightPending === 0) document.body.dataset.relight = "done";
    });
    return relightBusy[r];
  }
  async function applyRelight(r) {
    const render = data.renders[r], R = render.relighting;
    const choice = R.lights.map((_, i) => Number(document.getElementById(`relight-${r}-${i}`).value));
    const changed = choice.map((k, i) => k >= 0 && k !== R.lights[i].rendered);
    const any = changed.some(Boolean);
    const status = document.getElementById(`relight-status-${r}`);
    status.textContent = "relighting…";
    const started = performance.now();
    const F = R.factors, need = [F.count, F.material, F.weight, F.diffuse, F.specular];
    R.lights.forEach((L, i) => { if (changed[i]) need.push(L.own, L.under); });
    for (const d of data.differences) if (d.scaleWhere) need.push(d.scaleWhere);
    await ensure(any ? need : []);
    const decoded = performance.now();
    R.images.forEach((key, g) => {
      const blob = sources[key].about.blob;
      if (!(blob in pristine)) pristine[blob] = arrays[blob];
      arrays[blob] = any ? relitImage(R, g, pristine[blob], choice) : pristine[blob];
      if (any) relitKeys.add(key); else relitKeys.delete(key);
    });
    api.timings.relightImagesMs = performance.now() - decoded;
    const mine = new Set(data.images.filter((im) => im.render === r).map((im) => im.key));
    for (const key of mine) if (!R.images.includes(key)) { if (any) staleKeys.add(key); else staleKeys.delete(key); }
    for (const d of data.differences) {
      if (!mine.has(d.a)) continue;
      const both = R.images.includes(d.a) && R.images.includes(d.b);
      if (any && both) { recomputeDifference(d, R, render.ids ? arrays[render.ids] : null); relitKeys.add(d.key); staleKeys.delete(d.key); }
      else {
        restoreDifference(d); relitKeys.delete(d.key);
        if (any) staleKeys.add(d.key); else staleKeys.delete(d.key);
      }
    }
    api.timings.relightDifferencesMs = performance.now() - decoded - api.timings.relightImagesMs;
    for (const found of Object.values(layers)) found.signature = null;
    relabel();
    statsSection.replaceChildren();
    buildStats();
    draw(); updateProbe();
    document.getElementById(`relight-spectra-${r}`).replaceChildren(spectraPlot(R, choice));
    const ms = performance.now() - started;
    api.timings.relightMs = ms;
    api.timings.relightDecodeMs = decoded - started;
    status.textContent = any
      ? "relit: " + R.lights.map((L, i) => changed[i] ? `${L.label} → ${R.names[choice[i]]}` : null).filter(Boolean).join("; ") + ` (${ms.toFixed(0)} ms)`
      : "as rendered";
  }
  function relightPanel(render, r) {
    const R = render.relighting;
    const rows = R.lights.map((L, i) => {
      const groups = [];
      if (L.rendered < 0) groups.push(el("option", { value: -1, text: `as rendered (${L.spectrum})`, selected: true }));
      const families = [...new Set(R.families)];
      for (const family of families) {
        groups.push(el("optgroup", { label: family }, R.names.map((name, k) => R.families[k] === family
          ? el("option", { value: k, text: name + (k === L.rendered ? " (as rendered)" : ""), selected: k === L.rendered }) : null).filter(Boolean)));
      }
      const select = el("select", { id: `relight-${r}-${i}`, "aria-label": `spectrum of ${L.label}`,
        onchange: () => queueRelight(r) }, groups);
      return el("label", {}, [el("span", { class: "light-key", style: `border-color: ${LIGHT_COLOURS[i % LIGHT_COLOURS.length]}` }, []),
        `${L.label} (${L.kind}) `, select]);
    });
    const reset = el("button", { type: "button", id: `relight-reset-${r}`, text: "as rendered", onclick: () => {
      R.lights.forEach((L, i) => { document.getElementById(`relight-${r}-${i}`).value = L.rendered; });
      queueRelight(r);
    } });
    const kept = render.shading === "physical" ? "irradiance, intensity or radiance" : "luminance";
    return el("fieldset", { id: `relight-${r}` }, [
      el("legend", { text: `relight${data.renders.length > 1 ? " " + render.name : ""}` }),
      el("div", { class: "relight-row" }, [
        el("div", { class: "controls" }, [...rows, reset,
          el("output", { id: `relight-status-${r}`, "aria-live": "polite", text: "as rendered" })]),
        el("div", { id: `relight-spectra-${r}` }, []),
      ]),
      el("p", { class: "hint", text: `Each light keeps its kind, place and amount (${kept}); the images of ` +
        `${R.models.map((m) => ({ spectral: "the spectral model", rgb: "the RGB model" })[m] || m).join(" and ")} and their ΔE map are recomputed from the render's factors.` }),
    ]);
  }
  api.relight = async function (r, names) { // names: one spectrum name per light (null: as rendered)
    const R = data.renders[r].relighting;
    R.lights.forEach((L, i) => {
      const k = names[i] === null || names[i] === undefined ? L.rendered : R.names.indexOf(names[i]);
      if (k < 0 && names[i]) throw new Error(`no spectrum ${names[i]} offered`);
      document.getElementById(`relight-${r}-${i}`).value = k;
    });
    return queueRelight(r);
  };
  api.values = (key) => Array.from(arrays[sources[key].kind === "image" ? sources[key].about.blob : sources[key].about.blob]);
  api.differences = () => data.differences.map((d) => ({ key: d.key, stats: d.stats, regions: d.regions, scale: d.scale, scaleRule: d.scaleRule }));

  // --- the document ---------------------------------------------------------------------
  const header = el("header", {}, [
    el("h1", { text: "spectral view · " + data.title }),
    el("p", { text: `${W}×${H} pixels · ${SPACE.name} · ${data.renders.map((r) => r.units).filter(Boolean)[0] || ""}` }),
  ]);
  const options = keys.map((k) => [k, sources[k].label]);
  function select(id, label, value, onchange) {
    const node = el("select", { id, onchange: (e) => onchange(e.target.value) },
      options.map(([k, text]) => el("option", { value: k, text, selected: k === value })));
    return el("label", {}, [label + " ", node]);
  }
  const modeRadios = ["wipe", "a", "b"].map((m) => el("label", {}, [
    el("input", { type: "radio", name: "mode", value: m, id: "mode-" + m, checked: m === state.mode,
      onchange: () => setMode(m) }),
    " " + { wipe: "wipe A | B", a: "A only", b: "B only" }[m],
  ]));
  const evRange = el("input", { type: "range", id: "ev", min: -32, max: 32, step: 0.1,
    value: state.ev, "aria-label": "exposure (EV)", oninput: (e) => setExposure(Number(e.target.value)) });
  const evNumber = el("input", { type: "number", id: "ev-number", min: -EV_LIMIT, max: EV_LIMIT, step: 0.1,
    value: state.ev, "aria-label": "exposure in EV", onchange: (e) => { if (e.target.value.trim() !== "") setExposure(Number(e.target.value)); } });
  const tone = el("select", { id: "tone", onchange: (e) => setTone(e.target.value) },
    ["clip", "reinhard"].map((t) => el("option", { value: t, text: t, selected: t === state.tone })));
  const falseColour = el("input", { type: "checkbox", id: "false-colour",
    onchange: (e) => { state.falseColour = e.target.checked; updateFalseColourBar(); draw(); updateProbe(); } });
  const zoomLabel = el("output", { id: "zoom-label", "aria-live": "polite" });
  const controls = el("section", { "aria-label": "what to show" }, [
    el("fieldset", {}, [el("legend", { text: "compare" }), el("div", { class: "controls" }, [
      select("a-select", "A", state.a, (v) => { state.a = v; draw(); updateProbe(); }),
      select("b-select", "B", state.b, (v) => { state.b = v; draw(); updateProbe(); }),
      ...modeRadios,
    ])]),
    ...data.renders.map((r, i) => (r.relighting ? relightPanel(r, i) : null)).filter(Boolean),
    el("fieldset", {}, [el("legend", { text: "display" }), el("div", { class: "controls" }, [
      el("label", {}, ["exposure ", evRange]), el("label", {}, [evNumber, " EV"]),
      el("label", {}, ["tone ", tone]),
      el("label", {}, [falseColour, " false colour (luminance)"]),
      el("button", { type: "button", id: "zoom-fit", onclick: () => { fit(); draw(); }, text: "fit" }),
      el("button", { type: "button", id: "zoom-1", onclick: () => zoomTo(1), text: "1:1" }),
      zoomLabel,
    ])]),
  ]);
  const viewer = el("canvas", { id: "viewer", tabindex: 0, role: "img",
    "aria-label": "the images compared; arrow keys move the probe, Enter pins it" });
  const divider = el("div", { id: "divider", role: "slider", tabindex: 0, "aria-label": "wipe position",
    "aria-valuemin": 0, "aria-valuemax": 100, "aria-valuenow": 50 });
  const marker = el("div", { id: "marker", hidden: true });
  const labelA = el("div", { class: "side-label", id: "label-a" });
  const labelB = el("div", { class: "side-label", id: "label-b" });
  const stage = el("div", { class: "stage" }, [viewer, marker, divider, labelA, labelB]);
  const falseBar = el("div", { id: "false-colour-bar", hidden: true });
  const hint = el("p", { class: "hint", text:
    "Drag the divider to wipe; Space flips A and B, W wipes; wheel or +/− zooms, 0 fits, 1 is 1:1; " +
    "drag to pan; hover or click a pixel to probe it (click pins), arrow keys move the probe." });
  const probe = el("section", { class: "panel", id: "probe", "aria-live": "polite", "aria-label": "spectrum probe" });
  const statsSection = el("section", { id: "delta-e" });
  const notes = el("section", { id: "notes-section" }, [el("h2", { text: "Notes" }),
    el("ul", { class: "notes", id: "notes" }, [
      ...data.notes.map((n) => el("li", { text: n })),
      ...data.renders.map((r) => el("li", { class: "relight", text: `${r.name}: ${r.relight}` })),
      ...data.renders.map((r) => el("li", { text: `${r.name}: scene ${r.scene || "?"}, lights ${r.lights || "?"}, ${r.shading || "?"} shading, values ${r.units || "?"}` })),
    ])]);
  document.body.append(header, el("main", {}, [
    el("div", {}, [controls, stage, falseBar, hint, statsSection, notes]),
    el("aside", {}, [probe]),
  ]));

  // --- view: zoom, pan, wipe, flip ------------------------------------------------------
  function dpr() { return window.devicePixelRatio || 1; }
  function resize() {
    const w = Math.max(1, Math.round(viewer.clientWidth * dpr()));
    const h = Math.max(1, Math.round(viewer.clientHeight * dpr()));
    if (viewer.width !== w || viewer.height !== h) { viewer.width = w; viewer.height = h; }
  }
  function fit() {
    resize();
    const room = Math.min(viewer.width / W, viewer.height / H);
    state.scale = ZOOMS.filter((z) => z <= room).pop() || ZOOMS[0];
    state.ox = Math.round((viewer.width - W * state.scale) / 2);
    state.oy = Math.round((viewer.height - H * state.scale) / 2);
  }
  function zoomAround(scale, cx, cy) {
    const u = (cx - state.ox) / state.scale, v = (cy - state.oy) / state.scale;
    state.scale = scale;
    state.ox = Math.round(cx - u * scale);
    state.oy = Math.round(cy - v * scale);
    draw();
  }
  function zoomStep(direction, cx, cy) {
    const i = ZOOMS.indexOf(state.scale);
    const next = ZOOMS[Math.min(ZOOMS.length - 1, Math.max(0, (i < 0 ? ZOOMS.indexOf(1) : i) + direction))];
    zoomAround(next, cx === undefined ? viewer.width / 2 : cx, cy === undefined ? viewer.height / 2 : cy);
  }
  function zoomTo(scale) { zoomAround(scale, viewer.width / 2, viewer.height / 2); }
  function setMode(mode) {
    state.mode = mode;
    const radio = document.getElementById("mode-" + mode);
    if (radio) radio.checked = true;
    draw();
  }
  function flip() { setMode(state.mode === "a" ? "b" : "a"); }
  function setExposure(ev) {
    if (!Number.isFinite(ev)) return;
    state.ev = Math.max(-EV_LIMIT, Math.min(EV_LIMIT, ev));
    evRange.value = state.ev; evNumber.value = state.ev;
    draw(); updateProbe();
  }
  function setTone(t) { state.tone = t; tone.value = t; draw(); updateProbe(); }
  function dividerX() { return Math.round(state.divider * viewer.width); }
  function draw() {
    resize();
    const ctx = viewer.getContext("2d");
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.fillStyle = "#2b2b2b";
    ctx.fillRect(0, 0, viewer.width, viewer.height);
    const w = W * state.scale, h = H * state.scale;
    const first = state.mode === "b" ? state.b : state.a;
    ctx.drawImage(layer(first).canvas, state.ox, state.oy, w, h);
    if (state.mode === "wipe") {
      const x = dividerX();
      ctx.save();
      ctx.beginPath();
      ctx.rect(x, 0, viewer.width - x, viewer.height);
      ctx.clip();
      ctx.fillRect(x, 0, viewer.width - x, viewer.height);
      ctx.drawImage(layer(state.b).canvas, state.ox, state.oy, w, h);
      ctx.restore();
    }
    divider.hidden = state.mode !== "wipe";
    divider.style.left = dividerX() / dpr() + "px";
    divider.setAttribute("aria-valuenow", Math.round(state.divider * 100));
    labelA.textContent = state.mode === "b" ? "B: " + sources[state.b].label : "A: " + sources[state.a].label;
    labelB.textContent = state.mode === "wipe" ? "B: " + sources[state.b].label : "";
    labelB.hidden = state.mode !== "wipe";
    zoomLabel.textContent = `zoom ${state.scale >= 1 || state.scale === 2 / 3 ? +state.scale.toFixed(3) + "×" : "1/" + Math.round(1 / state.scale)}`;
    placeMarker();
  }
  api.draw = draw;
  api.setExposure = setExposure;
  api.setTone = setTone;
  api.setMode = setMode;
  api.set = function (which, key) { state[which] = key; document.getElementById(which + "-select").value = key; draw(); updateProbe(); };
  api.zoomTo = zoomTo;
  api.fit = () => { fit(); draw(); };
  // The canvas pixel (device pixels) at the centre of image pixel (x, y).
  api.imageToCanvas = (x, y) => [Math.floor(state.ox + (x + 0.5) * state.scale), Math.floor(state.oy + (y + 0.5) * state.scale)];
  api.canvasPixel = function (cx, cy) { return Array.from(viewer.getContext("2d").getImageData(cx, cy, 1, 1).data.slice(0, 3)); };
  api.dividerX = dividerX;

  function eventPixel(e) {
    const rect = viewer.getBoundingClientRect();
    const cx = (e.clientX - rect.left) * dpr(), cy = (e.clientY - rect.top) * dpr();
    return [cx, cy, Math.floor((cx - state.ox) / state.scale), Math.floor((cy - state.oy) / state.scale)];
  }
  let drag = null;
  viewer.addEventListener("pointerdown", (e) => {
    viewer.focus();
    viewer.setPointerCapture(e.pointerId);
    drag = { x: e.clientX, y: e.clientY, ox: state.ox, oy: state.oy, moved: false };
  });
  viewer.addEventListener("pointermove", (e) => {
    if (drag) {
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
      if (drag.moved) {
        state.ox = drag.ox + Math.round(dx * dpr()); state.oy = drag.oy + Math.round(dy * dpr());
        draw();
      }
      return;
    }
    if (!state.pinned) { const [, , x, y] = eventPixel(e); setProbe(x, y, false); }
  });
  viewer.addEventListener("pointerup", (e) => {
    if (drag && !drag.moved) {
      const [, , x, y] = eventPixel(e);
      const same = state.pinned && state.probe && state.probe[0] === x && state.probe[1] === y;
      setProbe(x, y, !same);
    }
    drag = null;
  });
  viewer.addEventListener("wheel", (e) => {
    e.preventDefault();
    const [cx, cy] = eventPixel(e);
    zoomStep(e.deltaY < 0 ? 1 : -1, cx, cy);
  }, { passive: false });
  let wiping = false;
  divider.addEventListener("pointerdown", (e) => { wiping = true; divider.setPointerCapture(e.pointerId); e.stopPropagation(); });
  divider.addEventListener("pointermove", (e) => {
    if (!wiping) return;
    const rect = viewer.getBoundingClientRect();
    state.divider = Math.min(1, Math.max(0, (e.clientX - rect.left) / rect.width));
    draw();
  });
  divider.addEventListener("pointerup", () => { wiping = false; });
  divider.addEventListener("keydown", (e) => {
    const step = e.shiftKey ? 0.1 : 0.01;
    if (e.key === "ArrowLeft") state.divider = Math.max(0, state.divider - step);
    else if (e.key === "ArrowRight") state.divider = Math.min(1, state.divider + step);
    else return;
    e.preventDefault(); e.stopPropagation(); draw();
  });
  document.addEventListener("keydown", (e) => {
    const t = e.target;
    if (t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "BUTTON")) return;
    if (e.key === " ") { e.preventDefault(); flip(); }
    else if (e.key === "w" || e.key === "W") setMode("wipe");
    else if (e.key === "a" || e.key === "A") setMode("a");
    else if (e.key === "b" || e.key === "B") setMode("b");
    else if (e.key === "+" || e.key === "=") zoomStep(1);
    else if (e.key === "-" || e.key === "_") zoomStep(-1);
    else if (e.key === "0") { fit(); draw(); }
    else if (e.key === "1") zoomTo(1);
    else if (t === viewer && e.key.startsWith("Arrow")) {
      e.preventDefault();
      const [x, y] = state.probe || [W >> 1, H >> 1];
      const d = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] }[e.key];
      setProbe(Math.min(W - 1, Math.max(0, x + d[0])), Math.min(H - 1, Math.max(0, y + d[1])), true);
    } else if (t === viewer && e.key === "Enter" && state.probe) setProbe(state.probe[0], state.probe[1], !state.pinned);
  });
  window.addEventListener("resize", () => draw());

  // --- the probe ------------------------------------------------------------------------
  function placeMarker() {
    if (!state.probe) { marker.hidden = true; return; }
    const [x, y] = state.probe, s = state.scale / dpr();
    marker.hidden = false;
    marker.style.left = (state.ox / dpr() + x * s - 1) + "px";
    marker.style.top = (state.oy / dpr() + y * s - 1) + "px";
    marker.style.width = Math.max(2, s) + "px";
    marker.style.height = Math.max(2, s) + "px";
  }
  function setProbe(x, y, pinned) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    state.probe = [x, y]; state.pinned = pinned;
    placeMarker(); updateProbe();
  }
  api.probe = (x, y) => setProbe(x, y, true);
  function chromaticity(r, g, b) {
    const T = SPACE.toXyz;
    const X = T[0] * r + T[1] * g + T[2] * b, Y = T[3] * r + T[4] * g + T[5] * b, Z = T[6] * r + T[7] * g + T[8] * b;
    const sum = X + Y + Z;
    return sum > 0 ? [X / sum, Y / sum] : null;
  }
  function objectName(render, i) {
    if (!render.ids) return "no object ids";
    const id = arrays[render.ids][i];
    if (id < 0) return "background (no object)";
    return render.objectNames[id] !== undefined ? render.objectNames[id] : `object ${id}`;
  }
  function updateProbe() {
    probe.replaceChildren(el("h2", { text: "Probe" }));
    if (!state.probe) { probe.append(el("p", { class: "hint", text: "Hover over or click a pixel." })); return; }
    const [x, y] = state.probe, i = y * W + x;
    probe.append(el("p", {}, [
      el("span", { id: "probe-pixel", text: `x ${x}, y ${y}` }), state.pinned ? " (pinned)" : "",
    ]));
    const objects = data.renders.map((r) => objectName(r, i));
    const sameObject = objects.every((o) => o === objects[0]);
    probe.append(el("p", {}, ["object: ", el("span", { id: "probe-object", text: sameObject ? objects[0] :
      data.renders.map((r, k) => `${r.name}: ${objects[k]}`).join("; ") })]));
    // Each image's linear values, swatch and chromaticity.
    const rows = [];
    const points = [];
    data.images.forEach((image, k) => {
      const lin = arrays[image.blob], p = 3 * i;
      const rgb = [lin[p], lin[p + 1], lin[p + 2]];
      const shown = [0, 0, 0];
      displayPixel(rgb[0], rgb[1], rgb[2], exposureFactor(state.ev), state.tone === "reinhard", shown, 0);
      const xy = rgb.every(Number.isFinite) ? chromaticity(...rgb) : null;
      if (xy) points.push({ xy, label: image.label, colour: `rgb(${shown.join(",")})`, k });
      rows.push(el("tr", { dataset: { key: image.key } }, [
        el("th", { scope: "row", text: image.label }),
        ...rgb.map((v, c) => el("td", { class: "value", dataset: { channel: "RGB"[c] }, text: formatValue(v) })),
        el("td", {}, [el("span", { class: "swatch", style: `background: rgb(${shown.join(",")})`,
          title: `shown as sRGB ${shown.join(", ")}`, role: "img", "aria-label": `swatch sRGB ${shown.join(", ")}` })]),
        el("td", { class: "xy", text: xy ? `${xy[0].toFixed(4)}, ${xy[1].toFixed(4)}` : "– (black)" }),
      ]));
    });
    probe.append(el("table", { id: "probe-values" }, [
      el("caption", { text: `linear ${SPACE.name} values (swatches at ${state.ev} EV, ${state.tone})` }),
      el("thead", {}, [el("tr", {}, ["image", "R", "G", "B", "", "x, y"].map((t) => el("th", { scope: "col", text: t })))]),
      el("tbody", {}, rows),
    ]));
    if (data.differences.length) {
      probe.append(el("table", { id: "probe-delta-e" }, [el("tbody", {}, data.differences.map((d) =>
        el("tr", { dataset: { key: d.key } }, [el("th", { scope: "row", text: d.label }),
          el("td", { class: "value", text: formatValue(arrays[d.blob][i]) })])))]));
    }
    data.renders.forEach((render, r) => { if (render.cube) probe.append(spectrumPlot(render, r, x, y)); });
    if (!data.renders.some((r) => r.cube)) probe.append(el("p", { class: "hint", text: "No spectral EXR given: no spectrum to show." }));
    probe.append(chromaticityDiagram(points));
  }
  function spectrumPlot(render, r, x, y) {
    const cube = render.cube, k = cube.stride, wl = cube.wavelengths, n = wl.length;
    const bw = Math.ceil(W / k);
    const px = x - (x % k), py = y - (y % k);
    const values = arrays[cube.blob].subarray(((py / k) * bw + px / k) * n, ((py / k) * bw + px / k + 1) * n);
    const top = Math.max(...Array.from(values).filter(Number.isFinite), 0) || 1;
    const w = 400, h = 170, l = 58, b = 24, t = 8, rr = 8;
    const sx = (v) => l + (v - wl[0]) / (wl[n - 1] - wl[0] || 1) * (w - l - rr);
    const sy = (v) => t + (1 - v / top) * (h - t - b);
    const line = Array.from(values).map((v, j) => `${sx(wl[j]).toFixed(1)},${sy(Number.isFinite(v) ? v : 0).toFixed(1)}`).join(" ");
    const ticks = [];
    for (let v = Math.ceil(wl[0] / 50) * 50; v <= wl[n - 1]; v += 50) {
      ticks.push(svg("line", { x1: sx(v), x2: sx(v), y1: h - b, y2: h - b + 4, stroke: "#333" }));
      ticks.push(svg("text", { x: sx(v), y: h - 6, "text-anchor": "middle", text: String(v) }));
    }
    const plot = svg("svg", { width: w, height: h, role: "img", id: `probe-spectrum-${r}`,
      "aria-label": `spectrum of pixel ${px}, ${py} from ${cube.source}` }, [
      svg("rect", { x: l, y: t, width: w - l - rr, height: h - t - b, fill: "#fff", stroke: "#999" }),
      svg("polyline", { points: line, fill: "none", stroke: "#c0392b", "stroke-width": 1.5 }),
      ...ticks,
      svg("text", { x: l - 4, y: t + 8, "text-anchor": "end", text: Number(top.toPrecision(3)).toString() }),
      svg("text", { x: l - 4, y: h - b, "text-anchor": "end", text: "0" }),
    ]);
    const table = el("table", { id: `probe-spectrum-table-${r}` }, [
      el("thead", {}, [el("tr", {}, [el("th", { scope: "col", text: "λ (nm)" }), el("th", { scope: "col", text: "value" })])]),
      el("tbody", {}, Array.from(values).map((v, j) => el("tr", {}, [
        el("td", { class: "wavelength", text: String(wl[j]) }), el("td", { class: "value", text: formatValue(v) })]))),
    ]);
    let where = k > 1 ? ` (the kept pixel ${px}, ${py}: every ${k}th pixel's spectrum is in the page)` : "";
    if (render.relighting && render.relighting.images.some((key) => relitKeys.has(key))) where += " (as rendered: the spectrum is not relit)";
    return el("div", { class: "spectrum" }, [
      el("h3", { text: `${render.name}: spectrum${where}` }),
      el("p", { class: "hint", text: `${Array.from(values).some((v) => !Number.isFinite(v)) ? "NaN or infinite bands shown at 0 · " : ""}${cube.units}` }),
      plot, el("details", {}, [el("summary", { text: "values per band" }), el("div", { class: "scroll" }, [table])]),
    ]);
  }
  function chromaticityDiagram(points) {
    const w = 300, h = 320, l = 30, b = 24, sx = (x) => l + x / 0.8 * (w - l - 8), sy = (y) => h - b - y / 0.9 * (h - b - 8);
    const locus = data.locus.map(([x, y]) => `${sx(x).toFixed(1)},${sy(y).toFixed(1)}`).join(" ");
    const parts = [svg("polygon", { points: locus, fill: "#f4f4f4", stroke: "#444" })];
    const P = SPACE.primaries;
    if (P) parts.push(svg("polygon", { points: [0, 2, 4].map((j) => `${sx(P[j])},${sy(P[j + 1])}`).join(" "), fill: "none", stroke: "#888", "stroke-dasharray": "3 2" }));
    parts.push(svg("circle", { cx: sx(SPACE.white[0]), cy: sy(SPACE.white[1]), r: 2.5, fill: "#888" }));
    for (const v of [0.2, 0.4, 0.6, 0.8]) parts.push(svg("text", { x: sx(v), y: h - 8, "text-anchor": "middle", text: String(v) }));
    for (const v of [0.2, 0.4, 0.6, 0.8]) parts.push(svg("text", { x: l - 4, y: sy(v) + 3, "text-anchor": "end", text: String(v) }));
    const marks = ["circle", "rect", "path"];
    points.forEach((p) => {
      const x = sx(p.xy[0]), y = sy(p.xy[1]), kind = marks[p.k % 3];
      const attrs = { fill: p.colour, stroke: "#000" };
      const mark = kind === "circle" ? svg("circle", { cx: x, cy: y, r: 4, ...attrs })
        : kind === "rect" ? svg("rect", { x: x - 3.5, y: y - 3.5, width: 7, height: 7, ...attrs })
          : svg("path", { d: `M${x},${y - 5}L${x + 5},${y + 4}L${x - 5},${y + 4}Z`, ...attrs });
      mark.append(svg("title", { text: `${p.label}: x ${p.xy[0].toFixed(4)}, y ${p.xy[1].toFixed(4)}` }));
      parts.push(mark);
    });
    const legend = el("p", { class: "hint", text: "CIE 1931 xy: spectral locus, the space's gamut (dashed) and white; " +
      points.map((p) => `${["●", "■", "▲"][p.k % 3]} ${p.label}`).join(", ") });
    return el("div", {}, [el("h3", { text: "Chromaticity" }),
      svg("svg", { width: w, height: h, id: "chromaticity", role: "img", "aria-label": "chromaticity diagram of the probed pixel" }, parts), legend]);
  }

  // --- ΔE statistics, colour bar, histogram ---------------------------------------------
  function colourBar(table, lo, hi, labels, id, caption) {
    const canvas = el("canvas", { width: 256, height: 14, class: "bar", id, role: "img", "aria-label": caption });
    const ctx = canvas.getContext("2d"), image = ctx.createImageData(256, 14);
    for (let x = 0; x < 256; x++) for (let y = 0; y < 14; y++) {
      const o = 4 * (y * 256 + x);
      image.data[o] = table[3 * x]; image.data[o + 1] = table[3 * x + 1]; image.data[o + 2] = table[3 * x + 2]; image.data[o + 3] = 255;
    }
    ctx.putImageData(image, 0, 0);
    return el("div", {}, [canvas, el("div", { class: "hint", text: caption + " · " + labels })]);
  }
  function updateFalseColourBar() {
    falseBar.hidden = !state.falseColour;
    const [lo, hi] = data.falseColour;
    falseBar.replaceChildren(colourBar(VIRIDIS, lo, hi, `2^${lo} … 2^${hi} (black: Y ≤ 0)`, "false-colour-canvas",
      "false colour: exposed luminance Y on a log scale"));
  }
  function statsTable(d) {
    const s = d.stats;
    const cell = (key, label, digits) => el("tr", {}, [el("th", { scope: "row", text: label }),
      el("td", { dataset: { stat: key, value: String(s[key]) }, text: key.startsWith("share") ? (100 * s[key]).toFixed(1) + " %" : formatStat(s[key], digits) })]);
    return el("table", { id: `stats-${d.key}`, "aria-label": `ΔE 2000 statistics over ${d.statisticsOver}` }, [
      el("tbody", {}, [
        el("tr", {}, [el("th", { scope: "row", text: "pixels" }), el("td", { dataset: { stat: "count", value: String(s.count) }, text: String(s.count) })]),
        cell("mean", "mean"), cell("median", "median"), cell("p95", "95th percentile"), cell("max", "max"),
        cell("share_above_1", "share above 1"), cell("share_above_2", "share above 2"), cell("share_above_5", "share above 5"),
      ]),
    ]);
  }
  function regionsTable(d) {
    if (!d.regions.length) return el("p", { class: "hint", text: "no per-object rows (no common object ids)" });
    const head = ["object", "pixels", "mean", "median", "p95", "max"];
    return el("table", { id: `regions-${d.key}` }, [
      el("caption", { text: "per object (rows left out of the headline in grey)" }),
      el("thead", {}, [el("tr", {}, head.map((t) => el("th", { scope: "col", text: t })))]),
      el("tbody", {}, d.regions.map((row) => el("tr", { class: row.included === false ? "left-out" : null, dataset: { id: row.id } }, [
        el("th", { scope: "row", text: row.name + (row.included === false ? " (left out)" : "") }),
        el("td", { text: String(row.count) }),
        ...["mean", "median", "p95", "max"].map((k) => el("td", { dataset: { stat: k, value: String(row[k]) }, text: formatStat(row[k]) })),
      ]))),
    ]);
  }
  function histogram(d) {
    const { edges, counts } = d.histogram, top = Math.max(...counts, 1);
    const w = 420, h = 140, l = 34, b = 22, t = 6, rr = 6;
    const sx = (v) => l + v / (edges[edges.length - 1] || 1) * (w - l - rr), sy = (c) => t + (1 - c / top) * (h - t - b);
    const parts = [svg("rect", { x: l, y: t, width: w - l - rr, height: h - t - b, fill: "#fff", stroke: "#999" })];
    counts.forEach((c, j) => { if (c > 0) parts.push(svg("rect", { x: sx(edges[j]), y: sy(c), width: Math.max(0.5, sx(edges[j + 1]) - sx(edges[j]) - 0.5), height: h - b - sy(c), fill: "#6a3d9a" })); });
    for (const [key, colour] of [["mean", "#e67e22"], ["median", "#27ae60"], ["p95", "#c0392b"]]) {
      const x = sx(d.stats[key]);
      parts.push(svg("line", { x1: x, x2: x, y1: t, y2: h - b, stroke: colour, "stroke-width": 1.5 }, [svg("title", { text: `${key} ${formatStat(d.stats[key])}` })]));
    }
    parts.push(svg("text", { x: l, y: h - 6, "text-anchor": "start", text: "0" }));
    parts.push(svg("text", { x: w - rr, y: h - 6, "text-anchor": "end", text: formatStat(edges[edges.length - 1], 2) }));
    parts.push(svg("text", { x: l - 4, y: t + 8, "text-anchor": "end", text: String(top) }));
    return el("div", {}, [svg("svg", { width: w, height: h, id: `histogram-${d.key}`, role: "img",
      "aria-label": `histogram of ΔE 2000 over ${d.statisticsOver}` }, parts),
    el("p", { class: "hint", text: "histogram of the pixels counted; lines: mean (orange), median (green), 95th percentile (red)" })]);
  }
  function buildStats() {
    if (!data.differences.length) { statsSection.append(el("p", { class: "hint", text: "One image: no ΔE map." })); return; }
    for (const d of data.differences) {
      statsSection.append(el("section", { class: "panel", id: `difference-${d.key}` }, [
        el("h2", { text: d.label }),
        d.statsFile ? el("p", { class: "hint", text: `statistics as ${d.statsFile} gives them (checked against the images)` }) : "",
        d.scaleRule ? el("p", { class: "hint", text: d.scaleRule }) : "",
        colourBar(MAGMA, 0, d.vmax, `0 … ${d.vmax} (larger values in the top colour)`, `bar-${d.key}`, "ΔE 2000 map colours"),
        el("p", { class: "over", text: `Statistics as spectral compare gives them, over ${d.statisticsOver}:` }),
        el("div", { class: "stats-row" }, [statsTable(d), histogram(d)]), regionsTable(d),
      ]));
    }
  }

  // --- start: decode the arrays, then draw ----------------------------------------------
  async function start() {
    api.timings.scriptMs = started;
    const blobKeys = Object.keys(data.blobs).filter((k) => !data.blobs[k].lazy); // the rest on demand
    const decoded = await Promise.all(blobKeys.map(decode));
    blobKeys.forEach((k, j) => { arrays[k] = decoded[j]; });
    api.timings.decodedMs = performance.now() - started;
    buildStats();
    updateFalseColourBar();
    data.renders.forEach((r, i) => {
      if (r.relighting) document.getElementById(`relight-spectra-${i}`).replaceChildren(spectraPlot(r.relighting, r.relighting.lights.map((L) => L.rendered)));
    });
    const drawing = performance.now();
    fit(); draw(); updateProbe();
    api.timings.drawMs = performance.now() - drawing;
    api.timings.readyMs = performance.now();
    document.body.dataset.ready = "true";
  }
  start().catch((error) => {
    document.body.dataset.ready = "error";
    document.body.prepend(el("p", { role: "alert", text: "The page could not open its data: " + error }));
    api.error = String(error);
  });
})();
