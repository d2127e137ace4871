// The REST API as the console uses it: cookie session, CSRF header, errors as sentences.

const API = "/api/v1";
const SAFE = new Set(["GET", "HEAD", "OPTIONS"]);

export class ApiError extends Error {
  // status: HTTP status; sentence: what to tell the person; fields: {name: reason} of a 422.
  constructor(status, sentence, fields = {}, code = null) {
    super(sentence);
    this.status = status;
    this.sentence = sentence;
    this.fields = fields;
    this.code = code;
  }
}

export function csrfToken() {
  const match = document.cookie.match(/(?:^|;\s*)exo_csrf=([^;]+)/);
  return match ? decodeURIComponent(match[1]) : "";
}

function sentence(text) {
  const s = String(text || "").trim();
  if (!s) return "";
  const first = s.charAt(0).toUpperCase() + s.slice(1);
  return /[.!?]$/.test(first) ? first : `${first}.`;
}

const GENERIC = {
  400: "The request could not be read. Please try again.",
  401: "You are not logged in.",
  403: "Your role does not allow this.",
  404: "This item does not exist, or it belongs to a patient who is not yours.",
  409: "This cannot be done in the item's current state.",
  413: "That is too much data for one request.",
  422: "Some entries are not valid; see the messages next to the fields.",
  429: "Too many attempts. Wait a moment and try again.",
};

function fieldName(loc) {
  // ["body", "params", "duration_s"] -> "duration_s"; ["body", "code"] -> "code"
  const parts = (loc || []).filter((p) => p !== "body" && p !== "query" && p !== "path");
  const params = parts.indexOf("params");
  if (params >= 0 && parts.length > params + 1) return String(parts[params + 1]);
  return parts.length ? String(parts[0]) : "";
}

// method: the request's; a read that fails changed nothing, a write may have to be checked
async function toError(response, method) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  const status = response.status;
  if (status === 422 && body && Array.isArray(body.detail)) {
    const fields = {};
    for (const item of body.detail) {
      const name = fieldName(item.loc) || "_form";
      fields[name] ||= sentence(item.msg.replace(/^Value error, /, ""));
    }
    return new ApiError(status, GENERIC[422], fields, "validation");
  }
  let text = body && typeof body.detail === "string" ? sentence(body.detail) : "";
  if (status === 429 && response.headers.get("Retry-After")) {
    text = `${text || GENERIC[429]} Try again in ${response.headers.get("Retry-After")} s.`.trim();
  }
  if (status === 404 && text) text = `${text} Either it does not exist, or it belongs to a patient who is not yours.`;
  if (status >= 500) text = "The service had a problem answering. Please try again; if it repeats, tell the engineer on duty.";
  const retryAfter = response.headers.get("Retry-After");
  if (status === 503 && body?.code === "database_busy") {
    text = "The database is busy with other work. Please try again in a moment.";
  } else if (status === 503 && body?.code === "database_unavailable") {
    text = SAFE.has(method)
      ? "The service's database cannot be reached, so nothing could be read (and nothing was changed). If it lasts more than a minute, tell the engineer on duty."
      : `The database cannot be reached right now. Try again in ${retryAfter || "a few"} s, and check first whether your last change was saved; if it repeats, tell the engineer on duty.`;
  }
  const fields = body && body.field ? { [body.field]: text } : {};
  return new ApiError(status, text || GENERIC[status] || `The service answered with an error (${status}).`, fields, body?.code ?? null);
}

let onUnauthenticated = () => {};
let onActivity = () => {};
export function setHandlers(handlers) {
  onUnauthenticated = handlers.unauthenticated || onUnauthenticated;
  onActivity = handlers.activity || onActivity;
}

// Every request in flight, so a stop can clear the way: a browser opens at most six
// connections to one host and queues the rest, so a stop must never wait behind a hung one.
const inFlight = new Set();  // {abort()} of requests and event streams

// The six are shared by every tab of the console: a stop asks the others to end what they
// have in flight, their streams included (each follows again on its own afterwards).
const tabs = typeof BroadcastChannel === "function" ? new BroadcastChannel("recupera-console-stop") : null;
function endInFlight({ keepTelemetry }) {
  for (const other of [...inFlight]) if (!(keepTelemetry && other.keptOnStop)) other.abort();
}
if (tabs) tabs.onmessage = (event) => { if (event.data === "stop") endInFlight({ keepTelemetry: false }); };

// A request the database refused as busy changed nothing: a read, or a write whose caller says
// it may be sent again (retryBusy: registering a patient, planning, approving, scheduling),
// is sent again after the answer's Retry-After (at most BUSY_RETRY_MAX_S), BUSY_RETRIES times.
// Never a robot command or a login: a command must not reach the robot seconds after its
// click (each busy answer can take the database's 10 s busy timeout), and a login's failed
// attempt counts against the throttle. A stop cancels the wait, as every request in flight.
const BUSY_RETRIES = 2;
const BUSY_RETRY_MAX_S = 5;

function interrupted() {
  const error = new ApiError(0, "The request was interrupted to send a stop first.", {}, "aborted");
  error.aborted = true;
  return error;
}

function unanswered(controller) {
  if (controller.signal.aborted && controller.signal.reason !== "timeout") return interrupted();
  return new ApiError(0, controller.signal.aborted
    ? "The service did not answer in time. Check the network connection and try again."
    : "The service cannot be reached. Check the network connection and try again.");
}

async function busyAnswer(response) {
  if (response.status !== 503) return false;
  try {
    return (await response.clone().json()).code === "database_busy";
  } catch {
    return false;
  }
}

function pause(seconds, controller) {
  return new Promise((resolve, reject) => {
    if (controller.signal.aborted) return reject(unanswered(controller));
    const timer = setTimeout(resolve, seconds * 1000);
    controller.signal.addEventListener("abort", () => {
      clearTimeout(timer);
      reject(unanswered(controller));
    }, { once: true });
  });
}

function retryAfterS(response) {
  const header = response.headers.get("Retry-After");
  const seconds = header === null ? NaN : Number(header);
  return Number.isFinite(seconds) ? Math.min(Math.max(seconds, 0), BUSY_RETRY_MAX_S) : 1;
}

export async function api(method, path, body = undefined, { quiet401 = false, timeoutS = null, retryBusy = SAFE.has(method) } = {}) {
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (!SAFE.has(method)) headers["X-CSRF-Token"] = csrfToken();
  const controller = new AbortController();
  const timer = timeoutS ? setTimeout(() => controller.abort("timeout"), timeoutS * 1000) : null;
  inFlight.add(controller);
  let response;
  try {
    for (let attempt = 0; ; attempt += 1) {
      response = await fetch(API + path, {
        method,
        headers,
        credentials: "same-origin",
        body: body === undefined ? undefined : JSON.stringify(body),
        signal: controller.signal,
      });
      if (!retryBusy || attempt >= BUSY_RETRIES || !(await busyAnswer(response))) break;
      await pause(retryAfterS(response), controller);
    }
    if (controller.signal.aborted) throw unanswered(controller);  // a stop while it was read
  } catch (error) {
    throw error instanceof ApiError ? error : unanswered(controller);
  } finally {
    clearTimeout(timer);
    inFlight.delete(controller);
  }
  if (!response.ok) {
    const error = await toError(response, method);
    if (response.status === 401 && !quiet401) onUnauthenticated(error);
    throw error;
  }
  onActivity();
  if (response.status === 204) return null;
  return response.json();
}

// Stop or emergency-stop the robot (kind "stop" | "estop"). Sent at once, before anything
// else: every other request in flight, in this tab and the console's others, is aborted
// right after it is handed to the browser, so it gets a connection even when those hang.
// This tab's telemetry stays: it is one connection, and the robot's state after the stop
// comes from the supervisor through it even when the service's database cannot answer (a
// stream opened again would be refused with the database). Never queued, never
// deduplicated: each press sends one. Resolves to the supervisor's answer {state, requested}.
export async function sendStop(sessionId, kind = "stop", timeoutS = 5) {
  const controller = new AbortController();
  const timer = setTimeout(() => controller.abort(), timeoutS * 1000);
  const sent = fetch(`${API}/sessions/${sessionId}/${kind}`, {
    method: "POST",
    headers: { Accept: "application/json", "Content-Type": "application/json", "X-CSRF-Token": csrfToken() },
    credentials: "same-origin",
    body: "{}",
    signal: controller.signal,
    priority: "high",
  });
  endInFlight({ keepTelemetry: true });
  tabs?.postMessage("stop");
  let response;
  try {
    response = await sent;
  } catch {
    throw new ApiError(0, controller.signal.aborted
      ? `No answer to the stop within ${timeoutS} s. Press STOP again; if the robot still moves, use the robot's own emergency stop switch.`
      : "The stop could not be sent: the service cannot be reached. Use the robot's own emergency stop switch.");
  } finally {
    clearTimeout(timer);
  }
  if (!response.ok) {
    const error = await toError(response, "POST");
    if (response.status === 503 && String(error.code).startsWith("database_")) {
      // the login could not be checked: the stop did not reach the supervisor
      error.sentence = error.message = "The stop was not confirmed: the service's database did not answer. Press STOP again. A motion also stops by itself within a second when this console's heartbeat cannot get through; if the robot still moves, use the robot's own emergency stop switch.";
    }
    throw error;
  }
  onActivity();
  return response.json();
}

// Server-sent telemetry of a session (20 Hz: state, reference and measured actuator
// positions); onSample(sample) per event, onEnd() when the stream ends or is aborted.
export function telemetryEvents(sessionId, onSample, onEnd) {
  const source = new EventSource(`${API}/sessions/${sessionId}/telemetry`, { withCredentials: true });
  let ended = false;
  const handle = {
    keptOnStop: true,  // see sendStop
    abort() {
      if (ended) return;
      ended = true;
      source.close();
      inFlight.delete(handle);
      onEnd();
    },
  };
  inFlight.add(handle);
  source.addEventListener("telemetry", (event) => onSample(JSON.parse(event.data)));
  source.onerror = () => handle.abort();
  return handle;
}

export const get = (path, opts) => api("GET", path, undefined, opts);
export const post = (path, body, opts) => api("POST", path, body ?? {}, opts);
// a write that changes nothing when the database refuses it as busy, so may be sent again
export const postAgainIfBusy = (path, body) => api("POST", path, body ?? {}, { retryBusy: true });
export const put = (path, body) => api("PUT", path, body);
export const patch = (path, body) => api("PATCH", path, body);
export const del = (path) => api("DELETE", path);

// Server-sent events of a job; calls onJob(job) per event, onEnd() when the stream ends.
export function jobEvents(jobId, onJob, onEnd) {
  const source = new EventSource(`${API}/jobs/${jobId}/events`, { withCredentials: true });
  let ended = false;
  const handle = { abort: () => end() };  // in flight: a stop in any tab ends it
  const end = () => {
    if (ended) return;
    ended = true;
    source.close();
    inFlight.delete(handle);
    onEnd();
  };
  inFlight.add(handle);
  for (const name of ["state", "progress"]) {
    source.addEventListener(name, (event) => {
      const job = JSON.parse(event.data);
      onActivity();
      onJob(job);
      if (["succeeded", "failed", "cancelled"].includes(job.state)) end();
    });
  }
  source.onerror = end;
  return { close: end };
}
