// Who is logged in, and the inactivity clock the API applies to the cookie session.

import { get, post, setHandlers } from "./api.js";

const WARN_BEFORE_S = 60;
const state = { user: null, timeoutS: 900, lastActivity: Date.now(), ended: null, mustChange: false };
const listeners = new Set();

export const currentUser = () => state.user;
export const mustChangePassword = () => state.mustChange;
export function setMustChangePassword(value) {
  state.mustChange = value;
  changed();
}
export const endedReason = () => state.ended;
export function onChange(listener) {
  listeners.add(listener);
}
function changed() {
  for (const listener of listeners) listener(state.user);
}

export function setUser(user, timeoutS) {
  state.user = user;
  if (timeoutS) {
    state.timeoutS = timeoutS;
    sessionStorage.setItem("exo.timeout_s", String(timeoutS));
  }
  state.lastActivity = Date.now();
  state.ended = null;
  state.mustChange = false;
  if (user) sessionStorage.setItem("exo.logged_in", "1");
  changed();
}

export function endSession(reason) {
  // reason: a sentence shown on the login page ("Your login expired after inactivity.")
  if (!state.user && !sessionStorage.getItem("exo.logged_in")) return;
  state.user = null;
  state.ended = reason;
  sessionStorage.removeItem("exo.logged_in");
  changed();
}

export async function restore() {
  state.timeoutS = Number(sessionStorage.getItem("exo.timeout_s")) || state.timeoutS;
  try {
    state.user = await get("/auth/me", { quiet401: true });
    state.lastActivity = Date.now();
  } catch (error) {
    state.user = null;
    if (error.status === 401 && sessionStorage.getItem("exo.logged_in")) {
      state.ended = `Your login has ended: ${error.sentence.charAt(0).toLowerCase()}${error.sentence.slice(1)} Please log in again.`;
      sessionStorage.removeItem("exo.logged_in");
    }
  }
  changed();
}

export async function logout() {
  try {
    await post("/auth/logout");
  } finally {
    sessionStorage.removeItem("exo.logged_in");
    state.user = null;
    state.ended = "You have logged out.";
    changed();
    sessionStorage.removeItem("exo.after_login");
  }
}

export function secondsLeft() {
  return state.timeoutS - (Date.now() - state.lastActivity) / 1000;
}

export async function stayLoggedIn() {
  await get("/auth/me");
}

setHandlers({
  unauthenticated: (error) => {
    const detail = error.sentence.toLowerCase();
    const reason = detail.includes("inactivity")
      ? "Your login expired after inactivity. Please log in again."
      : `Your login has ended (${detail.replace(/\.$/, "")}). Please log in again.`;
    endSession(reason);
  },
  activity: () => {
    state.lastActivity = Date.now();
  },
});

// The banner: a warning a minute before the inactivity timeout, then the end.
export function watchInactivity(banner, onExpired) {
  setInterval(() => {
    if (!state.user) {
      banner.hidden = true;
      return;
    }
    const left = secondsLeft();
    if (left <= 0) {
      banner.hidden = true;
      endSession("Your login expired after inactivity. Please log in again.");
      onExpired();
    } else if (left <= WARN_BEFORE_S) {
      if (banner.hidden || !banner.querySelector("button")) {
        banner.replaceChildren();
        const text = document.createElement("span");
        const button = document.createElement("button");
        button.textContent = "Stay logged in";
        button.className = "primary";
        button.onclick = () => stayLoggedIn().then(() => (banner.hidden = true));
        banner.append(text, button);
      }
      banner.querySelector("span").textContent = `You will be logged out in ${Math.ceil(left)} s because nothing happened for a while.`;
      banner.hidden = false;
    } else {
      banner.hidden = true;
    }
  }, 1000);
}
