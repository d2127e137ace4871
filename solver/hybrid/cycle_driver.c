/* The real-time cycle hy_cycle: one compiled call resolves S1..S7 and runs the dynamics.

   Not compiled on its own: solver.hybrid.cycle_tables generates the model-specific part
   (sizes, submechanism tables, kernel names, the hy_state struct) and CasADi the kernels;
   solver.hybrid.cycle_driver_c joins them with this file, rnea.c and cycle_entry.c into one
   translation unit, whose sha256 keys the compiled library (solver.hybrid.compiled).
   Units: m, rad, s, N, Nm. */
#pragma GCC optimize("O3")
#include <math.h>
#include <string.h>

#define HY_OK 0
#define HY_INVALID 1
#define HY_LOOP 2
#define HY_ACTUATOR 3
#define HY_MODE 4
#define HY_SINGULAR 5

#define HY_CHECK_ACTUATORS 1
#define HY_CHECK_MODE 2
#define HY_DYNAMICS 4
#define HY_FLOATING 8
#define HY_REUSE 16 /* dynamics on the last resolution, y not resolved again */

/* Dense LU with partial pivoting of the n x n column-major A, in place. */
static void hy_lu(double* A, int n, int* piv) {
  for (int k = 0; k < n; ++k) {
    int p = k;
    double best = fabs(A[k + k * n]);
    for (int i = k + 1; i < n; ++i) {
      double v = fabs(A[i + k * n]);
      if (v > best) { best = v; p = i; }
    }
    piv[k] = p;
    if (p != k) {
      for (int j = 0; j < n; ++j) {
        double t = A[k + j * n]; A[k + j * n] = A[p + j * n]; A[p + j * n] = t;
      }
    }
    double inv = 1.0 / A[k + k * n];  /* a zero pivot gives inf/NaN: a failed closure */
    for (int i = k + 1; i < n; ++i) A[i + k * n] *= inv;
    for (int j = k + 1; j < n; ++j) {
      double a = A[k + j * n];
      if (a != 0.0) for (int i = k + 1; i < n; ++i) A[i + j * n] -= A[i + k * n] * a;
    }
  }
}

/* Solve A x = b in place with the factors of hy_lu. */
static void hy_lu_solve(const double* LU, int n, const int* piv, double* b) {
  for (int k = 0; k < n; ++k) {
    if (piv[k] != k) { double t = b[k]; b[k] = b[piv[k]]; b[piv[k]] = t; }
  }
  for (int j = 0; j < n; ++j) {
    double bj = b[j];
    if (bj != 0.0) for (int i = j + 1; i < n; ++i) b[i] -= LU[i + j * n] * bj;
  }
  for (int j = n - 1; j >= 0; --j) {
    b[j] /= LU[j + j * n];
    double bj = b[j];
    if (bj != 0.0) for (int i = 0; i < j; ++i) b[i] -= LU[i + j * n] * bj;
  }
}

/* K_u of numerical submechanism i factorised along its generated sparse pattern
   (hy_ku_lu_<i>, solver.hybrid.ku_elimination); if a pivot fails the threshold test, the
   dense LU with partial pivoting of the unmodified K_u instead, counted in lu_fallbacks. */
typedef struct { int dense; int piv[HY_MAXNC]; } hy_factor;

static void hy_ku_factor(hy_state* s, int i, double* Ku, hy_factor* F) {
  const int nc = hy_nc[i];
  double copy[HY_MAXNC * HY_MAXNC];
  memcpy(copy, Ku, sizeof(double) * nc * nc);
  F->dense = !hy_ku_lu[i](Ku);
  if (F->dense) {
    memcpy(Ku, copy, sizeof(double) * nc * nc);
    hy_lu(Ku, nc, F->piv);
    s->lu_fallbacks[0] += 1.0;
  }
}

/* K_u x = b in place with the factors of hy_ku_factor. */
static void hy_ku_solve_with(int i, const double* Ku, const hy_factor* F, double* b) {
  if (F->dense) hy_lu_solve(Ku, hy_nc[i], F->piv, b);
  else hy_ku_solve[i](Ku, b);
}

static double hy_norm2(const double* v, int n) {
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += v[i] * v[i];
  return sqrt(s);
}

static int hy_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i) if (!isfinite(v[i])) return 0;
  return 1;
}

/* Actuator positions q_a, velocities G_a yd and P = G_a^-T G^T (u = P tau) of submechanism
   i from its local q_l and G_l (nl x m, column-major); (G_a^T)^-1 is formed once. */
static void hy_actuators(hy_state* s, int i, const double* q_l, const double* Gl) {
  const int nl = hy_nl[i], m = hy_m[i], y0 = hy_y0[i];
  const int* urdf = hy_urdf[i];
  double At[HY_MAXM * HY_MAXM], inv[HY_MAXM * HY_MAXM];
  int pa[HY_MAXM];
  for (int r = 0; r < m; ++r) {
    const int a = hy_act[i][r];
    s->act[y0 + r] = q_l[a];
    double v = 0.0;
    for (int c = 0; c < m; ++c) {
      v += Gl[a + c * nl] * s->yd[y0 + c];
      At[c + r * m] = Gl[a + c * nl];
    }
    s->act_d[y0 + r] = v;
  }
  hy_lu(At, m, pa);
  for (int c = 0; c < m; ++c) {
    double* e = inv + c * m;
    for (int r = 0; r < m; ++r) e[r] = (r == c);
    hy_lu_solve(At, m, pa, e);
  }
  for (int j = 0; j < nl; ++j) {
    double* P = s->P + y0 + urdf[j] * 20;
    for (int r = 0; r < m; ++r) P[r] = 0.0;
    for (int c = 0; c < m; ++c) {
      const double g = Gl[j + c * nl];
      if (g != 0.0) for (int r = 0; r < m; ++r) P[r] += inv[r + c * m] * g;
    }
  }
}

/* Explicit constraints of one submechanism from its local q_l, K_u, K_y (closed loops):
   G, qd, qdd into the dense outputs, actuator rows, P = G_a^-T G^T. */
static void hy_explicit(hy_state* s, int i, const double* q_l, double* Ku, const double* Ky,
                        double* w, casadi_int* iw) {
  const int nl = hy_nl[i], m = hy_m[i], nc = hy_nc[i], y0 = hy_y0[i];
  const int* urdf = hy_urdf[i];
  double Gl[HY_MAXNL * HY_MAXM], qd_l[HY_MAXNL], k[HY_MAXNC], col[HY_MAXNC];
  hy_factor F;
  memset(Gl, 0, sizeof(double) * nl * m);
  for (int c = 0; c < m; ++c) Gl[hy_fixed[i][c] + c * nl] = 1.0;
  if (nc > 0) {
    hy_ku_factor(s, i, Ku, &F);
    for (int c = 0; c < m; ++c) {
      for (int r = 0; r < nc; ++r) col[r] = Ky[r + c * nc];
      hy_ku_solve_with(i, Ku, &F, col);
      for (int r = 0; r < nc; ++r) Gl[hy_free[i][r] + c * nl] = -col[r];
    }
  }
  const double* yd = s->yd + y0;
  const double* ydd = s->ydd + y0;
  for (int r = 0; r < nl; ++r) {
    double a = 0.0, b = 0.0;
    for (int c = 0; c < m; ++c) { a += Gl[r + c * nl] * yd[c]; b += Gl[r + c * nl] * ydd[c]; }
    qd_l[r] = a;
    s->qd[urdf[r]] = a;
    s->qdd[urdf[r]] = b;
  }
  if (nc > 0) {
    const casadi_real* arg[2] = {q_l, qd_l};
    casadi_real* res[1] = {k};
    hy_k[i](arg, res, iw, w, 0);
    hy_ku_solve_with(i, Ku, &F, k);
    for (int r = 0; r < nc; ++r) s->qdd[urdf[hy_free[i][r]]] += k[r];
  }
  for (int c = 0; c < m; ++c)
    for (int r = 0; r < nl; ++r) s->G[urdf[r] + (y0 + c) * HY_N] = Gl[r + c * nl];
  hy_actuators(s, i, q_l, Gl);
}

/* The spine: closed form q, qd, qdd, G, twist Jacobian J, det J, then the condition. */
static void hy_spine(hy_state* s, double* w, casadi_int* iw) {
  const int i = 0, nl = hy_nl[0], y0 = hy_y0[0];
  double q_l[HY_MAXNL], qd_l[HY_MAXNL], qdd_l[HY_MAXNL], Gl[HY_MAXNL * 6], J[36], det, phi[18];
  const casadi_real* arg[3] = {s->y + y0, s->yd + y0, s->ydd + y0};
  casadi_real* res[6] = {q_l, qd_l, qdd_l, Gl, J, &det};
  hy_spine_gamma(arg, res, iw, w, 0);
  const casadi_real* parg[1] = {q_l};
  casadi_real* pres[1] = {phi};
  hy_spine_phi(parg, pres, iw, w, 0);
  s->residual[0] = hy_norm2(phi, hy_nc[0]);
  const int* urdf = hy_urdf[i];
  for (int r = 0; r < nl; ++r) {
    s->q[urdf[r]] = q_l[r];
    s->qd[urdf[r]] = qd_l[r];
    s->qdd[urdf[r]] = qdd_l[r];
    for (int c = 0; c < 6; ++c) s->G[urdf[r] + (y0 + c) * HY_N] = Gl[r + c * nl];
  }
  double JJ[36], e[6], fro = 0.0, fro_inv = 0.0;
  int piv[6];
  for (int k = 0; k < 36; ++k) { JJ[k] = J[k]; fro += J[k] * J[k]; }
  hy_lu(JJ, 6, piv);
  for (int c = 0; c < 6; ++c) {
    for (int r = 0; r < 6; ++r) e[r] = (r == c);
    hy_lu_solve(JJ, 6, piv, e);
    for (int r = 0; r < 6; ++r) fro_inv += e[r] * e[r];
  }
  s->spine_mode[0] = det;
  s->spine_mode[1] = sqrt(fro) * sqrt(fro_inv);
  hy_actuators(s, 0, q_l, Gl);
}

/* One Newton step u <- u - K_u^-1 phi on submechanism i from phi, K_u at q_l, then phi,
   K_u, K_y at the new q_l; returns ||phi|| there (m). */
static double hy_newton_step(hy_state* s, int i, double* q_l, double* phi, double* Ku,
                             double* Ky, double* w, casadi_int* iw) {
  const int nc = hy_nc[i];
  hy_factor F;
  const casadi_real* arg[1] = {q_l};
  casadi_real* res[3] = {phi, Ku, Ky};
  hy_ku_factor(s, i, Ku, &F);
  hy_ku_solve_with(i, Ku, &F, phi);
  for (int r = 0; r < nc; ++r) q_l[hy_free[i][r]] -= phi[r];
  hy_phiK[i](arg, res, iw, w, 0);
  return hy_norm2(phi, nc);
}

static void hy_fail(hy_state* s, double what, double value, double count) {
  s->fail[0] = what; s->fail[1] = value; s->fail[2] = count;
}

/* All seven resolutions. Newton runs on every numerical submechanism in lockstep until all
   seven residuals are <= HY_TOLERANCE (a closed submechanism takes the extra steps too, as
   the per-call resolution did), at most HY_MAX_ITERATIONS rounds. */
static int hy_resolve(hy_state* s, double* w, casadi_int* iw) {
  double q_l[HY_NSUB][HY_MAXNL], phi[HY_NSUB][HY_MAXNC];  /* on the stack: re-entrant */
  double Ku[HY_NSUB][HY_MAXNC * HY_MAXNC], Ky[HY_NSUB][HY_MAXNC * HY_MAXM];
  double dy = 0.0;
  for (int j = 0; j < 20; ++j) {
    double d = fabs(s->y[j] - s->y_warm[j]);
    if (!(d <= dy)) dy = d;  /* an infinite y_warm (after a failure) forces a cold start */
  }
  const int warm = dy <= HY_WARM_RADIUS;
  hy_spine(s, w, iw);
  for (int i = 1; i < HY_NSUB; ++i) {
    const int nl = hy_nl[i], m = hy_m[i], y0 = hy_y0[i];
    const int* urdf = hy_urdf[i];
    for (int r = 0; r < nl; ++r) {  /* first-order predictor q_warm + G_warm (y - y_warm) */
      double q = warm ? s->q_warm[urdf[r]] : s->q_design[urdf[r]];
      if (warm)
        for (int c = 0; c < m; ++c)
          q += s->G[urdf[r] + (y0 + c) * HY_N] * (s->y[y0 + c] - s->y_warm[y0 + c]);
      q_l[i][r] = q;
    }
    for (int c = 0; c < m; ++c) q_l[i][hy_fixed[i][c]] = s->y[y0 + c];
    const casadi_real* arg[1] = {q_l[i]};
    casadi_real* res[3] = {phi[i], Ku[i], Ky[i]};
    hy_phiK[i](arg, res, iw, w, 0);
  }
  for (int rounds = 1;; ++rounds) {
    int closed = s->residual[0] <= HY_TOLERANCE, finite = isfinite(s->residual[0]);
    for (int i = 1; i < HY_NSUB; ++i) {
      double r = hy_newton_step(s, i, q_l[i], phi[i], Ku[i], Ky[i], w, iw);
      s->residual[i] = r;
      closed = closed && r <= HY_TOLERANCE;
      finite = finite && isfinite(r);
    }
    s->iterations[0] = rounds;
    if (closed) break;
    if (rounds >= HY_MAX_ITERATIONS || !finite) {
      int worst = 0;
      double largest = -1.0;
      for (int i = 0; i < HY_NSUB; ++i) {
        double r = isfinite(s->residual[i]) ? s->residual[i] : INFINITY;
        if (r > largest) { largest = r; worst = i; }
      }
      /* a failed solve must not seed the next one: start the next from the design pose */
      for (int j = 0; j < 20; ++j) s->y_warm[j] = INFINITY;
      hy_fail(s, worst, s->residual[worst], rounds);
      return HY_LOOP;
    }
  }
  for (int i = 1; i < HY_NSUB; ++i) {
    for (int r = 0; r < hy_nl[i]; ++r) s->q[hy_urdf[i][r]] = q_l[i][r];
    hy_explicit(s, i, q_l[i], Ku[i], Ky[i], w, iw);
  }
  memcpy(s->q_warm, s->q, sizeof(double) * HY_N);
  memcpy(s->y_warm, s->y, sizeof(double) * 20);
  return HY_OK;
}

