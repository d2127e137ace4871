// A job's live progress (server-sent events), cancel, and how it ended; the jobs list.

import { get, jobEvents, post } from "../api.js";
import { h, mount, message, number, stateBadge, toast, when } from "../dom.js";

const TERMINAL = ["succeeded", "failed", "cancelled"];
const FOLLOW_RETRY_S = 5;

export function failureSentence(error) {
  if (!error) return "The solver stopped without saying why.";
  const reason = error.reason || error.message || "";
  switch (error.type) {
    case "Infeasible":
    case "infeasible":
      return `This motion cannot be reached by the robot: ${error.limit ? `the limit "${error.limit}" is in the way` : "a limit is in the way"}${error.detail ? ` (${error.detail})` : ""}. Change the parameters and plan again.`;
    case "InvalidParameters":
    case "invalid_parameters":
      return `The parameter "${error.field}" is not valid: ${reason}.`;
    case "SolverFailed":
    case "solver_failed":
      return `The solver did not converge${error.detail ? `: ${error.detail}` : ""}. Try the other solver or gentler parameters.`;
    case "lease_expired":
      return `The worker solving this motion stopped several times (${reason}). Tell the engineer on duty.`;
    default:
      return `The solve failed: ${error.message || error.type}.`;
  }
}

export async function jobPage(jobId, { ticket }) {
  let job = await get(`/jobs/${jobId}`);
  const state = h("span");
  const bar = h("div");
  const figures = h("dl", { class: "kv" });
  const outcome = h("div", { id: "outcome" });
  const cancel = h("button", { type: "button", class: "danger", id: "cancel-job" }, "Cancel this solve");
  cancel.addEventListener("click", async () => {
    cancel.disabled = true;
    try {
      job = await post(`/jobs/${jobId}/cancel`);
      toast(job.state === "cancelled" ? "The solve was cancelled." : "Cancelling: the solver stops at its next iteration.");
      draw();
    } catch (failure) {
      toast(failure.sentence, "bad");
      cancel.disabled = false;
    }
  });

  function draw() {
    state.replaceChildren(stateBadge(job.state), job.cancel_requested && !TERMINAL.includes(job.state) ? " (cancel requested)" : "");
    const p = job.progress || {};
    const fraction = job.state === "succeeded" ? 1 : p.fraction ?? 0;
    bar.style.width = `${Math.round(100 * fraction)}%`;
    bar.parentElement?.setAttribute("aria-valuenow", String(Math.round(100 * fraction)));
    figures.replaceChildren(
      h("dt", {}, "Iteration"), h("dd", { id: "iteration" }, p.iteration ?? "—"),
      h("dt", {}, "Cost"), h("dd", { id: "cost" }, number(p.cost)),
      h("dt", {}, "Constraint violation"), h("dd", {}, number(p.feasibility)),
      h("dt", {}, "Done"), h("dd", { id: "fraction" }, `${Math.round(100 * fraction)} %`),
      h("dt", {}, "Queued"), h("dd", {}, when(job.created_at)),
      h("dt", {}, "Started"), h("dd", {}, when(job.started_at)),
      h("dt", {}, "Finished"), h("dd", {}, when(job.finished_at)),
    );
    cancel.hidden = TERMINAL.includes(job.state);
    if (job.state === "succeeded") {
      outcome.replaceChildren(
        message("The motion is solved. Review it before approving.", "ok"),
        h("a", { class: "button primary", href: `#/trajectories/${job.trajectory_id}`, id: "review" }, "Review the trajectory"),
      );
    } else if (job.state === "failed") {
      outcome.replaceChildren(message(failureSentence(job.error), "bad"), h("button", { type: "button", onclick: () => history.back() }, "Back to the form"));
    } else if (job.state === "cancelled") {
      outcome.replaceChildren(message("This solve was cancelled; nothing was stored.", "info"));
    } else {
      outcome.replaceChildren(message(job.state === "queued" ? "Waiting for a free worker…" : "Solving…", "info"));
    }
  }

  mount(
    h("h1", {}, `Solving motion (job #${jobId})`),
    h("div", { class: "card" },
      h("p", {}, "State: ", state),
      h("div", { class: "progress", role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100" }, bar),
      figures,
      cancel,
    ),
    outcome,
  );
  draw();
  // The stream ends on a terminal state, after sse_max_s, or when the service cannot answer:
  // then the page reads the job once and follows again, saying so while it cannot.
  const lost = h("div", { id: "job-unreachable" });
  outcome.before(lost);
  const follow = () => {
    if (!ticket() || TERMINAL.includes(job.state)) return;
    jobEvents(jobId, (next) => {
      job = next;
      lost.replaceChildren();
      if (ticket()) draw();
    }, async () => {
      if (!ticket()) return;
      try {
        job = await get(`/jobs/${jobId}`);
        lost.replaceChildren();
        draw();
      } catch (failure) {
        if (failure.aborted || failure.status === 401 || failure.status === 404) return;
        const why = failure.sentence.charAt(0).toLowerCase() + failure.sentence.slice(1);
        const text = `The progress cannot be read right now: ${why} The page tries again every ${FOLLOW_RETRY_S} s.`;
        if (lost.textContent !== text) lost.replaceChildren(message(text, "bad"));  // an alert: said once
        setTimeout(follow, FOLLOW_RETRY_S * 1000);
        return;
      }
      if (!TERMINAL.includes(job.state)) setTimeout(follow, 1000);
    });
  };
  follow();
}

export async function jobsPage() {
  const jobs = await get("/jobs");
  mount(
    h("h1", {}, "Motions being solved and solved"),
    jobs.length
      ? h("table", { id: "jobs" },
          h("thead", {}, h("tr", {}, ...["Job", "State", "Queued", "Finished", "Trajectory"].map((t) => h("th", {}, t)))),
          h("tbody", {}, ...jobs.map((j) => h("tr", {},
            h("td", {}, h("a", { href: `#/jobs/${j.id}` }, `Job #${j.id}`)),
            h("td", {}, stateBadge(j.state)),
            h("td", {}, when(j.created_at)),
            h("td", {}, when(j.finished_at)),
            h("td", {}, j.trajectory_id ? h("a", { href: `#/trajectories/${j.trajectory_id}` }, `Review #${j.trajectory_id}`) : "—"),
          ))))
      : message("No jobs yet.", "info"),
  );
}
