// Line plots as SVG: time on x, one or more curves, optional horizontal limit lines.

const NS = "http://www.w3.org/2000/svg";
export const COLOURS = ["#1f5fbf", "#d9480f", "#2b8a3e", "#862e9c", "#c2255c", "#0b7285"];
const W = 560, H = 260, M = { left: 62, right: 14, top: 12, bottom: 40 };

function el(tag, attrs, text) {
  const node = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  if (text !== undefined) node.textContent = text;
  return node;
}

function ticks(lo, hi, count = 5) {
  const span = hi - lo || 1;
  const step = 10 ** Math.floor(Math.log10(span / count));
  const nice = [1, 2, 5, 10].map((m) => m * step).find((s) => span / s <= count) || step * 10;
  const out = [];
  for (let v = Math.ceil(lo / nice) * nice; v <= hi + 1e-12; v += nice) out.push(Number(v.toPrecision(12)));
  return out;
}

function label(v) {
  return Math.abs(v) >= 1000 || (Math.abs(v) < 0.01 && v !== 0) ? v.toExponential(1) : String(Number(v.toFixed(3)));
}

// curves: [{name, values, colour?, dashed?}] sharing ``t`` (a curve without a name is left out
// of the legend); limits: [lower, upper] drawn dashed, or null; note: a legend line of its own.
export function linePlot({ title, t, curves, unit, limits = null, note = null }) {
  const finite = curves.flatMap((c) => c.values.filter((v) => v !== null && Number.isFinite(v)));
  if (limits) finite.push(...limits);
  let lo = Math.min(...finite), hi = Math.max(...finite);
  if (!Number.isFinite(lo)) { lo = -1; hi = 1; }
  if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
  const pad = 0.06 * (hi - lo);
  lo -= pad; hi += pad;
  const t0 = t[0] ?? 0, t1 = t[t.length - 1] ?? 1;
  const x = (v) => M.left + ((v - t0) / (t1 - t0 || 1)) * (W - M.left - M.right);
  const y = (v) => H - M.bottom - ((v - lo) / (hi - lo)) * (H - M.top - M.bottom);
  const svg = el("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": title });
  for (const v of ticks(lo, hi)) {
    svg.append(el("line", { x1: M.left, x2: W - M.right, y1: y(v), y2: y(v), stroke: "#e3e7ed" }));
    svg.append(el("text", { x: M.left - 6, y: y(v) + 4, "text-anchor": "end", "font-size": 12, fill: "#5b6675" }, label(v)));
  }
  for (const v of ticks(t0, t1)) {
    svg.append(el("text", { x: x(v), y: H - M.bottom + 18, "text-anchor": "middle", "font-size": 12, fill: "#5b6675" }, label(v)));
  }
  svg.append(el("text", { x: (M.left + W - M.right) / 2, y: H - 4, "text-anchor": "middle", "font-size": 12, fill: "#5b6675" }, "time [s]"));
  svg.append(el("text", { x: 14, y: (H - M.bottom) / 2, "font-size": 12, fill: "#5b6675", transform: `rotate(-90 14 ${(H - M.bottom) / 2})`, "text-anchor": "middle" }, unit));
  svg.append(el("rect", { x: M.left, y: M.top, width: W - M.left - M.right, height: H - M.top - M.bottom, fill: "none", stroke: "#b8c1cc" }));
  if (limits) {
    for (const v of limits) svg.append(el("line", { x1: M.left, x2: W - M.right, y1: y(v), y2: y(v), stroke: "#b3261e", "stroke-dasharray": "6 4" }));
  }
  curves.forEach((curve, i) => {
    let d = "";
    let pen = "M";
    curve.values.forEach((v, k) => {
      if (v === null || !Number.isFinite(v)) { pen = "M"; return; }
      d += `${pen}${x(t[k]).toFixed(1)},${y(v).toFixed(1)} `;
      pen = "L";
    });
    const stroke = curve.colour || COLOURS[i % COLOURS.length];
    svg.append(el("path", { d, fill: "none", stroke, "stroke-width": 2, ...(curve.dashed ? { "stroke-dasharray": "7 5" } : {}) }));
  });
  const legend = document.createElement("div");
  legend.className = "legend";
  curves.forEach((curve, i) => {
    if (!curve.name) return;
    const item = document.createElement("span");
    item.style.setProperty("--c", curve.colour || COLOURS[i % COLOURS.length]);
    item.textContent = curve.name;
    legend.append(item);
  });
  if (limits) {
    const item = document.createElement("span");
    item.style.setProperty("--c", "#b3261e");
    item.textContent = "limit";
    legend.append(item);
  }
  if (note) {
    const item = document.createElement("em");
    item.textContent = note;
    legend.append(item);
  }
  const box = document.createElement("figure");
  box.className = "plot";
  box.style.margin = "0";
  const heading = document.createElement("h3");
  heading.textContent = title;
  box.append(heading, svg, legend);
  return box;
}
