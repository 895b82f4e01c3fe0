/* postfilter.c - the temporal post-filter (postfilter.h). */
#include <math.h>
#include <string.h>

#include "predictive/postfilter.h"
#include "backend/context.h"
#include "predictive/gop.h"
#include "geometry/local_fit.h"
#include "geometry/normals.h"

struct sac_postfilter {
    const sac_allocator *a;
    size_t n, m;
    uint32_t *start, *ring; /* CSR: vertex v's ring is ring[start[v] .. start[v + 1]) */
    const uint32_t *faces;  /* the caller's (m x 3), which outlive pf */
    double *nrm;            /* scratch: the normals of a pass's frames ((gop + 1) x n x 3) */
    unsigned gop;
    double *pass, *est;     /* scratch: one pass's output of a segment (gop x n x 3), an estimate */
    double *ests;           /* encoder: every target's estimate of a pass (gop x n x 3), made on first use */
    const sac_backend *be;  /* the table whose postfilter_estimate runs (the C reference until bound) */
    sac_backend_filter *be_state;
    sac_backend_filter *cpu_state; /* while bound to another table: the C reference's, its fallback */
    sac_message fallback;   /* why a bound table fell back to the C reference; empty if it did not */
};

void sac__postfilter_destroy(sac_postfilter *pf)
{
    if (!pf) return;
    if (pf->be_state) pf->be->filter_destroy(pf->be_state);
    if (pf->cpu_state) sac__backend_cpu.filter_destroy(pf->cpu_state);
    sac__free(pf->a, pf->start);
    sac__free(pf->a, pf->ring);
    sac__free(pf->a, pf->nrm);
    sac__free(pf->a, pf->pass);
    sac__free(pf->a, pf->est);
    sac__free(pf->a, pf->ests);
    sac__free(pf->a, pf);
}

/* inserts u into the sorted list l of *len entries (capacity cap), dropping the largest past it */
static void insert_sorted(uint32_t *l, uint32_t *len, uint32_t cap, uint32_t u)
{
    uint32_t i = *len;
    while (i > 0 && l[i - 1] > u) i--;
    if (i > 0 && l[i - 1] == u) return;
    if (i == cap) return;
    uint32_t end = *len < cap ? *len : cap - 1;
    memmove(l + i + 1, l + i, (end - i) * sizeof *l);
    l[i] = u;
    if (*len < cap) (*len)++;
}

sac_error sac__postfilter_create(const sac_allocator *a, sac_message *msg, size_t n, size_t m, const uint32_t *faces,
                                 unsigned gop, sac_postfilter **out)
{
    *out = NULL;
    sac_postfilter *pf = sac__alloc(a, 1, sizeof *pf);
    if (!pf) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    pf->a = a;
    pf->n = n;
    pf->ests = NULL;
    pf->start = sac__alloc(a, n + 1, sizeof *pf->start);
    uint32_t *len = sac__alloc(a, n + 1, sizeof *len);
    pf->ring = sac__alloc(a, n * SAC_POSTFILTER_RING + 1, sizeof *pf->ring);
    pf->m = m;
    pf->faces = faces;
    pf->nrm = sac__alloc(a, ((size_t)gop + 1) * 3 * n, sizeof *pf->nrm);
    pf->gop = gop;
    pf->pass = sac__alloc(a, (size_t)gop * 3 * n, sizeof *pf->pass);
    pf->est = sac__alloc(a, 3 * n, sizeof *pf->est);
    if (!pf->start || !len || !pf->ring || !pf->nrm || !pf->pass || !pf->est) {
        sac__free(a, len);
        sac__postfilter_destroy(pf);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    memset(len, 0, (n + 1) * sizeof *len);
    for (size_t j = 0; j < m; j++)
        for (int c = 0; c < 3; c++) {
            const uint32_t v = faces[3 * j + (size_t)c];
            for (int d = 1; d < 3; d++) {
                const uint32_t u = faces[3 * j + (size_t)((c + d) % 3)];
                insert_sorted(pf->ring + (size_t)v * SAC_POSTFILTER_RING, len + v, SAC_POSTFILTER_RING, u);
            }
        }
    /* compact the fixed-width lists */
    uint32_t at = 0;
    for (size_t v = 0; v < n; v++) {
        pf->start[v] = at;
        memmove(pf->ring + at, pf->ring + v * SAC_POSTFILTER_RING, len[v] * sizeof *pf->ring);
        at += len[v];
    }
    pf->start[n] = at;
    sac__free(a, len);
    pf->be = &sac__backend_cpu;
    pf->be_state = pf->cpu_state = NULL;
    pf->fallback.text[0] = 0;
    const sac_backend_filter_mesh mesh = {n, pf->start, pf->ring, (size_t)gop + 1};
    sac_error err = sac__cpu_filter_create(a, msg, NULL, &mesh, &pf->be_state);
    if (err != SAC_OK) {
        sac__postfilter_destroy(pf);
        return err;
    }
    *out = pf;
    return SAC_OK;
}

sac_error sac__postfilter_bind_table(sac_postfilter *pf, sac_context *ctx, const sac_backend *be, sac_message *msg)
{
    const sac_backend_filter_mesh mesh = {pf->n, pf->start, pf->ring, (size_t)pf->gop + 1};
    sac_backend_filter *st = NULL, *cpu = NULL;
    sac_error err = be->filter_create(ctx, msg, &mesh, &st);
    /* another table falls back to the C reference, which then needs a state of its own */
    if (err == SAC_OK && be != &sac__backend_cpu) err = sac__backend_cpu.filter_create(ctx, msg, &mesh, &cpu);
    if (err != SAC_OK) {
        if (st) be->filter_destroy(st);
        return err;
    }
    pf->be->filter_destroy(pf->be_state);
    if (pf->cpu_state) sac__backend_cpu.filter_destroy(pf->cpu_state);
    pf->be = be;
    pf->be_state = st;
    pf->cpu_state = cpu;
    return SAC_OK;
}

sac_error sac__postfilter_bind(sac_postfilter *pf, sac_context *ctx, sac_message *msg)
{
    return sac__postfilter_bind_table(pf, ctx, ctx->be, msg);
}

const char *sac__postfilter_fallback(const sac_postfilter *pf) { return pf->fallback.text; }

const char *sac__postfilter_table_name(const sac_postfilter *pf) { return pf->be->name; }

/* The frames frame f (a < f <= b) is estimated from: f + o for o = -1, 1, -2, 2, -4, 4 in that
 * order, those in [a, b]. Returns how many. */
static size_t window(size_t a, size_t b, size_t f, size_t out[SAC_POSTFILTER_WINDOW])
{
    static const int offs[SAC_POSTFILTER_WINDOW] = {-1, 1, -2, 2, -4, 4};
    size_t k = 0;
    for (int i = 0; i < SAC_POSTFILTER_WINDOW; i++) {
        const long long s = (long long)f + offs[i];
        if (s >= (long long)a && s <= (long long)b) out[k++] = (size_t)s;
    }
    return k;
}

/* Each vertex's normal in frame x (geometry/normals.h), normalized; zero where it has no
 * positive finite length. */
static void normals(const sac_postfilter *pf, const double *x, double *nrm)
{
    sac__vertex_normals(pf->n, pf->m, pf->faces, x, nrm);
    for (size_t v = 0; v < pf->n; v++) {
        double *nv = nrm + 3 * v;
        const double len = sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        for (int r = 0; r < 3; r++) nv[r] = len > 0 && isfinite(len) ? nv[r] / len : 0.0;
    }
}

/* v's ring in frame q, gathered once for all its fits: the centroid qc and the offsets from it. */
typedef struct ring_target {
    uint32_t count;
    double qc[3], d[3 * SAC_POSTFILTER_RING];
} ring_target;

static void ring_gather(const sac_backend_filter_mesh *pf, size_t v, const double *q, ring_target *t)
{
    const uint32_t r0 = pf->start[v], count = pf->start[v + 1] - r0;
    t->count = count;
    if (count < 3) return; /* no fit */
    for (int r = 0; r < 3; r++) t->qc[r] = 0;
    for (uint32_t i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) t->qc[r] += q[3 * (size_t)pf->ring[r0 + i] + (size_t)r];
    for (int r = 0; r < 3; r++) t->qc[r] /= (double)count;
    for (uint32_t i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) t->d[3 * i + (uint32_t)r] = q[3 * (size_t)pf->ring[r0 + i] + (size_t)r] - t->qc[r];
}

/* The half of a ring fit that the ring in frame p (normal np at v) alone decides, kept for
 * every target frame it serves: the offsets da_i = p_i - pc, p_v - pc, lambda and
 * M = (P + lambda np np^T)^-1. */
typedef struct ring_source {
    int ok; /* 0: no fit from this frame (fewer than 3 neighbours, a singular system) */
    double dx[3], lambda, M[9], da[3 * SAC_POSTFILTER_RING];
} ring_source;

static void source_prepare(const sac_backend_filter_mesh *pf, size_t v, const double *p, const double np[3], ring_source *s)
{
    const uint32_t r0 = pf->start[v], count = pf->start[v + 1] - r0;
    s->ok = 0;
    if (count < 3) return;
    double a[3 * SAC_POSTFILTER_RING], pc[3] = {0, 0, 0};
    for (uint32_t i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) {
            a[3 * i + (uint32_t)r] = p[3 * (size_t)pf->ring[r0 + i] + (size_t)r];
            pc[r] += a[3 * i + (uint32_t)r];
        }
    for (int r = 0; r < 3; r++) pc[r] /= (double)count;
    double P[9] = {0};
    for (uint32_t i = 0; i < count; i++) {
        double *da = s->da + 3 * i;
        for (int r = 0; r < 3; r++) da[r] = a[3 * i + (uint32_t)r] - pc[r];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) P[3 * r + c] += da[r] * da[c];
    }
    s->lambda = SAC_POSTFILTER_RIDGE * (P[0] + P[4] + P[8]) / 3.0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) P[3 * r + c] += s->lambda * np[r] * np[c];
    if (!sac__inverse3(P, s->M)) return;
    const double *x = p + 3 * v;
    for (int r = 0; r < 3; r++) s->dx[r] = x[r] - pc[r];
    s->ok = 1;
}

/* Sources side by side (source_prepare_lanes, source_fit_lanes): each lane's operations are
 * its own, in the scalar functions' order, so the bits are theirs; the lanes let the CPU
 * overlap their divisions and use its vector units (as the predictor's fits do). */
#define PF_LANES SAC_HORN_LANES

/* source_prepare of v from the frames p[l] (normals np[l] at v) into s[l], l < lanes <= PF_LANES */
static void source_prepare_lanes(const sac_backend_filter_mesh *pf, size_t v, size_t lanes, const double *const p[],
                                 const double *const np[], ring_source *const s[])
{
    enum { L = PF_LANES };
    const uint32_t r0 = pf->start[v], count = pf->start[v + 1] - r0;
    if (count < 3 || lanes != L) {
        for (size_t l = 0; l < lanes; l++) source_prepare(pf, v, p[l], np[l], s[l]);
        return;
    }
    double pc[3][L] = {{0}}, P[9][L] = {{0}}, c[9][L], det[L];
    for (uint32_t i = 0; i < count; i++) {
        const size_t u = 3 * (size_t)pf->ring[r0 + i];
        for (int r = 0; r < 3; r++)
            for (int l = 0; l < L; l++) pc[r][l] += p[l][u + (size_t)r];
    }
    for (int r = 0; r < 3; r++)
        for (int l = 0; l < L; l++) pc[r][l] /= (double)count;
    for (uint32_t i = 0; i < count; i++) {
        const size_t u = 3 * (size_t)pf->ring[r0 + i];
        for (int l = 0; l < L; l++) {
            double *da = s[l]->da + 3 * i;
            for (int r = 0; r < 3; r++) da[r] = p[l][u + (size_t)r] - pc[r][l];
            for (int r = 0; r < 3; r++)
                for (int k = 0; k < 3; k++) P[3 * r + k][l] += da[r] * da[k];
        }
    }
    for (int l = 0; l < L; l++) {
        s[l]->lambda = SAC_POSTFILTER_RIDGE * (P[0][l] + P[4][l] + P[8][l]) / 3.0;
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++) P[3 * r + k][l] += s[l]->lambda * np[l][r] * np[l][k];
    }
    sac__cofactors3_lanes((const double(*)[L])P, c, det); /* sac__inverse3's, then its divisions */
    for (int i = 0; i < 9; i++)
        for (int l = 0; l < L; l++) s[l]->M[i] = c[i][l] / det[l];
    for (int l = 0; l < L; l++) {
        s[l]->ok = det[l] > 0 && isfinite(det[l]);
        for (int r = 0; r < 3; r++) s[l]->dx[r] = p[l][3 * v + (size_t)r] - pc[r][l];
    }
}

/* The other half: the fit's out from a prepared source s to the ring t (normal nq). */
static int source_fit(const ring_source *s, const ring_target *t, const double np[3], const double nq[3], double out[3])
{
    double H[9] = {0};
    for (uint32_t i = 0; i < t->count; i++) {
        const double *db = t->d + 3 * i, *da = s->da + 3 * i;
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) H[3 * r + c] += db[r] * da[c];
    }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) H[3 * r + c] += s->lambda * nq[r] * np[c];
    double J[9], norm2 = 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            J[3 * r + c] = H[3 * r] * s->M[c] + H[3 * r + 1] * s->M[3 + c] + H[3 * r + 2] * s->M[6 + c];
            norm2 += J[3 * r + c] * J[3 * r + c];
        }
    if (!(norm2 <= 3.0 * SAC_LOCAL_FIT_MAX_STRETCH * SAC_LOCAL_FIT_MAX_STRETCH)) return 0;
    const double *d = s->dx;
    for (int r = 0; r < 3; r++) out[r] = t->qc[r] + J[3 * r] * d[0] + J[3 * r + 1] * d[1] + J[3 * r + 2] * d[2];
    return 1;
}

/* source_fit of the sources s[l] (normals np[l]) to the ring t (normal nq), l < lanes <= PF_LANES:
 * ok[l] and out[l] */
static void source_fit_lanes(const ring_source *const s[], size_t lanes, const ring_target *t, const double *const np[],
                             const double nq[3], int ok[], double out[][3])
{
    enum { L = PF_LANES };
    if (lanes != L) {
        for (size_t l = 0; l < lanes; l++) ok[l] = source_fit(s[l], t, np[l], nq, out[l]);
        return;
    }
    double H[9][L] = {{0}}, J[9][L], norm2[L] = {0};
    for (uint32_t i = 0; i < t->count; i++) {
        const double *db = t->d + 3 * i;
        for (int l = 0; l < L; l++) {
            const double *da = s[l]->da + 3 * i;
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) H[3 * r + c][l] += db[r] * da[c];
        }
    }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            for (int l = 0; l < L; l++) H[3 * r + c][l] += s[l]->lambda * nq[r] * np[l][c];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            for (int l = 0; l < L; l++) {
                const double *M = s[l]->M;
                J[3 * r + c][l] = H[3 * r][l] * M[c] + H[3 * r + 1][l] * M[3 + c] + H[3 * r + 2][l] * M[6 + c];
                norm2[l] += J[3 * r + c][l] * J[3 * r + c][l];
            }
    for (int l = 0; l < L; l++) {
        ok[l] = norm2[l] <= 3.0 * SAC_LOCAL_FIT_MAX_STRETCH * SAC_LOCAL_FIT_MAX_STRETCH;
        const double *d = s[l]->dx;
        for (int r = 0; r < 3; r++)
            out[l][r] = t->qc[r] + J[3 * r][l] * d[0] + J[3 * r + 1][l] * d[1] + J[3 * r + 2][l] * d[2];
    }
}

/* v's 1-ring fit from frame p (normal np at v) to the ring t (normal nq): with the ring's
 * centroids pc, qc, P = sum (p_i - pc)(p_i - pc)^T, H = sum (q_i - qc)(p_i - pc)^T and
 * lambda = SAC_POSTFILTER_RIDGE trace(P) / 3, J = (H + lambda nq np^T)(P + lambda np np^T)^-1:
 * the affine map of the ring, which does not span its normal, told to carry p's normal onto
 * q's (no polar decomposition: 6 fits per vertex and frame). Writes J's image of p_v into
 * out; 0 where there is no fit (fewer than 3 neighbours, a singular system, or a map whose
 * squared Frobenius norm is not at most 3 SAC_LOCAL_FIT_MAX_STRETCH^2). */
static int ring_fit(const sac_backend_filter_mesh *pf, size_t v, const double *p, const ring_target *t, const double np[3],
                    const double nq[3], double out[3])
{
    ring_source s;
    source_prepare(pf, v, p, np, &s);
    return s.ok && source_fit(&s, t, np, nq, out);
}

size_t sac__postfilter_pass_scratch(size_t frames) { return frames * sizeof(ring_source); }

void sac__postfilter_pass_range(const sac_backend_filter_mesh *mesh, size_t v0, size_t v1, const sac_backend_filter_pass *pass,
                                void *scratch)
{
    ring_source *src = scratch; /* mesh->frames of them: len + 1 <= gop + 1 */
    uint8_t need[SAC_GOP_MAX + 1] = {0};
    for (size_t i = 0; i < pass->len; i++)
        if (pass->kappa[i])
            for (size_t j = 0; j < pass->nw[i]; j++) need[pass->win[i][j]] = 1;
    ring_target t;
    size_t needed[SAC_GOP_MAX + 1], nneed = 0;
    for (size_t s = 0; s <= pass->len; s++)
        if (need[s]) needed[nneed++] = s;
    for (size_t v = v0; v < v1; v++) {
        for (size_t x = 0; x < nneed; x += PF_LANES) {
            const size_t lanes = nneed - x < PF_LANES ? nneed - x : PF_LANES;
            const double *p[PF_LANES], *np[PF_LANES];
            ring_source *sp[PF_LANES];
            for (size_t l = 0; l < lanes; l++) {
                const size_t s = needed[x + l];
                p[l] = pass->src[s], np[l] = pass->nsrc[s] + 3 * v, sp[l] = src + s;
            }
            source_prepare_lanes(mesh, v, lanes, p, np, sp);
        }
        for (size_t i = 0; i < pass->len; i++) {
            const double *cur = pass->src[i + 1] + 3 * v;
            double *dst = pass->dst[i] + 3 * v;
            if (!pass->kappa[i]) {
                for (int r = 0; r < 3; r++) dst[r] = cur[r];
                continue;
            }
            /* sac__postfilter_estimate_range's estimate of v, then the segment's apply */
            double acc[3] = {0, 0, 0};
            unsigned used = 0;
            ring_gather(mesh, v, pass->src[i + 1], &t);
            const ring_source *fs[SAC_POSTFILTER_WINDOW];
            const double *np[SAC_POSTFILTER_WINDOW];
            size_t nf = 0;
            for (size_t j = 0; j < pass->nw[i] && t.count >= 3; j++) { /* the window's sources with a fit, in order */
                const size_t s = pass->win[i][j];
                if (src[s].ok) fs[nf] = src + s, np[nf++] = pass->nsrc[s] + 3 * v;
            }
            for (size_t x = 0; x < nf; x += PF_LANES) {
                const size_t lanes = nf - x < PF_LANES ? nf - x : PF_LANES;
                int ok[PF_LANES];
                double out[PF_LANES][3];
                source_fit_lanes(fs + x, lanes, &t, np + x, pass->nsrc[i + 1] + 3 * v, ok, out);
                for (size_t l = 0; l < lanes; l++) {
                    if (!ok[l]) continue;
                    for (int r = 0; r < 3; r++) acc[r] += out[l][r];
                    used++;
                }
            }
            const double k = (double)pass->kappa[i] / SAC_POSTFILTER_ONE;
            for (int r = 0; r < 3; r++) {
                const double e = used ? acc[r] / (double)used : cur[r];
                const double est = isfinite(e) ? e : cur[r];
                dst[r] = pass->estimates ? est : cur[r] + k * (est - cur[r]);
            }
        }
    }
}

void sac__postfilter_estimate_range(const sac_backend_filter_mesh *pf, size_t v0, size_t v1, const double *cur,
                                    const double *ncur, const double *const *refs, const double *const *nrefs,
                                    size_t k, double *est)
{
    ring_target t;
    for (size_t v = v0; v < v1; v++) {
        double acc[3] = {0, 0, 0}, o[3];
        unsigned used = 0;
        ring_gather(pf, v, cur, &t);
        for (size_t j = 0; j < k && t.count >= 3; j++) {
            if (!ring_fit(pf, v, refs[j], &t, nrefs[j] + 3 * v, ncur + 3 * v, o)) continue;
            for (int r = 0; r < 3; r++) acc[r] += o[r];
            used++;
        }
        for (int r = 0; r < 3; r++) {
            const double e = used ? acc[r] / (double)used : cur[3 * v + (size_t)r];
            /* a non-finite estimate (overflowing input) leaves the vertex as decoded */
            est[3 * v + (size_t)r] = isfinite(e) ? e : cur[3 * v + (size_t)r];
        }
    }
}

/* pf->est = the estimate of frame cur through the bound table; where that fails (a device
 * error) the C reference, which gives the same bits, computes it instead and pf stays on it,
 * keeping the device's message (sac__postfilter_fallback). */
static void estimate(sac_postfilter *pf, const double *cur, const double *ncur, const double *const *refs,
                     const double *const *nrefs, size_t k)
{
    if (pf->be != &sac__backend_cpu) {
        if (pf->be->postfilter_estimate(pf->be_state, &pf->fallback, cur, ncur, refs, nrefs, k, pf->est) == SAC_OK)
            return;
        pf->be->filter_destroy(pf->be_state);
        pf->be = &sac__backend_cpu;
        pf->be_state = pf->cpu_state;
        pf->cpu_state = NULL;
    }
    pf->be->postfilter_estimate(pf->be_state, NULL, cur, ncur, refs, nrefs, k, pf->est);
}

/* Encoder: the kappa in 0..SAC_POSTFILTER_ONE that brings cur + kappa/16 (est - cur) nearest
 * target in the least-squares sense (the continuous optimum, rounded and clamped). */
static unsigned choose_kappa(size_t n, const double *cur, const double *est, const double *target)
{
    double num = 0, den = 0;
    for (size_t i = 0; i < 3 * n; i++) {
        const double d = est[i] - cur[i];
        num += d * (target[i] - cur[i]);
        den += d * d;
    }
    if (!(den > 0) || !(num > 0)) return 0;
    const double k = floor(SAC_POSTFILTER_ONE * num / den + 0.5);
    return k >= SAC_POSTFILTER_ONE ? SAC_POSTFILTER_ONE : (unsigned)k;
}

/* out = cur + kappa / 16 (est - cur), per coordinate (out may be est). */
static void apply(size_t n, const double *cur, const double *est, unsigned kappa, double *out)
{
    const double k = (double)kappa / SAC_POSTFILTER_ONE;
    for (size_t i = 0; i < 3 * n; i++) out[i] = cur[i] + k * (est[i] - cur[i]);
}

void sac__postfilter_segment(sac_postfilter *pf, size_t a, size_t b, int b_intra, unsigned passes,
                             const double *const *in, const double *const *target, uint8_t *kappa, double *const *out)
{
    const size_t n3 = 3 * pf->n, len = b - a;
    const double *src[SAC_GOP_MAX + 1], *nsrc[SAC_GOP_MAX + 1];
    /* the table's whole pass, which gives the per-target loop's bits below: the decoder's, and
     * the encoder's where it has room for every target's estimate (its fits of each frame are
     * then made once for all the targets whose window holds it, instead of once per target) */
    if (target && pf->be->postfilter_pass && !pf->ests) pf->ests = sac__alloc(pf->a, (size_t)pf->gop * n3, sizeof *pf->ests);
    const int whole = pf->be->postfilter_pass && (!target || pf->ests);
    for (unsigned p = 0; p < passes; p++) {
        /* the last pass writes out; the others alternate with the scratch so that a pass reads
         * the last one's output whole (frame a: as decoded) */
        const int to_out = (passes - 1 - p) % 2 == 0;
        for (size_t s = 0; s <= len; s++) {
            src[s] = p == 0 || s == 0 ? in[s] : to_out ? pf->pass + (s - 1) * n3 : out[s - 1];
            nsrc[s] = pf->nrm + s * n3;
            if (p == 0 || s > 0) normals(pf, src[s], pf->nrm + s * n3); /* frame a's stay */
        }
        if (whole) {
            double *dst[SAC_GOP_MAX];
            unsigned kap[SAC_GOP_MAX];
            size_t nw[SAC_GOP_MAX], win[SAC_POSTFILTER_WINDOW];
            uint8_t widx[SAC_GOP_MAX][SAC_POSTFILTER_WINDOW];
            for (size_t i = 0; i < len; i++) {
                const size_t f = a + 1 + i;
                dst[i] = target ? pf->ests + i * n3 : to_out ? out[i] : pf->pass + i * n3;
                kap[i] = f == b && b_intra ? 0 : target ? 1 : kappa[p * len + i]; /* the encoder: every estimate */
                nw[i] = window(a, b, f, win);
                for (size_t j = 0; j < nw[i]; j++) widx[i][j] = (uint8_t)(win[j] - a);
            }
            const sac_backend_filter_pass ps = {len, src, nsrc, kap, nw, (const uint8_t(*)[SAC_POSTFILTER_WINDOW])widx, dst,
                                                target != NULL};
            pf->be->postfilter_pass(pf->be_state, &ps);
            for (size_t i = 0; target && i < len; i++) { /* the encoder: each strength from its estimate, then the blend */
                double *to = to_out ? out[i] : pf->pass + i * n3;
                const double *cur = src[i + 1];
                const unsigned k = kap[i] ? choose_kappa(pf->n, cur, pf->ests + i * n3, target[i]) : 0;
                kappa[p * len + i] = (uint8_t)k;
                if (k) apply(pf->n, cur, pf->ests + i * n3, k, to);
                else if (to != cur) memcpy(to, cur, n3 * sizeof *to);
            }
            continue;
        }
        for (size_t f = a + 1; f <= b; f++) {
            const size_t i = f - a - 1;
            double *dst = to_out ? out[i] : pf->pass + i * n3;
            const double *cur = src[f - a];
            unsigned k = 0;
            if (!(f == b && b_intra)) {
                size_t win[SAC_POSTFILTER_WINDOW];
                const double *refs[SAC_POSTFILTER_WINDOW], *nrefs[SAC_POSTFILTER_WINDOW];
                const size_t nw = window(a, b, f, win);
                for (size_t j = 0; j < nw; j++) refs[j] = src[win[j] - a], nrefs[j] = nsrc[win[j] - a];
                if (target || (k = kappa[p * len + i]) != 0) estimate(pf, cur, nsrc[f - a], refs, nrefs, nw);
                if (target) {
                    k = choose_kappa(pf->n, cur, pf->est, target[i]);
                    kappa[p * len + i] = (uint8_t)k;
                }
            } else if (target) {
                kappa[p * len + i] = 0;
            }
            if (k) apply(pf->n, cur, pf->est, k, dst);
            else if (dst != cur) memcpy(dst, cur, n3 * sizeof *dst);
        }
    }
}
