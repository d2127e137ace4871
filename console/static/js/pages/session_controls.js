// The hardware supervisor's controls of one session: its state, the pre-flight checklist,
// arm, start, the console heartbeat, the live view, and after a stop or a fault:
// acknowledge, release and the return to standing. The stop itself is the stop bar's
// (stop_bar.js), which works whatever happens here.

import { get, post, telemetryEvents } from "../api.js";
import { busy, h, message, number, toast } from "../dom.js";
import { checkCell } from "../checks.js";
import { liveView } from "../actuator_groups.js";

const STATE_WORDS = {
  unconfigured: ["The robot is starting up.", ""],
  inactive: ["The robot is not powered: its drives are off.", ""],
  armed: ["Armed: the drives hold the wearer in the start pose. Press Start to begin the motion.", "warn"],
  active: ["Moving: the motion is running. Press STOP (or Space / Esc) to stop it at once.", "warn"],
  stopping: ["Stopping: the robot slows down along its planned path.", "warn"],
  holding: ["Holding: the drives hold the wearer still in the current pose.", "ok"],
  fault: ["Fault: the robot stopped because of a problem (below) and holds the wearer.", "bad"],
};
const HEARTBEAT_STATES = new Set(["armed", "active", "stopping"]);
const STOPS = new Set(["operator_stop", "emergency_stop"]);  // a person's, recorded like faults
const STATUS_POLL_S = 2;

function unavailable(failure) {
  return failure.code === "supervisor_unavailable"
    ? "The robot's supervisor does not answer. Check that the robot is on; the engineer on duty can see it in the service's health page."
    : failure.sentence;
}

function checklist(report) {
  const names = Object.keys(report.checks);
  return h("div", { id: "preflight" },
    report.passed
      ? message("Pre-flight passed: every check is within its limit.", "ok")
      : message(`Pre-flight failed: ${names.filter((n) => !report.checks[n].passed).length} check(s) are outside their limits. The session cannot be armed.`, "bad"),
    h("table", { id: "preflight-checks" },
      h("thead", {}, h("tr", {}, ...["Check", "Value", "Limit", "Result", "Where"].map((t) => h("th", {}, t)))),
      h("tbody", {}, ...names.map((name) => {
        const c = report.checks[name];
        return h("tr", { dataset: { check: name, passed: String(c.passed) } },
          checkCell(name),
          h("td", { class: "num" }, number(c.value, 4)),
          h("td", { class: "num" }, number(c.limit, 4)),
          h("td", { class: c.passed ? "pass" : "fail" }, c.passed ? "✓ passed" : "✗ failed"),
          h("td", { class: "muted" }, report.detail[name] ?? ""));
      }))));
}

// ``therapy``: the session record; ``onChange()``: redraw what depends on the session record
// (its state, events and logs) after the robot changed state. Returns {element, status(s), leave()}.
export function sessionControls(therapy, { ticket, onChange }) {
  const id = therapy.id;
  let status = null;
  let heartbeatTimer = null;
  let heartbeatPending = false;
  let heartbeatPeriodS = 0.25;
  let stream = null;
  let lastSampleAt = 0;
  let left = false;
  const live = liveView();

  const stateBadge = h("span", { class: "badge robot-state", id: "robot-state" }, "…");
  const stateText = h("p", { id: "robot-state-text", class: "state-text" }, "Asking the robot's supervisor…");
  const faults = h("div", { id: "faults" });
  const feedback = h("div", { id: "controls-message", role: "status" });
  const checks = h("div", { id: "preflight-box" });
  const after = h("div", { id: "after-stop" });

  const say = (text, kind = "info") => feedback.replaceChildren(text ? message(text, kind) : "");
  // busy() enables its button again when the action ends: redraw after it, the state decides
  const act = (button, action) => busy(button, action).finally(draw);
  const preflightButton = h("button", { type: "button", id: "preflight-run" }, "Run the pre-flight check");
  const armButton = h("button", { type: "button", class: "primary", id: "arm" }, "Arm");
  const startButton = h("button", { type: "button", class: "primary", id: "start" }, "Start the motion");

  preflightButton.addEventListener("click", () => act(preflightButton, async () => {
    say("Checking the motion against every limit and the robot's measured pose…");
    try {
      const report = await post(`/sessions/${id}/preflight`, {}, { timeoutS: 150 });
      checks.replaceChildren(checklist(report));
      say("");
    } catch (failure) {
      say(unavailable(failure), "bad");
    }
  }));
  armButton.addEventListener("click", () => act(armButton, async () => {
    say("Arming: building the set-points, the pre-flight check again, then the drives are switched on…");
    try {
      const armed = await post(`/sessions/${id}/arm`, {}, { timeoutS: 150 });
      checks.replaceChildren(checklist(armed.preflight));
      say("Armed: the drives hold the start pose.", "ok");
      status = { ...(status || {}), state: armed.state, session_id: id };
      startHeartbeat();
    } catch (failure) {
      say(unavailable(failure), "bad");
      if (failure.code === "preflight_failed") preflightButton.click();
    }
  }));
  startButton.addEventListener("click", () => act(startButton, async () => {
    try {
      await heartbeat();  // the supervisor starts only with a fresh console heartbeat
      status = await post(`/sessions/${id}/start`);
      say("The motion started. Keep this page open: the robot stops by itself if the console stops answering.", "ok");
    } catch (failure) {
      say(unavailable(failure), "bad");
    }
  }));

  // -- the console heartbeat: renewed while this session is armed or moving ----------------
  async function heartbeat() {
    const answer = await post(`/sessions/${id}/heartbeat`, {}, { timeoutS: heartbeatPeriodS * 4 });
    heartbeatPeriodS = Math.min(0.5, Math.max(0.1, answer.expires_in_s / 4));
  }
  function startHeartbeat() {
    if (heartbeatTimer || left) return;
    const beat = async () => {
      heartbeatTimer = setTimeout(beat, heartbeatPeriodS * 1000);
      if (heartbeatPending) return;  // one at a time; a hung one times out
      heartbeatPending = true;
      try {
        await heartbeat();
      } catch (failure) {
        if (!failure.aborted) say(`The console heartbeat did not reach the robot: ${failure.sentence}`, "bad");
      } finally {
        heartbeatPending = false;
      }
    };
    beat();
  }
  function stopHeartbeat() {
    clearTimeout(heartbeatTimer);
    heartbeatTimer = null;
  }

  // -- the robot's state: the telemetry stream, and polling when it is not flowing --------
  function follow() {
    if (left || stream) return;
    stream = telemetryEvents(id, (sample) => {
      lastSampleAt = performance.now();
      live.add(sample);
      update(sample);
    }, () => {
      stream = null;
      if (!left) setTimeout(follow, 500);  // the stream ends every sse_max_s, or on a stop
    });
  }
  async function poll() {
    if (left) return;
    if (performance.now() - lastSampleAt > STATUS_POLL_S * 1000) {
      try {
        update(await get("/supervisor", { timeoutS: 5 }));
      } catch (failure) {
        if (!failure.aborted) {
          stateBadge.textContent = "no answer";
          stateText.textContent = unavailable(failure);
        }
      }
    }
    setTimeout(poll, STATUS_POLL_S * 1000);
  }

  function update(next) {
    const before = status ? `${status.state}/${status.session_id}` : null;
    status = next;
    if (before !== `${next.state}/${next.session_id}`) {
      if (before !== null && feedback.querySelector(".message:not(.bad)")) say("");  // it said what was going on before
      draw();
      if (before !== null) onChange();
    } else if (next.faults.length !== faults.childElementCount) {
      draw();
    }
  }

  function draw() {
    if (!ticket() || !status) return;
    const { state } = status;
    const mine = status.session_id === id;
    const busyElsewhere = status.session_id !== null && !mine && state !== "inactive";
    const [words, kind] = STATE_WORDS[state] ?? [`The robot is ${state}.`, ""];
    stateBadge.textContent = state;
    stateBadge.className = `badge robot-state ${kind}`;
    stateBadge.dataset.state = state;
    stateText.textContent = busyElsewhere ? `${words} The robot is busy with session #${status.session_id}.` : words;
    faults.replaceChildren(...status.faults.map((f) =>
      h("div", { class: `message ${STOPS.has(f.code) ? "info" : "bad"}`, dataset: { fault: f.code } }, `${f.code.replaceAll("_", " ")}${f.actuator ? ` (${f.actuator.replaceAll("_", " ")})` : ""}: ${f.message}`)));
    const runnable = therapy.state === "scheduled" && (state === "inactive" || state === "holding") && !busyElsewhere;
    preflightButton.disabled = !runnable;
    armButton.disabled = !runnable;
    startButton.disabled = !(state === "armed" && mine && !status.faults.length);
    if (mine && HEARTBEAT_STATES.has(state)) startHeartbeat();
    else stopHeartbeat();
    after.replaceChildren(...afterStop(state, status.faults.length > 0));
  }

  // -- after a stop, a fault or the motion's end -----------------------------------------
  function afterStop(state, faulted) {
    const parts = [];
    if (faulted) {
      const onlyStops = status.faults.every((f) => STOPS.has(f.code));
      const ack = h("button", { type: "button", class: "primary", id: "acknowledge" }, onlyStops ? "Acknowledge the stop" : "Acknowledge the faults");
      ack.addEventListener("click", () => busy(ack, async () => {
        try {
          update(await post("/supervisor/acknowledge"));
          toast(state === "fault" ? "Faults acknowledged: the drives are reset and off." : "Acknowledged.");
        } catch (failure) {
          say(unavailable(failure), "bad");
        }
      }));
      parts.push(h("div", { class: "card" },
        h("h3", {}, onlyStops ? "Acknowledge the stop" : "Acknowledge the faults"),
        h("p", {}, state === "fault"
          ? "Read the faults above and make sure the wearer is safe. Acknowledging resets the drives; they are then off."
          : `Nothing starts until ${onlyStops ? "the stop is" : "they are"} acknowledged; acknowledging clears the record above and leaves the robot as it is.`),
        ack));
    }
    if (state === "holding") {
      const secured = h("input", { type: "checkbox", id: "secured", style: "width:auto; min-height:auto" });
      const release = h("button", { type: "button", class: "danger", id: "release", disabled: true }, "Release: switch the drives off");
      secured.addEventListener("change", () => (release.disabled = !secured.checked));
      release.addEventListener("click", () => busy(release, async () => {
        try {
          update(await post("/supervisor/release"));
          toast("Released: the drives are off.");
        } catch (failure) {
          say(unavailable(failure), "bad");
        }
      }));
      const stand = h("button", { type: "button", class: "primary", id: "return-to-standing" }, "Plan a return to standing from this pose");
      const standError = h("div", { id: "return-to-standing-message" });
      stand.addEventListener("click", () => busy(stand, () => planStand(standError)));
      parts.push(
        h("div", { class: "card", id: "return-box" },
          h("h3", {}, "Return to standing"),
          h("p", {}, "The robot holds the wearer where it stopped. Plan a stand-up motion that starts from the robot's measured pose, review and approve it, then schedule and arm it: it is armed from this held pose."),
          stand, standError),
        h("div", { class: "card warning", id: "release-box" },
          h("h3", {}, "Release the robot"),
          h("p", { class: "warning-text" }, "Releasing switches every drive off: the exoskeleton no longer holds the wearer. Secure the wearer first (seated, or held by a second person and the body-weight support)."),
          h("label", { style: "font-weight:400; display:flex; gap:.6rem; align-items:center" }, secured, "The wearer is secured."),
          release));
    }
    return parts;
  }

  async function planStand(box) {
    box.replaceChildren(message("Planning a stand-up from the measured pose…", "info"));
    const types = await get("/motion-types");
    const stand = types.find((t) => t.name === "stand");
    const offered = stand && stand.parameters.some((p) => p.name === "start");
    try {
      const motion = await post("/motions", { patient_id: therapy.patient_id, type: "stand", params: { backend: "fddp", start: "measured" } });
      location.hash = `#/jobs/${motion.job_id}`;
    } catch (failure) {
      // the API's sentence, without the list of every known parameter it may append
      const why = (failure.fields?.start || failure.sentence).replace(/;\s*known:.*$/s, ".").replace(/\.\.$/, ".");
      box.replaceChildren(message(offered
        ? `The stand-up could not be planned: ${why}`
        : `The planner cannot start a motion from the robot's measured pose yet (it answered: ${why}). Until it can, keep holding the wearer and ask the engineer on duty.`, "bad"));
    }
  }

  const element = h("section", { class: "supervisor", id: "supervisor-controls", "aria-label": "Robot controls" },
    h("div", { class: "controls-grid" },
      h("div", { class: "controls-main" },
        h("div", { class: "spread" }, h("h2", { style: "margin:0" }, "Robot"), stateBadge),
        stateText,
        faults,
        h("div", { class: "row controls-buttons" }, preflightButton, armButton, startButton),
        feedback,
        after),
      h("div", { class: "controls-live" },
        h("h2", { style: "margin-top:0" }, "Live: reference and measured positions"),
        live.element)),
    checks);

  follow();
  poll();
  return {
    element,
    // the robot is this session's (armed, moving, stopping, holding or faulted after it):
    // the session's record may lag it
    mine: () => Boolean(status && status.session_id === id && status.state !== "inactive"),
    leave() {
      left = true;
      stopHeartbeat();
      stream?.abort();
    },
  };
}
