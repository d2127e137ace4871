// Therapy sessions: the list and one session's page: the stop bar, the robot's controls
// (session_controls.js), the session's facts, events, record and report.

import { get } from "../api.js";
import { h, humanize, mount, message, number, stateBadge, when } from "../dom.js";
import { recordedPlots } from "../actuator_groups.js";
import { parameterTable } from "../params_table.js";
import { stopBar } from "../stop_bar.js";
import { sessionControls } from "./session_controls.js";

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

const RECORD_RETRY_S = 2;
const RECORD_TIMEOUT_S = 5;  // a read that hangs counts as one that failed
const REPORT_NOT_YET = "The report of this session is not available: the service has none for it yet.";

// The report link, checked first: GET answers 404 while there is no report (or no reports
// route yet); only the headers are awaited, the PDF itself is not downloaded here.
async function reportBox(therapy) {
  const href = `/api/v1/sessions/${therapy.id}/report.pdf`;
  const box = h("div", { id: "report" });
  if (therapy.state === "scheduled" || therapy.state === "running") {
    box.append(h("p", { class: "muted" }, "The report is made once the session has run."));
    return box;
  }
  const controller = new AbortController();
  try {
    const response = await fetch(href, { credentials: "same-origin", signal: controller.signal });
    controller.abort();
    if (response.ok) box.append(h("a", { class: "button", href, target: "_blank", id: "report-link" }, "Open the session report (PDF)"));
    else box.append(message(response.status === 404 ? REPORT_NOT_YET : "The report could not be fetched right now. Reload the page to try again.", "info"));
  } catch {
    box.append(message("The report could not be fetched right now. Reload the page to try again.", "info"));
  }
  return box;
}

function eventsList(therapy) {
  const events = [[therapy.created_at, "Scheduled"]];
  if (therapy.started_at) events.push([therapy.started_at, "Started on the robot"]);
  if (therapy.ended_at) events.push([therapy.ended_at, therapy.state === "completed" ? "Completed" : `Stopped: ${therapy.end_reason || "no reason recorded"}`]);
  return h("ol", { class: "events", id: "session-events" },
    ...events.map(([at, what]) => h("li", {}, h("span", { class: "muted" }, when(at)), " ", what)));
}

async function recordBox(id) {
  const logs = await get(`/sessions/${id}/logs?limit=500`);
  const samples = logs.batches.reduce((n, b) => n + b.reference.length, 0);
  if (!samples) return h("div", { id: "session-record" }, message("No samples recorded: the session has not run yet.", "info"));
  const period = logs.batches[0].period_s;
  return h("div", { id: "session-record" },
    h("p", { id: "session-log" }, `${samples} samples (${number(samples * period, 2)} s at ${number(1 / period, 0)} Hz) in ${logs.batches.length} batches${logs.next_after_seq !== null ? " (the first 500 batches shown)" : ""}. Raw CAN traffic: `,
      h("a", { href: `/api/v1/sessions/${id}/can-log`, id: "can-log" }, "download the BLF file"), "."),
    h("div", { class: "plots", id: "recorded-plots" }, ...recordedPlots(logs.batches)));
}

export async function sessionPage(id, ctx) {
  // The stop bar first, before anything is fetched: it works whatever the rest does.
  let controls = null;
  const bar = stopBar(id, () => controls?.refresh?.());
  ctx.onLeave(() => bar.remove());
  mount(bar.element, h("p", { class: "muted" }, "Loading the session…"));
  const therapy = await get(`/sessions/${id}`);
  let lastRead = new Date();
  const [patient, trajectory, types] = await Promise.all([get(`/patients/${therapy.patient_id}`), get(`/trajectories/${therapy.trajectory_id}`), get("/motion-types")]);
  const job = await get(`/jobs/${trajectory.job_id}`);
  const motion = await get(`/motions/${job.motion_request_id}`);
  if (!ctx.ticket()) return;
  const state = h("dd", { id: "session-state" }, therapy.state);
  const badge = h("span", { id: "session-badge" }, stateBadge(therapy.state));
  const events = h("div", {}, eventsList(therapy));
  const record = h("div", {}, message("Loading the session's record…", "info"));
  const report = h("div", {});
  const endReason = h("dd", { id: "end-reason" }, therapy.end_reason || "—");
  // Said while the session's record cannot be read (the service's database away): what is
  // shown of it is the last read, and may be out of date; the robot's own state is not.
  const stale = message("", "bad");
  stale.id = "session-stale";
  stale.hidden = true;
  // While the session runs (or the robot is this session's: armed, moving or holding), its
  // record is polled every second until the supervisor's recorder has written how it ended
  // (it lags the robot's state by a moment). A read that fails is tried again every
  // RECORD_RETRY_S, whatever the session's state was.
  let again = null;
  async function refresh() {
    clearTimeout(again);
    let fresh;
    try {
      fresh = await get(`/sessions/${id}`, { timeoutS: RECORD_TIMEOUT_S });
    } catch (failure) {
      if (!ctx.ticket() || failure.status === 401 || failure.status === 404) throw failure;
      if (!failure.aborted) {  // a stop's abort of the read says nothing about the record
        const why = failure.sentence.charAt(0).toLowerCase() + failure.sentence.slice(1);
        const text = `The session's record cannot be read right now, so its state and events here are as they were at ${lastRead.toLocaleTimeString()} and may be out of date: ${why} The robot's own state, under Robot, comes from the robot. The page tries again every ${RECORD_RETRY_S} s.`;
        if (stale.textContent !== text) stale.textContent = text;  // an alert: said once
        stale.hidden = false;
        badge.dataset.stale = "true";
      }
      again = setTimeout(() => refresh().catch(() => {}), RECORD_RETRY_S * 1000);
      throw failure;
    }
    lastRead = new Date();
    if (!ctx.ticket()) return;
    stale.hidden = true;
    delete badge.dataset.stale;
    Object.assign(therapy, fresh);
    state.textContent = fresh.state;
    badge.replaceChildren(stateBadge(fresh.state));
    endReason.textContent = fresh.end_reason || "—";
    events.replaceChildren(eventsList(fresh));
    // the record also lags the robot's start: polled while the robot is this session's
    if (fresh.state === "running" || (fresh.state === "scheduled" && controls?.mine())) {
      clearTimeout(again);
      again = setTimeout(() => refresh().catch(() => {}), 1000);
      return;
    }
    record.replaceChildren(await recordBox(id));
    report.replaceChildren(await reportBox(fresh));
  }
  ctx.onLeave(() => clearTimeout(again));
  controls = sessionControls(therapy, { ticket: ctx.ticket, onChange: () => refresh().catch(() => {}) });
  controls.refresh = () => refresh().catch(() => {});
  ctx.onLeave(() => controls.leave());
  mount(
    bar.element,
    h("p", {}, h("a", { href: `#/patients/${patient.id}` }, `← Patient ${patient.code}`)),
    h("div", { class: "spread" }, h("h1", {}, `Session #${therapy.id} for ${patient.code}: ${humanize(motion.type)}`), badge),
    stale,
    h("p", { class: "muted keys-help" }, "Stop the robot at any time with the red STOP button at the bottom of the window, or with Space or Esc anywhere on this page. Leaving this page while the robot moves stops it, too: the robot stops by itself when the console's heartbeat ends."),
    controls.element,
    h("div", { class: "session-facts" },
      h("section", {},
        h("h2", {}, "Session"),
        h("dl", { class: "kv card", id: "session-details" },
          h("dt", {}, "State"), state,
          h("dt", {}, "Trajectory"), h("dd", {}, h("a", { href: `#/trajectories/${therapy.trajectory_id}` }, `Trajectory #${therapy.trajectory_id}`), ` (approval #${therapy.approval_id})`),
          h("dt", {}, "Scheduled for"), h("dd", {}, when(therapy.scheduled_for)),
          h("dt", {}, "Notes"), h("dd", {}, therapy.notes || "—"),
          h("dt", {}, "End reason"), endReason,
        ),
        h("h2", {}, "Events"),
        events,
        h("h2", {}, "Report"),
        report),
      h("section", {},
        h("h2", {}, "Motion parameters"),
        parameterTable(motion, types))),
    h("h2", {}, "Recorded: reference and measured positions"),
    record,
  );
  // a failure the stale message does not already say (a 401 or a 404) goes in the record box
  refresh().catch((failure) => { if (stale.hidden) record.replaceChildren(message(failure.sentence, "bad")); });
}
