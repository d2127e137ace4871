// Login, and the password change (forced after a one-time password).

import { post } from "../api.js";
import { h, mount, message, toast } from "../dom.js";
import { afterLogin, home } from "../nav.js";
import * as session from "../session.js";
import { field, formValues, showErrors } from "./forms.js";

export function loginPage() {
  const error = h("div", { class: "form-error", role: "alert" });
  const submit = h("button", { type: "submit", class: "primary" }, "Log in");
  const form = h("form", { class: "card narrow", novalidate: true },
    h("h1", {}, "Log in"),
    session.endedReason() ? message(session.endedReason(), "info") : null,
    field({ name: "username", label: "User name", autocomplete: "username", required: true }),
    field({ name: "password", label: "Password", type: "password", autocomplete: "current-password", required: true }),
    error,
    submit,
    h("p", { class: "muted" }, "First start: log in as admin with the one-time password that the service printed when it started."),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const values = formValues(form);
    if (!values.username || !values.password) {
      error.textContent = "Enter your user name and password.";
      return;
    }
    submit.disabled = true;
    error.textContent = "";
    try {
      const login = await post("/auth/login", values, { quiet401: true });
      session.setUser(login.user, login.inactivity_timeout_s);
      if (login.password_change_required) {
        session.setMustChangePassword(true);
        location.hash = "#/password";
      } else {
        toast(`Welcome, ${login.user.username}.`);
        afterLogin();
      }
    } catch (failure) {
      error.textContent = failure.status === 401 ? "Wrong user name or password." : failure.sentence;
    } finally {
      submit.disabled = false;
    }
  });
  mount(form);
  form.querySelector("input").focus();
}

export function passwordPage() {
  const forced = session.mustChangePassword();
  const error = h("div", { class: "form-error", role: "alert" });
  const form = h("form", { class: "card narrow", novalidate: true },
    h("h1", {}, forced ? "Choose your own password" : "Change your password"),
    forced ? message("You logged in with a one-time password. Choose your own password before you continue; nothing else works until then.", "info") : null,
    field({ name: "current_password", label: forced ? "One-time password" : "Current password", type: "password", autocomplete: "current-password" }),
    field({ name: "new_password", label: "New password", type: "password", autocomplete: "new-password", help: "At least 12 characters; a passphrase of several words is easiest to remember." }),
    field({ name: "repeat", label: "New password again", type: "password", autocomplete: "new-password" }),
    error,
    h("button", { type: "submit", class: "primary" }, "Save password"),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const values = formValues(form);
    showErrors(form, {});
    error.textContent = "";
    if (values.new_password !== values.repeat) {
      showErrors(form, { repeat: "The two new passwords differ." });
      return;
    }
    try {
      await post("/auth/password", { current_password: values.current_password, new_password: values.new_password });
      session.setMustChangePassword(false);
      toast("Your password is saved. Other logins of your account were ended.");
      location.hash = home();
    } catch (failure) {
      if (failure.fields && Object.keys(failure.fields).length) showErrors(form, failure.fields);
      else error.textContent = failure.sentence;
    }
  });
  mount(form);
}
