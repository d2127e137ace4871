/* The spanning tree's RNEA inside the compiled cycle (after cycle_driver.c).

   Featherstone's recursive Newton-Euler algorithm in local joint frames with Pinocchio's
   conventions (RBDA Table 5.1; pinocchio.rnea): forward, the placement liMi = placement *
   joint motion, v_i = liMi^-1 v_parent + S_i qd_i, a_i = liMi^-1 a_parent + S_i qdd_i +
   v_i x S_i qd_i from a_0 = -gravity, f_i = I_i a_i + v_i x* (I_i v_i) - fext_i; backward,
   tau_i = S_i^T f_i + armature_i qdd_i and f_parent += liMi f_i. Joint types: Pinocchio's
   free flyer (xyz + quaternion xyzw, v and a in the base frame), revolute and prismatic
   about any axis. The
   placements, axes, inertias and frames come from the hy_state buffer, filled from the
   Pinocchio model (realtime_cycle.CompiledCycle); wrenches act on frames (LOCAL), as in
   frame.placement.act(wrench) on the frame's parent joint. N, Nm, m, rad, SI throughout. */
/* ---- spanning-tree RNEA in local frames (Featherstone; Pinocchio's conventions) ---- */
static void hy_cross3(const double* a, const double* b, double* out) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

static void hy_rnea(hy_state* s, const int* index, int floating) {
  static const double identity_quaternion[7] = {0, 0, 0, 0, 0, 0, 1};
  static const double zero6[6] = {0, 0, 0, 0, 0, 0};
  const double* bq = floating ? s->base_q : identity_quaternion;
  const double* bv = floating ? s->base_v : zero6;
  const double* ba = floating ? s->base_a : zero6;
  double R[HY_NJ][9], p[HY_NJ][3], v[HY_NJ][6], a[HY_NJ][6], f[HY_NJ][6];
  memset(f, 0, sizeof(f));
  if (floating) {
    const int nw = index[HY_IX_NWRENCH];
    for (int k = 0; k < nw; ++k) {
      const int frame = index[HY_IX_WRENCH_FRAME + k];
      const int joint = index[HY_IX_FRAME_PARENT + frame];
      const double* FR = s->frame_R + 9 * frame;
      const double* Fp = s->frame_p + 3 * frame;
      const double* wr = s->wrench + 6 * k;
      double lin[3], ang[3], t[3];
      for (int r = 0; r < 3; ++r) {
        lin[r] = FR[r] * wr[0] + FR[r + 3] * wr[1] + FR[r + 6] * wr[2];
        ang[r] = FR[r] * wr[3] + FR[r + 3] * wr[4] + FR[r + 6] * wr[5];
      }
      hy_cross3(Fp, lin, t);
      for (int r = 0; r < 3; ++r) { f[joint][r] -= lin[r]; f[joint][3 + r] -= ang[r] + t[r]; }
    }
  }
  for (int k = 0; k < 6; ++k) { v[0][k] = 0.0; a[0][k] = 0.0; }
  for (int k = 0; k < 3; ++k) a[0][k] = -s->gravity[k];
  for (int j = 1; j < HY_NJ; ++j) {
    const int parent = index[HY_IX_PARENT + j], kind = index[HY_IX_KIND + j];
    const int iq = index[HY_IX_IDX_Q + j];
    const double* PR = s->place_R + 9 * j;
    const double* Pp = s->place_p + 3 * j;
    const double* u = s->axis + 3 * j;
    double JR[9], Jp[3] = {0, 0, 0}, vJ[6] = {0, 0, 0, 0, 0, 0}, aJ[6] = {0, 0, 0, 0, 0, 0};
    if (kind == 0) {  /* free flyer: xyz + quaternion xyzw, v and a in the base frame */
      const double x = bq[3], y = bq[4], z = bq[5], ww = bq[6];
      JR[0] = 1 - 2 * (y * y + z * z); JR[3] = 2 * (x * y - z * ww); JR[6] = 2 * (x * z + y * ww);
      JR[1] = 2 * (x * y + z * ww); JR[4] = 1 - 2 * (x * x + z * z); JR[7] = 2 * (y * z - x * ww);
      JR[2] = 2 * (x * z - y * ww); JR[5] = 2 * (y * z + x * ww); JR[8] = 1 - 2 * (x * x + y * y);
      for (int k = 0; k < 3; ++k) Jp[k] = bq[k];
      for (int k = 0; k < 6; ++k) { vJ[k] = bv[k]; aJ[k] = ba[k]; }
    } else {
      const int t = iq - 7;
      const double qj = s->q[t], qdj = s->qd[t], qddj = s->qdd[t];
      if (kind == 1) {  /* revolute: R = cos I + sin [u]x + (1 - cos) u u^T */
        const double c = cos(qj), sn = sin(qj), oc = 1.0 - c;
        JR[0] = c + oc * u[0] * u[0];
        JR[1] = oc * u[0] * u[1] + sn * u[2];
        JR[2] = oc * u[0] * u[2] - sn * u[1];
        JR[3] = oc * u[0] * u[1] - sn * u[2];
        JR[4] = c + oc * u[1] * u[1];
        JR[5] = oc * u[1] * u[2] + sn * u[0];
        JR[6] = oc * u[0] * u[2] + sn * u[1];
        JR[7] = oc * u[1] * u[2] - sn * u[0];
        JR[8] = c + oc * u[2] * u[2];
        for (int k = 0; k < 3; ++k) { vJ[3 + k] = u[k] * qdj; aJ[3 + k] = u[k] * qddj; }
      } else {  /* prismatic */
        for (int k = 0; k < 9; ++k) JR[k] = (k % 4 == 0);
        for (int k = 0; k < 3; ++k) { Jp[k] = u[k] * qj; vJ[k] = u[k] * qdj; aJ[k] = u[k] * qddj; }
      }
    }
    /* liMi = placement * joint motion */
    double* Ri = R[j];
    double* pi = p[j];
    if (index[HY_IX_ROTATED + j]) {
      for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
          Ri[r + 3 * c] =
              PR[r] * JR[3 * c] + PR[r + 3] * JR[3 * c + 1] + PR[r + 6] * JR[3 * c + 2];
      for (int r = 0; r < 3; ++r)
        pi[r] = Pp[r] + PR[r] * Jp[0] + PR[r + 3] * Jp[1] + PR[r + 6] * Jp[2];
    } else {  /* the spanning tree's joint frames carry no rotation (docs/hybrid-model.md) */
      for (int k = 0; k < 9; ++k) Ri[k] = JR[k];
      for (int r = 0; r < 3; ++r) pi[r] = Pp[r] + Jp[r];
    }
    /* v_i = liMi^-1 v_parent + vJ, a_i = liMi^-1 a_parent + aJ + v_i x vJ */
    const double* vp = v[parent];
    const double* ap = a[parent];
    double t[3], wv[3], wa[3];
    hy_cross3(pi, vp + 3, t);
    for (int k = 0; k < 3; ++k) { wv[k] = vp[k] - t[k]; }
    hy_cross3(pi, ap + 3, t);
    for (int k = 0; k < 3; ++k) { wa[k] = ap[k] - t[k]; }
    double* vi = v[j];
    double* ai = a[j];
    for (int c = 0; c < 3; ++c) {
      vi[c] = Ri[3 * c] * wv[0] + Ri[3 * c + 1] * wv[1] + Ri[3 * c + 2] * wv[2] + vJ[c];
      vi[3 + c] = Ri[3 * c] * vp[3] + Ri[3 * c + 1] * vp[4] + Ri[3 * c + 2] * vp[5] + vJ[3 + c];
      ai[c] = Ri[3 * c] * wa[0] + Ri[3 * c + 1] * wa[1] + Ri[3 * c + 2] * wa[2] + aJ[c];
      ai[3 + c] = Ri[3 * c] * ap[3] + Ri[3 * c + 1] * ap[4] + Ri[3 * c + 2] * ap[5] + aJ[3 + c];
    }
    double c1[3], c2[3];
    hy_cross3(vi + 3, vJ, c1);
    hy_cross3(vi, vJ + 3, c2);
    for (int k = 0; k < 3; ++k) ai[k] += c1[k] + c2[k];
    hy_cross3(vi + 3, vJ + 3, c1);
    for (int k = 0; k < 3; ++k) ai[3 + k] += c1[k];
    const double mass = s->mass[j];
    if (mass != 0.0 || s->inertia_nonzero[j] != 0.0) {
      const double* com = s->com + 3 * j;
      const double* Ic = s->inertia + 9 * j;
      double lin_v[3], ang_v[3], lin_a[3], ang_a[3], x[3];
      /* I m = (mass (m_lin - c x m_ang), Ic m_ang + c x lin) */
      hy_cross3(com, vi + 3, x);
      for (int k = 0; k < 3; ++k) lin_v[k] = mass * (vi[k] - x[k]);
      hy_cross3(com, lin_v, x);
      for (int k = 0; k < 3; ++k)
        ang_v[k] = Ic[k] * vi[3] + Ic[k + 3] * vi[4] + Ic[k + 6] * vi[5] + x[k];
      hy_cross3(com, ai + 3, x);
      for (int k = 0; k < 3; ++k) lin_a[k] = mass * (ai[k] - x[k]);
      hy_cross3(com, lin_a, x);
      for (int k = 0; k < 3; ++k)
        ang_a[k] = Ic[k] * ai[3] + Ic[k + 3] * ai[4] + Ic[k + 6] * ai[5] + x[k];
      /* + v x* (I v) = (w x lin, w x ang + v x lin) */
      double y1[3], y2[3];
      hy_cross3(vi + 3, lin_v, y1);
      for (int k = 0; k < 3; ++k) f[j][k] += lin_a[k] + y1[k];
      hy_cross3(vi + 3, ang_v, y1);
      hy_cross3(vi, lin_v, y2);
      for (int k = 0; k < 3; ++k) f[j][3 + k] += ang_a[k] + y1[k] + y2[k];
    }
  }
  for (int j = HY_NJ - 1; j >= 1; --j) {
    const int parent = index[HY_IX_PARENT + j], kind = index[HY_IX_KIND + j];
    const int iv = index[HY_IX_IDX_V + j];
    const double* fj = f[j];
    const double* u = s->axis + 3 * j;
    if (kind == 0) {
      for (int k = 0; k < 6; ++k) s->tau[iv + k] = fj[k];
    } else if (kind == 1) {
      s->tau[iv] = u[0] * fj[3] + u[1] * fj[4] + u[2] * fj[5];
    } else {
      s->tau[iv] = u[0] * fj[0] + u[1] * fj[1] + u[2] * fj[2];
    }
    /* the drives' reflected inertia, as pinocchio.rnea's model.armature (1-DoF joints) */
    if (kind != 0) s->tau[iv] += s->armature[iv] * s->qdd[iv - 6];
    if (parent > 0) {
      /* f_parent += liMi f_j = (R lin, R ang + p x R lin) */
      const double* Ri = R[j];
      double lin[3], ang[3], t[3];
      for (int r = 0; r < 3; ++r) {
        lin[r] = Ri[r] * fj[0] + Ri[r + 3] * fj[1] + Ri[r + 6] * fj[2];
        ang[r] = Ri[r] * fj[3] + Ri[r + 3] * fj[4] + Ri[r + 6] * fj[5];
      }
      hy_cross3(p[j], lin, t);
      for (int k = 0; k < 3; ++k) { f[parent][k] += lin[k]; f[parent][3 + k] += ang[k] + t[k]; }
    }
  }
}

