/* The entry point hy_cycle (after cycle_driver.c and rnea.c): input checks, the seven
   resolutions, the Table I and assembly-mode checks, the RNEA and u = P tau. */
/* u = P tau_q and tau_y = G^T tau_q, block by block. */
static void hy_actuation(hy_state* s) {
  const double* tau = s->tau + 6;
  for (int i = 0; i < HY_NSUB; ++i) {
    const int nl = hy_nl[i], m = hy_m[i], y0 = hy_y0[i];
    const int* urdf = hy_urdf[i];
    for (int r = 0; r < m; ++r) {
      double u = 0.0, ty = 0.0;
      for (int j = 0; j < nl; ++j) {
        u += s->P[(y0 + r) + urdf[j] * 20] * tau[urdf[j]];
        ty += s->G[urdf[j] + (y0 + r) * HY_N] * tau[urdf[j]];
      }
      s->u[y0 + r] = u;
      s->tau_y[y0 + r] = ty;
    }
  }
}

/* finite base motion, unit quaternion, finite wrenches */
static int hy_floating_valid(const hy_state* s, const int* index) {
  if (!hy_finite(s->base_q, 7) || !hy_finite(s->base_v, 6) || !hy_finite(s->base_a, 6))
    return 0;
  if (fabs(hy_norm2(s->base_q + 3, 4) - 1.0) > 1e-6) return 0;
  return hy_finite(s->wrench, 6 * index[HY_IX_NWRENCH]);
}

/* y inside Table II (NaN fails), yd and ydd finite, and the floating-base inputs */
static int hy_inputs_valid(const hy_state* s, const int* index, int flags) {
  for (int j = 0; j < 20; ++j)
    if (!(s->y[j] >= s->y_lower[j] && s->y[j] <= s->y_upper[j])) return 0;
  if (!hy_finite(s->yd, 20) || !hy_finite(s->ydd, 20)) return 0;
  return !(flags & HY_FLOATING) || hy_floating_valid(s, index);
}

CASADI_SYMBOL_EXPORT int hy_cycle(double* state, const int* index, int flags) {
  hy_state* s = (hy_state*)state;
  double w[HY_SZ_W];
  casadi_int iw[HY_SZ_IW];
  if (flags & HY_REUSE) {
    if (!hy_floating_valid(s, index)) return HY_INVALID;
    hy_rnea(s, index, flags & HY_FLOATING);
    hy_actuation(s);
    return HY_OK;
  }
  if (!hy_inputs_valid(s, index, flags)) return HY_INVALID;
  int status = hy_resolve(s, w, iw);
  if (status != HY_OK) return status;
  if (flags & HY_CHECK_ACTUATORS) {
    for (int j = 0; j < 20; ++j) {
      if (!(s->act[j] >= s->act_lower[j] && s->act[j] <= s->act_upper[j])) {
        hy_fail(s, j, s->act[j], 0);
        return HY_ACTUATOR;
      }
    }
  }
  if (flags & HY_CHECK_MODE) {
    if (!(s->spine_mode[0] * s->spine_sign[0] > 0.0)) return HY_MODE;
    if (!(s->spine_mode[1] <= HY_MAX_CONDITION)) return HY_SINGULAR;
  }
  if (flags & HY_DYNAMICS) {
    hy_rnea(s, index, flags & HY_FLOATING);
    hy_actuation(s);
  }
  return HY_OK;
}
