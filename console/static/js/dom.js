// Small DOM helpers: element construction, toasts, formatting. No framework.

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === null || value === undefined || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (value === true) el.setAttribute(key, "");
    else el.setAttribute(key, String(value));
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

export function mount(...children) {
  const view = document.getElementById("view");
  view.replaceChildren(...children.flat().filter((c) => c !== null && c !== undefined && c !== false));
  view.focus({ preventScroll: true });
  return view;
}

export function toast(text, kind = "ok") {
  const box = h("div", { class: `toast ${kind === "bad" ? "bad" : ""}` }, text);
  const toasts = document.getElementById("toasts");
  toasts.append(box);
  while (toasts.children.length > 2) toasts.firstElementChild.remove();
  setTimeout(() => box.remove(), kind === "bad" ? 8000 : 4000);
}

export function message(text, kind = "info") {
  return h("div", { class: `message ${kind}`, role: kind === "bad" ? "alert" : "status" }, text);
}

export function when(iso) {
  if (!iso) return "—";
  return new Date(iso).toLocaleString(undefined, { dateStyle: "medium", timeStyle: "short" });
}

export function number(value, digits = 3) {
  if (value === null || value === undefined) return "—";
  if (typeof value !== "number") return String(value);
  if (value !== 0 && (Math.abs(value) < 1e-3 || Math.abs(value) >= 1e5)) return value.toExponential(1);
  return String(Number(value.toFixed(digits)));
}

export function humanize(name) {
  const words = name.replace(/_(s|m|kg|n|rad)$/, "").replaceAll("_", " ");
  return words.charAt(0).toUpperCase() + words.slice(1);
}

export function stateBadge(state) {
  const kind = { succeeded: "ok", completed: "ok", failed: "bad", aborted: "warn", cancelled: "warn", running: "", queued: "" }[state] ?? "";
  return h("span", { class: `badge ${kind}` }, state.replaceAll("_", " "));
}

// Runs an async action from a button: disables it meanwhile, shows errors as a toast.
export async function busy(button, action) {
  button.disabled = true;
  button.classList.add("busy");
  try {
    return await action();
  } finally {
    button.disabled = false;
    button.classList.remove("busy");
  }
}
