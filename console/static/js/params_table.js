// A motion's parameters as a table with units, from the solver's own definitions
// (GET /motion-types): the value asked for (or the default the solver used), and whether it
// differs from the default.

import { h, humanize, number } from "./dom.js";

export function parameterTable(motion, types) {
  const type = types.find((t) => t.name === motion.type);
  const specs = type ? type.parameters : [];
  const asked = motion.params || {};
  const known = new Set(specs.map((s) => s.name));
  const rows = specs.map((spec) => {
    const value = Object.hasOwn(asked, spec.name) ? asked[spec.name] : spec.default;
    const changed = value !== spec.default;
    return h("tr", { dataset: { param: spec.name } },
      h("td", {}, humanize(spec.name), h("div", { class: "check-name mono" }, spec.name)),
      h("td", { class: "num" }, value === null || value === undefined ? "—" : typeof value === "number" ? number(value, 4) : String(value)),
      h("td", {}, spec.unit && spec.unit !== "-" ? spec.unit : ""),
      h("td", { class: changed ? "changed" : "muted" }, changed ? `changed (default ${spec.default ?? "none"})` : "default"),
    );
  });
  // what the request carried that no form field defines: the backend, and what the service
  // filled in (start_joints_rad: the measured pose a motion starts from [rad; m])
  for (const [name, value] of Object.entries(asked)) {
    if (known.has(name)) continue;
    rows.push(h("tr", { dataset: { param: name } },
      h("td", {}, humanize(name), h("div", { class: "check-name mono" }, name)),
      h("td", { class: Array.isArray(value) ? "vector" : "" }, Array.isArray(value) ? value.map((v) => number(v, 3)).join(", ") : typeof value === "object" ? JSON.stringify(value) : String(value)),
      h("td", {}, ""),
      h("td", { class: "muted" }, "")));
  }
  return h("table", { class: "params", id: "motion-params" },
    h("thead", {}, h("tr", {}, h("th", {}, "Parameter"), h("th", {}, "Value"), h("th", {}, "Unit"), h("th", {}, ""))),
    h("tbody", {}, rows));
}
