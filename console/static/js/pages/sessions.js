// Therapy sessions: the list and one session's page. The live controls (pre-flight, arm,
// start, live view, stop) belong to the hardware supervisor and go into the marked slot.

import { get } from "../api.js";
import { h, mount, message, stateBadge, when } from "../dom.js";

export async function sessionsPage() {
  const [sessions, patients] = await Promise.all([get("/sessions"), get("/patients")]);
  const code = Object.fromEntries(patients.map((p) => [p.id, p.code]));
  mount(
    h("h1", {}, "Sessions"),
    sessions.length
      ? h("table", { id: "sessions" },
          h("thead", {}, h("tr", {}, ...["Session", "Patient", "State", "Scheduled for", "Notes"].map((t) => h("th", {}, t)))),
          h("tbody", {}, ...sessions.map((s) => h("tr", { class: "clickable", onclick: () => (location.hash = `#/sessions/${s.id}`) },
            h("td", {}, h("a", { href: `#/sessions/${s.id}` }, `Session #${s.id}`)),
            h("td", {}, code[s.patient_id] ?? `#${s.patient_id}`),
            h("td", {}, stateBadge(s.state)),
            h("td", {}, when(s.scheduled_for)),
            h("td", {}, s.notes),
          ))))
      : message("No sessions yet: approve a trajectory on its review page, then schedule it there.", "info"),
  );
}

export async function sessionPage(id) {
  const [therapy, logs] = await Promise.all([get(`/sessions/${id}`), get(`/sessions/${id}/logs?limit=500`)]);
  const patient = await get(`/patients/${therapy.patient_id}`);
  const samples = logs.batches.reduce((n, b) => n + b.reference.length, 0);
  const channels = logs.batches.length ? logs.batches[0].channels : [];
  mount(
    h("p", {}, h("a", { href: `#/patients/${patient.id}` }, `← Patient ${patient.code}`)),
    h("div", { class: "spread" }, h("h1", {}, `Session #${therapy.id} for ${patient.code}`), stateBadge(therapy.state)),
    h("dl", { class: "kv card", id: "session-details" },
      h("dt", {}, "State"), h("dd", { id: "session-state" }, therapy.state),
      h("dt", {}, "Trajectory"), h("dd", {}, h("a", { href: `#/trajectories/${therapy.trajectory_id}` }, `Trajectory #${therapy.trajectory_id}`), ` (approval #${therapy.approval_id})`),
      h("dt", {}, "Scheduled for"), h("dd", {}, when(therapy.scheduled_for)),
      h("dt", {}, "Notes"), h("dd", {}, therapy.notes || "—"),
      h("dt", {}, "Created"), h("dd", {}, when(therapy.created_at)),
      h("dt", {}, "Started"), h("dd", {}, when(therapy.started_at)),
      h("dt", {}, "Ended"), h("dd", {}, when(therapy.ended_at)),
      h("dt", {}, "End reason"), h("dd", {}, therapy.end_reason || "—"),
    ),
    // Filled by the hardware supervisor's console part: pre-flight checklist, arm, start,
    // live view, and a stop button visible and reachable at all times. Nothing fake here.
    h("section", { class: "supervisor-slot", id: "supervisor-controls", "data-pending": "hardware-supervisor", "aria-label": "Robot controls" },
      h("h2", { style: "margin-top:0" }, "Robot controls"),
      h("p", {}, "Not available yet: the pre-flight checklist, arming, start, the live view and the stop button come with the hardware supervisor. Until then this session cannot be run from the console."),
    ),
    h("h2", {}, "Session log"),
    samples
      ? h("p", { id: "session-log" }, `${samples} samples in ${logs.batches.length} batches; channels: ${channels.join(", ")}.`)
      : message("No samples recorded: the session has not run yet.", "info"),
  );
}
