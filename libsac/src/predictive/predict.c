/* predict.c - the predictive mode's predictors: each vertex from the local motion of its
 * decoded 2-ring (predictive.h). */
#include "predictive/state.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry/gradient.h"
#include "geometry/horn.h"
#include "geometry/local_fit.h"
#include "geometry/mix.h"

/* How strongly each fit pulls the affine map toward the rigid one (geometry/local_fit.h:
 * lambda = c * trace(P) / 3, P the ring's weighted scatter in the reference frame, so the
 * choice does not depend on the mesh's size or the step). Fit 0 is the rigid fit; the best
 * strength differs between animations and frames, so the encoder chooses one per frame. */
static const double fit_ridge[SAC_PRED_FITS] = {0.0, 0.003, 0.03, 0.3};

/* Fit value fit (the frame's; decoder-checked against its stream's version, anything else
 * taken as 0) of the ring from ref's points a: fits SAC_PRED_FIT_IDENTITY + k are fit k
 * toward the identity. */
static int fit_from(const sac_pred *p, unsigned fit, const sac_fit_ring *ring, const double *a, double pc[3], double qc[3],
                    double J[9])
{
    if (fit >= 2 * SAC_PRED_FITS) fit = 0;
    if (fit >= SAC_PRED_FIT_IDENTITY && p->arith == SAC_FIT_ARITH_HORN)
        return sac__local_fit_identity_from(ring, a, fit_ridge[fit - SAC_PRED_FIT_IDENTITY], pc, qc, J);
    return sac__local_fit_from(p->arith, ring, a, fit_ridge[fit % SAC_PRED_FITS], pc, qc, J);
}

/* fit_from of one ring from n references' points a[j]: ok[j], pc[j], qc[j], J[j] (set where
 * ok[j]), bit for bit fit_from's; in the HORN arithmetic SAC_HORN_LANES fits side by side. */
static void fits_from(const sac_pred *p, unsigned fit, const sac_fit_ring *ring, size_t n, const double *const a[],
                      double pc[][3], double qc[][3], double J[][9], int ok[])
{
    if (fit >= 2 * SAC_PRED_FITS) fit = 0;
    if (p->arith != SAC_FIT_ARITH_HORN) {
        for (size_t j = 0; j < n; j++) ok[j] = fit_from(p, fit, ring, a[j], pc[j], qc[j], J[j]);
        return;
    }
    const int identity = fit >= SAC_PRED_FIT_IDENTITY;
    const double ridge = fit_ridge[identity ? fit - SAC_PRED_FIT_IDENTITY : fit];
    for (size_t j = 0; j < n; j += SAC_HORN_LANES) {
        const size_t lanes = n - j < SAC_HORN_LANES ? n - j : SAC_HORN_LANES;
        sac__local_fit_lanes(ring, lanes, a + j, ridge, identity, pc + j, J + j, ok + j);
        for (size_t l = j; l < j + lanes; l++)
            for (int r = 0; r < 3; r++) qc[l][r] = ring->qc[r];
    }
}

/* v's decoded 2-ring in this frame: b its positions, w its weights (neighbours corrected in
 * this frame, a non-zero residual, carry this frame's measured motion, the others only echo
 * their prediction: the corrected ones weigh SAC_PRED_MOVED_WEIGHT times more). Returns the
 * ring's size. */
static size_t ring_current(const sac_pred *p, size_t k, double b[3 * MAX_RING], double w[MAX_RING])
{
    const uint32_t r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    const uint32_t near = p->nb_start[k + 1] - p->nb_start[k]; /* the ring starts with them */
    for (uint32_t i = r0; i < r1; i++) {
        const uint32_t u = p->ring[i];
        const size_t j = i - r0;
        w[j] = p->rabs[u] == 0 ? 1.0 : SAC_PRED_MOVED_WEIGHT;
        if (j < near) w[j] *= p->near_weight;
        for (int r = 0; r < 3; r++) b[3 * j + (size_t)r] = p->cur[3 * (size_t)u + (size_t)r];
    }
    if (p->dist_weight && r1 > r0) { /* w_i times mean(d) / (d_i + mean(d) / 1000), d in frame a */
        const double *ref = p->refs->a, *x = ref + 3 * (size_t)p->order[k];
        double d[MAX_RING], mean = 0;
        for (uint32_t i = r0; i < r1; i++) {
            const double *y = ref + 3 * (size_t)p->ring[i];
            d[i - r0] = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) + (x[2] - y[2]) * (x[2] - y[2]));
            mean += d[i - r0];
        }
        mean /= (double)(r1 - r0);
        if (mean > 0 && isfinite(mean)) /* else (a collapsed or overflowing ring) the weights stay */
            for (uint32_t i = r0; i < r1; i++) w[i - r0] *= mean / (d[i - r0] + 1e-3 * mean);
    }
    return r1 - r0;
}

/* The same ring's positions in the reference frame ref. */
static void ring_ref(const sac_pred *p, size_t k, const double *ref, double a[3 * MAX_RING])
{
    const uint32_t r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    for (uint32_t i = r0; i < r1; i++)
        for (int r = 0; r < 3; r++) a[3 * (i - r0) + (size_t)r] = ref[3 * (size_t)p->ring[i] + (size_t)r];
}

/* x carried by the local fit (pc, qc, J) of geometry/local_fit.h: qc + J (x - pc). */
static void fit_apply(const double pc[3], const double qc[3], const double J[9], const double x[3], double out[3])
{
    const double d[3] = {x[0] - pc[0], x[1] - pc[1], x[2] - pc[2]};
    for (int r = 0; r < 3; r++) out[r] = qc[r] + J[3 * r] * d[0] + J[3 * r + 1] * d[1] + J[3 * r + 2] * d[2];
}

/* The local motion that best maps v's decoded 2-ring from the reference frame to this frame
 * (geometry/local_fit.c), applied to v. Fit 0: the rigid motion (Kabsch). Fitting over up to
 * 16 decoded vertices averages out their quantization noise, which a single triangle's
 * deformation gradient amplifies. Fits 1..3: an affine map with a ridge toward the rigid one,
 * which follows the stretch and shear of skin over joints that a rigid fit cannot, while the
 * ridge keeps the direction the (nearly flat) ring does not span, its normal, rigid. ring:
 * the ring in this frame (ring_current, prepared once for both of a B-frame's references).
 * Returns 0 with fewer than 3 points. */
#if MAX_RING > SAC_LOCAL_FIT_MAX_POINTS
#error "a ring holds more points than a prepared fit"
#endif

static int predict_fit(const sac_pred *p, size_t k, const double *ref, const sac_fit_ring *ring, double pred[3])
{
    double a[3 * MAX_RING], pc[3], qc[3], J[9];
    if (ring->count < 3) return 0;
    ring_ref(p, k, ref, a);
    if (!fit_from(p, p->refs->fit, ring, a, pc, qc, J)) return 0;
    fit_apply(pc, qc, J, ref + 3 * (size_t)p->order[k], pred);
    return 1;
}

static void predict_from(const sac_pred *p, size_t k, const double *ref, const double *ref2, double pred[3]);

/* V predicted from a mix of its references. Each reference's local fit carries v
 * onto this frame, as predict_fit does; the mix is the one whose same mix of the fits best
 * explains the decoded 2-ring itself (least squares over the ring's residuals, the weights
 * summing to 1 and pulled toward the frame's own: all on ref a in a P-frame, the distance
 * weights of a and b in a B-frame). A local shape is then predicted from several earlier
 * ones: an elbow half bent is a mix of the frames where it was straight and where it was
 * bent, which no single reference holds. The decoder fits the weights from what it has
 * decoded: they cost no bits. Returns 0 where a fit of a or b fails (the caller's fallbacks
 * apply); a further reference whose fit fails is left out. */
#define MIX_REFS (2 + SAC_PRED_MORE_MAX)
#if MIX_REFS > SAC_MIX_MAX
#error "a mix of references takes more than SAC_MIX_MAX"
#endif
/* The pull toward the frame's own weights, relative to the references' mean squared ring
 * residual (part of the format: the decoder fits the same weights). */
#define SAC_PRED_MIX_PRIOR 0.1
/* a mix whose weights add up in absolute value beyond this extrapolates too far to trust */
#define MIX_MAX_ABS 8.0

static int predict_mix(const sac_pred *p, size_t k, double pred[3])
{
    const sac_pred_refs *rf = p->refs;
    const uint32_t r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
    const size_t count = r1 - r0;
    if (count < 3) return 0;
    const double *refs[MIX_REFS];
    double prior[MIX_REFS];
    size_t nref = 0;
    refs[nref] = rf->a, prior[nref++] = rf->b ? 1.0 - rf->alpha : 1.0;
    if (rf->b) refs[nref] = rf->b, prior[nref++] = rf->alpha;
    const size_t fixed = nref;
    for (unsigned i = 0; i < rf->nmore && nref < MIX_REFS; i++) refs[nref] = rf->more[i], prior[nref++] = 0.0;
    double a[MIX_REFS][3 * MAX_RING], b[3 * MAX_RING], w[MAX_RING], sw[MAX_RING];
    ring_current(p, k, b, w);
    for (size_t i = 0; i < count; i++) sw[i] = sqrt(w[i]);
    sac_fit_ring ring;
    sac__local_fit_prepare(count, b, w, &ring);
    const uint32_t v = p->order[k];
    const double *ap[MIX_REFS];
    double pcs[MIX_REFS][3], qcs[MIX_REFS][3], Js[MIX_REFS][9];
    int ok[MIX_REFS];
    for (size_t j = 0; j < nref; j++) ring_ref(p, k, refs[j], a[j]), ap[j] = a[j];
    fits_from(p, rf->fit, &ring, nref, ap, pcs, qcs, Js, ok);
    double P[MIX_REFS][3], E[MIX_REFS][3 * MAX_RING], pr[MIX_REFS];
    size_t used = 0;
    for (size_t j = 0; j < nref; j++) {
        const double *pc = pcs[j], *qc = qcs[j], *J = Js[j];
        if (!ok[j]) {
            if (j < fixed) return 0;
            continue;
        }
        fit_apply(pc, qc, J, refs[j] + 3 * (size_t)v, P[used]);
        for (size_t i = 0; i < count; i++) { /* the fit's residual on the ring, sqrt-weighted */
            double ai[3];
            fit_apply(pc, qc, J, a[j] + 3 * i, ai);
            for (int r = 0; r < 3; r++) E[used][3 * i + (size_t)r] = sw[i] * (ai[r] - b[3 * i + (size_t)r]);
        }
        pr[used++] = prior[j];
    }
    double beta[MIX_REFS];
    memcpy(beta, pr, used * sizeof *beta);
    if (used > fixed) {
        double G[MIX_REFS * MIX_REFS];
        for (size_t i = 0; i < used; i++)
            for (size_t j = 0; j <= i; j++) {
                double g = 0;
                for (size_t x = 0; x < 3 * count; x++) g += E[i][x] * E[j][x];
                G[i * used + j] = G[j * used + i] = g;
            }
        (void)sac__mix_weights(used, G, pr, SAC_PRED_MIX_PRIOR, MIX_MAX_ABS, beta);
    }
    for (int r = 0; r < 3; r++) {
        double x = 0;
        for (size_t j = 0; j < used; j++) x += beta[j] * P[j][r];
        pred[r] = x;
    }
    return 1;
}

/* A B-frame: the local shape interpolated between the two references, each carried by the local fit
 * onto this frame's decoded 2-ring; where no fit exists, positions interpolated linearly. */
void sac__pred_predict(const sac_pred *p, size_t k, double pred[3])
{
    const sac_pred_refs *rf = p->refs;
    if (rf->nmore && predict_mix(p, k, pred)) return;
    if (!rf->b) {
        predict_from(p, k, rf->a, rf->a2, pred);
        return;
    }
    const uint32_t v = p->order[k];
    double pa[3], pb[3];
    double b[3 * MAX_RING], w[MAX_RING]; /* the ring in this frame, once for both references */
    sac_fit_ring ring;
    sac__local_fit_prepare(ring_current(p, k, b, w), b, w, &ring);
    if (ring.count >= 3) { /* both fits side by side: predict_fit's of a and of b */
        double a[2][3 * MAX_RING], pc[2][3], qc[2][3], J[2][9];
        int ok[2];
        ring_ref(p, k, rf->a, a[0]);
        ring_ref(p, k, rf->b, a[1]);
        const double *ap[2] = {a[0], a[1]};
        fits_from(p, rf->fit, &ring, 2, ap, pc, qc, J, ok);
        if (ok[0] && ok[1]) {
            fit_apply(pc[0], qc[0], J[0], rf->a + 3 * (size_t)v, pa);
            fit_apply(pc[1], qc[1], J[1], rf->b + 3 * (size_t)v, pb);
            for (int r = 0; r < 3; r++) pred[r] = (1 - rf->alpha) * pa[r] + rf->alpha * pb[r];
            return;
        }
    }
    for (int r = 0; r < 3; r++)
        pred[r] = (1 - rf->alpha) * rf->a[3 * (size_t)v + (size_t)r] + rf->alpha * rf->b[3 * (size_t)v + (size_t)r];
}

/* A P-frame: from the one reference (ref2: the frame before it, or NULL). */
static void predict_from(const sac_pred *p, size_t k, const double *ref, const double *ref2, double pred[3])
{
    const uint32_t v = p->order[k];
    const double *pv = ref + 3 * (size_t)v;
    double b[3 * MAX_RING], w[MAX_RING];
    sac_fit_ring ring;
    sac__local_fit_prepare(ring_current(p, k, b, w), b, w, &ring);
    if (predict_fit(p, k, ref, &ring, pred)) return;
    double acc[3] = {0, 0, 0};
    int cnt = 0;
    for (uint32_t i = p->cand_start[k]; i < p->cand_start[k + 1]; i++) {
        const uint32_t *g = p->faces + 3 * (size_t)p->cand[i];
        const double *a0 = ref + 3 * (size_t)g[0], *a1 = ref + 3 * (size_t)g[1], *a2 = ref + 3 * (size_t)g[2];
        const double *b0 = p->cur + 3 * (size_t)g[0], *b1 = p->cur + 3 * (size_t)g[1], *b2 = p->cur + 3 * (size_t)g[2];
        double J[9];
        if (!sac__gradient_one(a0, a1, a2, b0, b1, b2, J)) continue;
        double d[3] = {pv[0] - a0[0], pv[1] - a0[1], pv[2] - a0[2]};
        for (int r = 0; r < 3; r++) acc[r] += b0[r] + J[3 * r] * d[0] + J[3 * r + 1] * d[1] + J[3 * r + 2] * d[2];
        cnt++;
    }
    if (cnt > 0) {
        for (int r = 0; r < 3; r++) pred[r] = acc[r] / cnt;
        return;
    }
    uint32_t nb0 = p->nb_start[k], nb1 = p->nb_start[k + 1];
    if (nb1 > nb0) { /* move with the decoded neighbours */
        for (uint32_t i = nb0; i < nb1; i++)
            for (int r = 0; r < 3; r++) acc[r] += p->cur[3 * (size_t)p->nb[i] + (size_t)r] - ref[3 * (size_t)p->nb[i] + (size_t)r];
        for (int r = 0; r < 3; r++) pred[r] = pv[r] + acc[r] / (nb1 - nb0);
        return;
    }
    for (int r = 0; r < 3; r++) /* a component's first vertex: constant velocity */
        pred[r] = pv[r] + (ref2 ? pv[r] - ref2[3 * (size_t)v + (size_t)r] : 0.0);
}

int sac__pred_local_frame_finite(const sac_pred *p, uint32_t v)
{
    /* a NaN or zero length takes the world axes; a finite positive one gives an n of about
     * unit length, whose t1 is at least sqrt(2/3) of it: only an infinite one makes B
     * non-finite */
    const double *nv = p->normal + 3 * (size_t)v;
    const double s = nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2];
    return !(s > DBL_MAX);
}

/* An orthonormal frame (t1, t2, n) at vertex v from the previous frame's normal, or the
 * world axes where the normal vanishes; deterministic (the tangent comes from the world axis
 * least aligned with n). */
void sac__pred_local_frame(const sac_pred *p, uint32_t v, double B[9])
{
    const double *nv = p->normal + 3 * (size_t)v;
    double len = sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
    if (!(len > 0)) {
        for (int i = 0; i < 9; i++) B[i] = (i % 4 == 0) ? 1.0 : 0.0;
        return;
    }
    double n[3] = {nv[0] / len, nv[1] / len, nv[2] / len};
    int axis = fabs(n[0]) <= fabs(n[1]) && fabs(n[0]) <= fabs(n[2]) ? 0 : fabs(n[1]) <= fabs(n[2]) ? 1 : 2;
    double e[3] = {0, 0, 0};
    e[axis] = 1;
    double t1[3] = {n[1] * e[2] - n[2] * e[1], n[2] * e[0] - n[0] * e[2], n[0] * e[1] - n[1] * e[0]};
    double l1 = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int i = 0; i < 3; i++) t1[i] /= l1;
    double t2[3] = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
    /* columns: B[3 r + c] is row r of column c */
    for (int r = 0; r < 3; r++) {
        B[3 * r + 0] = t1[r];
        B[3 * r + 1] = t2[r];
        B[3 * r + 2] = n[r];
    }
}