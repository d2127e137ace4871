// Review a trajectory: 3D preview, validation table, joint- and actuator-space plots, and
// Approve, which sends the content hash this page displayed (what you saw is what you approve).

import { get, postAgainIfBusy } from "../api.js";
import { h, humanize, mount, message, number, toast, when } from "../dom.js";
import { currentUser } from "../session.js";
import { linePlot } from "../plot.js";
import { checkCell } from "../checks.js";
import { parameterTable } from "../params_table.js";
import { field, formValues, showErrors } from "./forms.js";

const SIDES = ["right", "left"];
const JOINT_GROUPS = [
  ["Knee stroke", ["knee"], "m"],
  ["Hip angles", ["hip_roll", "hip_pitch", "hip_yaw"], "rad"],
  ["Ankle angles", ["ankle_roll", "ankle_pitch", "ankle_yaw"], "rad"],
];

function jointPlots(series) {
  const plots = [];
  for (const [title, joints, unit] of JOINT_GROUPS) {
    for (const side of SIDES) {
      const curves = joints.filter((j) => series[`${side}_${j}`]).map((j) => ({ name: humanize(j), values: series[`${side}_${j}`] }));
      if (curves.length) plots.push(linePlot({ title: `${title}, ${side} leg`, t: series.t, curves, unit: `${unit === "m" ? "stroke [m]" : "angle [rad]"}` }));
    }
  }
  return plots;
}

function actuatorPlots(data) {
  const groups = [
    ["Spine actuators (Stewart legs)", (n) => n.startsWith("spine_actuator")],
    ["Knee actuators", (n) => n.endsWith("knee_actuator")],
    ["Right hip motors", (n) => n.startsWith("right_hip_motor")],
    ["Left hip motors", (n) => n.startsWith("left_hip_motor")],
    ["Right ankle motors", (n) => n.startsWith("right_ankle_motor")],
    ["Left ankle motors", (n) => n.startsWith("left_ankle_motor")],
  ];
  const names = Object.keys(data.series).filter((n) => n !== "t");
  return groups.map(([title, test]) => {
    const members = names.filter(test);
    const unit = data.units[members[0]] === "m" ? "position [m]" : "angle [rad]";
    return linePlot({
      title,
      t: data.series.t,
      curves: members.map((n) => ({ name: humanize(n.replace(/^(right|left)_/, members.length > 2 ? "" : "$1_")), values: data.series[n] })),
      unit,
      limits: data.limits[members[0]],
    });
  });
}

function validationTable(validation) {
  const checks = Object.entries(validation.checks || {});
  const unavailable = Object.entries(validation.unavailable || {});
  return h("div", {},
    h("table", { id: "validation" },
      h("thead", {}, h("tr", {}, h("th", {}, "Check"), h("th", {}, "Value"), h("th", {}, "Limit"), h("th", {}, "Result"))),
      h("tbody", {}, ...checks.map(([name, c]) => h("tr", { dataset: { check: name } },
        checkCell(name),
        h("td", { class: "num" }, number(c.value, 4)),
        h("td", { class: "num" }, number(c.limit, 4)),
        h("td", { class: c.passed ? "pass" : "fail" }, c.passed ? "✓ passed" : "✗ failed"),
      ))),
    ),
    unavailable.length ? h("p", { class: "muted" }, "Not checked: ", unavailable.map(([n, why]) => `${humanize(n)} (${why})`).join("; ")) : null,
  );
}

function scheduleForm(trajectory) {
  const error = h("div", { class: "form-error", role: "alert" });
  const form = h("form", { class: "card panel", novalidate: true, id: "schedule" },
    h("h2", {}, "Schedule a session"),
    field({ name: "scheduled_for", label: "When (optional)", type: "datetime-local" }),
    field({ name: "notes", label: "Notes (optional)", type: "textarea", maxlength: "500" }),
    error,
    h("button", { type: "submit", class: "primary" }, "Schedule session"),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const v = formValues(form);
    showErrors(form, {});
    const body = { trajectory_id: trajectory.id, notes: v.notes };
    if (v.scheduled_for) body.scheduled_for = new Date(v.scheduled_for).toISOString();
    try {
      const created = await postAgainIfBusy("/sessions", body);
      toast(`Session #${created.id} scheduled.`);
      location.hash = `#/sessions/${created.id}`;
    } catch (failure) {
      const left = showErrors(form, failure.fields);
      error.textContent = Object.keys(failure.fields).length && !Object.keys(left).length ? "" : failure.sentence;
    }
  });
  return form;
}

function approvalBox(trajectory, redraw) {
  const user = currentUser();
  if (trajectory.approved) {
    return h("div", { id: "approval" },
      message(`Approved ${when(trajectory.approval.approved_at)} (approval #${trajectory.approval.id}).`, "ok"),
      user.role === "therapist" ? scheduleForm(trajectory) : null);
  }
  if (user.role !== "therapist") {
    return h("div", { id: "approval" }, message("Only a therapist of this patient can approve a trajectory; engineers review it here.", "info"));
  }
  if (!trajectory.validation_passed) {
    return h("div", { id: "approval" },
      message("This trajectory failed the solver's validation (see the failed checks), so it cannot be approved. Plan the motion again with other parameters.", "bad"),
      h("button", { type: "button", class: "primary", disabled: true, id: "approve" }, "Approve"));
  }
  const shown = trajectory.content_hash;
  const button = h("button", { type: "button", class: "primary", id: "approve" }, "Approve this trajectory");
  const error = h("div", { class: "form-error", role: "alert" });
  button.addEventListener("click", async () => {
    button.disabled = true;
    error.textContent = "";
    try {
      await postAgainIfBusy(`/trajectories/${trajectory.id}/approval`, { content_hash: shown });
      toast("Trajectory approved.");
      redraw();
    } catch (failure) {
      error.textContent = failure.status === 409
        ? `${failure.sentence} The trajectory may have changed since this page was loaded; reload the page and review it again.`
        : failure.sentence;
      button.disabled = false;
    }
  });
  return h("div", { id: "approval" },
    h("p", {}, "By approving you confirm you reviewed the motion above for this patient. You approve exactly the file with this content hash:"),
    h("p", { class: "mono", id: "shown-hash" }, shown),
    button, error);
}

export async function reviewPage(id, ctx) {
  const trajectory = await get(`/trajectories/${id}`);
  const user = currentUser();
  const [series, job] = await Promise.all([get(`/trajectories/${id}/series`), get(`/jobs/${trajectory.job_id}`)]);
  let patient = null;
  let motion = null;
  let types = [];
  if (user.role === "therapist") {
    [patient, motion, types] = await Promise.all([get(`/patients/${trajectory.patient_id}`), get(`/motions/${job.motion_request_id}`), get("/motion-types")]);
  }
  if (!ctx.ticket()) return;
  const s = trajectory.summary;
  async function refreshApproval() {
    const fresh = await get(`/trajectories/${id}`);
    document.getElementById("approval").replaceWith(approvalBox(fresh, refreshApproval));
  }
  const actuators = h("div", { class: "plots", id: "actuator-plots" }, h("p", { class: "muted" }, "Computing the actuator positions through the full model…"));
  mount(
    patient ? h("p", {}, h("a", { href: `#/patients/${patient.id}` }, `← Patient ${patient.code}`)) : null,
    h("div", { class: "spread" },
      h("h1", {}, `Review: ${motion ? humanize(motion.type) : "trajectory"} #${trajectory.id}${patient ? ` for ${patient.code}` : ""}`),
      trajectory.validation_passed ? h("span", { class: "badge ok" }, "validation passed") : h("span", { class: "badge bad" }, "validation failed"),
    ),
    h("div", { class: "review" },
      h("section", {},
        h("h2", {}, "3D preview"),
        h("iframe", { class: "preview-frame", id: "preview", title: "3D preview of the exoskeleton along this trajectory", src: `/console/preview/${trajectory.id}` }),
        h("p", { class: "muted" }, "The full mechanism (Stewart spine, hip and ankle levers and rods, knee linkage) with its loops closed at every instant. Use the panel in the preview to play, pause, scrub and change speed."),
      ),
      h("section", {},
        h("h2", {}, "Solution"),
        h("dl", { class: "kv card" },
          h("dt", {}, "Solver"), h("dd", {}, s.backend ?? "—"),
          h("dt", {}, "Converged"), h("dd", {}, s.converged ? "yes" : "no"),
          h("dt", {}, "Iterations"), h("dd", {}, s.iterations ?? "—"),
          h("dt", {}, "Solve time"), h("dd", {}, `${number(s.solve_time_s, 2)} s`),
          h("dt", {}, "Cost"), h("dd", {}, number(s.cost)),
          h("dt", {}, "Created"), h("dd", {}, when(trajectory.created_at)),
        ),
        motion ? [h("h2", {}, "Motion parameters"), parameterTable(motion, types)] : null,
        h("h2", {}, "Validation"),
        validationTable(trajectory.validation),
        h("h2", {}, "Approval"),
        approvalBox(trajectory, refreshApproval),
      ),
    ),
    h("h2", {}, "Joint space"),
    h("div", { class: "plots", id: "joint-plots" }, ...jointPlots(series.series)),
    h("h2", {}, "Actuator space"),
    actuators,
  );
  try {
    const data = await get(`/trajectories/${id}/actuator-series`);
    if (ctx.ticket()) actuators.replaceChildren(...actuatorPlots(data));
  } catch (failure) {
    actuators.replaceChildren(message(failure.sentence, "bad"));
  }
}
