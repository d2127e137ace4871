// Reference against measured actuator positions, one plot per group (knee, hip, ankle,
// spine): live from the session's telemetry, and afterwards from its recorded log.

import { h } from "./dom.js";
import { COLOURS, linePlot } from "./plot.js";

// scale: from the telemetry's SI unit (m, rad) to the plotted one (mm reads better than m)
export const GROUPS = [
  { key: "knee", title: "Knee actuators", unit: "stroke [mm]", scale: 1000, test: (n) => n.endsWith("knee_actuator") },
  { key: "hip", title: "Hip motors", unit: "angle [rad]", scale: 1, test: (n) => n.includes("_hip_motor_") },
  { key: "ankle", title: "Ankle motors", unit: "angle [rad]", scale: 1, test: (n) => n.includes("_ankle_motor_") },
  { key: "spine", title: "Spine actuators (Stewart legs)", unit: "length [mm]", scale: 1000, test: (n) => n.startsWith("spine_actuator") },
];
const NOTE = "dashed: reference (planned), solid: measured";

function shortName(name) {
  return name.replace("_actuator", "").replace("_motor", "").replaceAll("_", " ");
}

// Plots of ``names`` over ``t`` [s]: reference[k][i] and measured[k][i] per sample k, actuator i.
export function groupPlots(names, t, reference, measured) {
  return GROUPS.map((group) => {
    const members = names.map((n, i) => [n, i]).filter(([n]) => group.test(n));
    const curves = members.flatMap(([name, i], j) => {
      const colour = COLOURS[j % COLOURS.length];
      return [
        { name: shortName(name), colour, values: measured.map((row) => row[i] * group.scale) },
        { name: "", colour, dashed: true, values: reference.map((row) => row[i] * group.scale) },
      ];
    });
    const plot = linePlot({ title: group.title, t, curves, unit: group.unit, note: NOTE });
    plot.dataset.group = group.key;
    return plot;
  });
}

// A rolling window of telemetry samples, redrawn at most every ``redrawS``.
export function liveView(windowS = 12, redrawS = 0.25) {
  const box = h("div", { class: "plots live", id: "live-plots" },
    h("p", { class: "muted" }, "The live view starts when the robot is armed: reference and measured positions of every actuator, 20 times a second."));
  const samples = [];
  let names = null;
  let t0 = null;
  let drawn = 0;
  return {
    element: box,
    add(sample) {
      // no loop yet (nothing armed), or the loop's first instant before any set-point went out
      const unset = (values) => values.every((v) => v === 0);
      if (!sample.actuators || unset(sample.reference) || unset(sample.measured)) return;
      const now = performance.now() / 1000;
      t0 ??= now;
      names = sample.actuators;
      samples.push({ t: now - t0, reference: sample.reference, measured: sample.measured });
      while (samples.length && samples[0].t < now - t0 - windowS) samples.shift();
      if (now - drawn < redrawS) return;
      drawn = now;
      box.replaceChildren(...groupPlots(names, samples.map((s) => s.t), samples.map((s) => s.reference), samples.map((s) => s.measured)));
      box.dataset.samples = String(samples.length);
    },
  };
}

// The recorded session from GET /sessions/{id}/logs: positions of every cycle.
export function recordedPlots(batches) {
  const channels = batches[0].channels;
  const names = channels.filter((c) => c.endsWith(".position")).map((c) => c.slice(0, -".position".length));
  const columns = names.map((n) => channels.indexOf(`${n}.position`));
  const t = [], reference = [], measured = [];
  for (const batch of batches) {
    batch.reference.forEach((row, k) => {
      t.push(batch.t_start_s + k * batch.period_s);
      reference.push(columns.map((c) => row[c]));
      measured.push(columns.map((c) => batch.measured[k][c]));
    });
  }
  // a few hundred points per curve are enough on screen
  const every = Math.max(1, Math.floor(t.length / 400));
  const pick = (rows) => rows.filter((_, k) => k % every === 0);
  return groupPlots(names, pick(t), pick(reference), pick(measured));
}
