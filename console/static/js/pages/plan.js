// Plan a motion: one form per motion type, generated from GET /motion-types (the solver's
// own parameter definitions: nothing about parameters is written down here).

import { get, postAgainIfBusy } from "../api.js";
import { h, humanize, mount, number } from "../dom.js";
import { showErrors } from "./forms.js";

function rangeText(spec) {
  if (spec.kind === "choice") return `One of: ${spec.choices.join(", ")}.`;
  if (spec.lower === null || spec.upper === null) return "";
  const unit = spec.unit ? ` ${spec.unit}` : "";
  return `From ${number(spec.lower, 4)} to ${number(spec.upper, 4)}${unit}.`;
}

function parameterField(spec) {
  const id = `p-${spec.name}`;
  let input;
  if (spec.kind === "choice") {
    input = h("select", { id, name: spec.name },
      ...spec.choices.map((c) => h("option", { value: c, selected: c === spec.default }, c)));
  } else {
    const numeric = spec.kind === "number" || spec.kind === "integer";
    input = h("input", {
      id,
      name: spec.name,
      type: numeric ? "number" : "text",
      step: spec.kind === "integer" ? "1" : "any",
      min: spec.lower ?? null,
      max: spec.upper ?? null,
      value: spec.default ?? "",
      placeholder: spec.optional ? "leave empty for the default" : null,
      dataset: { kind: spec.kind },
    });
  }
  const help = [spec.help, rangeText(spec)].filter(Boolean).join(" ");
  return h("div", { class: "field", dataset: { field: spec.name } },
    h("label", { for: id }, humanize(spec.name), spec.unit && spec.unit !== "steps" ? h("span", { class: "muted" }, ` [${spec.unit}]`) : null),
    input,
    h("div", { class: "help" }, help),
    h("div", { class: "error", role: "alert" }),
  );
}

function readParams(form, type) {
  const params = {};
  const missing = {};
  for (const spec of type.parameters) {
    const element = form.elements[spec.name];
    const raw = element.value.trim();
    if (raw === "") {
      if (!spec.optional) missing[spec.name] = "Enter a value.";
      continue;
    }
    const numeric = spec.kind === "number" || spec.kind === "integer";
    // a number the browser cannot read goes as text: the solver's check names it
    params[spec.name] = numeric && raw !== "" && Number.isFinite(Number(raw)) ? Number(raw) : raw;
  }
  params.backend = form.elements.backend.value;
  return { params, missing };
}

export async function planPage(patientId) {
  const [patient, types] = await Promise.all([get(`/patients/${patientId}`), get("/motion-types")]);
  const wanted = new URLSearchParams(location.hash.split("?")[1] || "").get("type");
  let current = types.find((t) => t.name === wanted) || types[0];
  const holder = h("div");
  const tabs = h("div", { class: "tabs", role: "tablist" });

  function draw() {
    tabs.replaceChildren(...types.map((t) =>
      h("button", { type: "button", role: "tab", "aria-selected": String(t === current), dataset: { type: t.name }, onclick: () => { current = t; draw(); } }, t.label)));
    const formError = h("div", { class: "form-error", role: "alert" });
    const submit = h("button", { type: "submit", class: "primary", id: "start-solve" }, `Plan "${current.label}"`);
    const backends = h("fieldset", { class: "field", dataset: { field: "backend" } },
      h("legend", {}, h("strong", {}, "Solver")),
      ...current.backends.map((b) => h("label", { style: "font-weight:400; display:flex; gap:.6rem; align-items:flex-start; margin:.3rem 0" },
        h("input", { type: "radio", name: "backend", value: b.name, checked: b.name === current.default_backend, style: "width:auto; min-height:auto; margin-top:.3rem" }),
        h("span", {}, h("strong", {}, b.name), ` — ${b.help}`))),
      h("div", { class: "error", role: "alert" }),
    );
    const form = h("form", { class: "card", novalidate: true, id: "plan-form", dataset: { type: current.name } },
      h("p", {}, current.description),
      h("div", { class: "grid-form" }, ...current.parameters.map(parameterField)),
      backends,
      formError,
      submit,
    );
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      showErrors(form, {});
      formError.textContent = "";
      const { params, missing } = readParams(form, current);
      if (Object.keys(missing).length) {
        showErrors(form, missing);
        formError.textContent = "Correct the marked fields.";
        return;
      }
      submit.disabled = true;
      try {
        const motion = await postAgainIfBusy("/motions", { patient_id: patientId, type: current.name, params });
        location.hash = `#/jobs/${motion.job_id}`;
      } catch (failure) {
        const left = showErrors(form, failure.fields || {});
        const stray = Object.values(left);
        formError.textContent = stray.length ? stray.join(" ") : (Object.keys(failure.fields || {}).length ? "Correct the marked fields." : failure.sentence);
      } finally {
        submit.disabled = false;
      }
    });
    holder.replaceChildren(form);
  }
  draw();
  mount(
    h("p", {}, h("a", { href: `#/patients/${patientId}` }, `← Patient ${patient.code}`)),
    h("h1", {}, `Plan a motion for ${patient.code}`),
    h("p", { class: "muted" }, `Solved for this patient's body: ${number(patient.height_m, 2)} m, ${number(patient.body_mass_kg, 1)} kg.`),
    tabs,
    holder,
  );
}
