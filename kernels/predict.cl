/* predict.cl - the predictive mode's decoder, pass 2 (predictive/residual.c,
 * sac__pred_reconstruct): each vertex predicted from its decoded 2-ring and the reference
 * frames (predictive/predict.c), its residual added in its local frame.
 *
 * Part of the bitstream's arithmetic, so this is the C reference operation for operation: the
 * same loops in the same order, only + - * / sqrt fabs and comparisons (correctly rounded or
 * exact in double in OpenCL C), FP_CONTRACT OFF. On a device that honours that (PoCL does) the
 * positions are the C path's bit for bit. Double only (-DSAC_FP64). The embedded program
 * "predict" is local_fit.cl followed by this file (kernels/meson.build): the fits, the
 * rotation and the ridge solve are local_fit.cl's.
 *
 * Work: one work-group per frame (get_group_id(0) = the frame's task t); its work-items share
 * the frame's vertices level by level (sched: the order positions grouped by dependency level,
 * level l's at sched[lstart[l] .. lstart[l + 1])), a barrier between levels, since a vertex
 * reads only vertices of lower levels of the same frame. Any local size works.
 *
 * Layout: frames (n x 3 doubles) one after the other in refs; a task's parameters are
 * SAC_PR_TASK uints at task + SAC_PR_TASK t: [0] ref a, [1] ref b, [2] ref a2 (indices into
 * refs, SAC_PR_NONE where absent), [3] fit, [4] nmore, [5] count (the vertices of the order to
 * build), [6 .. 6 + SAC_PR_MORE) the further references; alpha[t]. Per task, n-sized blocks:
 * normal (refs a's unnormalized vertex normals), q (by order position), rabs, out (the frame's
 * positions, read back by later levels). bad[t]: atomic_min of the order positions whose
 * position is not finite (the host starts it at count). */
#ifdef SAC_FP64

#define SAC_PR_RING 16          /* MAX_RING of predictive/state.h */
#define SAC_PR_MORE 16          /* SAC_PRED_MORE_MAX */
#define SAC_PR_MIX (2 + SAC_PR_MORE)
#define SAC_PR_TASK (6 + SAC_PR_MORE)
#define SAC_PR_NONE 0xffffffffu
#define SAC_PR_MOVED_WEIGHT 3.0 /* SAC_PRED_MOVED_WEIGHT */
#define SAC_PR_MIX_PRIOR 0.1    /* SAC_PRED_MIX_PRIOR */
#define SAC_PR_MIX_MAX_ABS 8.0  /* MIX_MAX_ABS */
#define SAC_PR_DEGENERATE_EPS 1e-6
#define SAC_PR_FITS 4           /* SAC_PRED_FITS: fit values 4..7 are SAC_PRED_FIT_IDENTITY's */

__constant double pr_fit_ridge[4] = {0.0, 0.003, 0.03, 0.3}; /* predict.c's fit_ridge */

/* sac__local_fit_prepare's ring: the weights' inverse sum, the centroid, gb and w (q - qc) */
typedef struct pr_ring {
    uint count;
    double inv, qc[3], gb, wb[3 * SAC_PR_RING];
} pr_ring;

static void pr_ring_prepare(uint count, const double *q, const double *w, pr_ring *g)
{
    g->count = count;
    if (count < 3 || count > SAC_PR_RING) return;
    double wsum = 0, qc[3] = {0, 0, 0};
    for (uint i = 0; i < count; i++) {
        wsum += w[i];
        for (int r = 0; r < 3; r++) qc[r] += w[i] * q[3 * i + (uint)r];
    }
    g->inv = 1.0 / wsum;
    for (int r = 0; r < 3; r++) g->qc[r] = qc[r] * g->inv;
    double gb = 0;
    for (uint i = 0; i < count; i++) {
        const double db[3] = {q[3 * i] - g->qc[0], q[3 * i + 1] - g->qc[1], q[3 * i + 2] - g->qc[2]};
        for (int r = 0; r < 3; r++) g->wb[3 * i + (uint)r] = w[i] * db[r];
        gb += g->wb[3 * i] * db[0] + g->wb[3 * i + 1] * db[1] + g->wb[3 * i + 2] * db[2];
    }
    g->gb = gb;
}

/* sac__local_fit_from (identity: sac__local_fit_identity_from, the fits toward the
 * identity): ring g (its points q, weights w) from the reference points p */
static int pr_fit_from(uint arith, int identity, const pr_ring *g, const double *q, const double *w, const double *p,
                       double ridge, double pc[3], double qc[3], double J[9])
{
    const uint count = g->count;
    if (count < 3) return 0;
    double H[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, P[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    if (arith != SAC_LF_ARITH_HORN) { /* local_fit_polar */
        double wsum = 0;
        for (int r = 0; r < 3; r++) pc[r] = qc[r] = 0;
        for (uint i = 0; i < count; i++) {
            wsum += w[i];
            for (int r = 0; r < 3; r++) {
                pc[r] += w[i] * p[3 * i + (uint)r];
                qc[r] += w[i] * q[3 * i + (uint)r];
            }
        }
        const double inv = 1.0 / wsum;
        for (int r = 0; r < 3; r++) {
            pc[r] *= inv;
            qc[r] *= inv;
        }
        for (uint i = 0; i < count; i++)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) H[3 * r + c] += w[i] * (q[3 * i + (uint)r] - qc[r]) * (p[3 * i + (uint)c] - pc[c]);
        if (lf_polar_u(H, J) & SAC_LF_NONFINITE) return 0;
        if (!(ridge > 0)) return 1;
        for (uint i = 0; i < count; i++)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) P[3 * r + c] += w[i] * (p[3 * i + (uint)r] - pc[r]) * (p[3 * i + (uint)c] - pc[c]);
        lf_ridge_solve(0, ridge, H, P, J);
        return 1;
    }
    if (count > SAC_PR_RING) return 0;
    for (int r = 0; r < 3; r++) qc[r] = g->qc[r];
    for (int r = 0; r < 3; r++) pc[r] = 0; /* local_fit_horn */
    for (uint i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) pc[r] += w[i] * p[3 * i + (uint)r];
    for (int r = 0; r < 3; r++) pc[r] *= g->inv;
    double S[6] = {0, 0, 0, 0, 0, 0};
    for (uint i = 0; i < count; i++) {
        const double da[3] = {p[3 * i] - pc[0], p[3 * i + 1] - pc[1], p[3 * i + 2] - pc[2]};
        const double wa[3] = {w[i] * da[0], w[i] * da[1], w[i] * da[2]};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) H[3 * r + c] += g->wb[3 * i + (uint)r] * da[c];
        S[0] += wa[0] * da[0], S[1] += wa[1] * da[1], S[2] += wa[2] * da[2];
        S[3] += wa[0] * da[1], S[4] += wa[0] * da[2], S[5] += wa[1] * da[2];
    }
    const double ga = S[0] + S[1] + S[2];
    if (identity) {
        for (int i = 0; i < 9; i++) {
            if (!isfinite(H[i])) return 0;
            J[i] = i % 4 == 0 ? 1.0 : 0.0;
        }
    } else if (lf_rotation_horn(H, sqrt(ga * g->gb), J) & SAC_LF_NONFINITE) {
        return 0;
    }
    if (!(ridge > 0)) return 1;
    P[0] = S[0], P[1] = S[3], P[2] = S[4], P[3] = S[3], P[4] = S[1], P[5] = S[5], P[6] = S[4], P[7] = S[5], P[8] = S[2];
    lf_ridge_solve(1, ridge, H, P, J);
    return 1;
}

/* predict.c's fit_apply: qc + J (x - pc) */
static void pr_fit_apply(const double pc[3], const double qc[3], const double J[9], const double x[3], double out[3])
{
    const double d[3] = {x[0] - pc[0], x[1] - pc[1], x[2] - pc[2]};
    for (int r = 0; r < 3; r++) out[r] = qc[r] + J[3 * r] * d[0] + J[3 * r + 1] * d[1] + J[3 * r + 2] * d[2];
}

static void pr_load3(__global const double *x, uint v, double out[3])
{
    for (int r = 0; r < 3; r++) out[r] = x[3 * (size_t)v + (size_t)r];
}

/* The plan and one frame's state, as predict.c's sac_pred view reads them. */
typedef struct pr_view {
    __global const uint *order, *cand_start, *cand, *nb_start, *nb, *ring_start, *ring, *faces;
    __global const double *cur, *a, *b, *a2, *normal;
    __global const uint *rabs;
    double alpha, near_weight;
    uint fit, arith, dist_weight;
} pr_view;

/* predict.c's ring_current: position k's decoded 2-ring in this frame and its weights */
static uint pr_ring_current(const pr_view *p, uint k, double b[3 * SAC_PR_RING], double w[SAC_PR_RING])
{
    const uint r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    const uint near = p->nb_start[k + 1] - p->nb_start[k];
    for (uint i = r0; i < r1; i++) {
        const uint u = p->ring[i], j = i - r0;
        w[j] = p->rabs[u] == 0 ? 1.0 : SAC_PR_MOVED_WEIGHT;
        if (j < near) w[j] *= p->near_weight;
        for (int r = 0; r < 3; r++) b[3 * j + (uint)r] = p->cur[3 * (size_t)u + (size_t)r];
    }
    if (p->dist_weight && r1 > r0) {
        double x[3], d[SAC_PR_RING], mean = 0;
        pr_load3(p->a, p->order[k], x);
        for (uint i = r0; i < r1; i++) {
            double y[3];
            pr_load3(p->a, p->ring[i], y);
            d[i - r0] = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) + (x[2] - y[2]) * (x[2] - y[2]));
            mean += d[i - r0];
        }
        mean /= (double)(r1 - r0);
        if (mean > 0 && isfinite(mean))
            for (uint i = r0; i < r1; i++) w[i - r0] *= mean / (d[i - r0] + 1e-3 * mean);
    }
    return r1 - r0;
}

/* predict.c's ring_ref */
static void pr_ring_ref(const pr_view *p, uint k, __global const double *ref, double a[3 * SAC_PR_RING])
{
    const uint r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    for (uint i = r0; i < r1; i++)
        for (int r = 0; r < 3; r++) a[3 * (i - r0) + (uint)r] = ref[3 * (size_t)p->ring[i] + (size_t)r];
}

/* predict.c's fit_from: the frame's fit value (8 and above: 0) */
static int pr_fit_of(const pr_view *p, const pr_ring *g, const double *q, const double *w, const double *a, double pc[3],
                     double qc[3], double J[9])
{
    const uint fit = p->fit < 2 * SAC_PR_FITS ? p->fit : 0;
    if (fit >= SAC_PR_FITS && p->arith == SAC_LF_ARITH_HORN)
        return pr_fit_from(p->arith, 1, g, q, w, a, pr_fit_ridge[fit - SAC_PR_FITS], pc, qc, J);
    return pr_fit_from(p->arith, 0, g, q, w, a, pr_fit_ridge[fit % SAC_PR_FITS], pc, qc, J);
}

/* predict.c's predict_fit */
static int pr_predict_fit(const pr_view *p, uint k, __global const double *ref, const pr_ring *g, const double *q,
                          const double *w, double pred[3])
{
    double a[3 * SAC_PR_RING], pc[3], qc[3], J[9], x[3];
    if (g->count < 3) return 0;
    pr_ring_ref(p, k, ref, a);
    if (!pr_fit_of(p, g, q, w, a, pc, qc, J)) return 0;
    pr_load3(ref, p->order[k], x);
    pr_fit_apply(pc, qc, J, x, pred);
    return 1;
}

/* geometry/mix.c's sac__mix_weights with common/cholesky.c's dense solve */
static void pr_mix_weights(uint k, const double *G, const double *prior, double rel_mu, double max_abs, double *beta)
{
    for (uint i = 0; i < k; i++) beta[i] = prior[i];
    if (k < 2 || k > SAC_PR_MIX) return;
    double trace = 0;
    for (uint i = 0; i < k; i++) trace += G[i * k + i];
    const double mu = rel_mu * trace / (double)k;
    if (!(mu > 0) || !isfinite(mu)) return;
    const uint n = k - 1;
    double A[(SAC_PR_MIX - 1) * (SAC_PR_MIX - 1)], y[SAC_PR_MIX - 1], Gp[SAC_PR_MIX];
    for (uint i = 0; i < k; i++) {
        Gp[i] = 0;
        for (uint j = 0; j < k; j++) Gp[i] += G[i * k + j] * prior[j];
    }
    for (uint i = 0; i < n; i++) {
        for (uint j = 0; j < n; j++) A[i * n + j] = G[(i + 1) * k + j + 1] - G[(i + 1) * k] - G[j + 1] + G[0];
        A[i * n + i] += mu;
        y[i] = -(Gp[i + 1] - Gp[0]);
    }
    for (uint j = 0; j < n; j++) { /* sac__chol_dense */
        double s = A[j * n + j];
        for (uint c = 0; c < j; c++) s -= A[j * n + c] * A[j * n + c];
        if (!(s > 0.0)) return;
        const double d = sqrt(s);
        A[j * n + j] = d;
        for (uint i = j + 1; i < n; i++) {
            double t = A[i * n + j];
            for (uint c = 0; c < j; c++) t -= A[i * n + c] * A[j * n + c];
            A[i * n + j] = t / d;
        }
    }
    for (uint i = 0; i < n; i++) { /* sac__chol_solve */
        double s = y[i];
        for (uint c = 0; c < i; c++) s -= A[i * n + c] * y[c];
        y[i] = s / A[i * n + i];
    }
    for (uint i = n; i-- > 0;) {
        double s = y[i];
        for (uint c = i + 1; c < n; c++) s -= A[c * n + i] * y[c];
        y[i] = s / A[i * n + i];
    }
    double abs_sum = 0;
    for (uint i = 0; i < n; i++) beta[i + 1] += y[i], beta[0] -= y[i];
    for (uint i = 0; i < k; i++) abs_sum += fabs(beta[i]);
    if (!(abs_sum <= max_abs))
        for (uint i = 0; i < k; i++) beta[i] = prior[i];
}

/* predict.c's predict_mix: refs a, b and the further ones more[0 .. nmore) */
static int pr_predict_mix(const pr_view *p, uint k, __global const double *refs, size_t n3, __global const uint *more,
                          uint nmore, double pred[3])
{
    const uint r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    const uint count = r1 - r0;
    if (count < 3) return 0;
    __global const double *rs[SAC_PR_MIX];
    double prior[SAC_PR_MIX];
    uint nref = 0;
    rs[nref] = p->a, prior[nref++] = p->b ? 1.0 - p->alpha : 1.0;
    if (p->b) rs[nref] = p->b, prior[nref++] = p->alpha;
    const uint fixed = nref;
    for (uint i = 0; i < nmore && nref < SAC_PR_MIX; i++) rs[nref] = refs + (size_t)more[i] * n3, prior[nref++] = 0.0;
    double a[3 * SAC_PR_RING], b[3 * SAC_PR_RING], w[SAC_PR_RING], sw[SAC_PR_RING];
    pr_ring_current(p, k, b, w);
    for (uint i = 0; i < count; i++) sw[i] = sqrt(w[i]);
    pr_ring g;
    pr_ring_prepare(count, b, w, &g);
    double P[SAC_PR_MIX][3], E[SAC_PR_MIX][3 * SAC_PR_RING], pr[SAC_PR_MIX];
    uint used = 0;
    for (uint j = 0; j < nref; j++) {
        __global const double *ref = rs[j];
        pr_ring_ref(p, k, ref, a);
        double pc[3], qc[3], J[9], x[3];
        if (!pr_fit_of(p, &g, b, w, a, pc, qc, J)) {
            if (j < fixed) return 0;
            continue;
        }
        pr_load3(ref, p->order[k], x);
        pr_fit_apply(pc, qc, J, x, P[used]);
        for (uint i = 0; i < count; i++) {
            double ai[3];
            pr_fit_apply(pc, qc, J, a + 3 * i, ai);
            for (int r = 0; r < 3; r++) E[used][3 * i + (uint)r] = sw[i] * (ai[r] - b[3 * i + (uint)r]);
        }
        pr[used++] = prior[j];
    }
    double beta[SAC_PR_MIX];
    for (uint j = 0; j < used; j++) beta[j] = pr[j];
    if (used > fixed) {
        double G[SAC_PR_MIX * SAC_PR_MIX];
        for (uint i = 0; i < used; i++)
            for (uint j = 0; j <= i; j++) {
                double s = 0;
                for (uint x = 0; x < 3 * count; x++) s += E[i][x] * E[j][x];
                G[i * used + j] = G[j * used + i] = s;
            }
        pr_mix_weights(used, G, pr, SAC_PR_MIX_PRIOR, SAC_PR_MIX_MAX_ABS, beta);
    }
    for (int r = 0; r < 3; r++) {
        double x = 0;
        for (uint j = 0; j < used; j++) x += beta[j] * P[j][r];
        pred[r] = x;
    }
    return 1;
}

/* geometry/gradient.c's edge_frame and sac__gradient_one */
static void pr_cross3(double r[3], const double a[3], const double b[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static double pr_dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static int pr_edge_frame(const double p1[3], const double p2[3], const double p3[3], double e1[3], double e2[3], double n[3])
{
    for (int r = 0; r < 3; r++) e1[r] = p2[r] - p1[r], e2[r] = p3[r] - p1[r];
    pr_cross3(n, e1, e2);
    const double len = sqrt(pr_dot3(n, n));
    const int degenerate = !(len > SAC_PR_DEGENERATE_EPS * (pr_dot3(e1, e1) + pr_dot3(e2, e2)));
    if (len > 0) {
        const double s = 1.0 / sqrt(len);
        n[0] *= s;
        n[1] *= s;
        n[2] *= s;
    }
    return degenerate;
}

static int pr_gradient_one(const double p1[3], const double p2[3], const double p3[3], const double q1[3], const double q2[3],
                           const double q3[3], double J[9])
{
    double a[3], b[3], c[3], d[3], e[3], f[3];
    if (pr_edge_frame(p1, p2, p3, a, b, c)) return 0; /* J is not read then */
    (void)pr_edge_frame(q1, q2, q3, d, e, f);
    double r0[3], r1[3], r2[3];
    pr_cross3(r0, b, c);
    pr_cross3(r1, c, a);
    pr_cross3(r2, a, b);
    const double inv_det = 1.0 / pr_dot3(a, r0);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++) J[i * 3 + k] = (d[i] * r0[k] + e[i] * r1[k] + f[i] * r2[k]) * inv_det;
    return 1;
}

/* predict.c's predict_from: a P-frame from ref (ref2: the frame before it, or NULL) */
static void pr_predict_from(const pr_view *p, uint k, __global const double *ref, __global const double *ref2, double pred[3])
{
    const uint v = p->order[k];
    double pv[3], b[3 * SAC_PR_RING], w[SAC_PR_RING];
    pr_load3(ref, v, pv);
    pr_ring g;
    pr_ring_prepare(pr_ring_current(p, k, b, w), b, w, &g);
    if (pr_predict_fit(p, k, ref, &g, b, w, pred)) return;
    double acc[3] = {0, 0, 0};
    int cnt = 0;
    for (uint i = p->cand_start[k]; i < p->cand_start[k + 1]; i++) {
        __global const uint *f = p->faces + 3 * (size_t)p->cand[i];
        double a0[3], a1[3], a2[3], b0[3], b1[3], b2[3], J[9];
        pr_load3(ref, f[0], a0), pr_load3(ref, f[1], a1), pr_load3(ref, f[2], a2);
        pr_load3(p->cur, f[0], b0), pr_load3(p->cur, f[1], b1), pr_load3(p->cur, f[2], b2);
        if (!pr_gradient_one(a0, a1, a2, b0, b1, b2, J)) continue;
        const double d[3] = {pv[0] - a0[0], pv[1] - a0[1], pv[2] - a0[2]};
        for (int r = 0; r < 3; r++) acc[r] += b0[r] + J[3 * r] * d[0] + J[3 * r + 1] * d[1] + J[3 * r + 2] * d[2];
        cnt++;
    }
    if (cnt > 0) {
        for (int r = 0; r < 3; r++) pred[r] = acc[r] / cnt;
        return;
    }
    const uint nb0 = p->nb_start[k], nb1 = p->nb_start[k + 1];
    if (nb1 > nb0) {
        for (uint i = nb0; i < nb1; i++)
            for (int r = 0; r < 3; r++) acc[r] += p->cur[3 * (size_t)p->nb[i] + (size_t)r] - ref[3 * (size_t)p->nb[i] + (size_t)r];
        for (int r = 0; r < 3; r++) pred[r] = pv[r] + acc[r] / (nb1 - nb0);
        return;
    }
    for (int r = 0; r < 3; r++) pred[r] = pv[r] + (ref2 ? pv[r] - ref2[3 * (size_t)v + (size_t)r] : 0.0);
}

/* predict.c's sac__pred_predict */
static void pr_predict(const pr_view *p, uint k, __global const double *refs, size_t n3, __global const uint *more, uint nmore,
                       double pred[3])
{
    if (nmore && pr_predict_mix(p, k, refs, n3, more, nmore, pred)) return;
    if (!p->b) {
        pr_predict_from(p, k, p->a, p->a2, pred);
        return;
    }
    const uint v = p->order[k];
    double pa[3], pb[3], b[3 * SAC_PR_RING], w[SAC_PR_RING];
    pr_ring g;
    pr_ring_prepare(pr_ring_current(p, k, b, w), b, w, &g);
    if (pr_predict_fit(p, k, p->a, &g, b, w, pa) && pr_predict_fit(p, k, p->b, &g, b, w, pb)) {
        for (int r = 0; r < 3; r++) pred[r] = (1 - p->alpha) * pa[r] + p->alpha * pb[r];
        return;
    }
    for (int r = 0; r < 3; r++)
        pred[r] = (1 - p->alpha) * p->a[3 * (size_t)v + (size_t)r] + p->alpha * p->b[3 * (size_t)v + (size_t)r];
}

/* predict.c's sac__pred_local_frame: the orthonormal (t1, t2, n) at v, as columns of B */
static void pr_local_frame(__global const double *normal, uint v, double B[9])
{
    double nv[3];
    pr_load3(normal, v, nv);
    const double len = sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
    if (!(len > 0)) {
        for (int i = 0; i < 9; i++) B[i] = (i % 4 == 0) ? 1.0 : 0.0;
        return;
    }
    const double n[3] = {nv[0] / len, nv[1] / len, nv[2] / len};
    const int axis = fabs(n[0]) <= fabs(n[1]) && fabs(n[0]) <= fabs(n[2]) ? 0 : fabs(n[1]) <= fabs(n[2]) ? 1 : 2;
    double e[3] = {0, 0, 0};
    e[axis] = 1;
    double t1[3] = {n[1] * e[2] - n[2] * e[1], n[2] * e[0] - n[0] * e[2], n[0] * e[1] - n[1] * e[0]};
    const double l1 = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int i = 0; i < 3; i++) t1[i] /= l1;
    const double t2[3] = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
    for (int r = 0; r < 3; r++) {
        B[3 * r + 0] = t1[r];
        B[3 * r + 1] = t2[r];
        B[3 * r + 2] = n[r];
    }
}

__kernel void sac_pred_reconstruct(uint n, uint nlevels, double step, double near_weight, uint dist_weight, uint arith,
                                   uint has_vscale, __global const uint *order, __global const uint *cand_start,
                                   __global const uint *cand, __global const uint *nb_start, __global const uint *nb,
                                   __global const uint *ring_start, __global const uint *ring, __global const uint *faces,
                                   __global const double *vscale, __global const uint *lstart, __global const uint *sched,
                                   __global const double *refs, __global const uint *task, __global const double *alpha,
                                   __global const double *normal, __global const long *q, __global const uint *rabs,
                                   __global double *out, __global uint *bad)
{
    const uint t = (uint)get_group_id(0), lid = (uint)get_local_id(0), lsize = (uint)get_local_size(0);
    const size_t n3 = 3 * (size_t)n;
    __global const uint *tp = task + (size_t)SAC_PR_TASK * t;
    pr_view p;
    p.order = order, p.cand_start = cand_start, p.cand = cand, p.nb_start = nb_start, p.nb = nb;
    p.ring_start = ring_start, p.ring = ring, p.faces = faces;
    p.cur = out + n3 * t;
    p.a = refs + (size_t)tp[0] * n3;
    p.b = tp[1] == SAC_PR_NONE ? 0 : refs + (size_t)tp[1] * n3;
    p.a2 = tp[2] == SAC_PR_NONE ? 0 : refs + (size_t)tp[2] * n3;
    p.normal = normal + n3 * t;
    p.rabs = rabs + (size_t)n * t;
    p.alpha = alpha[t], p.near_weight = near_weight;
    p.fit = tp[3], p.arith = arith, p.dist_weight = dist_weight;
    const uint nmore = tp[4] < SAC_PR_MORE ? tp[4] : SAC_PR_MORE, count = tp[5];
    __global const long *qt = q + n3 * t;
    __global double *pos = out + n3 * t;
    for (uint l = 0; l < nlevels; l++) {
        for (uint i = lstart[l] + lid; i < lstart[l + 1]; i += lsize) {
            const uint k = sched[i];
            if (k >= count) continue;
            const uint v = order[k];
            double pred[3], B[9], x[3];
            pr_predict(&p, k, refs, n3, tp + 6, nmore, pred);
            pr_local_frame(p.normal, v, B);
            const double vstep = step * (has_vscale ? vscale[v] : 1.0);
            const double qk[3] = {(double)qt[3 * (size_t)k], (double)qt[3 * (size_t)k + 1], (double)qt[3 * (size_t)k + 2]};
            int finite = 1;
            for (int r = 0; r < 3; r++) {
                x[r] = pred[r] + vstep * (B[3 * r] * qk[0] + B[3 * r + 1] * qk[1] + B[3 * r + 2] * qk[2]);
                finite &= isfinite(x[r]) != 0;
            }
            if (!finite) {
                atomic_min(bad + t, k);
                continue;
            }
            for (int r = 0; r < 3; r++) pos[3 * (size_t)v + (size_t)r] = x[r];
        }
        barrier(CLK_GLOBAL_MEM_FENCE);
    }
}
#endif
