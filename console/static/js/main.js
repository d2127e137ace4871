// The console's shell: hash routes, navigation by role, account menu.

import { h, mount, message } from "./dom.js";
import * as session from "./session.js";
import { home } from "./nav.js";
import { loginPage, passwordPage } from "./pages/login.js";
import { patientsPage, patientPage } from "./pages/patients.js";
import { planPage } from "./pages/plan.js";
import { jobPage, jobsPage } from "./pages/jobs.js";
import { reviewPage } from "./pages/review.js";
import { sessionPage, sessionsPage } from "./pages/sessions.js";
import { usersPage, auditPage } from "./pages/admin.js";

const ROUTES = [
  [/^\/login$/, loginPage, null],
  [/^\/password$/, passwordPage, "any"],
  [/^\/patients$/, patientsPage, ["therapist"]],
  [/^\/patients\/(\d+)$/, patientPage, ["therapist"]],
  [/^\/patients\/(\d+)\/plan$/, planPage, ["therapist"]],
  [/^\/jobs$/, jobsPage, ["therapist", "engineer"]],
  [/^\/jobs\/(\d+)$/, jobPage, ["therapist", "engineer"]],
  [/^\/trajectories\/(\d+)$/, reviewPage, ["therapist", "engineer"]],
  [/^\/sessions$/, sessionsPage, ["therapist"]],
  [/^\/sessions\/(\d+)$/, sessionPage, ["therapist"]],
  [/^\/admin\/users$/, usersPage, ["admin"]],
  [/^\/admin\/audit$/, auditPage, ["admin"]],
];

const NAV = {
  therapist: [["#/patients", "Patients"], ["#/sessions", "Sessions"], ["#/jobs", "Motions"]],
  engineer: [["#/jobs", "Jobs"]],
  admin: [["#/admin/users", "Users"], ["#/admin/audit", "Audit log"]],
};

function drawChrome(user) {
  const nav = document.getElementById("nav");
  const account = document.getElementById("account");
  const path = location.hash.slice(1);
  nav.replaceChildren(
    ...(user && !session.mustChangePassword()
      ? NAV[user.role].map(([href, label]) =>
          h("a", { href, class: path.startsWith(href.slice(1)) ? "active" : "" }, label))
      : []),
  );
  account.replaceChildren(
    ...(user
      ? [
          h("span", {}, `${user.username} (${user.role})`),
          h("a", { href: "#/password" }, "Password"),
          h("button", { type: "button", id: "logout", onclick: () => session.logout().then(() => (location.hash = "#/login")) }, "Log out"),
        ]
      : []),
  );
}

let rendering = 0;
let leaving = [];  // what the shown page undoes when another is shown (timers, streams, keys)
async function render() {
  const ticket = ++rendering;
  for (const undo of leaving.splice(0)) undo();
  const path = location.hash.replace(/^#/, "") || "/";
  const user = session.currentUser();
  drawChrome(user);
  if (!user) {
    if (path !== "/login") {
      sessionStorage.setItem("exo.after_login", path);
      location.replace("#/login");
      return;
    }
    return loginPage();
  }
  if (session.mustChangePassword() && path !== "/password") {
    location.replace("#/password");
    return;
  }
  if (path === "/" || path === "/login") {
    location.replace(home());
    return;
  }
  for (const [pattern, page, roles] of ROUTES) {
    const match = path.match(pattern);
    if (!match) continue;
    if (Array.isArray(roles) && !roles.includes(user.role)) {
      return mount(h("h1", {}, "Not available"), message(`This page is for the ${roles.join(" or ")} role; you are logged in as ${user.role}.`, "bad"), h("a", { href: home() }, "Go to your start page"));
    }
    try {
      await page(...match.slice(1).map(Number), { ticket: () => ticket === rendering, onLeave: (undo) => leaving.push(undo) });
    } catch (error) {
      if (error.status === 401) return;
      if (error.status === 403 && /one-time password/i.test(error.sentence)) {
        session.setMustChangePassword(true);
        location.replace("#/password");
        return;
      }
      mount(h("h1", {}, "Something went wrong"), message(error.sentence || "The page could not be shown. Reload to try again.", "bad"), h("a", { href: home() }, "Go to your start page"));
    }
    return;
  }
  mount(h("h1", {}, "Page not found"), message("There is no page at this address.", "bad"), h("a", { href: home() }, "Go to your start page"));
}

session.onChange((user) => {
  drawChrome(user);
  if (!user && location.hash !== "#/login") render();
});
window.addEventListener("hashchange", render);
window.addEventListener("unhandledrejection", (event) => {
  if (event.reason && event.reason.sentence) {
    event.preventDefault();
    if (event.reason.aborted) return;  // interrupted on purpose (a stop clears the way)
    import("./dom.js").then(({ toast }) => toast(event.reason.sentence, "bad"));
  }
});

await session.restore();
session.watchInactivity(document.getElementById("banner"), render);
render();
