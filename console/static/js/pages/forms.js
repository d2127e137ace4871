// Form fields with a label, help text and an error slot the API's 422 fills.

import { h } from "../dom.js";

export function field({ name, label, type = "text", help = "", value = "", unit = "", ...attrs }) {
  const id = `f-${name}`;
  const input = type === "select"
    ? h("select", { id, name, ...attrs }, ...(attrs.options || []).map(([v, text]) => h("option", { value: v, selected: String(v) === String(value) }, text)))
    : type === "textarea"
      ? h("textarea", { id, name, ...attrs }, value)
      : h("input", { id, name, type, value, ...attrs });
  if (type === "select") input.removeAttribute("options");
  return h("div", { class: "field", dataset: { field: name } },
    h("label", { for: id }, label, unit ? h("span", { class: "muted" }, ` [${unit}]`) : null),
    input,
    help ? h("div", { class: "help", id: `${id}-help` }, help) : null,
    h("div", { class: "error", id: `${id}-error`, role: "alert" }),
  );
}

export function formValues(form) {
  const values = {};
  for (const element of form.elements) {
    if (!element.name) continue;
    if (element.type === "radio" && !element.checked) continue;
    if (element.type === "checkbox") {
      (values[element.name] ||= []);
      if (element.checked) values[element.name].push(element.value);
      continue;
    }
    values[element.name] = element.value;
  }
  return values;
}

// Puts each {name: sentence} next to its field; returns the errors no field took.
export function showErrors(form, errors) {
  const left = { ...errors };
  for (const box of form.querySelectorAll(".field")) {
    const name = box.dataset.field;
    const text = errors[name] || "";
    box.querySelector(".error").textContent = text;
    const input = box.querySelector("input, select, textarea");
    if (input) input.setAttribute("aria-invalid", text ? "true" : "false");
    delete left[name];
  }
  return left;
}
