// The stop bar of every session page: a large STOP and an emergency stop, fixed at the
// bottom of the window whatever is scrolled or loading, reachable by keyboard (Space or
// Escape anywhere on the page; Escape even while typing). A stop is sent at once and never
// waits behind another request (api.sendStop); the supervisor's answer is shown beside it.

import { sendStop } from "./api.js";
import { h } from "./dom.js";

const REQUESTED = {
  operator_stop: "a controlled stop into a held posture",
  emergency_stop: "an emergency stop (the fastest controlled stop, then holding)",
};

function typing(target) {
  return target instanceof HTMLElement && (target.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(target.tagName));
}

// Mounts the bar for session ``sessionId``; ``onAnswer(answer)`` after each stop's answer.
// Returns {element, remove()}: the page puts ``element`` in and calls ``remove`` on leaving.
export function stopBar(sessionId, onAnswer = () => {}) {
  const answer = h("div", { class: "stop-answer", id: "stop-answer", role: "status", "aria-live": "assertive" },
    "Space or Esc stops the robot from anywhere on this page.");
  async function press(kind) {
    const at = new Date().toLocaleTimeString();
    answer.className = "stop-answer sending";
    answer.textContent = kind === "estop" ? "Emergency stop sent…" : "Stop sent…";
    try {
      const reply = await sendStop(sessionId, kind);
      answer.className = "stop-answer ok";
      answer.dataset.state = reply.state;
      answer.textContent = `${at}: the supervisor took ${REQUESTED[reply.requested] ?? reply.requested} (it arrived while the robot was ${reply.state.replaceAll("_", " ")}).`;
      onAnswer(reply);
    } catch (failure) {
      answer.className = "stop-answer bad";
      answer.textContent = `${at}: ${failure.sentence}`;
    }
  }
  const stop = h("button", { type: "button", class: "stop", id: "stop", "aria-keyshortcuts": "Space Escape", title: "Stop the robot (Space or Esc)", onclick: () => press("stop") },
    h("span", { class: "stop-word" }, "STOP"), h("span", { class: "stop-keys" }, "Space / Esc"));
  const estop = h("button", { type: "button", class: "estop", id: "estop", title: "Emergency stop: the fastest controlled stop", onclick: () => press("estop") },
    "Emergency stop");
  const element = h("aside", { class: "stop-bar", id: "stop-bar", "aria-label": "Stop the robot" }, stop, estop, answer);

  function onKey(event) {
    const key = event.key;
    if (key !== "Escape" && key !== " ") return;
    if (key === " " && typing(event.target)) return;
    if (event.repeat) {
      event.preventDefault();
      return;
    }
    event.preventDefault();  // Space would also press the focused button or scroll
    press("stop");
  }
  // Capture phase: no handler of the page can swallow the key first. The keyup of Space is
  // swallowed too, or it would click whatever button has the focus.
  const swallowSpace = (event) => {
    if (event.key === " " && !typing(event.target)) event.preventDefault();
  };
  document.addEventListener("keydown", onKey, true);
  document.addEventListener("keyup", swallowSpace, true);
  document.body.classList.add("has-stop-bar");
  return {
    element,
    remove() {
      document.removeEventListener("keydown", onKey, true);
      document.removeEventListener("keyup", swallowSpace, true);
      document.body.classList.remove("has-stop-bar");
    },
  };
}
