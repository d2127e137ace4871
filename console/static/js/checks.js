// Check names in words a therapist understands: the solver's validation checks
// (solver/ocp/validation) and the supervisor's pre-flight checks (hardware/motion/preflight.py,
// docs/supervisor.md). The engineering name stays visible beside each sentence.

import { h, humanize } from "./dom.js";

const GROUP_WORDS = { spine: "spine", hip: "hips", knee: "knees", ankle: "ankles" };

const VALIDATION = {
  non_finite_values: "The solution holds only real numbers (no gaps or overflows).",
  joint_range_violation: "Every joint stays inside its range of motion.",
  joint_velocity_violation: "No joint moves faster than the robot allows.",
  torque_limit_violation: "No joint needs more force than the robot can give.",
  integration_residual: "Positions, speeds and accelerations fit together from one instant to the next.",
  acceleration_residual: "The planned accelerations are consistent with the speeds.",
  dynamics_residual: "The forces add up: the motion obeys the laws of physics for this body.",
  contact_drift_m: "The feet stay where they are placed while they carry weight.",
  com_final_error_m: "The body's centre of mass ends where the motion should bring it.",
  final_speed: "The motion ends at rest.",
  com_drop_error_m: "The body lowers by the planned height.",
  posture_final_error: "The motion ends in the planned posture.",
  max_landing_error_m: "Each step lands where it was planned.",
  min_com_support_margin_m: "The body's weight stays over the feet at every instant (balance).",
  solver_converged: "The planner found a finished solution.",
  min_normal_force_N: "Every foot that carries weight is pressed onto the floor.",
  actuator_range_violation: "Every actuator stays inside its travel range.",
  actuator_velocity_violation: "No actuator has to move faster than it can.",
  actuator_force_violation: "No actuator has to push or pull harder than it can.",
  actuator_unresolved_knots: "The robot's linkages can follow the motion at every instant.",
  min_normal_force_margin_N: "Every loaded foot presses on the floor with some force to spare.",
  load_transfer_margin_N: "Weight shifts gradually from one foot to the other.",
  min_cop_margin_m: "The pressure under each foot stays away from the edges of the sole.",
  max_friction_ratio: "The feet do not come close to slipping.",
  min_sole_height_m: "No sole goes below the floor.",
  max_load_split_error: "Weight is shared between the feet as planned.",
  replay_fell: "In a physics simulation of the robot and this body, nobody falls.",
  replay_com_error_m: "In the physics simulation, the body follows the planned path closely.",
  replay_slip_m: "In the physics simulation, the feet do not slip.",
  replay_final_sole_error_m: "In the physics simulation, the feet end where planned.",
  replay_contact_mismatches: "In the physics simulation, the feet touch and lift off when planned.",
};

const PREFLIGHT = {
  actuator_range_excess: "Every actuator stays inside its travel range.",
  joint_range_excess: "Every joint stays inside its range of motion.",
  actuator_speed_ratio: "No actuator has to move faster than it can.",
  actuator_force_ratio: "No actuator has to push or pull harder than it can.",
  actuator_acceleration_ratio: "The drives can follow how quickly the motion speeds up and slows down.",
  actuator_jerk_ratio: "The drives can follow how abruptly the motion changes.",
  start_offset_ratio: "The robot stands where the motion begins.",
  standing_still_ratio: "The robot is standing still.",
  start_at_rest_ratio: "The motion begins at rest.",
  bus_load: "The robot's communication lines have enough spare capacity.",
  drives_not_operational: "All 20 drives are switched on and ready.",
  active_emcy: "No drive reports an error.",
};

function pattern(name) {
  let m = name.match(/^max_(spine|hip|knee|ankle)_(acceleration|jerk)$/);
  if (m) {
    return m[2] === "acceleration"
      ? `The ${GROUP_WORDS[m[1]]} speed up and slow down gently.`
      : `The ${GROUP_WORDS[m[1]]} change their acceleration smoothly (no jolts).`;
  }
  m = name.match(/^(.+)_advance_error_m$/);
  if (m) return `The ${humanize(m[1]).toLowerCase()} moves forward by the planned step length.`;
  return null;
}

// The plain sentence of a check, or null when none is written for this name.
export function checkSentence(name) {
  return VALIDATION[name] ?? PREFLIGHT[name] ?? pattern(name);
}

// A table cell: the sentence, and the engineering name below it (for engineers).
export function checkCell(name) {
  const sentence = checkSentence(name);
  return h("td", { class: sentence ? "check" : "check unexplained" },
    sentence ?? humanize(name),
    h("div", { class: "check-name mono" }, name));
}
