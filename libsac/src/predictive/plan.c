/* plan.c - the predictive mode's plan of a mesh: the vertex order, each vertex's predictor
 * faces, decoded neighbours and decoded 2-ring, the component links and the vertex steps
 * (predictive.h). */
#include "predictive/state.h"
#include "predictive/order.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/alloc.h"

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
    uint32_t *in = sac__calloc(a, n + 1, sizeof *in); /* in[w] == k + 1: w is in vertex k's 2-ring already */
    p->order = sac__alloc(a, n, sizeof *p->order);
    p->cand_start = sac__alloc(a, n + 1, sizeof *p->cand_start);
    p->nb_start = sac__alloc(a, n + 1, sizeof *p->nb_start);
    p->cand = sac__alloc(a, n * MAX_CAND + 1, sizeof *p->cand);
    p->nb = sac__alloc(a, n * MAX_NB + 1, sizeof *p->nb);
    p->ring_start = sac__alloc(a, n + 1, sizeof *p->ring_start);
    p->ring = sac__alloc(a, n * MAX_RING + 1, sizeof *p->ring);
    if (!vf_start || !vf || !rank || !in || !p->order || !p->cand_start || !p->nb_start || !p->cand || !p->nb ||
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
    /* the decoded 2-ring: the decoded neighbours, then their decoded neighbours, each once */
    size_t nr = 0;
    for (size_t k = 0; k < n; k++) {
        const uint32_t stamp = (uint32_t)k + 1;
        p->ring_start[k] = (uint32_t)nr;
        for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1] && nr - p->ring_start[k] < MAX_RING; i++)
            p->ring[nr++] = p->nb[i], in[p->nb[i]] = stamp;
        for (uint32_t i = p->nb_start[k]; i < p->nb_start[k + 1]; i++) {
            uint32_t u = p->nb[i];
            for (uint32_t s = vf_start[u]; s < vf_start[u + 1]; s++)
                for (int e = 0; e < 3; e++) {
                    uint32_t w = F[3 * (size_t)vf[s] + (size_t)e];
                    if (rank[w] >= k || nr - p->ring_start[k] >= MAX_RING || in[w] == stamp) continue;
                    p->ring[nr++] = w, in[w] = stamp;
                }
        }
    }
    p->ring_start[n] = (uint32_t)nr;
done:
    sac__free(a, vf_start);
    sac__free(a, vf);
    sac__free(a, rank);
    sac__free(a, in);
    return err;
}

/* GRID's plan bit SAC_PRED_PLAN_LINKS: a component's first vertices have almost no decoded ring
 * of their own, so they fell back to weak predictions (the first to constant velocity over a
 * whole group of frames, the next ones to their decoded neighbours' translation), and their
 * error carried the whole component. Each component after the first, up to
 * the SAC_PRED_LINK_MAX-th, is linked to the vertex of the components before it nearest to
 * its first vertex in frame 0; that vertex and the next ones a breadth-first walk over the
 * mesh from it meets (SAC_PRED_LINK_PROXY in all, every one decoded before the component)
 * join the decoded 2-ring of each of the component's vertices whose own has fewer than
 * SAC_PRED_LINK_RING vertices (up to MAX_RING), so they move with the surface next to them.
 * Components are contiguous in the order, so the walk stays among decoded vertices; a ring
 * that holds enough of its own surface is better without the link. Cost: SAC_PRED_LINK_MAX x
 * nverts distances at most, once. */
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
    sac__pred_models_init(p, 0);
    sac__pred_models_init(p, 1);
    if (err != SAC_OK) {
        sac__pred_destroy(p);
        return err;
    }
    *out = p;
    return SAC_OK;
}

void sac__pred_set_encoder(sac_pred *p, double drift_max, double follow, double dead_zone, double dead_zone_normal)
{
    p->drift_max = drift_max;
    p->follow = follow;
    p->dead_zone = dead_zone;
    p->dead_zone_normal = dead_zone_normal;
}

/* GRID's plan bit SAC_PRED_PLAN_VSTEP: vertex v's step is the grid step times
 * sqrt(h_v / mean h), clamped to [1/2, 2], where h_v is the harmonic mean of the lengths of
 * the edges at v in decoded frame 0 (each face at v gives its two edges at v; zero lengths
 * left out) and the mean is over the vertices with an edge. STED measures each edge's
 * length change relative to its length, so a uniform step spends too few bits where the
 * triangles are small and too many where they are large; the step that minimizes the bits
 * for the same mean relative error grows with the local edge length. KG, which sees
 * absolute error, grows, so the encoder's rate control takes it only where STED binds.
 * The square root and the harmonic mean beat the other powers and means tried (bench/README.md). */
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


void sac__pred_set_coder(sac_pred *p, int coder) { p->coder = coder; }

void sac__pred_set_arith(sac_pred *p, unsigned major) { p->arith = major >= 2 ? SAC_FIT_ARITH_HORN : SAC_FIT_ARITH_POLAR; }
