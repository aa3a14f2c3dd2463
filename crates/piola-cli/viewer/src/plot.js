// The stats.csv series under the view: one column against time, with the
// current time marked.

import { label } from './colour.js';

export class Plot {
  constructor(canvas, select) {
    this.canvas = canvas;
    this.select = select;
    this.columns = [];
    this.rows = [];
    this.time = 0;
    select.addEventListener('change', () => this.draw());
  }

  // Parses CSV text (a header line, then numbers) and keeps the chosen column.
  setCsv(text) {
    const lines = text.trim().split('\n');
    const header = lines[0].split(',');
    const chosen = this.select.value;
    this.columns = header;
    this.rows = lines.slice(1).filter((l) => l.length > 0).map((l) => l.split(',').map(Number));
    if (this.select.options.length !== header.length - 1) {
      this.select.replaceChildren(...header.slice(1).map((h) => new Option(h, h)));
      this.select.value = header.includes(chosen) ? chosen : header.includes('kinetic_energy') ? 'kinetic_energy' : header[1];
    }
    this.draw();
  }

  setTime(t) {
    this.time = t;
    this.draw();
  }

  draw() {
    const c = this.canvas;
    const scale = window.devicePixelRatio || 1;
    c.width = Math.max(1, Math.round(c.clientWidth * scale));
    c.height = Math.max(1, Math.round(c.clientHeight * scale));
    const g = c.getContext('2d');
    g.setTransform(scale, 0, 0, scale, 0, 0);
    const [w, h] = [c.clientWidth, c.clientHeight];
    g.clearRect(0, 0, w, h);
    const col = this.columns.indexOf(this.select.value);
    if (col < 1 || this.rows.length === 0) return;
    const ts = this.rows.map((r) => r[0]);
    const vs = this.rows.map((r) => r[col]).filter(Number.isFinite);
    const [t0, t1] = [ts[0], Math.max(ts[ts.length - 1], ts[0] + 1e-12)];
    let [v0, v1] = [Math.min(...vs), Math.max(...vs)];
    if (v1 === v0) [v0, v1] = [v0 - 1, v1 + 1];
    const [left, right, top, bottom] = [70, 10, 8, 18];
    const x = (t) => left + ((t - t0) / (t1 - t0)) * (w - left - right);
    const y = (v) => h - bottom - ((v - v0) / (v1 - v0)) * (h - top - bottom);
    g.fillStyle = '#444';
    g.font = '11px system-ui, sans-serif';
    g.fillText(label(v1), 4, top + 8);
    g.fillText(label(v0), 4, h - bottom);
    g.fillText(`${label(t0)} s`, left, h - 4);
    g.fillText(`${label(t1)} s`, w - right - 50, h - 4);
    g.strokeStyle = '#1f77b4';
    g.lineWidth = 1.5;
    g.beginPath();
    this.rows.forEach((r, i) => (i === 0 ? g.moveTo(x(r[0]), y(r[col])) : g.lineTo(x(r[0]), y(r[col]))));
    g.stroke();
    g.strokeStyle = '#d62728';
    g.beginPath();
    g.moveTo(x(this.time), top);
    g.lineTo(x(this.time), h - bottom);
    g.stroke();
  }
}
