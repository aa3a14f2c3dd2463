// The colour map of the scene description (the engine's viridis table, so
// the page and preview.png agree): values to RGB in [0, 1].

export class ColourMap {
  constructor(table) {
    this.table = table.map((c) => c.map((x) => x / 255));
  }

  // The colour at fraction t of the map (clamped; NaN is the low end).
  at(t) {
    const n = this.table.length - 1;
    const s = Number.isNaN(t) ? 0 : Math.min(Math.max(t, 0), 1) * n;
    const low = Math.min(Math.floor(s), n - 1);
    const f = s - low;
    const [a, b] = [this.table[low], this.table[low + 1]];
    return [0, 1, 2].map((k) => (1 - f) * a[k] + f * b[k]);
  }

  // The colour at t in linear RGB, as three.js takes vertex colours.
  linearAt(t) {
    return this.at(t).map((c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4)));
  }

  // A CSS gradient from the low end (bottom) to the high end (top).
  css() {
    const stops = this.table.map((c, i) =>
      `rgb(${c.map((x) => Math.round(255 * x)).join(',')}) ${(100 * i) / (this.table.length - 1)}%`);
    return `linear-gradient(to top, ${stops.join(', ')})`;
  }
}

// The smallest and largest finite value.
export function range(values) {
  let [min, max] = [Infinity, -Infinity];
  for (const v of values) {
    if (Number.isFinite(v)) {
      min = Math.min(min, v);
      max = Math.max(max, v);
    }
  }
  return min <= max ? [min, max] : [0, 0];
}

export function label(v) {
  return Math.abs(v) >= 1e4 || (v !== 0 && Math.abs(v) < 1e-2) ? v.toExponential(3) : v.toPrecision(4);
}
