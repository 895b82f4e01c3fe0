/* predictive.c - the predictive mode (see predictive.h and codec/gop.h).
 *
 * Traversal: one component at a time from its lowest vertex, breadth-first or (format 1.7)
 * the vertex with the most decoded neighbours first (codec/pred_order.c), so every vertex
 * but a component's first has decoded neighbours when it is coded.
 * Prediction of vertex v in an inter-coded frame: the local motion that best maps v's
 * decoded 2-ring in the reference frame onto the same vertices already decoded in this
 * frame, applied to v's reference position: rigid (Kabsch), or from format 1.2 on an affine
 * map pulled toward the rigid one, as the frame's fit byte says (the encoder codes the frame
 * with each of the SAC_PRED_FITS fits and keeps the smallest). A P-frame has one reference
 * (the anchor before); a B-frame has one on each side and takes the mean of the two
 * predictions weighted by distance, which interpolates the local shape between them. From
 * format 1.6 a frame may also mix in the anchors before its references (predict_mix): each
 * vertex's mix is fitted to its decoded 2-ring, so a pose that comes back is predicted from
 * where it was seen before. Where no fit exists, the
 * deformation gradient of a decoded neighbouring triangle carries v (Sumner's fourth vertex,
 * geometry/gradient.c); failing that v moves with its decoded neighbours (P) or is
 * interpolated (B); a component's first vertex moves with constant velocity (P).
 * Coding: DPCM. The residual x - prediction, expressed in the vertex's local frame (two
 * tangents and the normal of the reference frame), is quantized to a multiple of the step
 * (format 1.9: optionally the vertex's own, from its edge lengths in frame 0) with a dead
 * zone and coded per axis by adaptive Exp-Golomb, the context chosen by the size of the
 * decoded neighbours' residuals in this frame and of v's own in the reference frame;
 * with residual coder 1 (format 1.4) the sign has contexts of its own and the models carry on
 * from frame to frame (predictive.h).
 * What the encoder aims at (aim(), encoder only): STED measures each neighbourhood's shape,
 * so the encoder follows part of the error its decoded neighbours share, within a hard cap.
 * Error bound: |decoded - input| <= drift_max + |dead zone| steps, where the dead
 * zone is 0.6 step per tangent axis and 0.75 along the normal in P-frames, 2.5 times that in
 * B-frames and 3.5 times in those no frame refers to (the encoder's dz_scale; sac.h states
 * it). Frame 0 and I-frames are snapped to a grid 2^intra_shift times
 * finer (format 1.3) and coded spatially. */
#include "predictive/predictive.h"
#include "predictive/order.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "coding/mesh_connectivity.h"
#include "coding/face_order.h"
#include "coding/mesh_positions.h"
#include "coding/mesh_traversal.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"
#include "common/alloc.h"
#include "geometry/gradient.h"
#include "geometry/local_fit.h"
#include "geometry/normals.h"
#include "geometry/mix.h"

#define MAX_CAND 6
#define MAX_NB 8
#define MAX_RING 16 /* decoded vertices of the 2-ring used for the local rigid fit */
#define NB_BUCKETS 5
#define PREV_BUCKETS 3
#define NCTX (NB_BUCKETS * PREV_BUCKETS)
/* Grid coordinates beyond 2^40 steps from the origin are damage, not data. */
#define Q_LIMIT ((int64_t)1 << 40)
/* The encoder's dead zone, in steps: a residual is coded as 0 while |x - prediction| is below
 * it. Above 1/2 it trades a little error for far fewer non-zero residuals, which also keeps
 * the decoded neighbourhoods consistent from frame to frame, so the predictions that use them
 * stay good. With P-frames only 0.75 was best (horse_collapse: 4.62 bpvf at STED 0.0137
 * against about 5.05 with 0.5; 1.0 worse again). With B-frames the anchors are worth more:
 * 0.6 here and 1.5 in B-frames (SAC_PRED_B_DEADZONE_SCALE 2.5) against 0.75 and 1.5 gives,
 * at STED 0.02, pdance 1.90 against 1.91 bpvf, horse_collapse 2.54 against 2.62, pjump 3.33
 * against 3.43 (0.5 and 1.5: 1.93, 2.55; 1.0 and 1.5: 2.10, 2.84). An encoder choice only:
 * the decoder never sees it. */
#ifndef SAC_PRED_DEADZONE /* bench/ablations_predictive.py builds with -DSAC_PRED_DEADZONE=... */
#define SAC_PRED_DEADZONE 0.6
#endif
/* Along the normal. STED barely sees an error there, and with P-frames only a wider dead zone
 * paid (pdance at STED 0.02: 1.5 gave 2.49 bpvf against 2.61 with 0.75); with B-frames it no
 * longer does (gop 8: 0.75 gives 1.91, 1.0 1.96, 1.5 2.08; horse_collapse 2.62, 2.61, 2.66). */
#ifndef SAC_PRED_DEADZONE_NORMAL /* bench/ablations_predictive.py builds with -DSAC_PRED_DEADZONE_NORMAL=... */
#define SAC_PRED_DEADZONE_NORMAL 0.75
#endif
/* How much of the decoded neighbours' shared error the encoder follows (see aim(); on pdance
 * at STED 0.02: 0.5 -> 2.75 bpvf, 0.7 -> 2.65, 0.85 -> 2.61, 1.0 lets KG grow to 0.4 %). */
#ifndef SAC_PRED_DRIFT_FOLLOW /* bench/ablations_predictive.py builds with -DSAC_PRED_DRIFT_FOLLOW=... */
#define SAC_PRED_DRIFT_FOLLOW 0.85
#endif
/* The most it follows, in steps, is p->drift_max (SAC_PRED_DRIFT_MAX_DEFAULT, 3, unless the
 * caller sets sac_encode_options.drift_max): on pdance at STED 0.02 a cap of 3 costs 4 % more
 * bits than none and cuts KG from 0.35 % to 0.22 % (2 costs 6 %); with it the error has a
 * hard bound. At loose targets KG has room to spare: at STED 0.1 no cap codes pjump in 0.519
 * bpvf against 0.566 (KG 2.8 % against 1.6 %), samba in 0.538 against 0.577. */
#define SAC_PRED_MOVED_WEIGHT 3.0
/* Format 1.7 (GRID's plan, SAC_PRED_PLAN_NEAR): a ring's decoded neighbours, nearer the vertex
 * than the rest of its 2-ring, weigh this much more in the local fits and the mixes. Measured
 * at step 0.03 (order-free, the vertex order most decoded first), bpvf against 1: horse_collapse
 * 1.814 / 1.812 / 1.802 / 1.804 with 2 / 2.5 / 3 / 5 against 1.856 (0.5: 1.914), pdance 0.712
 * / - / 0.707 with 2 / 2.5 / 3 against 0.728, samba 0.969 with 2.5 against 1.016, pjump 1.327
 * against 1.383; STED within 1.5 %. With it (SAC_PRED_PLAN_DIST), each ring vertex's weight is
 * also divided by its distance from the vertex in the reference frame (relative to the ring's
 * mean): horse_collapse 1.771 against 1.812, samba 0.953 against 0.969, pjump 1.310 against
 * 1.327, pdance 0.704 (STED 0.0161) against 0.707 (0.0160) with 3; the distance squared: horse
 * 1.787, pdance 0.714. */
#define SAC_PRED_NEAR_WEIGHT 2.5
/* the mesh coder's grid positions take up to 30 bits per coordinate */
#define SAC_MESH_MAX_GRID_BITS 30

struct sac_pred {
    const sac_allocator *a;
    size_t n, m;
    uint32_t *faces;
    double origin[3], step;
    double drift_max;           /* encoder only: in steps */
    double near_weight;         /* format 1.7: the weight of a ring's decoded neighbours (1 before) */
    int dist_weight;            /* format 1.7: weights fall with the distance (SAC_PRED_PLAN_DIST) */
    uint32_t *order;            /* n */
    uint32_t *cand_start, *cand; /* CSR by order position: predictor faces */
    uint32_t *nb_start, *nb;     /* CSR by order position: decoded neighbours */
    uint32_t *ring_start, *ring; /* CSR by order position: decoded 2-ring vertices */
    double *cur;                 /* n x 3: the frame being decoded */
    double *normal;              /* n x 3: area-weighted vertex normals of refs->a (unnormalized) */
    uint32_t *rabs;              /* n: |residual| summed over axes, this frame */
    const sac_pred_refs *refs;   /* what the frame being coded is predicted from */
    int coder;                   /* the residual coder (format 1.4: GRID's coder byte) */
    sac_eg_model model[2][NCTX][3]; /* [0]: P-frames and RFRAMEs, [1]: B-frames */
    sac_rc_bit sign[2][3][5];    /* coder 1: [set][axis][the decoded neighbours' residuals] */
    int8_t *qs;                  /* n x 3: each residual clamped to -2..2, this frame */
    double *vscale;              /* n: each vertex's step over the grid step (NULL: 1) */
};

double sac__mean_edge_length(size_t ntris, const uint32_t *faces, const double *pos)
{
    double sum = 0;
    for (size_t j = 0; j < ntris; j++)
        for (int k = 0; k < 3; k++) {
            const double *p = pos + 3 * (size_t)faces[3 * j + (size_t)k], *q = pos + 3 * (size_t)faces[3 * j + (size_t)(k + 1) % 3];
            sum += sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
        }
    return ntris ? sum / (3.0 * (double)ntris) : 0;
}

void sac__pred_destroy(sac_pred *p)
{
    if (!p) return;
    const sac_allocator *a = p->a;
    void *arrays[] = {p->faces, p->order, p->cand_start, p->cand, p->nb_start, p->nb, p->ring_start, p->ring,
                      p->cur, p->rabs, p->normal, p->qs, p->vscale};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; i++) sac__free(a, arrays[i]);
    sac__free(a, p);
}

static int has_vertex(const uint32_t *f, uint32_t v) { return f[0] == v || f[1] == v || f[2] == v; }

/* The faces of each vertex (CSR: vf_start n + 1, vf 3 m), in face order. NULLs if out of memory. */
static void vertex_faces(const sac_allocator *a, size_t n, size_t m, const uint32_t *F, uint32_t **vf_start_out,
                         uint32_t **vf_out)
{
    uint32_t *vf_start = sac__calloc(a, n + 1, sizeof *vf_start), *vf = sac__alloc(a, 3 * m + 1, sizeof *vf);
    uint32_t *fill = sac__calloc(a, n + 1, sizeof *fill);
    if (vf_start && vf && fill) {
        for (size_t j = 0; j < 3 * m; j++) vf_start[F[j] + 1]++;
        for (size_t v = 0; v < n; v++) vf_start[v + 1] += vf_start[v];
        for (size_t j = 0; j < m; j++)
            for (int k = 0; k < 3; k++) {
                const uint32_t v = F[3 * j + (size_t)k];
                vf[vf_start[v] + fill[v]++] = (uint32_t)j;
            }
    } else {
        sac__free(a, vf_start);
        sac__free(a, vf);
        vf_start = vf = NULL;
    }
    sac__free(a, fill);
    *vf_start_out = vf_start;
    *vf_out = vf;
}

/* Builds the order and, per vertex, its predictor faces and decoded neighbours. */
static sac_error build_plan(sac_pred *p, sac_message *msg, sac_pred_order_rule rule)
{
    const sac_allocator *a = p->a;
    const size_t n = p->n, m = p->m;
    const uint32_t *F = p->faces;
    sac_error err = SAC_OK;
    uint32_t *vf_start, *vf;
    vertex_faces(a, n, m, F, &vf_start, &vf);
    uint32_t *rank = sac__alloc(a, n + 1, sizeof *rank);
    p->order = sac__alloc(a, n, sizeof *p->order);
    p->cand_start = sac__alloc(a, n + 1, sizeof *p->cand_start);
    p->nb_start = sac__alloc(a, n + 1, sizeof *p->nb_start);
    p->cand = sac__alloc(a, n * MAX_CAND + 1, sizeof *p->cand);
    p->nb = sac__alloc(a, n * MAX_NB + 1, sizeof *p->nb);
    p->ring_start = sac__alloc(a, n + 1, sizeof *p->ring_start);
    p->ring = sac__alloc(a, n * MAX_RING + 1, sizeof *p->ring);
    if (!vf_start || !vf || !rank || !p->order || !p->cand_start || !p->nb_start || !p->cand || !p->nb ||
        !p->ring_start || !p->ring) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    /* rank[v] = position in the order */
    if ((err = sac__pred_order(a, msg, rule, n, m, F, vf_start, vf, p->order, rank)) != SAC_OK) goto done;
    /* per vertex: predictor faces, then decoded neighbours */
    size_t nc = 0, nn = 0;
    for (size_t k = 0; k < n; k++) {
        uint32_t v = p->order[k];
        p->cand_start[k] = (uint32_t)nc;
        p->nb_start[k] = (uint32_t)nn;
        size_t here = 0;
        /* level 1: the face across each decoded edge of a face of v */
        for (uint32_t s = vf_start[v]; s < vf_start[v + 1] && here < MAX_CAND; s++) {
            const uint32_t *f = F + 3 * (size_t)vf[s];
            uint32_t x = f[0] == v ? f[1] : f[0], y = f[2] == v ? f[1] : f[2];
            if (x == y || rank[x] >= k || rank[y] >= k) continue;
            for (uint32_t t = vf_start[x]; t < vf_start[x + 1] && here < MAX_CAND; t++) {
                const uint32_t *g = F + 3 * (size_t)vf[t];
                if (vf[t] == vf[s] || !has_vertex(g, y) || has_vertex(g, v)) continue;
                uint32_t c = g[0] != x && g[0] != y ? g[0] : g[1] != x && g[1] != y ? g[1] : g[2];
                if (rank[c] >= k) continue;
                int dup = 0;
                for (size_t i = p->cand_start[k]; i < nc; i++) dup |= p->cand[i] == vf[t];
                if (!dup) p->cand[nc++] = vf[t], here++;
            }
        }
        /* level 2: any decoded face touching a decoded neighbour */
        for (uint32_t s = vf_start[v]; s < vf_start[v + 1] && here == 0; s++) {
            const uint32_t *f = F + 3 * (size_t)vf[s];
            for (int e = 0; e < 3 && here < MAX_CAND; e++) {
                uint32_t u = f[e];
                if (u == v || rank[u] >= k) continue;
                for (uint32_t t = vf_start[u]; t < vf_start[u + 1] && here < MAX_CAND; t++) {
                    const uint32_t *g = F + 3 * (size_t)vf[t];
                    if (rank[g[0]] >= k || rank[g[1]] >= k || rank[g[2]] >= k) continue;
                    int dup = 0;
                    for (size_t i = p->cand_start[k]; i < nc; i++) dup |= p->cand[i] == vf[t];
                    if (!dup) p->cand[nc++] = vf[t], here++;
                }
            }
        }
        for (uint32_t s = vf_start[v]; s < vf_start[v + 1]; s++)
            for (int e = 0; e < 3; e++) {
                uint32_t u = F[3 * (size_t)vf[s] + (size_t)e];
                if (u == v || rank[u] >= k || nn - p->nb_start[k] >= MAX_NB) continue;
                int dup = 0;
                for (size_t i = p->nb_start[k]; i < nn; i++) dup |= p->nb[i] == u;
                if (!dup) p->nb[nn++] = u;
            }
    }
    p->cand_start[n] = (uint32_t)nc;
    p->nb_start[n] = (uint32_t)nn;
    /* the decoded 2-ring: the decoded neighbours, then their decoded neighbours */
    size_t nr = 0;
    for (size_t k = 0; k < n; k++) {
        p->ring_start[k] = (uint32_t)nr;
        for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1] && nr - p->ring_start[k] < MAX_RING; i++)
            p->ring[nr++] = p->nb[i];
        for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1]; i++) {
            uint32_t u = p->nb[i];
            for (uint32_t s = vf_start[u]; s < vf_start[u + 1]; s++)
                for (int e = 0; e < 3; e++) {
                    uint32_t w = F[3 * (size_t)vf[s] + (size_t)e];
                    if (rank[w] >= k || nr - p->ring_start[k] >= MAX_RING) continue;
                    int dup = 0;
                    for (size_t j = p->ring_start[k]; j < nr; j++) dup |= p->ring[j] == w;
                    if (!dup) p->ring[nr++] = w;
                }
        }
    }
    p->ring_start[n] = (uint32_t)nr;
done:
    sac__free(a, vf_start);
    sac__free(a, vf);
    sac__free(a, rank);
    return err;
}

/* Format 1.7 (GRID's plan byte, SAC_PRED_PLAN_LINKS): a component's first vertices have almost no decoded ring
 * of their own, so they fell back to weak predictions (the first to constant velocity over a
 * whole group of frames, the next ones to their decoded neighbours' translation), and their
 * error carried the whole component (on chickencrossing, 41 components: over half of the
 * decoded error was each component's own translation). Each component after the first, up to
 * the SAC_PRED_LINK_MAX-th, is linked to the vertex of the components before it nearest to
 * its first vertex in frame 0; that vertex and the next ones a breadth-first walk over the
 * mesh from it meets (SAC_PRED_LINK_PROXY in all, every one decoded before the component)
 * join the decoded 2-ring of each of the component's vertices whose own has fewer than
 * SAC_PRED_LINK_RING vertices (up to MAX_RING), so they move with the surface next to them.
 * Components are contiguous in the order, so the walk stays among decoded vertices.
 * Measured on chickencrossing at step 0.035 (order-free, breadth-first): 0.683 bpvf against
 * 1.000, KG 0.547 against 0.576 %, STED 0.0148 against 0.0173 (a proxy of 3 / 4 / 7 / 9 / 16 with rings under
 * 3: 0.712 / 0.698 / 0.698 / 0.699 / 0.720; 7 with rings under 4 / 5 / 6 / 8: 0.682 / 0.683 /
 * 0.699 / 0.962: a ring that holds enough of its own surface is better without). Cost:
 * SAC_PRED_LINK_MAX x nverts distances at most, once. */
#define SAC_PRED_LINK_RING 5
#define SAC_PRED_LINK_PROXY 7
#define SAC_PRED_LINK_MAX 256

sac_error sac__pred_link(sac_pred *p, sac_message *msg, const double *pos0)
{
    const sac_allocator *a = p->a;
    const size_t n = p->n;
    const uint32_t *F = p->faces;
    sac_error err = SAC_OK;
    uint32_t *vf_start, *vf;
    vertex_faces(a, n, p->m, F, &vf_start, &vf);
    uint32_t *rank = sac__alloc(a, n + 1, sizeof *rank), *seen = sac__calloc(a, n + 1, sizeof *seen);
    uint32_t *ring_start = sac__alloc(a, n + 1, sizeof *ring_start), *ring = sac__alloc(a, n * MAX_RING + 1, sizeof *ring);
    if (!vf_start || !vf || !rank || !seen || !ring_start || !ring) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto done;
    }
    for (size_t k = 0; k < n; k++) rank[p->order[k]] = (uint32_t)k;
    uint32_t proxy[SAC_PRED_LINK_PROXY];
    size_t nproxy = 0, nr = 0, roots = 0;
    for (size_t k = 0; k < n; k++) {
        if (p->nb_start[k] == p->nb_start[k + 1]) { /* a component's first vertex */
            nproxy = 0;
            if (k > 0 && roots++ < SAC_PRED_LINK_MAX) {
                const double *x = pos0 + 3 * (size_t)p->order[k];
                double best = INFINITY;
                for (size_t i = 0; i < k; i++) { /* ties: the first in the order */
                    const double *y = pos0 + 3 * (size_t)p->order[i];
                    const double d = (x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) + (x[2] - y[2]) * (x[2] - y[2]);
                    if (d < best) best = d, proxy[0] = p->order[i], nproxy = 1;
                }
                if (nproxy) seen[proxy[0]] = (uint32_t)k;
                for (size_t h = 0; h < nproxy && nproxy < SAC_PRED_LINK_PROXY; h++) {
                    const uint32_t u = proxy[h];
                    for (uint32_t s = vf_start[u]; s < vf_start[u + 1] && nproxy < SAC_PRED_LINK_PROXY; s++)
                        for (int e = 0; e < 3 && nproxy < SAC_PRED_LINK_PROXY; e++) {
                            const uint32_t w = F[3 * (size_t)vf[s] + (size_t)e];
                            if (seen[w] == (uint32_t)k || rank[w] >= k) continue;
                            seen[w] = (uint32_t)k;
                            proxy[nproxy++] = w;
                        }
                }
            }
        }
        const uint32_t r0 = p->ring_start[k], r1 = p->ring_start[k + 1];
        ring_start[k] = (uint32_t)nr;
        for (uint32_t i = r0; i < r1; i++) ring[nr++] = p->ring[i];
        if (r1 - r0 < SAC_PRED_LINK_RING)
            for (size_t i = 0; i < nproxy && nr - ring_start[k] < MAX_RING; i++) ring[nr++] = proxy[i];
    }
    ring_start[n] = (uint32_t)nr;
    sac__free(a, p->ring_start);
    sac__free(a, p->ring);
    p->ring_start = ring_start;
    p->ring = ring;
    ring_start = ring = NULL;
done:
    sac__free(a, vf_start);
    sac__free(a, vf);
    sac__free(a, rank);
    sac__free(a, seen);
    sac__free(a, ring_start);
    sac__free(a, ring);
    return err;
}

/* Model set 0 (P-frames, RFRAMEs) or 1 (B-frames) as an adaptive coder starts. */
static void models_init(sac_pred *p, int set)
{
    for (int c = 0; c < NCTX; c++)
        for (int r = 0; r < 3; r++) sac__eg_model_init(&p->model[set][c][r]);
    sac__rc_bits_init(&p->sign[set][0][0], sizeof p->sign[set] / sizeof(sac_rc_bit));
}

sac_error sac__pred_create(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                           const uint32_t *faces, const double origin[3], double step, unsigned plan,
                           sac_pred **out)
{
    *out = NULL;
    if (!(step > 0) || !isfinite(step)) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "grid step %g is not positive", step);
    sac_pred *p = sac__calloc(a, 1, sizeof *p);
    if (!p) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    p->a = a;
    p->n = nverts;
    p->m = ntris;
    memcpy(p->origin, origin, sizeof p->origin);
    p->step = step;
    p->drift_max = SAC_PRED_DRIFT_MAX_DEFAULT;
    p->near_weight = plan & SAC_PRED_PLAN_NEAR ? SAC_PRED_NEAR_WEIGHT : 1.0;
    p->dist_weight = (plan & SAC_PRED_PLAN_DIST) != 0;
    p->faces = sac__alloc(a, 3 * ntris, sizeof *p->faces);
    p->cur = sac__alloc(a, 3 * nverts, sizeof(double));
    p->normal = sac__alloc(a, 3 * nverts, sizeof(double));
    p->rabs = sac__calloc(a, nverts, sizeof *p->rabs);
    p->qs = sac__calloc(a, 3 * nverts + 1, 1);
    sac_error err = SAC_OK;
    if (!p->faces || !p->cur || !p->rabs || !p->normal || !p->qs)
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) {
        memcpy(p->faces, faces, 3 * ntris * sizeof *faces);
        err = build_plan(p, msg, plan & SAC_PRED_PLAN_ORDER ? SAC_PRED_ORDER_MOST_DECODED : SAC_PRED_ORDER_BREADTH_FIRST);
    }
    /* valid models from the start, whatever order the frames come in */
    models_init(p, 0);
    models_init(p, 1);
    if (err != SAC_OK) {
        sac__pred_destroy(p);
        return err;
    }
    *out = p;
    return SAC_OK;
}

void sac__pred_set_drift_max(sac_pred *p, double steps) { p->drift_max = steps; }

/* Format 1.9 (GRID's plan, SAC_PRED_PLAN_VSTEP): vertex v's step is the grid step times
 * sqrt(h_v / mean h), clamped to [1/2, 2], where h_v is the harmonic mean of the lengths of
 * the edges at v in decoded frame 0 (each face at v gives its two edges at v; zero lengths
 * left out) and the mean is over the vertices with an edge. STED measures each edge's
 * length change relative to its length, so a uniform step spends too few bits where the
 * triangles are small and too many where they are large; the step that minimizes the bits
 * for the same mean relative error grows with the local edge length. KG, which sees
 * absolute error, grows, so the encoder's rate control takes it only where STED binds.
 * The square root is the best of the powers 1/4, 1/2, 3/4 and 1 measured on horse_collapse
 * (order-free, KG 0.5 %, STED 0.02: 1.586, 1.566, 1.574 and 1.613 bpvf against 1.622), the
 * harmonic mean beats the arithmetic (1.559 against 1.566). */
sac_error sac__pred_scale(sac_pred *p, sac_message *msg, const double *pos0)
{
    const size_t n = p->n;
    double *inv = sac__calloc(p->a, 2 * n + 1, sizeof *inv), *cnt = inv + n;
    if (!p->vscale) p->vscale = sac__alloc(p->a, n + 1, sizeof *p->vscale);
    if (!inv || !p->vscale) {
        sac__free(p->a, inv);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    for (size_t j = 0; j < p->m; j++)
        for (int k = 0; k < 3; k++) {
            const uint32_t u = p->faces[3 * j + (size_t)k], w = p->faces[3 * j + (size_t)(k + 1) % 3];
            const double *a = pos0 + 3 * (size_t)u, *b = pos0 + 3 * (size_t)w;
            const double l = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
            if (l > 0) inv[u] += 1 / l, inv[w] += 1 / l, cnt[u] += 1, cnt[w] += 1;
        }
    double mean = 0;
    size_t used = 0;
    for (size_t v = 0; v < n; v++) /* inv[v] becomes h_v */
        if (cnt[v] > 0) inv[v] = cnt[v] / inv[v], mean += inv[v], used++;
    mean = used ? mean / (double)used : 0;
    for (size_t v = 0; v < n; v++) {
        const double r = cnt[v] > 0 && mean > 0 ? inv[v] / mean : 1.0;
        /* a damaged frame 0 can give infinities: the scale stays defined and in range */
        const double s = isfinite(r) ? sqrt(r) : 1.0;
        p->vscale[v] = !(s >= SAC_PRED_VSTEP_MIN) ? SAC_PRED_VSTEP_MIN : s > SAC_PRED_VSTEP_MAX ? SAC_PRED_VSTEP_MAX : s;
    }
    sac__free(p->a, inv);
    return SAC_OK;
}

/* vertex v's step over the grid step */
static double vertex_scale(const sac_pred *p, uint32_t v) { return p->vscale ? p->vscale[v] : 1.0; }

void sac__pred_set_coder(sac_pred *p, int coder) { p->coder = coder; }

size_t sac__pred_models_bytes(void) { return sizeof ((sac_pred *)0)->model[0] + sizeof ((sac_pred *)0)->sign[0]; }

void sac__pred_models_save(const sac_pred *p, int bframe, void *buf)
{
    memcpy(buf, p->model[bframe != 0], sizeof p->model[0]);
    memcpy((char *)buf + sizeof p->model[0], p->sign[bframe != 0], sizeof p->sign[0]);
}

void sac__pred_models_load(sac_pred *p, int bframe, const void *buf)
{
    memcpy(p->model[bframe != 0], buf, sizeof p->model[0]);
    memcpy(p->sign[bframe != 0], (const char *)buf + sizeof p->model[0], sizeof p->sign[0]);
}

static unsigned bucket_nb(uint32_t sum, uint32_t count)
{
    if (count == 0) return NB_BUCKETS - 1;
    /* mean |r| (summed over axes) of the neighbours, in quarter steps */
    uint32_t q = 4 * sum / count;
    return q == 0 ? 0 : q <= 4 ? 1 : q <= 8 ? 2 : q <= 20 ? 3 : 4;
}

static unsigned bucket_prev(uint32_t r) { return r == 0 ? 0 : r <= 2 ? 1 : 2; }

/* How strongly each fit pulls the affine map toward the rigid one (geometry/local_fit.h:
 * lambda = c * trace(P) / 3, P the ring's weighted scatter in the reference frame, so the
 * choice does not depend on the mesh's size or the step). Fit 0 is the rigid fit. Measured at
 * step 0.02 (bpvf, the encoder choosing per frame against rigid only): pjump 2.62 against
 * 4.66, samba 2.04 against 3.34, pdance 1.59 against 2.36, horse_collapse 2.75 against 2.91
 * (c = 0.001, 0.01, 0.1: about the same; one fixed c is 1-10 % worse than the choice: the best
 * c differs between animations and between frames). */
static const double fit_ridge[SAC_PRED_FITS] = {0.0, 0.003, 0.03, 0.3};

/* v's decoded 2-ring in this frame: b its positions, w its weights (neighbours corrected in
 * this frame, a non-zero residual, carry this frame's measured motion, the others only echo
 * their prediction: the corrected ones weigh 3 times more; measured: 2.5 % fewer bits at equal
 * STED on pdance and horse_collapse, 1/4 costs 10 % more, 10 costs 3 % more). Returns the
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
 * ridge keeps the direction the (nearly flat) ring does not span, its normal, rigid. count,
 * b, w: the ring in this frame (ring_current, computed once for both of a B-frame's
 * references). Returns 0 with fewer than 3 points. */
static int predict_fit(const sac_pred *p, size_t k, const double *ref, size_t count, const double b[3 * MAX_RING],
                       const double w[MAX_RING], double pred[3])
{
    double a[3 * MAX_RING], pc[3], qc[3], J[9];
    if (count < 3) return 0;
    ring_ref(p, k, ref, a);
    const unsigned fit = p->refs->fit < SAC_PRED_FITS ? p->refs->fit : 0;
    if (!sac__local_fit(count, a, b, w, fit_ridge[fit], pc, qc, J)) return 0;
    fit_apply(pc, qc, J, ref + 3 * (size_t)p->order[k], pred);
    return 1;
}

static void predict_from(const sac_pred *p, size_t k, const double *ref, const double *ref2, double pred[3]);

/* Format 1.6: v predicted from a mix of its references. Each reference's local fit carries v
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
 * residual. Measured under rate control at STED 0.02 and KG 0.5 % (order-free; bpvf with 0.01
 * / 0.03 / 0.1 / 0.3 / 1): horse_collapse - / 1.875 / 1.852 / 1.838 / 1.826, the first 100
 * frames of pdance - / 0.707 / 0.693 / 0.713 / -, all of pdance 0.738 (mixing in every frame
 * that can) / - / 0.669 / - / 0.731. */
#ifndef SAC_PRED_MIX_PRIOR /* bench/ablations_predictive.py builds with -DSAC_PRED_MIX_PRIOR=... */
#define SAC_PRED_MIX_PRIOR 0.1
#endif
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
    double a[3 * MAX_RING], b[3 * MAX_RING], w[MAX_RING], sw[MAX_RING];
    ring_current(p, k, b, w);
    for (size_t i = 0; i < count; i++) sw[i] = sqrt(w[i]);
    const unsigned fit = rf->fit < SAC_PRED_FITS ? rf->fit : 0;
    const uint32_t v = p->order[k];
    double P[MIX_REFS][3], E[MIX_REFS][3 * MAX_RING], pr[MIX_REFS];
    size_t used = 0;
    for (size_t j = 0; j < nref; j++) {
        const double *ref = refs[j];
        ring_ref(p, k, ref, a);
        double pc[3], qc[3], J[9];
        if (!sac__local_fit(count, a, b, w, fit_ridge[fit], pc, qc, J)) {
            if (j < fixed) return 0;
            continue;
        }
        fit_apply(pc, qc, J, ref + 3 * (size_t)v, P[used]);
        for (size_t i = 0; i < count; i++) { /* the fit's residual on the ring, sqrt-weighted */
            double ai[3];
            fit_apply(pc, qc, J, a + 3 * i, ai);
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
static void predict(const sac_pred *p, size_t k, double pred[3])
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
    const size_t count = ring_current(p, k, b, w);
    if (predict_fit(p, k, rf->a, count, b, w, pa) && predict_fit(p, k, rf->b, count, b, w, pb)) {
        for (int r = 0; r < 3; r++) pred[r] = (1 - rf->alpha) * pa[r] + rf->alpha * pb[r];
        return;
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
    const size_t count = ring_current(p, k, b, w);
    if (predict_fit(p, k, ref, count, b, w, pred)) return;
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

/* One P-frame, both directions: enc != NULL encodes target, else decodes from dec. */
/* An orthonormal frame (t1, t2, n) at vertex v from the previous frame's normal, or the
 * world axes where the normal vanishes; deterministic (the tangent comes from the world axis
 * least aligned with n). */
static void local_frame(const sac_pred *p, uint32_t v, double B[9])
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

/* The encoder's aim for vertex v: its input position moved by part of the error its decoded
 * neighbours already carry (DRIFT_FOLLOW of their mean offset). STED measures the shape of
 * each neighbourhood, not where it lies, so an error the neighbours share costs little, and
 * following it leaves far fewer residuals to code (measured on pdance, at STED 0.02: 2.6
 * against 3.1 bpvf); the part not followed keeps the drift bounded (KG). Encoder only. */
static void aim(const sac_pred *p, size_t k, const double *target, double out[3])
{
    const uint32_t v = p->order[k];
    const uint32_t n0 = p->nb_start[k], n1 = p->nb_start[k + 1];
    double off[3] = {0, 0, 0};
    for (uint32_t i = n0; i < n1; i++)
        for (int r = 0; r < 3; r++) off[r] += p->cur[3 * (size_t)p->nb[i] + (size_t)r] - target[3 * (size_t)p->nb[i] + (size_t)r];
    double f = n1 > n0 ? SAC_PRED_DRIFT_FOLLOW / (double)(n1 - n0) : 0.0;
    /* never aim further than drift_max steps from the input: a hard error bound */
    const double len = f * sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]),
                 cap = p->drift_max * p->step * vertex_scale(p, v);
    if (len > cap) f *= cap / len;
    for (int r = 0; r < 3; r++) out[r] = target[3 * (size_t)v + (size_t)r] + f * off[r];
}

/* One inter-coded frame (P or B, from p->refs), both directions: enc != NULL encodes target
 * with the dead zone scaled by dz_scale, else decodes from dec. */
static sac_error inter(sac_pred *p, sac_message *msg, sac_rc_encoder *enc, const double *target, double dz_scale,
                       sac_rc_decoder *dec, double *out, uint32_t *rabs_out)
{
    const double *ref = p->refs->a;
    const uint32_t *rabs_ref = p->refs->rabs_a;
    const int set = p->refs->b != NULL, coder1 = p->coder >= 1;
    sac_eg_model(*model)[3] = p->model[set];
    sac_rc_bit(*sign)[5] = p->sign[set];
    if (!coder1 || p->refs->fresh) models_init(p, set);
    sac__vertex_normals(p->n, p->m, p->faces, ref, p->normal);
    /* the dead zone per local axis (tangent, tangent, normal) */
    const double dz[3] = {SAC_PRED_DEADZONE * dz_scale, SAC_PRED_DEADZONE * dz_scale, SAC_PRED_DEADZONE_NORMAL * dz_scale};
    for (size_t k = 0; k < p->n; k++) {
        const uint32_t v = p->order[k];
        double pred[3], B[9];
        predict(p, k, pred);
        local_frame(p, v, B);
        const double vstep = p->step * vertex_scale(p, v); /* format 1.9: the vertex's own step */
        uint32_t sum = 0, cnt = 0;
        for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1]; i++, cnt++) sum += p->rabs[p->nb[i]];
        unsigned ctx = bucket_nb(sum, cnt) * PREV_BUCKETS + bucket_prev(rabs_ref ? rabs_ref[v] : 0);
        uint32_t rsum = 0;
        int64_t q[3];
        /* coder 1: a residual's sign is coded in the context of the sum of its decoded
         * neighbours' on the same axis (clamped): the prediction's error is smooth over
         * the surface, and the signs of neighbouring residuals agree (measured at step 0.02
         * with carried models: 0.5 % fewer bits on horse_collapse and chickencrossing, 2.5 %
         * on samba, 3 % on pdance, 4 % on pjump) */
        sac_rc_bit *sg[3];
        for (int c = 0; c < 3; c++) {
            int ss = 0;
            for (uint32_t i = p->nb_start[k]; coder1 && i < p->nb_start[k + 1]; i++) ss += p->qs[3 * (size_t)p->nb[i] + (size_t)c];
            sg[c] = coder1 ? &sign[c][ss <= -2 ? 0 : ss == -1 ? 1 : ss == 0 ? 2 : ss == 1 ? 3 : 4] : &model[ctx][c].sign;
        }
        if (enc) {
            double goal[3], d[3];
            aim(p, k, target, goal);
            for (int r = 0; r < 3; r++) d[r] = (goal[r] - pred[r]) / vstep;
            for (int c = 0; c < 3; c++) {
                /* DPCM in the local frame: |error| <= dz[c] steps per local axis */
                double dd = B[c] * d[0] + B[3 + c] * d[1] + B[6 + c] * d[2];
                double rq = fabs(dd) < dz[c] ? 0.0 : floor(dd + 0.5);
                if (!(rq > -(double)Q_LIMIT && rq < (double)Q_LIMIT))
                    return sac__fail(msg, SAC_ERROR_NUMERICAL, "vertex %u: prediction left the position grid", (unsigned)v);
                q[c] = (int64_t)rq;
                sac__eg_encode_signed_ctx(enc, &model[ctx][c], sg[c], q[c]);
            }
        } else {
            for (int c = 0; c < 3; c++) {
                q[c] = sac__eg_decode_signed_ctx(dec, &model[ctx][c], sg[c]);
                if (q[c] > Q_LIMIT || q[c] < -Q_LIMIT)
                    return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "vertex %u: residual out of range", (unsigned)v);
            }
        }
        for (int r = 0; r < 3; r++) {
            double x = pred[r] + vstep * (B[3 * r] * (double)q[0] + B[3 * r + 1] * (double)q[1] + B[3 * r + 2] * (double)q[2]);
            if (!isfinite(x)) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "vertex %u: position not finite", (unsigned)v);
            int64_t ad = q[r] < 0 ? -q[r] : q[r];
            rsum += ad > 1000000 ? 1000000u : (uint32_t)ad;
            p->cur[3 * (size_t)v + (size_t)r] = x;
            p->qs[3 * (size_t)v + (size_t)r] = (int8_t)(q[r] > 1 ? 2 : q[r] < -1 ? -2 : q[r]);
        }
        p->rabs[v] = rsum;
    }
    memcpy(out, p->cur, 3 * p->n * sizeof(double));
    if (rabs_out) memcpy(rabs_out, p->rabs, p->n * sizeof *rabs_out);
    return SAC_OK;
}

sac_error sac__pred_inter_encode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, const double *target,
                                 double dz_scale, sac_writer *w, double *out, uint32_t *rabs_out)
{
    sac_rc_encoder e;
    sac__rc_enc_init(&e, w);
    p->refs = refs;
    sac_error err = inter(p, msg, &e, target, dz_scale, NULL, out, rabs_out);
    p->refs = NULL;
    sac__rc_enc_finish(&e);
    if (err == SAC_OK && sac__writer_error(w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return err;
}

sac_error sac__pred_inter_decode(sac_pred *p, sac_message *msg, const sac_pred_refs *refs, sac_reader *r, double *out,
                                 uint32_t *rabs_out)
{
    sac_rc_decoder d;
    sac__rc_dec_init(&d, r);
    p->refs = refs;
    sac_error err = inter(p, msg, NULL, NULL, 1.0, &d, out, rabs_out);
    p->refs = NULL;
    if (err != SAC_OK) return err;
    err = sac__rc_dec_status(&d);
    if (err != SAC_OK) return sac__fail(msg, err, "the residual block is %s", err == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    return SAC_OK;
}

/* The traversal coder rebuilds the faces in its own order: the encoder's must be in it
 * already (sac_encode puts them there), which one more traversal checks. */
static sac_error traversal_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts,
                                  size_t ntris, const uint32_t *faces)
{
    uint32_t *f2 = sac__alloc(a, 3 * ntris + 1, sizeof *f2), *newid = sac__alloc(a, nverts + 1, sizeof *newid);
    sac_error err = SAC_OK;
    if (!f2 || !newid) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__traversal_encode(a, msg, e, nverts, ntris, faces, f2, newid);
    if (err == SAC_OK && memcmp(f2, faces, 3 * ntris * sizeof *f2) != 0)
        err = sac__fail(msg, SAC_ERROR_INTERNAL, "the faces are not in the traversal coder's order");
    sac__free(a, f2);
    sac__free(a, newid);
    return err;
}

/* Format 1.4, connectivity 2: each coded vertex's input index, as the signed difference from
 * the one before (the input's numbering follows the surface in most meshes: on the shared
 * animations 4 to 9 bits per vertex, bench/permutation_cost.py), adaptive Exp-Golomb. */
static void ids_encode(sac_rc_encoder *e, size_t n, const uint32_t *ids)
{
    sac_eg_model m;
    sac__eg_model_init(&m);
    int64_t prev = 0;
    for (size_t i = 0; i < n; i++) {
        sac__eg_encode_signed(e, &m, (int64_t)ids[i] - prev);
        prev = ids[i];
    }
}

static sac_error ids_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t n, uint32_t *ids)
{
    unsigned char *seen = sac__calloc(a, n + 1, 1);
    if (!seen) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_eg_model m;
    sac__eg_model_init(&m);
    int64_t prev = 0;
    sac_error err = SAC_OK;
    for (size_t i = 0; i < n && err == SAC_OK; i++) {
        int64_t delta = sac__eg_decode_signed(d, &m);
        /* |delta| < 2^40 keeps the sum in range; the index must be new and below n */
        if (delta > Q_LIMIT || delta < -Q_LIMIT || prev + delta < 0 || prev + delta >= (int64_t)n || seen[prev + delta]) {
            err = sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "the vertex numbering is not a permutation (vertex %zu)", i);
            break;
        }
        prev += delta;
        seen[prev] = 1;
        ids[i] = (uint32_t)prev;
    }
    sac__free(a, seen);
    return err;
}

/* Format 1.5, connectivity 3: the known faces (the traversal coder's, renumbered by ids)
 * against which face_order.c codes the input's. */
static uint32_t *known_faces(const sac_allocator *a, size_t ntris, const uint32_t *trav, const uint32_t *ids)
{
    uint32_t *k = sac__alloc(a, 3 * ntris + 1, sizeof *k);
    if (k)
        for (size_t j = 0; j < 3 * ntris; j++) k[j] = ids[trav[j]];
    return k;
}

/* The faces, ahead of the positions: the triangle list (connectivity 0), the traversal
 * (1 and 2), or (3) the traversal of trav, the numbering and the face order of faces. */
static sac_error conn_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts, size_t ntris,
                             const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav)
{
    if (conn == SAC_PRED_CONN_LIST) return sac__connectivity_encode(a, msg, e, nverts, ntris, faces);
    if (conn == SAC_PRED_CONN_NONE) return SAC_OK;
    if (conn != SAC_PRED_CONN_TRAVERSAL_ORDER) return traversal_encode(a, msg, e, nverts, ntris, faces);
    sac_error err = traversal_encode(a, msg, e, nverts, ntris, trav);
    if (err != SAC_OK) return err;
    ids_encode(e, nverts, ids);
    uint32_t *k = known_faces(a, ntris, trav, ids);
    if (!k) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    err = sac__face_order_encode(a, msg, e, nverts, ntris, k, faces);
    sac__free(a, k);
    return err;
}

static sac_error conn_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t nverts, size_t ntris,
                             uint32_t *faces, sac_pred_conn conn)
{
    if (conn == SAC_PRED_CONN_LIST) return sac__connectivity_decode(a, msg, d, nverts, ntris, faces);
    if (conn == SAC_PRED_CONN_NONE) return SAC_OK;
    if (conn != SAC_PRED_CONN_TRAVERSAL_ORDER) return sac__traversal_decode(a, msg, d, nverts, ntris, faces);
    uint32_t *trav = sac__alloc(a, 3 * ntris + 1, sizeof *trav), *ids = sac__alloc(a, nverts + 1, sizeof *ids), *k = NULL;
    sac_error err = trav && ids ? SAC_OK : sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__traversal_decode(a, msg, d, nverts, ntris, trav);
    if (err == SAC_OK) err = ids_decode(a, msg, d, nverts, ids);
    if (err == SAC_OK && !(k = known_faces(a, ntris, trav, ids))) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    if (err == SAC_OK) err = sac__face_order_decode(a, msg, d, nverts, ntris, k, faces);
    sac__free(a, trav);
    sac__free(a, ids);
    sac__free(a, k);
    return err;
}

sac_error sac__pred_conn_bytes(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                               const uint32_t *faces, sac_pred_conn conn, const uint32_t *ids,
                               const uint32_t *trav, size_t *bytes)
{
    sac_writer w;
    sac__writer_init(&w, a);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, &w);
    sac_error err = conn_encode(a, msg, &e, nverts, ntris, faces, conn, ids, trav);
    sac__rc_enc_finish(&e);
    if (err == SAC_OK && sac__writer_error(&w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    *bytes = w.size;
    sac__writer_free(&w);
    return err;
}

sac_error sac__pred_intra_encode(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double origin[3], double step, const double *pos,
                                 sac_pred_conn conn, const uint32_t *ids, const uint32_t *trav, sac_writer *w,
                                 double *out)
{
    int64_t lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
    for (size_t i = 0; i < nverts; i++)
        for (int k = 0; k < 3; k++) {
            double q = floor((pos[3 * i + (size_t)k] - origin[k]) / step + 0.5);
            if (!(q > -(double)Q_LIMIT && q < (double)Q_LIMIT))
                return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "vertex %zu is %g steps from the grid origin: the step is too small", i, q);
            if ((int64_t)q < lo[k]) lo[k] = (int64_t)q;
            if ((int64_t)q > hi[k]) hi[k] = (int64_t)q;
        }
    unsigned bits = 1;
    for (int k = 0; k < 3; k++)
        while (bits < 31 && (uint64_t)(hi[k] - lo[k]) >= ((uint64_t)1 << bits)) bits++;
    if (bits > SAC_MESH_MAX_GRID_BITS)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "the frame spans more than 2^%d grid steps: the step is too small",
                         SAC_MESH_MAX_GRID_BITS);
    uint32_t *q = sac__alloc(a, 3 * nverts, sizeof *q);
    if (!q) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    for (size_t i = 0; i < nverts; i++)
        for (int k = 0; k < 3; k++) {
            int64_t v = (int64_t)floor((pos[3 * i + (size_t)k] - origin[k]) / step + 0.5);
            q[3 * i + (size_t)k] = (uint32_t)(v - lo[k]);
            out[3 * i + (size_t)k] = origin[k] + (double)v * step;
        }
    sac__put_u8(w, (uint8_t)bits);
    for (int k = 0; k < 3; k++) sac__put_u64(w, (uint64_t)lo[k]);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, w);
    sac_error err = conn_encode(a, msg, &e, nverts, ntris, faces, conn, ids, trav);
    if (err == SAC_OK) err = sac__grid_positions_encode(a, msg, &e, nverts, ntris, faces, bits, q);
    if (err == SAC_OK && conn == SAC_PRED_CONN_TRAVERSAL_IDS) ids_encode(&e, nverts, ids); /* format 1.4: after the positions */
    sac__rc_enc_finish(&e);
    sac__free(a, q);
    if (err == SAC_OK && sac__writer_error(w) != SAC_OK) err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    return err;
}

sac_error sac__pred_intra_decode(const sac_allocator *a, sac_message *msg, sac_reader *r, size_t nverts,
                                 size_t ntris, uint32_t *faces, const double origin[3], double step,
                                 sac_pred_conn conn, uint32_t *ids, double *out)
{
    unsigned bits = sac__get_u8(r);
    int64_t lo[3];
    for (int k = 0; k < 3; k++) lo[k] = (int64_t)sac__get_u64(r);
    if (sac__reader_failed(r)) return sac__fail(msg, SAC_ERROR_TRUNCATED_STREAM, "positions block truncated");
    if (bits < 1 || bits > SAC_MESH_MAX_GRID_BITS) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "positions block: %u grid bits", bits);
    for (int k = 0; k < 3; k++)
        if (lo[k] < -Q_LIMIT || lo[k] > Q_LIMIT) return sac__fail(msg, SAC_ERROR_CORRUPT_STREAM, "positions block: grid offset out of range");
    uint32_t *q = sac__alloc(a, 3 * nverts, sizeof *q);
    if (!q) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_rc_decoder d;
    sac__rc_dec_init(&d, r);
    sac_error err = conn_decode(a, msg, &d, nverts, ntris, faces, conn);
    if (err == SAC_OK) err = sac__grid_positions_decode(a, msg, &d, nverts, ntris, faces, bits, q);
    if (err == SAC_OK && conn == SAC_PRED_CONN_TRAVERSAL_IDS) err = ids_decode(a, msg, &d, nverts, ids);
    if (err == SAC_OK && (err = sac__rc_dec_status(&d)) != SAC_OK)
        sac__fail(msg, err, "positions block is %s", err == SAC_ERROR_TRUNCATED_STREAM ? "truncated" : "corrupt");
    if (err == SAC_OK)
        for (size_t i = 0; i < nverts; i++)
            for (int k = 0; k < 3; k++) out[3 * i + (size_t)k] = origin[k] + (double)(lo[k] + (int64_t)q[3 * i + (size_t)k]) * step;
    sac__free(a, q);
    return err;
}
