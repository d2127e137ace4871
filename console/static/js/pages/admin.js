// Admin: accounts (create, role, deactivate, revoke logins), therapist assignment, audit log.

import { get, patch, post, put } from "../api.js";
import { h, mount, message, toast, when } from "../dom.js";
import { currentUser } from "../session.js";
import { field, formValues, showErrors } from "./forms.js";

const ROLES = [["therapist", "therapist"], ["engineer", "engineer"], ["admin", "admin"]];

function userRow(user, redraw) {
  const me = currentUser();
  const role = h("select", { "aria-label": `Role of ${user.username}`, name: `role-${user.id}` },
    ...ROLES.map(([v, t]) => h("option", { value: v, selected: v === user.role }, t)));
  role.addEventListener("change", async () => {
    try {
      await patch(`/users/${user.id}`, { role: role.value });
      toast(`${user.username} is now ${role.value}.`);
    } catch (failure) {
      toast(failure.sentence, "bad");
      role.value = user.role;
    }
    redraw();
  });
  const active = h("button", { type: "button", class: user.active ? "danger" : "", dataset: { action: "toggle-active" } }, user.active ? "Deactivate" : "Activate");
  active.addEventListener("click", async () => {
    try {
      await patch(`/users/${user.id}`, { active: !user.active });
      toast(user.active ? `${user.username} is deactivated and logged out everywhere.` : `${user.username} is active again.`);
      redraw();
    } catch (failure) {
      toast(failure.sentence, "bad");
    }
  });
  const revoke = h("button", { type: "button", dataset: { action: "revoke" } }, "End logins");
  revoke.addEventListener("click", async () => {
    try {
      await post(`/users/${user.id}/revoke-sessions`);
      toast(`Every login of ${user.username} was ended.`);
      if (user.id === me.id) location.reload();
    } catch (failure) {
      toast(failure.sentence, "bad");
    }
  });
  return h("tr", { dataset: { user: user.username } },
    h("td", {}, user.username, user.id === me.id ? h("span", { class: "muted" }, " (you)") : null),
    h("td", {}, role),
    h("td", {}, user.active ? h("span", { class: "badge ok" }, "active") : h("span", { class: "badge bad" }, "deactivated")),
    h("td", {}, when(user.created_at)),
    h("td", {}, h("div", { class: "row" }, active, revoke)),
  );
}

function createForm(redraw) {
  const error = h("div", { class: "form-error", role: "alert" });
  const form = h("form", { class: "card panel", novalidate: true, id: "new-user" },
    h("h2", {}, "Create an account"),
    h("div", { class: "grid-form" },
      field({ name: "username", label: "User name", autocomplete: "off", help: "3 to 64 letters, digits, dots, dashes or underscores." }),
      field({ name: "password", label: "Initial password", type: "password", autocomplete: "new-password", help: "At least 12 characters; tell it to the person in private." }),
      field({ name: "role", label: "Role", type: "select", options: ROLES, value: "therapist" }),
    ),
    error,
    h("button", { type: "submit", class: "primary" }, "Create account"),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    showErrors(form, {});
    error.textContent = "";
    try {
      const user = await post("/users", formValues(form));
      toast(`Account ${user.username} (${user.role}) created.`);
      redraw();
    } catch (failure) {
      const left = showErrors(form, failure.fields);
      if (!Object.keys(failure.fields).length || Object.keys(left).length) error.textContent = failure.sentence;
    }
  });
  return form;
}

function assignForm(users) {
  const therapists = users.filter((u) => u.role === "therapist" && u.active);
  const error = h("div", { class: "form-error", role: "alert" });
  const form = h("form", { class: "card panel", novalidate: true, id: "assign" },
    h("h2", {}, "Assign therapists to a patient"),
    h("p", { class: "muted" }, "Patients are pseudonymous and only their therapists see them. Use the patient number shown on the patient's page."),
    field({ name: "patient_id", label: "Patient number", type: "number", min: "1", step: "1" }),
    h("fieldset", { class: "field", dataset: { field: "user_ids" } },
      h("legend", {}, h("strong", {}, "Therapists")),
      ...therapists.map((t) => h("label", { style: "font-weight:400; display:flex; gap:.5rem; align-items:center" },
        h("input", { type: "checkbox", name: "user_ids", value: t.id, style: "width:auto; min-height:auto" }), t.username)),
      h("div", { class: "error", role: "alert" }),
    ),
    error,
    h("button", { type: "submit", class: "primary" }, "Save assignment"),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    showErrors(form, {});
    error.textContent = "";
    const v = formValues(form);
    if (!v.patient_id) return showErrors(form, { patient_id: "Enter the patient number." });
    if (!(v.user_ids || []).length) return showErrors(form, { user_ids: "Choose at least one therapist." });
    try {
      await put(`/patients/${Number(v.patient_id)}/therapists`, { user_ids: v.user_ids.map(Number) });
      toast(`Patient #${v.patient_id} now has ${v.user_ids.length} therapist(s).`);
    } catch (failure) {
      const left = showErrors(form, failure.fields);
      if (!Object.keys(failure.fields).length || Object.keys(left).length) error.textContent = failure.status === 404 ? "There is no patient with this number." : failure.sentence;
    }
  });
  return form;
}

export async function usersPage() {
  const users = await get("/users");
  const redraw = () => usersPage();
  mount(
    h("h1", {}, "Users"),
    h("table", { id: "users" },
      h("thead", {}, h("tr", {}, ...["User", "Role", "Status", "Created", "Actions"].map((t) => h("th", {}, t)))),
      h("tbody", {}, ...users.map((u) => userRow(u, redraw)))),
    createForm(redraw),
    assignForm(users),
  );
}

export async function auditPage() {
  const [report, entries] = await Promise.all([get("/audit/verify"), get("/audit?limit=1000")]);
  const newest = entries.slice().reverse();
  mount(
    h("h1", {}, "Audit log"),
    report.ok
      ? message(`The audit chain verifies: ${report.entries} entries, none altered or removed.`, "ok")
      : message(`The audit chain does NOT verify${report.first_bad_id ? ` from entry #${report.first_bad_id}` : ""}: ${report.reason || "unknown reason"}. Tell the engineer on duty.`, "bad"),
    h("button", { type: "button", id: "verify", onclick: () => auditPage() }, "Verify again"),
    h("table", { id: "audit" },
      h("thead", {}, h("tr", {}, ...["#", "When", "Who", "What", "On", "Details"].map((t) => h("th", {}, t)))),
      h("tbody", {}, ...newest.map((e) => h("tr", {},
        h("td", { class: "num" }, e.id),
        h("td", {}, when(e.at)),
        h("td", {}, e.actor),
        h("td", {}, e.action),
        h("td", {}, e.target),
        h("td", { class: "mono" }, Object.keys(e.details).length ? JSON.stringify(e.details) : ""),
      )))),
    entries.length === 1000 ? h("p", { class: "muted" }, "Showing the first 1000 entries.") : null,
  );
}
