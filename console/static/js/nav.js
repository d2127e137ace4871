// Where each role starts, and where to go after logging in.

import { currentUser } from "./session.js";

export const HOME = { therapist: "#/patients", engineer: "#/jobs", admin: "#/admin/users" };

export function home() {
  const user = currentUser();
  return user ? HOME[user.role] : "#/login";
}

const REACHES = {
  therapist: (path) => !path.startsWith("/admin"),
  engineer: (path) => path.startsWith("/jobs") || path.startsWith("/trajectories"),
  admin: (path) => path.startsWith("/admin"),
};

// Back to the page a login that ended interrupted, if the new user's role may see it.
export function afterLogin() {
  const wanted = sessionStorage.getItem("exo.after_login");
  sessionStorage.removeItem("exo.after_login");
  const user = currentUser();
  const fits = wanted && wanted !== "/login" && wanted !== "/" && user && REACHES[user.role](wanted);
  location.hash = fits ? `#${wanted}` : home();
}
