// Patients: the therapist's list, registration, and one patient's history.

import { get, postAgainIfBusy } from "../api.js";
import { h, mount, message, number, stateBadge, toast, when } from "../dom.js";
import { field, formValues, showErrors } from "./forms.js";

export async function patientsPage() {
  const patients = await get("/patients");
  const error = h("div", { class: "form-error", role: "alert" });
  const form = h("form", { class: "card panel", novalidate: true, id: "new-patient" },
    h("h2", {}, "Register a patient"),
    h("div", { class: "grid-form" },
      field({ name: "code", label: "Patient code", help: "A pseudonym such as P-0042: 3 to 32 letters, digits or dashes. No names.", autocomplete: "off" }),
      field({ name: "height_m", label: "Height", unit: "m", type: "number", step: "0.01", min: "1.0", max: "2.2", help: "Standing height, 1.00 to 2.20 m." }),
      field({ name: "body_mass_kg", label: "Body mass", unit: "kg", type: "number", step: "0.1", min: "30", max: "200", help: "30 to 200 kg." }),
    ),
    error,
    h("button", { type: "submit", class: "primary" }, "Register patient"),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const v = formValues(form);
    showErrors(form, {});
    error.textContent = "";
    const body = { code: v.code.trim(), height_m: Number(v.height_m), body_mass_kg: Number(v.body_mass_kg) };
    const missing = {};
    if (!body.code) missing.code = "Enter a patient code.";
    if (!v.height_m) missing.height_m = "Enter the height in metres.";
    if (!v.body_mass_kg) missing.body_mass_kg = "Enter the body mass in kilograms.";
    if (Object.keys(missing).length) return showErrors(form, missing);
    try {
      const patient = await postAgainIfBusy("/patients", body);
      toast(`Patient ${patient.code} registered.`);
      location.hash = `#/patients/${patient.id}`;
    } catch (failure) {
      const left = showErrors(form, failure.fields);
      if (Object.keys(left).length || !Object.keys(failure.fields).length) error.textContent = failure.sentence;
    }
  });
  const rows = patients.map((p) =>
    h("tr", { class: "clickable", onclick: () => (location.hash = `#/patients/${p.id}`) },
      h("td", {}, h("a", { href: `#/patients/${p.id}` }, p.code)),
      h("td", { class: "num" }, `${number(p.height_m, 2)} m`),
      h("td", { class: "num" }, `${number(p.body_mass_kg, 1)} kg`),
      h("td", {}, when(p.created_at)),
      h("td", { class: "num" }, `#${p.id}`),
    ));
  mount(
    h("h1", {}, "Your patients"),
    patients.length
      ? h("table", { id: "patients" }, h("thead", {}, h("tr", {}, h("th", {}, "Code"), h("th", {}, "Height"), h("th", {}, "Body mass"), h("th", {}, "Registered"), h("th", {}, "Number"))), h("tbody", {}, rows))
      : message("You have no patients yet. Register one below.", "info"),
    form,
  );
}

export async function patientPage(id) {
  const [patient, motions, jobs, sessions] = await Promise.all([
    get(`/patients/${id}`),
    get(`/motions?patient_id=${id}`),
    get("/jobs"),
    get(`/sessions?patient_id=${id}`),
  ]);
  const jobOf = Object.fromEntries(jobs.map((j) => [j.motion_request_id, j]));
  const motionRows = motions.map((m) => {
    const job = jobOf[m.id];
    const trajectory = job && job.trajectory_id;
    return h("tr", {},
      h("td", {}, when(m.requested_at)),
      h("td", {}, m.type),
      h("td", {}, m.params.backend || "fddp"),
      h("td", {}, stateBadge(job ? job.state : m.job_state)),
      h("td", {}, h("a", { href: `#/jobs/${m.job_id}` }, "Progress")),
      h("td", {}, trajectory ? h("a", { href: `#/trajectories/${trajectory}` }, `Review trajectory #${trajectory}`) : h("span", { class: "muted" }, "—")),
    );
  });
  const sessionRows = sessions.map((s) =>
    h("tr", {},
      h("td", {}, h("a", { href: `#/sessions/${s.id}` }, `Session #${s.id}`)),
      h("td", {}, stateBadge(s.state)),
      h("td", {}, when(s.scheduled_for)),
      h("td", {}, h("a", { href: `#/trajectories/${s.trajectory_id}` }, `Trajectory #${s.trajectory_id}`)),
      h("td", {}, s.notes || ""),
    ));
  const others = patient.therapist_ids.length - 1;
  mount(
    h("div", { class: "spread" },
      h("h1", {}, `Patient ${patient.code}`),
      h("a", { class: "button primary", href: `#/patients/${id}/plan`, id: "plan-motion" }, "Plan a motion"),
    ),
    h("dl", { class: "kv card" },
      h("dt", {}, "Height"), h("dd", {}, `${number(patient.height_m, 2)} m`),
      h("dt", {}, "Body mass"), h("dd", {}, `${number(patient.body_mass_kg, 1)} kg`),
      h("dt", {}, "Registered"), h("dd", {}, when(patient.created_at)),
      h("dt", {}, "Patient number"), h("dd", {}, `#${patient.id} (an admin assigns therapists by this number)`),
      h("dt", {}, "Therapists"), h("dd", {}, others > 0 ? `You and ${others} other therapist${others > 1 ? "s" : ""}` : "Only you"),
    ),
    h("h2", {}, "Motions and trajectories"),
    motions.length
      ? h("table", { id: "motions" }, h("thead", {}, h("tr", {}, ...["Requested", "Motion", "Solver", "State", "Job", "Trajectory"].map((t) => h("th", {}, t)))), h("tbody", {}, motionRows))
      : message("No motion planned yet for this patient.", "info"),
    h("h2", {}, "Sessions"),
    sessions.length
      ? h("table", { id: "sessions" }, h("thead", {}, h("tr", {}, ...["Session", "State", "Scheduled for", "Trajectory", "Notes"].map((t) => h("th", {}, t)))), h("tbody", {}, sessionRows))
      : message("No session scheduled yet. Approve a trajectory, then schedule it.", "info"),
    h("h2", {}, "Reports"),
    h("p", { class: "muted" }, "Session reports will appear here once sessions have run on the robot."),
  );
}
