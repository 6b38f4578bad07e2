// Pixel checks on PNG screenshots: a small PNG decoder (8-bit, non-interlaced, as Chromium
// writes them) and the measures the tests assert on.
import { inflateSync } from "node:zlib";

export function decodePng(buf) {
  if (buf.readUInt32BE(0) !== 0x89504e47) throw new Error("not a PNG");
  let off = 8, width = 0, height = 0, type = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off);
    const kind = buf.toString("ascii", off + 4, off + 8);
    const data = buf.subarray(off + 8, off + 8 + len);
    if (kind === "IHDR") {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      const depth = data[8];
      type = data[9];
      if (depth !== 8 || data[12] !== 0 || (type !== 0 && type !== 2 && type !== 6)) {
        throw new Error(`unsupported PNG (depth ${depth}, type ${type}, interlace ${data[12]})`);
      }
    } else if (kind === "IDAT") idat.push(data);
    else if (kind === "IEND") break;
    off += 12 + len;
  }
  const channels = { 0: 1, 2: 3, 6: 4 }[type];
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const out = new Uint8Array(width * height * 3);
  let prev = new Uint8Array(stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const cur = new Uint8Array(stride);
    for (let i = 0; i < stride; i++) {
      const a = i >= channels ? cur[i - channels] : 0;
      const b = prev[i];
      const c = i >= channels ? prev[i - channels] : 0;
      let p;
      switch (filter) {
        case 0: p = 0; break;
        case 1: p = a; break;
        case 2: p = b; break;
        case 3: p = (a + b) >> 1; break;
        case 4: {
          const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
          p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default: throw new Error(`bad PNG filter ${filter}`);
      }
      cur[i] = (line[i] + p) & 255;
    }
    for (let x = 0; x < width; x++) {
      for (let k = 0; k < 3; k++) out[(y * width + x) * 3 + k] = cur[x * channels + (channels === 1 ? 0 : k)];
    }
    prev = cur;
  }
  return { width, height, rgb: out };
}

/// Luminance of a rectangle, as rows.
function luma(img, rect) {
  const { x, y, w, h } = rect;
  const rows = [];
  for (let j = 0; j < h; j++) {
    const row = new Float64Array(w);
    for (let i = 0; i < w; i++) {
      const o = ((y + j) * img.width + (x + i)) * 3;
      row[i] = 0.2126 * img.rgb[o] + 0.7152 * img.rgb[o + 1] + 0.0722 * img.rgb[o + 2];
    }
    rows.push(row);
  }
  return rows;
}

/// What a picture of the weave shows, measured on `rect` (default: all of it):
/// mean and spread of luminance, the share of white pixels, and `periodicity`: the best
/// normalised autocorrelation of rows and of columns at a lag of 3..60 px past the first dip,
/// which is high for a woven pattern and low for noise or flat shading.
export function measure(img, rect = { x: 0, y: 0, w: img.width, h: img.height }) {
  const rows = luma(img, rect);
  const all = rows.flatMap((r) => Array.from(r));
  const mean = all.reduce((s, v) => s + v, 0) / all.length;
  const std = Math.sqrt(all.reduce((s, v) => s + (v - mean) ** 2, 0) / all.length);
  const white = all.filter((v) => v > 245).length / all.length;
  const cols = [];
  for (let i = 0; i < rect.w; i++) cols.push(Float64Array.from(rows, (r) => r[i]));
  const periodicity = Math.max(autocorrelationPeak(rows), autocorrelationPeak(cols));
  return { mean, std, white, periodicity };
}

/// The line less its running mean over 17 px: keeps the weave's fine structure, drops the
/// shading and the background's edges.
function detrend(line) {
  const r = 8, n = line.length, out = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    let s = 0, c = 0;
    for (let k = Math.max(0, i - r); k <= Math.min(n - 1, i + r); k++) { s += line[k]; c++; }
    out[i] = line[i] - s / c;
  }
  return out;
}

/// The median over lines of each line's best autocorrelation at a lag past its first dip
/// below zero: a repeat, not mere smoothness. Per line, since perspective changes the period
/// from line to line.
function autocorrelationPeak(lines) {
  const peaks = [];
  for (const original of lines) {
    const n = original.length;
    const maxLag = Math.min(60, Math.floor(n / 3));
    if (maxLag < 6) continue;
    const line = detrend(original);
    let v0 = 0;
    for (const v of line) v0 += v * v;
    // Flat lines (background, plain shading) have nothing to repeat.
    if (v0 < 4 * n) {
      peaks.push(0);
      continue;
    }
    let lag = 1, best = 0, dipped = false;
    for (; lag <= maxLag; lag++) {
      let s = 0;
      for (let i = 0; i + lag < n; i++) s += line[i] * line[i + lag];
      const r = s / v0;
      if (!dipped) dipped = r < 0;
      else best = Math.max(best, r);
    }
    peaks.push(best);
  }
  if (peaks.length === 0) return 0;
  peaks.sort((a, b) => a - b);
  return peaks[Math.floor(peaks.length / 2)];
}

/// Mean absolute difference per channel between two same-sized pictures, on `rect`.
export function difference(a, b, rect = { x: 0, y: 0, w: a.width, h: a.height }) {
  let sum = 0;
  for (let j = 0; j < rect.h; j++) {
    for (let i = 0; i < rect.w; i++) {
      const o = ((rect.y + j) * a.width + rect.x + i) * 3;
      for (let k = 0; k < 3; k++) sum += Math.abs(a.rgb[o + k] - b.rgb[o + k]);
    }
  }
  return sum / (rect.w * rect.h * 3);
}

/// The weave is on screen: not blank, not white, a repeating pattern.
export function looksWoven(m) {
  return m.std > 8 && m.white < 0.5 && m.mean < 235 && m.periodicity > 0.25;
}

/// Mean red, green and blue on `rect`.
export function meanRgb(img, rect = { x: 0, y: 0, w: img.width, h: img.height }) {
  const sum = [0, 0, 0];
  for (let j = 0; j < rect.h; j++) {
    for (let i = 0; i < rect.w; i++) {
      const o = ((rect.y + j) * img.width + rect.x + i) * 3;
      for (let k = 0; k < 3; k++) sum[k] += img.rgb[o + k];
    }
  }
  return sum.map((s) => s / (rect.w * rect.h));
}
