/* pkm.core._native: the common case of closed-loop inverse kinematics in one C call.
 *
 * The optional compiled lane of pkm.core.inverse (see pkm/core/native.py, which builds
 * the plans, checks them against Pinocchio and decides when this lane applies). For a
 * robot whose coordinates are q = v (revolute and prismatic joints only), whose closures
 * are all '3d' (Pinocchio's PointAnchorConstraintModel: the position of c2 in c1) and
 * whose task rows are translational in the world, it runs the first attempt of
 * pkm.core.inverse's continuation: Newton's iteration on
 *
 *     F(q) = [r(q) (live closure rows); e(q) (task rows); r(q) (structurally zero rows)]
 *
 * (as many live closure rows and task rows as coordinates: a square system; the plans of
 * other systems are only evaluated, by the tests)
 * from the seed over the whole segment, each step the LU solve of the square live system
 * (partial pivoting), with the same checks and decisions as the Python lane:
 *   - the seed closed (every closure row <= accept_tol);
 *   - each step checked to solve its system (|G dq + F| <= 1e-6 |F|), capped to max_step
 *     per coordinate, and at most `contraction` times the previous one (or <= 1e3 tol);
 *   - converged when every row of F is <= tol, within newton_iter steps;
 *   - the signs of the determinants of the passive closure block (assembly mode) and of
 *     the whole live system (working mode) those of the seed;
 *   - every joint with finite limits inside them (1e-9 slack).
 * Anything else hands the problem back (a code > 0) to the Python path, which decides.
 *
 * Kinematics (Pinocchio's conventions, checked against it by pkm/core/native.py at plan
 * time and by tests/test_native.py): oMi[j] = oMi[parent] (jointPlacement[j] M_j(q)),
 * M_j a rotation of q about the joint's unit axis (revolute) or a translation q along it
 * (prismatic); the '3d' residual r = R1^T (p2 - p1) with R1, p1 the placement of the
 * closure's frame on joint1 and p2 the point on joint2, and its exact derivative
 * dr/dq_i = R1^T (dp2/dq_i - dp1/dq_i - w1_i x (p2 - p1)), w1_i the world axis of joint i
 * where i moves joint1 (Pinocchio 4.1's PointAnchorConstraintModel.jacobian).
 *
 * Forward kinematics of robots with '6d' closures (FrameAnchorConstraintModel: log6 of
 * c1Mc2), alone or with '3d' ones, and a square or wide passive block: make_plan6 and
 * forward6_solve (the section "'6d' closures" below).
 *
 * Work buffers (about 115 kB) are allocated on the heap for each call, not on its stack
 * (a thread may have a stack of 32 kB: threading.stack_size); a plan is immutable and may
 * be shared by threads. The buffers a call writes must not overlap those it reads.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>
#include <stdlib.h>
#include <limits.h>
#include <stdint.h>

#define MAXJ 64   /* joints, the universe included */
#define MAXV 64   /* coordinates */
#define MAXC 16   /* closures ('3d'), or slots of three rows (a '6d' closure takes two: make_plan6) */
#define MAXR (3 * MAXC + 3)
#define PLAN_VERSION 2

enum { OK = 0, UNCLOSED = 1, NOT_CONVERGED = 2, MODE = 3, LIMITS = 4, STEP = 5, BAD_INPUT = 6 };

typedef struct {
    int nj, nv, nc, ncl, nt, nzero, fj, npas, square_pas, square_all, nlim, newton_iter;
    int parent[MAXJ], type[MAXJ], iq[MAXJ];
    int j1[MAXC], j2[MAXC];
    int live[MAXR], zero[MAXR], axis_t[3], pas[MAXV];
    int lim_i[MAXV];
    double P_R[MAXJ][9], P_p[MAXJ][3], ax[MAXJ][3];
    double c1_R[MAXC][9], c1_p[MAXC][3], c2_p[MAXC][3];
    double f_p[3];
    double lim_lo[MAXV], lim_hi[MAXV];
    double accept_tol, max_step, contraction;
    /* make_plan6 (zero in make_plan's plans): '6d' closures and wide passive blocks */
    int six;        /* a plan of make_plan6: forward runs forward6_solve, follow and solve hand back */
    int n6;         /* its '6d' closures */
    int kind[MAXC]; /* per slot: 0 a '3d' closure, 1 the first slot of a '6d' closure (its 6 rows), 2 its second */
    int pos[MAXR];  /* the row of F and G ([live; zero]) of each stacked closure row */
    double c2_R[MAXC][9];
    double exact_above, rank_rtol2, zero_tol, prec2, prec3;
} Plan;

static const char *CAPSULE = "pkm.core._native.Plan";

/* ---- small linear algebra --------------------------------------------------------- */
static inline void matvec(const double *R, const double *v, double *out) {
    out[0] = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
    out[1] = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
    out[2] = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
}
static inline void matTvec(const double *R, const double *v, double *out) {
    out[0] = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
    out[1] = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
    out[2] = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
}
static inline void matmul(const double *A, const double *B, double *out) {
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            out[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
}
static inline void cross(const double *a, const double *b, double *out) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* LU with partial pivoting of the n x n matrix A (row-major, leading dimension ld), in
 * place; piv[k] the row swapped with k. 0 on success, -1 on an exactly zero or non-finite
 * pivot. *sign: the sign of det A. */
static int lu(double *A, int n, int ld, int *piv, int *sign) {
    int s = 1;
    for (int k = 0; k < n; k++) {
        int p = k;
        double best = fabs(A[k * ld + k]);
        for (int i = k + 1; i < n; i++) {
            double v = fabs(A[i * ld + k]);
            if (v > best) { best = v; p = i; }
        }
        if (!(best > 0.0) || !isfinite(best)) return -1;
        piv[k] = p;
        if (p != k) {
            for (int c = 0; c < n; c++) { double t = A[k * ld + c]; A[k * ld + c] = A[p * ld + c]; A[p * ld + c] = t; }
            s = -s;
        }
        double d = A[k * ld + k];
        if (d < 0.0) s = -s;
        for (int i = k + 1; i < n; i++) {
            double f = A[i * ld + k] / d;
            A[i * ld + k] = f;
            if (f != 0.0)
                for (int c = k + 1; c < n; c++) A[i * ld + c] -= f * A[k * ld + c];
        }
    }
    *sign = s;
    return 0;
}

static void lu_solve(const double *LU, int n, int ld, const int *piv, double *b) {
    for (int k = 0; k < n; k++) {
        int p = piv[k];
        if (p != k) { double t = b[k]; b[k] = b[p]; b[p] = t; }
    }
    for (int i = 1; i < n; i++) {
        double s = b[i];
        for (int c = 0; c < i; c++) s -= LU[i * ld + c] * b[c];
        b[i] = s;
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int c = i + 1; c < n; c++) s -= LU[i * ld + c] * b[c];
        b[i] = s / LU[i * ld + i];
    }
}

/* ---- kinematics ------------------------------------------------------------------- */
typedef struct {
    double R[MAXJ][9], p[MAXJ][3];
    double w[MAXJ][3]; /* world axis of each joint */
    double c1Mc2_R[MAXC][9], c1Mc2_p[MAXC][3]; /* per '6d' closure (its first slot): closures6 */
} Kin;

static void closures6(const Plan *P, Kin *K, double *r, double (*J)[MAXV]);

/* The work buffers of one call (on the heap: see the header). */
typedef struct {
    Kin K;
    double r[3 * MAXC], J[3 * MAXC][MAXV], Jf[3][MAXV];
    double F[MAXR], G[MAXR * MAXV], A[MAXR * MAXV];
    double Fn[MAXR], Gn[MAXR * MAXV]; /* forward_solve's trial point */
    int piv[MAXR];
} Work;

static void forward_kinematics(const Plan *P, const double *q, Kin *K) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(K->R[0], I, sizeof I);
    K->p[0][0] = K->p[0][1] = K->p[0][2] = 0.0;
    for (int j = 1; j < P->nj; j++) {
        const double *a = P->ax[j];
        double lR[9], lp[3]; /* liMi = jointPlacement * M_j(q) */
        double v = q[P->iq[j]];
        if (P->type[j] == 0) {
            double s = sin(v), c = cos(v), Rj[9];
            if (a[0] == 1.0 && a[1] == 0.0 && a[2] == 0.0) {
                double M[9] = {1, 0, 0, 0, c, -s, 0, s, c};
                memcpy(Rj, M, sizeof M);
            } else if (a[0] == 0.0 && a[1] == 1.0 && a[2] == 0.0) {
                double M[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
                memcpy(Rj, M, sizeof M);
            } else if (a[0] == 0.0 && a[1] == 0.0 && a[2] == 1.0) {
                double M[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
                memcpy(Rj, M, sizeof M);
            } else { /* Rodrigues: I + s [a]x + (1 - c) [a]x^2 */
                double t = 1.0 - c, x = a[0], y = a[1], z = a[2];
                double M[9] = {c + t * x * x,     t * x * y - s * z, t * x * z + s * y,
                               t * x * y + s * z, c + t * y * y,     t * y * z - s * x,
                               t * x * z - s * y, t * y * z + s * x, c + t * z * z};
                memcpy(Rj, M, sizeof M);
            }
            matmul(P->P_R[j], Rj, lR);
            memcpy(lp, P->P_p[j], sizeof lp);
        } else {
            double d[3] = {a[0] * v, a[1] * v, a[2] * v}, e[3];
            memcpy(lR, P->P_R[j], sizeof lR);
            matvec(P->P_R[j], d, e);
            lp[0] = P->P_p[j][0] + e[0];
            lp[1] = P->P_p[j][1] + e[1];
            lp[2] = P->P_p[j][2] + e[2];
        }
        int pa = P->parent[j];
        double e[3];
        matmul(K->R[pa], lR, K->R[j]);
        matvec(K->R[pa], lp, e);
        K->p[j][0] = K->p[pa][0] + e[0];
        K->p[j][1] = K->p[pa][1] + e[1];
        K->p[j][2] = K->p[pa][2] + e[2];
        matvec(K->R[j], a, K->w[j]);
    }
}

/* Column i (velocity index) of the world point Jacobian of point x on joint k, added with
 * factor f to col (3). */
static inline void point_col(const Plan *P, const Kin *K, int j, const double *x, double f, double *col) {
    double c[3];
    if (P->type[j] == 0) {
        double d[3] = {x[0] - K->p[j][0], x[1] - K->p[j][1], x[2] - K->p[j][2]};
        cross(K->w[j], d, c);
    } else {
        c[0] = K->w[j][0]; c[1] = K->w[j][1]; c[2] = K->w[j][2];
    }
    col[0] += f * c[0]; col[1] += f * c[1]; col[2] += f * c[2];
}

/* F (nc + nt) and G ((nc + nt) x nv, row-major) at q, rows [live; task; zero]. */
static void evaluate(const Plan *P, const double *q, const double *target, double *F, double *G, Work *W) {
    Kin *Kp = &W->K;
    forward_kinematics(P, q, Kp);
    int nv = P->nv;
    double *r = W->r, (*J)[MAXV] = W->J, (*Jf)[MAXV] = W->Jf;
    for (int k = 0; k < P->nc; k++) {
        if (P->kind[k]) continue; /* the slots of a '6d' closure: closures6 */
        int a = P->j1[k], b = P->j2[k];
        double R1[9], p1[3], p2[3], e[3], d[3];
        matmul(Kp->R[a], P->c1_R[k], R1);
        matvec(Kp->R[a], P->c1_p[k], e);
        p1[0] = Kp->p[a][0] + e[0]; p1[1] = Kp->p[a][1] + e[1]; p1[2] = Kp->p[a][2] + e[2];
        matvec(Kp->R[b], P->c2_p[k], e);
        p2[0] = Kp->p[b][0] + e[0]; p2[1] = Kp->p[b][1] + e[1]; p2[2] = Kp->p[b][2] + e[2];
        d[0] = p2[0] - p1[0]; d[1] = p2[1] - p1[1]; d[2] = p2[2] - p1[2];
        matTvec(R1, d, &r[3 * k]);
        for (int i = 0; i < nv; i++) J[3 * k][i] = J[3 * k + 1][i] = J[3 * k + 2][i] = 0.0;
        /* support of joint2: + dp2; support of joint1: - dp1 - w x d */
        for (int j = b; j > 0; j = P->parent[j]) {
            double col[3] = {0, 0, 0}, o[3];
            point_col(P, Kp, j, p2, 1.0, col);
            matTvec(R1, col, o);
            int i = P->iq[j];
            J[3 * k][i] += o[0]; J[3 * k + 1][i] += o[1]; J[3 * k + 2][i] += o[2];
        }
        for (int j = a; j > 0; j = P->parent[j]) {
            double col[3] = {0, 0, 0}, o[3];
            point_col(P, Kp, j, p1, -1.0, col);
            if (P->type[j] == 0) {
                double wd[3];
                cross(Kp->w[j], d, wd);
                col[0] -= wd[0]; col[1] -= wd[1]; col[2] -= wd[2];
            }
            matTvec(R1, col, o);
            int i = P->iq[j];
            J[3 * k][i] += o[0]; J[3 * k + 1][i] += o[1]; J[3 * k + 2][i] += o[2];
        }
    }
    if (P->n6) closures6(P, Kp, r, J);
    /* the task point */
    int f = P->fj;
    double pf[3], e[3];
    matvec(Kp->R[f], P->f_p, e);
    pf[0] = Kp->p[f][0] + e[0]; pf[1] = Kp->p[f][1] + e[1]; pf[2] = Kp->p[f][2] + e[2];
    for (int i = 0; i < nv; i++) Jf[0][i] = Jf[1][i] = Jf[2][i] = 0.0;
    for (int j = f; j > 0; j = P->parent[j]) {
        double col[3] = {0, 0, 0};
        point_col(P, Kp, j, pf, 1.0, col);
        int i = P->iq[j];
        Jf[0][i] += col[0]; Jf[1][i] += col[1]; Jf[2][i] += col[2];
    }
    int row = 0;
    for (int k = 0; k < P->ncl; k++, row++) {
        F[row] = r[P->live[k]];
        memcpy(&G[row * nv], J[P->live[k]], sizeof(double) * nv);
    }
    for (int k = 0; k < P->nt; k++, row++) {
        F[row] = pf[P->axis_t[k]] - target[k];
        memcpy(&G[row * nv], Jf[P->axis_t[k]], sizeof(double) * nv);
    }
    for (int k = 0; k < P->nzero; k++, row++) {
        F[row] = r[P->zero[k]];
        memcpy(&G[row * nv], J[P->zero[k]], sizeof(double) * nv);
    }
}

static double maxabs(const double *v, int n) {
    double m = 0.0;
    for (int i = 0; i < n; i++) {
        double a = fabs(v[i]);
        if (!(a <= m)) m = a; /* NaN propagates */
    }
    return m;
}

/* Signs of the mode determinants at G: 0 when a system is exactly singular. */
static int mode_signs(const Plan *P, const double *G, int *sp, int *sa, Work *W) {
    int nv = P->nv, *piv = W->piv;
    double *A = W->A;
    *sp = *sa = 1;
    if (P->square_pas) {
        int n = P->ncl;
        for (int r = 0; r < n; r++)
            for (int c = 0; c < n; c++) A[r * n + c] = G[r * nv + P->pas[c]];
        if (lu(A, n, n, piv, sp)) return -1;
    }
    if (P->square_all) {
        int n = P->ncl + P->nt;
        memcpy(A, G, sizeof(double) * n * nv);
        if (lu(A, n, nv, piv, sa)) return -1;
    }
    return 0;
}

static int solve(const Plan *P, const double *q0, const double *target, double tol, double *q, int *evals, Work *W) {
    int nv = P->nv, nrow = 3 * P->nc + P->nt, live = P->ncl + P->nt;
    double *F = W->F, *G = W->G;
    memcpy(q, q0, sizeof(double) * nv);
    evaluate(P, q, target, F, G, W);
    *evals = 1;
    for (int k = 0; k < P->ncl; k++)
        if (!(fabs(F[k]) <= P->accept_tol)) return UNCLOSED;
    for (int k = live; k < nrow; k++)
        if (!(fabs(F[k]) <= P->accept_tol)) return UNCLOSED;
    int sp0, sa0;
    if (mode_signs(P, G, &sp0, &sa0, W)) return MODE;
    double prev = INFINITY;
    int converged = 0;
    for (int it = 0; it < P->newton_iter; it++) {
        if (maxabs(F, nrow) <= tol) { converged = 1; break; }
        for (int k = live * nv; k < nrow * nv; k++)
            if (G[k] != 0.0) return STEP; /* a structurally zero row that is not: the general step */
        double *A = W->A, dq[MAXV];
        int *piv = W->piv, s;
        memcpy(A, G, sizeof(double) * live * nv);
        if (lu(A, live, nv, piv, &s)) return STEP;
        for (int i = 0; i < live; i++) dq[i] = F[i];
        lu_solve(A, live, nv, piv, dq);
        for (int i = 0; i < live; i++) dq[i] = -dq[i];
        double fmax = maxabs(F, live), res = 0.0;
        for (int r = 0; r < live; r++) {
            double s2 = F[r];
            for (int c = 0; c < nv; c++) s2 += G[r * nv + c] * dq[c];
            double a = fabs(s2);
            if (!(a <= res)) res = a;
        }
        if (!(res <= 1e-6 * (fmax > 1e-300 ? fmax : 1e-300))) return STEP;
        double big = maxabs(dq, nv);
        if (big > P->max_step) {
            double c = P->max_step / big;
            for (int i = 0; i < nv; i++) dq[i] *= c;
            big = maxabs(dq, nv);
        }
        if (big > P->contraction * prev && big > 1e3 * tol) return NOT_CONVERGED;
        prev = big;
        for (int i = 0; i < nv; i++) q[i] += dq[i];
        evaluate(P, q, target, F, G, W);
        (*evals)++;
    }
    if (!converged && !(maxabs(F, nrow) <= tol)) return NOT_CONVERGED;
    int sp, sa;
    if (mode_signs(P, G, &sp, &sa, W) || sp != sp0 || sa != sa0) return MODE;
    for (int k = 0; k < P->nlim; k++) {
        double v = q[P->lim_i[k]];
        if (!(P->lim_lo[k] - 1e-9 <= v && v <= P->lim_hi[k] + 1e-9)) return LIMITS;
    }
    return OK;
}

/* The Gauss-Newton step dq (n = npas) of the square passive block of G (the first n rows:
 * the closure rows not structurally zero; the passive columns) for the residual rows F:
 * the LU solve, refused (-1) on an exactly singular block, on pivots below pivot_rtol
 * times the largest, or where dq does not solve the system to 1e-6 |F|. */
static int passive_step(const Plan *P, const double *F, const double *G, double pivot_rtol, double *dq, Work *W) {
    int nv = P->nv, n = P->npas, *piv = W->piv, sg;
    double *A = W->A;
    for (int i = 0; i < n; i++)
        for (int c = 0; c < n; c++) A[i * n + c] = G[i * nv + P->pas[c]];
    if (lu(A, n, n, piv, &sg)) return -1;
    if (pivot_rtol > 0.0) {
        double umax = 0.0, umin = INFINITY;
        for (int i = 0; i < n; i++) {
            double u = fabs(A[i * n + i]);
            if (u > umax) umax = u;
            if (u < umin) umin = u;
        }
        if (!(umin > pivot_rtol * umax)) return -1;
    }
    for (int i = 0; i < n; i++) dq[i] = F[i];
    lu_solve(A, n, n, piv, dq);
    for (int i = 0; i < n; i++) dq[i] = -dq[i];
    double fmax = maxabs(F, n), res = 0.0;
    for (int i = 0; i < n; i++) {
        double s2 = F[i];
        for (int c = 0; c < n; c++) s2 += G[i * nv + P->pas[c]] * dq[c];
        if (!(fabs(s2) <= res)) res = fabs(s2);
    }
    return res <= 1e-6 * (fmax > 1e-300 ? fmax : 1e-300) ? 0 : -1;
}

/* The sign of det(passive block of G) in *sign; -1 where it is exactly singular. */
static int passive_sign(const Plan *P, const double *G, int *sign, Work *W) {
    int nv = P->nv, n = P->npas, *piv = W->piv;
    double *A = W->A;
    for (int i = 0; i < n; i++)
        for (int c = 0; c < n; c++) A[i * n + c] = G[i * nv + P->pas[c]];
    return lu(A, n, n, piv, sign);
}

/* |r|^2 of the closure rows F (live rows first, then the structurally zero ones), the
 * rows put into r in the closures' stacked order, the order of the sum. */
static double stacked_norm2(const Plan *P, const double *F, double *r) {
    int nrow = 3 * P->nc;
    for (int k = 0; k < P->ncl; k++) r[P->live[k]] = F[k];
    for (int k = 0; k < P->nzero; k++) r[P->zero[k]] = F[P->ncl + k];
    double f2 = 0.0;
    for (int k = 0; k < nrow; k++) f2 += r[k] * r[k];
    return f2;
}

/* The trial point of the passive step dq (scaled down to max_step per coordinate):
 * qn = q + dq, evaluated into W->Fn, W->Gn; returns |r|^2 there (stacked_norm2), or -1
 * when the step is not finite (nothing evaluated). */
static double trial_step(const Plan *P, const double *q, double *dq, const double *target, double *qn, double *r,
                         int *evals, Work *W) {
    int n = P->npas;
    double big = maxabs(dq, n);
    if (!(big <= P->max_step)) {
        if (!isfinite(big)) return -1.0;
        double c = P->max_step / big;
        for (int i = 0; i < n; i++) dq[i] *= c;
    }
    memcpy(qn, q, sizeof(double) * P->nv);
    for (int i = 0; i < n; i++) qn[P->pas[i]] += dq[i];
    evaluate(P, qn, target, W->Fn, W->Gn, W);
    (*evals)++;
    return stacked_norm2(P, W->Fn, r);
}

/* Forward kinematics (a plan with nt = 0, pas = the passive columns, the limits those of
 * the passive joints): plain Gauss-Newton steps on the passive coordinates from q0 (the
 * actuated values set), each accepted only where |r|^2 decreases; the first lane of
 * pkm.core.forward (lambda = 0), which hands back at the first rejected step, a step it
 * would damp (a first step beyond max_step with more than two passive coordinates), a
 * passive block without a well-conditioned solve, or after `window` iterations. *f2 is
 * |r|^2 over every closure row (in stacked order). */
static int forward_solve(const Plan *P, const double *q0, double tol2, int max_iter, int window, double *q,
                         int *evals, double *f2out, Work *W) {
    int nv = P->nv, n = P->npas, nrow = 3 * P->nc;
    double *F = W->F, *G = W->G, *Fn = W->Fn, *Gn = W->Gn;
    static const double target[3] = {0, 0, 0};
    memcpy(q, q0, sizeof(double) * nv);
    evaluate(P, q, target, F, G, W);
    *evals = 1;
    /* |r|^2 in the stacked order of the closures' rows */
    double r[3 * MAXC];
    double f2 = stacked_norm2(P, F, r);
    int lane_end = max_iter < window ? max_iter : window;
    for (int it = 0; it < lane_end; it++) {
        if (f2 <= tol2) break;
        for (int k = P->ncl * nv; k < nrow * nv; k++)
            if (G[k] != 0.0) { *f2out = f2; return STEP; } /* NaN included */
        double dq[MAXV];
        if (n == 2) { /* pkm.core.forward._gn2, the same formula */
            double a = G[P->pas[0]], b = G[P->pas[1]], c = G[nv + P->pas[0]], d = G[nv + P->pas[1]];
            double e0 = F[0], e1 = F[1];
            double det = a * d - b * c, fro = a * a + b * b + c * c + d * d;
            if (!(fabs(det) > 1e-10 * fro)) { *f2out = f2; return STEP; }
            dq[0] = (b * e1 - d * e0) / det;
            dq[1] = (c * e0 - a * e1) / det;
        } else {
            if (passive_step(P, F, G, 1e-8, dq, W)) { *f2out = f2; return STEP; }
            if (it == 0 && maxabs(dq, n) > P->max_step) { *f2out = f2; return STEP; } /* Python damps it */
        }
        double qn[MAXV];
        double fn = trial_step(P, q, dq, target, qn, r, evals, W);
        if (fn < 0.0) { *f2out = f2; return STEP; }
        if (!(fn < f2)) { *f2out = f2; return NOT_CONVERGED; } /* rejected: the damped loop decides */
        memcpy(q, qn, sizeof(double) * nv);
        memcpy(F, Fn, sizeof(double) * nrow);
        memcpy(G, Gn, sizeof(double) * nrow * nv);
        f2 = fn;
    }
    *f2out = f2;
    if (!(f2 <= tol2)) return NOT_CONVERGED;
    for (int k = 0; k < P->nlim; k++) {
        double v = q[P->lim_i[k]];
        if (!(P->lim_lo[k] - 1e-9 <= v && v <= P->lim_hi[k] + 1e-9)) return LIMITS;
    }
    return OK;
}

/* The first attempt of pkm.core.home.follow (forward kinematics on home's assembly mode):
 * Newton's iteration on the passive coordinates from `trial` (q0 with the actuated values
 * of the end of the segment), each step the LU solve of the square passive block (the
 * closure rows not structurally zero; a structurally zero row not zero in the passive
 * columns hands back), checked to solve it, capped to max_step per coordinate, its
 * Euclidean norm at most `contraction` times the previous one (or <= 1e-9); converged at
 * |r|^2 <= tol^2 with the sign of det(passive block) that of q0. A forward plan. */
static int follow_solve(const Plan *P, const double *q0, const double *trial, double tol, int newton_iter,
                        double contraction, double *q, int *evals, Work *W) {
    int nv = P->nv, n = P->npas, nrow = 3 * P->nc;
    double *F = W->F, *G = W->G;
    int sign0, sg;
    static const double target[3] = {0, 0, 0};
    if (P->six) return STEP; /* home's Newton takes the exact Jacobian of log6: the Python path */
    evaluate(P, q0, target, F, G, W);
    if (passive_sign(P, G, &sign0, W)) return MODE;
    memcpy(q, trial, sizeof(double) * nv);
    evaluate(P, q, target, F, G, W);
    *evals = 2;
    double prev = -1.0, tol2 = tol * tol;
    int converged = 0;
    for (int it = 0; it < newton_iter; it++) {
        double f2 = 0.0;
        for (int k = 0; k < nrow; k++) f2 += F[k] * F[k];
        if (f2 <= tol2) { converged = 1; break; }
        for (int k = P->ncl; k < nrow; k++)
            for (int c = 0; c < n; c++)
                if (G[k * nv + P->pas[c]] != 0.0) return STEP;
        double dq[MAXV];
        if (passive_step(P, F, G, 0.0, dq, W)) return STEP;
        double big = maxabs(dq, n);
        if (big > P->max_step) {
            double c = P->max_step / big;
            for (int i = 0; i < n; i++) dq[i] *= c;
        }
        double nn = 0.0;
        for (int i = 0; i < n; i++) nn += dq[i] * dq[i];
        nn = sqrt(nn);
        if (!isfinite(nn)) return STEP;
        if (prev >= 0.0 && nn > contraction * prev && nn > 1e-9) return NOT_CONVERGED;
        prev = nn;
        for (int i = 0; i < n; i++) q[P->pas[i]] += dq[i];
        evaluate(P, q, target, F, G, W);
        (*evals)++;
    }
    if (!converged) {
        double f2 = 0.0;
        for (int k = 0; k < nrow; k++) f2 += F[k] * F[k];
        if (!(f2 <= tol2)) return NOT_CONVERGED;
    }
    if (passive_sign(P, G, &sg, W) || sg != sign0) return MODE;
    return OK;
}

/* ---- '6d' closures and wide passive blocks (make_plan6, forward6_solve) --------------
 *
 * The '6d' residual is Pinocchio 4.1's FrameAnchorConstraintModel.calc: log6(c1Mc2), the
 * linear part first, c1Mc2 = oMc1^-1 oMc2 (oMc1 = oMi[joint1] joint1_placement, the same
 * for c2), log6 and log3 as pinocchio/src/spatial/log.hxx computes them (the rotation
 * renormalized for log3, its Taylor branches at tr >= 3 - eps^(1/3), the axis from the
 * diagonal near pi). Its Jacobian is FrameAnchorConstraintModel.jacobian's: column i of a
 * joint supporting exactly one of joint1, joint2 is -+ oMc1^-1 . (the joint's world motion
 * subspace), i.e. [R1^T (v - p1 x w); R1^T w] with v = p_j x w (revolute; w the world
 * axis) or v = the world axis, w = 0 (prismatic), minus for joint1's side; zero where a
 * joint supports both. That Jacobian is d(log6)/dq only at closure: pkm.core.forward's
 * steps take the exact one, Jlog6(c2Mc1) times it (pinocchio::Jlog6, log.hxx), above
 * |r|^2 = exact_above, and so does forward6_solve (exact6). */
static void unskew(const double *M, double *v) {
    v[0] = 0.5 * (M[7] - M[5]);
    v[1] = 0.5 * (M[2] - M[6]);
    v[2] = 0.5 * (M[3] - M[1]);
}

/* pinocchio::internal::compute_theta_axis<i0> on the renormalized rotation Rn. */
static void theta_axis(int i0, double val, const double *Rn, double *angle, double *axis) {
    const double eps = 2.220446049250313e-16;
    int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;
#define RC(r, c) Rn[3 * (r) + (c)]
    double s = sqrt(val + eps + eps * eps) * (RC(i2, i1) >= RC(i1, i2) ? 1.0 : -1.0);
    axis[i0] = s / 2.0;
    axis[i1] = 1.0 / (2.0 * s) * (RC(i1, i0) + RC(i0, i1));
    axis[i2] = 1.0 / (2.0 * s) * (RC(i2, i0) + RC(i0, i2));
    double w = 1.0 / (2.0 * s) * (RC(i2, i1) - RC(i1, i2));
#undef RC
    double nrm = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    *angle = 2.0 * atan2(nrm, w);
    axis[0] /= nrm; axis[1] /= nrm; axis[2] /= nrm;
}

/* pinocchio::log3(R, theta): the angle-axis vector w and the angle theta. */
static void log3(const double *R, double prec, double *theta, double *w) {
    const double eps = 2.220446049250313e-16, pi = 3.14159265358979323846;
    double c0[3] = {R[0], R[3], R[6]}, c1[3] = {R[1], R[4], R[7]}, c2[3], Rn[9];
    double n0 = sqrt(c0[0] * c0[0] + c0[1] * c0[1] + c0[2] * c0[2]);
    double n1 = sqrt(c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2]);
    for (int i = 0; i < 3; i++) { c0[i] /= n0; c1[i] /= n1; }
    cross(c0, c1, c2);
    cross(c1, c2, c0);
    for (int i = 0; i < 3; i++) { Rn[3 * i] = c0[i]; Rn[3 * i + 1] = c1[i]; Rn[3 * i + 2] = c2[i]; }
    double tr = Rn[0] + Rn[4] + Rn[8];
    double cosv = (tr - 1.0) / 2.0;
    double acos_exp = sqrt(2.0 * (1.0 - cosv) + eps * eps);
    double nominal = tr <= 3.0 - prec ? (tr >= -1.0 + prec ? acos(cosv) : pi - acos_exp) : acos_exp;
    double as[3];
    unskew(Rn, as);
    if (cosv >= -1.0 + prec) {
        double n2 = as[0] * as[0] + as[1] * as[1] + as[2] * as[2];
        double t = nominal >= prec ? nominal / sin(nominal) : 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0;
        *theta = nominal;
        for (int i = 0; i < 3; i++) w[i] = t * as[i];
        return;
    }
    double val[3], th[3], ax[3][3];
    for (int i = 0; i < 3; i++) val[i] = 2.0 * Rn[4 * i] - tr + 1.0;
    for (int i = 0; i < 3; i++) theta_axis(i, val[i], Rn, &th[i], ax[i]);
    int k = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);
    *theta = th[k];
    for (int i = 0; i < 3; i++) w[i] = th[k] * ax[k][i];
}

/* pinocchio::log6(M) of M = (R, p): out = [linear; angular]. */
static void log6(const double *R, const double *p, double prec, double *out) {
    double as[3], w[3], theta, wxp[3];
    unskew(R, as);
    double t2 = as[0] * as[0] + as[1] * as[1] + as[2] * as[2];
    double tr = R[0] + R[4] + R[8];
    log3(R, prec, &theta, w);
    double st = sin(theta), ct = cos(theta), alpha, beta;
    if (tr >= 3.0 - prec) {
        alpha = 1.0 - t2 / 12.0 - t2 * t2 / 720.0;
        beta = 1.0 / 12.0 + t2 / 720.0;
    } else {
        alpha = theta * st / (2.0 * (1.0 - ct));
        beta = 1.0 / (theta * theta) - st / (2.0 * theta * (1.0 - ct));
    }
    cross(w, p, wxp);
    double wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2];
    for (int i = 0; i < 3; i++) {
        out[i] = alpha * p[i] - 0.5 * wxp[i] + (beta * wp) * w[i];
        out[3 + i] = w[i];
    }
}

/* The rows (six per '6d' closure, at its first slot's rows) of r and J (nv columns). */
static void closures6(const Plan *P, Kin *K, double *r, double (*J)[MAXV]) {
    int nv = P->nv;
    for (int k = 0; k < P->nc; k++) {
        if (P->kind[k] != 1) continue;
        int a = P->j1[k], b = P->j2[k], o = 3 * k;
        double R1[9], R2[9], p1[3], p2[3], e[3], d[3], R[9], p[3];
        matmul(K->R[a], P->c1_R[k], R1);
        matvec(K->R[a], P->c1_p[k], e);
        p1[0] = K->p[a][0] + e[0]; p1[1] = K->p[a][1] + e[1]; p1[2] = K->p[a][2] + e[2];
        matmul(K->R[b], P->c2_R[k], R2);
        matvec(K->R[b], P->c2_p[k], e);
        p2[0] = K->p[b][0] + e[0]; p2[1] = K->p[b][1] + e[1]; p2[2] = K->p[b][2] + e[2];
        for (int i = 0; i < 3; i++) /* R = R1^T R2 */
            for (int c = 0; c < 3; c++) R[3 * i + c] = R1[i] * R2[c] + R1[3 + i] * R2[3 + c] + R1[6 + i] * R2[6 + c];
        d[0] = p2[0] - p1[0]; d[1] = p2[1] - p1[1]; d[2] = p2[2] - p1[2];
        matTvec(R1, d, p);
        memcpy(K->c1Mc2_R[k], R, sizeof R);
        memcpy(K->c1Mc2_p[k], p, sizeof p);
        log6(R, p, P->prec2, &r[o]);
        for (int row = 0; row < 6; row++)
            for (int i = 0; i < nv; i++) J[o + row][i] = 0.0;
        unsigned char side[MAXJ] = {0}; /* 1: supports joint1 only, 2: joint2 only, 3: both */
        for (int j = a; j > 0; j = P->parent[j]) side[j] |= 1;
        for (int j = b; j > 0; j = P->parent[j]) side[j] |= 2;
        for (int pass = 0; pass < 2; pass++) {
            for (int j = pass ? b : a; j > 0; j = P->parent[j]) {
                if (side[j] == 3) continue;
                const double *w = K->w[j];
                double v[3], lin[3], ang[3], f = pass ? 1.0 : -1.0;
                if (P->type[j] == 0) {
                    double t[3];
                    cross(K->p[j], w, v);
                    cross(p1, w, t);
                    v[0] -= t[0]; v[1] -= t[1]; v[2] -= t[2];
                    matTvec(R1, v, lin);
                    matTvec(R1, w, ang);
                } else {
                    matTvec(R1, w, lin);
                    ang[0] = ang[1] = ang[2] = 0.0;
                }
                int i = P->iq[j];
                for (int c = 0; c < 3; c++) {
                    J[o + c][i] = f * lin[c];
                    J[o + 3 + c][i] = f * ang[c];
                }
            }
        }
    }
}

/* pinocchio::Jlog3(theta, w) (3 x 3, row-major). */
static void jlog3(double theta, const double *w, double prec3, double *A) {
    double st = sin(theta), ct = cos(theta);
    double st_1mct = st / (1.0 - ct);
    double alpha = theta < prec3 ? 1.0 / 12.0 + theta * theta / 720.0 : 1.0 / (theta * theta) - st_1mct / (2.0 * theta);
    double diag = theta < prec3 ? 0.5 * (2.0 - theta * theta / 6.0) : 0.5 * (theta * st_1mct);
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < 3; c++) A[3 * i + c] = alpha * w[i] * w[c];
    for (int i = 0; i < 3; i++) A[4 * i] += diag;
    double h[3] = {0.5 * w[0], 0.5 * w[1], 0.5 * w[2]};
    A[1] -= h[2]; A[2] += h[1]; A[3] += h[2]; A[5] -= h[0]; A[6] -= h[1]; A[7] += h[0];
}

/* pinocchio::Jlog6(M) of M = (R, p) (6 x 6, row-major). */
static void jlog6(const double *R, const double *p, double prec2, double prec3, double *L) {
    double w[3], t, A[9], C[9], B[9];
    log3(R, prec2, &t, w);
    jlog3(t, w, prec3, A);
    double t2 = t * t, tinv = 1.0 / t, t2inv = tinv * tinv;
    double st = sin(t), ct = cos(t);
    double inv_2_2ct = 1.0 / (2.0 * (1.0 - ct));
    double beta = t < prec3 ? 1.0 / 12.0 + t2 / 720.0 : t2inv - st * tinv * inv_2_2ct;
    double bdot = t < prec3 ? 1.0 / 360.0 : -2.0 * t2inv * t2inv + (1.0 + st * tinv) * t2inv * inv_2_2ct;
    double wTp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2], v3[3];
    for (int i = 0; i < 3; i++) v3[i] = (bdot * wTp) * w[i] - (t2 * bdot + 2.0 * beta) * p[i];
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < 3; c++) C[3 * i + c] = v3[i] * w[c] + beta * w[i] * p[c];
    for (int i = 0; i < 3; i++) C[4 * i] += wTp * beta;
    double h[3] = {0.5 * p[0], 0.5 * p[1], 0.5 * p[2]};
    C[1] -= h[2]; C[2] += h[1]; C[3] += h[2]; C[5] -= h[0]; C[6] -= h[1]; C[7] += h[0];
    matmul(C, A, B);
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < 3; c++) {
            L[6 * i + c] = A[3 * i + c];
            L[6 * i + 3 + c] = B[3 * i + c];
            L[6 * (3 + i) + c] = 0.0;
            L[6 * (3 + i) + 3 + c] = A[3 * i + c];
        }
}

/* The exact derivative of the '6d' rows of G (rows [live; zero], nv columns), as
 * pkm.core.forward._fill takes it above exact_above: Jlog6(c2Mc1) times the constraint
 * Jacobian's six rows of each '6d' closure (c1Mc2 from the evaluate that wrote G). */
static void exact6(const Plan *P, double *G, const Kin *K) {
    int nv = P->nv;
    for (int k = 0; k < P->nc; k++) {
        if (P->kind[k] != 1) continue;
        const double *R = K->c1Mc2_R[k], *p = K->c1Mc2_p[k];
        double Ri[9], pi[3], L[36], old[6][MAXV];
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++) Ri[3 * i + c] = R[3 * c + i];
        matvec(Ri, p, pi);
        pi[0] = -pi[0]; pi[1] = -pi[1]; pi[2] = -pi[2];
        jlog6(Ri, pi, P->prec2, P->prec3, L);
        for (int i = 0; i < 6; i++) memcpy(old[i], &G[P->pos[3 * k + i] * nv], sizeof(double) * nv);
        for (int i = 0; i < 6; i++) {
            double *row = &G[P->pos[3 * k + i] * nv];
            for (int c = 0; c < nv; c++) {
                double s2 = 0.0;
                for (int j = 0; j < 6; j++) s2 += L[6 * i + j] * old[j][c];
                row[c] = s2;
            }
        }
    }
}

/* The lambda = 0 step of pkm.core.constraints.gram_solve on the passive block Jp of G (its
 * first m = ncl rows: the closure rows not structurally zero; the passive columns) for
 * the rows F: m = n, the LU solve of Jp; m < n, the minimum-norm step Jp^T (Jp Jp^T)^-1 F
 * (an LU of the Gram matrix). Refused (-1) where Python takes the SVD instead: |Jp|_F = 0,
 * an exactly singular or non-finite solve, or |x|^2 rank_rtol^2 |Jp|_F^2 > b2 m (b2 =
 * |F|^2). dq = -x. */
static int gram_step(const Plan *P, const double *F, const double *G, double b2, double *dq, Work *W) {
    int nv = P->nv, n = P->npas, m = P->ncl, *piv = W->piv, sg;
    double *A = W->A, *Jp = &W->J[0][0], y[MAXR], x[MAXV], scale = 0.0, x2 = 0.0;
    /* Jp (m x n, row-major) in W->J: evaluate's scratch, free until its next call */
    for (int i = 0; i < m; i++)
        for (int c = 0; c < n; c++) Jp[i * n + c] = G[i * nv + P->pas[c]];
    if (m == n) {
        memcpy(A, Jp, sizeof(double) * n * n);
        for (int k = 0; k < n * n; k++) scale += Jp[k] * Jp[k];
    } else {
        for (int i = 0; i < m; i++)
            for (int k = 0; k <= i; k++) { /* four partial sums: not one chain of dependent additions */
                const double *a = &Jp[i * n], *b = &Jp[k * n];
                double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
                int c = 0;
                for (; c + 4 <= n; c += 4) {
                    s0 += a[c] * b[c]; s1 += a[c + 1] * b[c + 1]; s2 += a[c + 2] * b[c + 2]; s3 += a[c + 3] * b[c + 3];
                }
                for (; c < n; c++) s0 += a[c] * b[c];
                A[i * m + k] = A[k * m + i] = (s0 + s1) + (s2 + s3);
            }
        for (int i = 0; i < m; i++) scale += A[i * m + i];
    }
    if (!(scale > 0.0) || lu(A, m, m, piv, &sg)) return -1;
    for (int i = 0; i < m; i++) y[i] = F[i];
    lu_solve(A, m, m, piv, y);
    if (m == n) {
        memcpy(x, y, sizeof(double) * n);
    } else { /* x = Jp^T y */
        for (int c = 0; c < n; c++) x[c] = 0.0;
        for (int i = 0; i < m; i++)
            for (int c = 0; c < n; c++) x[c] += Jp[i * n + c] * y[i];
    }
    for (int c = 0; c < n; c++) {
        dq[c] = -x[c];
        x2 += x[c] * x[c];
    }
    if (!isfinite(x2) || x2 * P->rank_rtol2 * scale > b2 * m) return -1;
    return 0;
}

/* forward_solve for the plans of make_plan6 ('6d' closures; a passive block square or
 * wide, ncl <= npas): the lambda = 0 steps of pkm.core.forward._attempt, each accepted only
 * where |r|^2 decreases, on the exact Jacobian of the '6d' rows where |r|^2 > exact_above
 * (exact6): the 2 x 2 closed form (_gn2) where there are two passive coordinates and two
 * rows (the others exactly zero), else gram_step on the rows not structurally zero;
 * handed back at the first rejected step, a structurally zero row not zero to zero_tol
 * (pkm.core.constraints.zero_rows_vanish), a step Python would take by the SVD or damp (a
 * first step beyond max_step), or after `window` iterations. *f2out is |r|^2 over every
 * row. */
static int forward6_solve(const Plan *P, const double *q0, double tol2, int max_iter, int window, double *q,
                          int *evals, double *f2out, Work *W) {
    int nv = P->nv, n = P->npas, m = P->ncl, nrow = 3 * P->nc;
    double *F = W->F, *G = W->G, *Fn = W->Fn, *Gn = W->Gn;
    static const double target[3] = {0, 0, 0};
    memcpy(q, q0, sizeof(double) * nv);
    evaluate(P, q, target, F, G, W);
    *evals = 1;
    double r[3 * MAXC];
    double f2 = stacked_norm2(P, F, r);
    if (P->n6 && f2 > P->exact_above) exact6(P, G, &W->K);
    int lane_end = max_iter < window ? max_iter : window, code = NOT_CONVERGED;
    for (int it = 0; it < lane_end; it++) {
        if (f2 <= tol2) break;
        code = STEP;
        int exact_zero = 1; /* the structurally zero rows: exactly zero, or within zero_tol (else the SVD) */
        for (int k = m * nv; k < nrow * nv; k++) {
            double z = fabs(G[k]);
            if (!(z <= P->zero_tol)) goto out; /* NaN included */
            if (z != 0.0) exact_zero = 0;
        }
        double dq[MAXV];
        int closed_form = 0;
        if (n == 2 && m == 2 && exact_zero) { /* pkm.core.forward._gn2 (robot._block2: other rows exactly 0) */
            double a = G[P->pas[0]], b = G[P->pas[1]], c = G[nv + P->pas[0]], d = G[nv + P->pas[1]];
            double det = a * d - b * c, fro = a * a + b * b + c * c + d * d;
            if (fabs(det) > 1e-10 * fro) {
                dq[0] = (b * F[1] - d * F[0]) / det;
                dq[1] = (c * F[0] - a * F[1]) / det;
                closed_form = 1;
            }
        }
        if (!closed_form) {
            double b2 = 0.0;
            for (int k = 0; k < m; k++) b2 += F[k] * F[k];
            if (gram_step(P, F, G, b2, dq, W)) goto out;
            if (it == 0 && maxabs(dq, n) > P->max_step) goto out; /* Python damps it */
        }
        double qn[MAXV];
        double fn = trial_step(P, q, dq, target, qn, r, evals, W);
        if (fn < 0.0) goto out;
        code = NOT_CONVERGED;
        if (!(fn < f2)) goto out; /* rejected: the damped loop decides */
        if (P->n6 && fn > P->exact_above) exact6(P, Gn, &W->K);
        memcpy(q, qn, sizeof(double) * nv);
        memcpy(F, Fn, sizeof(double) * nrow);
        memcpy(G, Gn, sizeof(double) * nrow * nv);
        f2 = fn;
    }
    code = NOT_CONVERGED;
    if (!(f2 <= tol2)) goto out;
    code = LIMITS;
    for (int k = 0; k < P->nlim; k++) {
        double v = q[P->lim_i[k]];
        if (!(P->lim_lo[k] - 1e-9 <= v && v <= P->lim_hi[k] + 1e-9)) goto out;
    }
    code = OK;
out:
    *f2out = f2;
    return code;
}

/* ---- Python interface ------------------------------------------------------------- */
static void plan_free(PyObject *cap) { free(PyCapsule_GetPointer(cap, CAPSULE)); }

static int get_doubles(PyObject *o, Py_buffer *view, Py_ssize_t n, int writable, const char *what) {
    if (PyObject_GetBuffer(o, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    if (view->itemsize != 8 || view->format == NULL || strcmp(view->format, "d") != 0 ||
        (n >= 0 && view->len != n * 8)) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s: a contiguous float64 array of %zd values expected", what, n);
        return -1;
    }
    return 0;
}

/* A float argument `name` of `fn` (a Python float, an int or an object with __float__):
 * TypeError naming it when it is not a number, ValueError when it is an int beyond the
 * range of a float64 (10**400: OverflowError otherwise). Its value is checked by the caller. */
static int get_float_arg(PyObject *o, const char *fn, const char *name, double *out) {
    double v = PyFloat_AsDouble(o);
    if (v == -1.0 && PyErr_Occurred()) {
        if (PyErr_ExceptionMatches(PyExc_OverflowError)) {
            PyErr_Clear();
            PyErr_Format(PyExc_ValueError, "%s: %s is too large for a float64", fn, name);
        } else if (PyErr_ExceptionMatches(PyExc_TypeError)) {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError, "%s: %s must be a float, got %.100s", fn, name, Py_TYPE(o)->tp_name);
        }
        return -1;
    }
    *out = v;
    return 0;
}

/* An int argument `name` of `fn` (an int or an object with __index__; not a float):
 * TypeError naming it when it is not an int, ValueError when it is beyond the range of
 * a C long (10**30: OverflowError otherwise). Its value is checked by the caller. */
static int get_int_arg(PyObject *o, const char *fn, const char *name, long *out) {
    int over = 0;
    long v = PyLong_AsLongAndOverflow(o, &over);
    if (v == -1 && PyErr_Occurred()) {
        if (PyErr_ExceptionMatches(PyExc_TypeError)) {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError, "%s: %s must be an int, got %.100s", fn, name, Py_TYPE(o)->tp_name);
        }
        return -1;
    }
    if (over) {
        PyErr_Format(PyExc_ValueError, "%s: %s is too large for a C long", fn, name);
        return -1;
    }
    *out = v;
    return 0;
}

#define NEED(cond, msg)                                            \
    do {                                                           \
        if (!(cond)) {                                             \
            PyErr_SetString(PyExc_ValueError, "plan: " msg);       \
            goto fail;                                             \
        }                                                          \
    } while (0)

/* make_plan(ints: bytes of int64, doubles: float64 buffer) -> capsule. Layout: see native.py. */
static PyObject *make_plan(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 2) { PyErr_SetString(PyExc_TypeError, "make_plan(ints, doubles)"); return NULL; }
    Py_buffer bi, bd;
    if (PyObject_GetBuffer(args[0], &bi, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (bi.itemsize != 8 || bi.format == NULL || (strcmp(bi.format, "q") != 0 && strcmp(bi.format, "l") != 0)) {
        PyBuffer_Release(&bi);
        PyErr_SetString(PyExc_ValueError, "plan: ints must be int64");
        return NULL;
    }
    if (get_doubles(args[1], &bd, -1, 0, "plan doubles") < 0) { PyBuffer_Release(&bi); return NULL; }
    const long long *I = (const long long *)bi.buf;
    const double *D = (const double *)bd.buf;
    Py_ssize_t ni = bi.len / 8, nd = bd.len / 8, pi = 0, pd = 0;
    Plan *P = calloc(1, sizeof(Plan));
    if (!P) { PyBuffer_Release(&bi); PyBuffer_Release(&bd); return PyErr_NoMemory(); }
    NEED(ni >= 12, "ints too short");
    for (Py_ssize_t k = 0; k < ni; k++) NEED(I[k] >= 0 && I[k] <= INT_MAX, "ints out of range"); /* no truncation below */
    NEED(I[0] == PLAN_VERSION, "version");
    P->nj = (int)I[1]; P->nv = (int)I[2]; P->nc = (int)I[3]; P->ncl = (int)I[4]; P->nt = (int)I[5];
    P->fj = (int)I[6]; P->npas = (int)I[7]; P->square_pas = (int)I[8]; P->square_all = (int)I[9];
    P->nlim = (int)I[10]; P->newton_iter = (int)I[11];
    pi = 12;
    NEED(P->nj >= 2 && P->nj <= MAXJ, "joints");
    NEED(P->nv >= 1 && P->nv <= MAXV, "coordinates");
    NEED(P->nc >= 1 && P->nc <= MAXC, "closures");
    NEED(P->ncl >= 0 && P->ncl <= 3 * P->nc, "live rows");
    NEED(P->nt >= 0 && P->nt <= 3, "task rows"); /* 0: a forward plan (closures only) */
    NEED(P->fj >= 0 && P->fj < P->nj, "frame joint");
    NEED(P->npas >= 0 && P->npas <= P->nv, "passive columns");
    NEED(!P->square_pas || P->npas == P->ncl, "passive block");
    NEED(P->square_pas == 0 || P->square_pas == 1, "passive block flag");
    NEED(P->square_all == 0 || P->square_all == 1, "square flag");
    NEED(P->nlim >= 0 && P->nlim <= P->nv, "limits");
    NEED(P->newton_iter >= 1 && P->newton_iter <= 1000, "iterations");
    NEED(ni == 12 + 3 * (Py_ssize_t)(P->nj - 1) + 2 * P->nc + P->ncl + P->nt + P->npas + P->nlim, "ints: size");
    NEED(nd == 15 * (Py_ssize_t)(P->nj - 1) + 15 * P->nc + 3 + 2 * P->nlim + 3, "doubles: size");
#define GI() ((int)I[pi++])
#define GD() (D[pd++])
    P->nzero = 3 * P->nc - P->ncl;
    for (int j = 1; j < P->nj; j++) {
        P->parent[j] = GI(); P->type[j] = GI(); P->iq[j] = GI();
        NEED(P->parent[j] >= 0 && P->parent[j] < j, "parent");
        NEED(P->type[j] == 0 || P->type[j] == 1, "joint type");
        NEED(P->iq[j] >= 0 && P->iq[j] < P->nv, "joint index");
    }
    for (int k = 0; k < P->nc; k++) {
        P->j1[k] = GI(); P->j2[k] = GI();
        NEED(P->j1[k] >= 0 && P->j1[k] < P->nj && P->j2[k] >= 0 && P->j2[k] < P->nj, "closure joints");
    }
    int seen[MAXR] = {0};
    for (int k = 0; k < P->ncl; k++) {
        P->live[k] = GI();
        NEED(P->live[k] >= 0 && P->live[k] < 3 * P->nc && !seen[P->live[k]], "live row");
        seen[P->live[k]] = 1;
    }
    for (int k = 0, z = 0; k < 3 * P->nc; k++)
        if (!seen[k]) P->zero[z++] = k;
    for (int k = 0; k < P->nt; k++) {
        P->axis_t[k] = GI();
        NEED(P->axis_t[k] >= 0 && P->axis_t[k] < 3, "task axis");
    }
    for (int k = 0; k < P->npas; k++) {
        P->pas[k] = GI();
        NEED(P->pas[k] >= 0 && P->pas[k] < P->nv, "passive column");
    }
    for (int k = 0; k < P->nlim; k++) {
        P->lim_i[k] = GI();
        NEED(P->lim_i[k] >= 0 && P->lim_i[k] < P->nv, "limit index");
    }
    NEED(pi == ni, "ints too long");
    for (int j = 1; j < P->nj; j++) {
        for (int c = 0; c < 9; c++) P->P_R[j][c] = GD();
        for (int c = 0; c < 3; c++) P->P_p[j][c] = GD();
        for (int c = 0; c < 3; c++) P->ax[j][c] = GD();
    }
    for (int k = 0; k < P->nc; k++) {
        for (int c = 0; c < 9; c++) P->c1_R[k][c] = GD();
        for (int c = 0; c < 3; c++) P->c1_p[k][c] = GD();
        for (int c = 0; c < 3; c++) P->c2_p[k][c] = GD();
    }
    for (int c = 0; c < 3; c++) P->f_p[c] = GD();
    for (int k = 0; k < P->nlim; k++) { P->lim_lo[k] = GD(); P->lim_hi[k] = GD(); }
    P->accept_tol = GD(); P->max_step = GD(); P->contraction = GD();
    NEED(pd == nd, "doubles too long");
    for (Py_ssize_t k = 0; k < nd; k++) NEED(isfinite(D[k]), "non-finite value");
    NEED(P->accept_tol > 0.0 && P->max_step > 0.0 && P->contraction > 0.0, "tolerances");
#undef GI
#undef GD
    PyBuffer_Release(&bi);
    PyBuffer_Release(&bd);
    PyObject *cap = PyCapsule_New(P, CAPSULE, plan_free);
    if (!cap) free(P);
    return cap;
fail:
    free(P);
    PyBuffer_Release(&bi);
    PyBuffer_Release(&bd);
    return NULL;
}

/* make_plan6(ints, doubles, kinds, extra) -> capsule: a forward plan (nt = 0, ncl <= npas)
 * with '6d' closures. ints and doubles as make_plan's, each '6d' closure given as two
 * slots of three rows (both with its joints and placements: c1's rotation and
 * translation, c2's translation); kinds: int64 (nc,), per slot 0 ('3d'), 1 (the first
 * slot of a '6d' closure) or 2 (its second); extra: float64, c2's rotation per slot (9
 * each, row-major; read at the first slot of a '6d' closure), then exact_above (|r|^2,
 * m^2), rank_rtol^2 and zero_tol (pkm.core.constraints.ZERO_ROW_TOL). */
static PyObject *make_plan6(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 4) { PyErr_SetString(PyExc_TypeError, "make_plan6(ints, doubles, kinds, extra)"); return NULL; }
    PyObject *cap = make_plan(self, args, 2);
    if (!cap) return NULL;
    Plan *P = (Plan *)PyCapsule_GetPointer(cap, CAPSULE);
    Py_buffer bk, be;
    if (PyObject_GetBuffer(args[2], &bk, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) { Py_DECREF(cap); return NULL; }
    if (bk.itemsize != 8 || bk.format == NULL || (strcmp(bk.format, "q") != 0 && strcmp(bk.format, "l") != 0) ||
        bk.len != 8 * (Py_ssize_t)P->nc) {
        PyBuffer_Release(&bk);
        Py_DECREF(cap);
        PyErr_SetString(PyExc_ValueError, "plan6: kinds must be int64, one per slot");
        return NULL;
    }
    if (get_doubles(args[3], &be, 9 * (Py_ssize_t)P->nc + 3, 0, "plan6 extra") < 0) {
        PyBuffer_Release(&bk);
        Py_DECREF(cap);
        return NULL;
    }
    const long long *K = (const long long *)bk.buf;
    const double *E = (const double *)be.buf;
    const char *bad = NULL;
    int n6 = 0;
    if (P->nt != 0 || P->ncl > P->npas || P->npas < 1) bad = "plan6: a forward plan (no task rows, ncl <= npas)";
    for (int k = 0; k < P->nc && !bad; k++) {
        long long v = K[k];
        if (v == 1) {
            if (k + 1 >= P->nc || K[k + 1] != 2 || P->j1[k + 1] != P->j1[k] || P->j2[k + 1] != P->j2[k])
                bad = "plan6: a '6d' closure takes two slots of the same joints";
            n6++;
        } else if (v == 2) {
            if (k == 0 || K[k - 1] != 1) bad = "plan6: a second slot without its first";
        } else if (v != 0) {
            bad = "plan6: kinds are 0, 1 or 2";
        }
    }
    for (Py_ssize_t k = 0; k < 9 * (Py_ssize_t)P->nc + 3 && !bad; k++)
        if (!isfinite(E[k])) bad = "plan6: non-finite value";
    if (!bad && !(E[9 * P->nc] > 0.0 && E[9 * P->nc + 1] > 0.0 && E[9 * P->nc + 2] >= 0.0)) bad = "plan6: tolerances";
    if (!bad) {
        for (int k = 0; k < P->nc; k++) {
            P->kind[k] = (int)K[k];
            memcpy(P->c2_R[k], &E[9 * k], sizeof P->c2_R[k]);
        }
        P->n6 = n6;
        for (int k = 0; k < P->ncl; k++) P->pos[P->live[k]] = k;
        for (int k = 0; k < P->nzero; k++) P->pos[P->zero[k]] = P->ncl + k;
        P->exact_above = E[9 * P->nc];
        P->rank_rtol2 = E[9 * P->nc + 1];
        P->zero_tol = E[9 * P->nc + 2];
        P->prec2 = pow(2.220446049250313e-16, 1.0 / 3.0); /* TaylorSeriesExpansion<double>::precision<2>() */
        P->prec3 = pow(2.220446049250313e-16, 1.0 / 4.0); /* precision<3>() */
        P->six = 1;
    }
    PyBuffer_Release(&bk);
    PyBuffer_Release(&be);
    if (bad) {
        Py_DECREF(cap);
        PyErr_SetString(PyExc_ValueError, bad);
        return NULL;
    }
    return cap;
}

/* True when the byte ranges of two buffers overlap. */
static int overlap(const Py_buffer *a, const Py_buffer *b) {
    uintptr_t a0 = (uintptr_t)a->buf, b0 = (uintptr_t)b->buf;
    return a->len > 0 && b->len > 0 && a0 < b0 + (uintptr_t)b->len && b0 < a0 + (uintptr_t)a->len;
}

static const Plan *get_plan(PyObject *o) { return (const Plan *)PyCapsule_GetPointer(o, CAPSULE); }

/* solve(plan, q0, out, target, tol) -> (code, evaluations); out: float64 (nv,), written. */
static PyObject *py_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) { PyErr_SetString(PyExc_TypeError, "solve(plan, q0, out, target, tol)"); return NULL; }
    const Plan *P = get_plan(args[0]);
    if (!P) return NULL;
    double tol;
    if (get_float_arg(args[4], "solve", "tol", &tol) < 0) return NULL;
    Py_buffer bq, bo, bt;
    if (get_doubles(args[1], &bq, P->nv, 0, "q0") < 0) return NULL;
    if (get_doubles(args[2], &bo, P->nv, 1, "out") < 0) { PyBuffer_Release(&bq); return NULL; }
    if (get_doubles(args[3], &bt, P->nt, 0, "target") < 0) {
        PyBuffer_Release(&bq); PyBuffer_Release(&bo); return NULL;
    }
    int evals = 0, code;
    /* a square system only; out (written while q0 and target are read) overlapping neither */
    if (!(tol > 0.0 && isfinite(tol)) || overlap(&bq, &bo) || overlap(&bt, &bo) || P->ncl + P->nt != P->nv)
        code = BAD_INPUT;
    else {
        Work *W = malloc(sizeof(Work));
        if (!W) {
            PyBuffer_Release(&bq); PyBuffer_Release(&bo); PyBuffer_Release(&bt);
            return PyErr_NoMemory();
        }
        code = solve(P, (const double *)bq.buf, (const double *)bt.buf, tol, (double *)bo.buf, &evals, W);
        free(W);
    }
    PyBuffer_Release(&bq); PyBuffer_Release(&bo); PyBuffer_Release(&bt);
    return Py_BuildValue("(ii)", code, evals);
}

/* forward(plan, q0, out, tol2, max_iter, window) -> (code, evaluations, |r|^2); out written. */
static PyObject *py_forward(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 6) { PyErr_SetString(PyExc_TypeError, "forward(plan, q0, out, tol2, max_iter, window)"); return NULL; }
    const Plan *P = get_plan(args[0]);
    if (!P) return NULL;
    double tol2;
    long max_iter, window;
    if (get_float_arg(args[3], "forward", "tol2", &tol2) < 0 ||
        get_int_arg(args[4], "forward", "max_iter", &max_iter) < 0 ||
        get_int_arg(args[5], "forward", "window", &window) < 0)
        return NULL;
    Py_buffer bq, bo;
    if (get_doubles(args[1], &bq, P->nv, 0, "q0") < 0) return NULL;
    if (get_doubles(args[2], &bo, P->nv, 1, "out") < 0) { PyBuffer_Release(&bq); return NULL; }
    int evals = 0, code;
    double f2 = INFINITY;
    if (!(tol2 > 0.0 && isfinite(tol2)) || max_iter < 1 || window < 1 || overlap(&bq, &bo) || P->nt != 0 ||
        (P->six ? P->ncl > P->npas : P->npas != P->ncl) || P->npas < 1)
        code = BAD_INPUT;
    else {
        Work *W = malloc(sizeof(Work));
        if (!W) { PyBuffer_Release(&bq); PyBuffer_Release(&bo); return PyErr_NoMemory(); }
        code = (P->six ? forward6_solve : forward_solve)(P, (const double *)bq.buf, tol2,
                             max_iter > 100000 ? 100000 : (int)max_iter,
                             window > 100000 ? 100000 : (int)window, (double *)bo.buf, &evals, &f2, W);
        free(W);
    }
    PyBuffer_Release(&bq); PyBuffer_Release(&bo);
    return Py_BuildValue("(iid)", code, evals, f2);
}

/* follow(plan, q0, trial, out, tol, newton_iter, contraction) -> (code, evaluations). */
static PyObject *py_follow(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "follow(plan, q0, trial, out, tol, newton_iter, contraction)");
        return NULL;
    }
    const Plan *P = get_plan(args[0]);
    if (!P) return NULL;
    double tol, contraction;
    long iters;
    if (get_float_arg(args[4], "follow", "tol", &tol) < 0 ||
        get_int_arg(args[5], "follow", "newton_iter", &iters) < 0 ||
        get_float_arg(args[6], "follow", "contraction", &contraction) < 0)
        return NULL;
    Py_buffer bq, bt, bo;
    if (get_doubles(args[1], &bq, P->nv, 0, "q0") < 0) return NULL;
    if (get_doubles(args[2], &bt, P->nv, 0, "trial") < 0) { PyBuffer_Release(&bq); return NULL; }
    if (get_doubles(args[3], &bo, P->nv, 1, "out") < 0) { PyBuffer_Release(&bq); PyBuffer_Release(&bt); return NULL; }
    int evals = 0, code;
    if (!(tol > 0.0 && isfinite(tol)) || iters < 1 || iters > 100000 || !(contraction > 0.0 && isfinite(contraction)) ||
        overlap(&bq, &bo) || overlap(&bt, &bo) || P->nt != 0 || P->npas != P->ncl || P->npas < 1)
        code = BAD_INPUT;
    else {
        Work *W = malloc(sizeof(Work));
        if (!W) { PyBuffer_Release(&bq); PyBuffer_Release(&bt); PyBuffer_Release(&bo); return PyErr_NoMemory(); }
        code = follow_solve(P, (const double *)bq.buf, (const double *)bt.buf, tol, (int)iters, contraction,
                            (double *)bo.buf, &evals, W);
        free(W);
    }
    PyBuffer_Release(&bq); PyBuffer_Release(&bt); PyBuffer_Release(&bo);
    return Py_BuildValue("(ii)", code, evals);
}

/* evaluate(plan, q, target, F, G): F (nc3 + nt,), G ((nc3 + nt) * nv,) written (tests). */
static PyObject *py_evaluate(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) { PyErr_SetString(PyExc_TypeError, "evaluate(plan, q, target, F, G)"); return NULL; }
    const Plan *P = get_plan(args[0]);
    if (!P) return NULL;
    int nrow = 3 * P->nc + P->nt;
    Py_buffer bq, bt, bF, bG;
    if (get_doubles(args[1], &bq, P->nv, 0, "q") < 0) return NULL;
    if (get_doubles(args[2], &bt, P->nt, 0, "target") < 0) { PyBuffer_Release(&bq); return NULL; }
    if (get_doubles(args[3], &bF, nrow, 1, "F") < 0) { PyBuffer_Release(&bq); PyBuffer_Release(&bt); return NULL; }
    if (get_doubles(args[4], &bG, (Py_ssize_t)nrow * P->nv, 1, "G") < 0) {
        PyBuffer_Release(&bq); PyBuffer_Release(&bt); PyBuffer_Release(&bF); return NULL;
    }
    Work *W = NULL;
    if (overlap(&bF, &bG) || overlap(&bF, &bq) || overlap(&bF, &bt) || overlap(&bG, &bq) || overlap(&bG, &bt))
        PyErr_SetString(PyExc_ValueError, "evaluate: F and G must overlap neither each other nor q and target");
    else if (!(W = malloc(sizeof(Work))))
        PyErr_NoMemory();
    else
        evaluate(P, (const double *)bq.buf, (const double *)bt.buf, (double *)bF.buf, (double *)bG.buf, W);
    free(W);
    PyBuffer_Release(&bq); PyBuffer_Release(&bt); PyBuffer_Release(&bF); PyBuffer_Release(&bG);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

/* evaluate6(plan, q, F, G, exact) of a make_plan6 plan: F (3 nc,), G (3 nc * nv,) written,
 * rows [live; zero]; exact: the '6d' rows of G times Jlog6(c2Mc1) (exact6), as
 * forward6_solve takes them above exact_above (the plan check and the tests). */
static PyObject *py_evaluate6(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5) { PyErr_SetString(PyExc_TypeError, "evaluate6(plan, q, F, G, exact)"); return NULL; }
    const Plan *P = get_plan(args[0]);
    if (!P) return NULL;
    if (!P->six) { PyErr_SetString(PyExc_ValueError, "evaluate6: a plan of make_plan6 expected"); return NULL; }
    int exact = PyObject_IsTrue(args[4]);
    if (exact < 0) return NULL;
    int nrow = 3 * P->nc;
    Py_buffer bq, bF, bG;
    if (get_doubles(args[1], &bq, P->nv, 0, "q") < 0) return NULL;
    if (get_doubles(args[2], &bF, nrow, 1, "F") < 0) { PyBuffer_Release(&bq); return NULL; }
    if (get_doubles(args[3], &bG, (Py_ssize_t)nrow * P->nv, 1, "G") < 0) {
        PyBuffer_Release(&bq); PyBuffer_Release(&bF); return NULL;
    }
    Work *W = NULL;
    static const double target[3] = {0, 0, 0};
    if (overlap(&bF, &bG) || overlap(&bF, &bq) || overlap(&bG, &bq))
        PyErr_SetString(PyExc_ValueError, "evaluate6: F and G must overlap neither each other nor q");
    else if (!(W = malloc(sizeof(Work))))
        PyErr_NoMemory();
    else {
        evaluate(P, (const double *)bq.buf, target, (double *)bF.buf, (double *)bG.buf, W);
        if (exact) exact6(P, (double *)bG.buf, &W->K);
    }
    free(W);
    PyBuffer_Release(&bq); PyBuffer_Release(&bF); PyBuffer_Release(&bG);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"make_plan", (PyCFunction)(void (*)(void))make_plan, METH_FASTCALL, "make_plan(ints, doubles) -> plan"},
    {"make_plan6", (PyCFunction)(void (*)(void))make_plan6, METH_FASTCALL,
     "make_plan6(ints, doubles, kinds, extra) -> plan (a forward plan with '6d' closures)"},
    {"evaluate6", (PyCFunction)(void (*)(void))py_evaluate6, METH_FASTCALL, "evaluate6(plan, q, F, G, exact)"},
    {"solve", (PyCFunction)(void (*)(void))py_solve, METH_FASTCALL,
     "solve(plan, q0, out, target, tol) -> (code, evaluations)"},
    {"evaluate", (PyCFunction)(void (*)(void))py_evaluate, METH_FASTCALL, "evaluate(plan, q, target, F, G)"},
    {"follow", (PyCFunction)(void (*)(void))py_follow, METH_FASTCALL,
     "follow(plan, q0, trial, out, tol, newton_iter, contraction) -> (code, evaluations)"},
    {"forward", (PyCFunction)(void (*)(void))py_forward, METH_FASTCALL,
     "forward(plan, q0, out, tol2, max_iter, window) -> (code, evaluations, |r|^2)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_native",
                                    "Compiled lane of pkm.core.inverse (see pkm/core/native.py).", -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__native(void) {
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    if (PyModule_AddIntConstant(m, "PLAN_VERSION", PLAN_VERSION) < 0 || PyModule_AddIntConstant(m, "OK", OK) < 0 ||
        PyModule_AddIntConstant(m, "UNCLOSED", UNCLOSED) < 0 ||
        PyModule_AddIntConstant(m, "NOT_CONVERGED", NOT_CONVERGED) < 0 ||
        PyModule_AddIntConstant(m, "MODE", MODE) < 0 || PyModule_AddIntConstant(m, "LIMITS", LIMITS) < 0 ||
        PyModule_AddIntConstant(m, "STEP", STEP) < 0 || PyModule_AddIntConstant(m, "BAD_INPUT", BAD_INPUT) < 0) {
        Py_DECREF(m);
        return NULL;
    }
#ifdef PKM_NATIVE_SOURCE_SHA256 /* setup.py: the sha256 of this file, checked by pkm/core/native.py */
    if (PyModule_AddStringConstant(m, "SOURCE_SHA256", PKM_NATIVE_SOURCE_SHA256) < 0) {
        Py_DECREF(m);
        return NULL;
    }
#endif
    return m;
}
