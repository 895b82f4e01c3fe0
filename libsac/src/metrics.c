/*
 * metrics.c - the error metrics KG (Karni & Gotsman 2004) and STED (Vasa & Skala 2011).
 *
 * Both compare a decompressed animation with the original; the paper states its results in
 * them. They follow the project's method notes ("Error metrics"). Where the notes leave a detail
 * open, the choice below is what the STED paper describes as far as it says; the reference
 * tool's source could not be consulted, so these are ours:
 *  - ed(e) = (l_orig - l_dist) / l_orig, signed, 0 where l_orig = 0 (such an edge also has
 *    weight 0, so it never counts).
 *  - sigma_v is the population form of the length-weighted standard deviation,
 *    sqrt(sum w (ed - m)^2 / sum w) with m = sum w ed / sum w, w = original edge length of the
 *    same frame; sigma_v = 0 when every edge of N(v) has zero length. N(v) is a set: an edge
 *    touching two vertices of the ring counts once.
 *  - Vertices no face uses have no N(v); they are left out of the spatial mean (which is over
 *    the vertices some face uses, and all frames). They do count in the temporal mean.
 *  - Temporal edges: k = 0..t-2 joins frame k to k+1. The reference length of edge k is the mean
 *    original temporal length over edges k-5..k+5, the edge itself included, clipped to
 *    0..t-2 at the ends (fewer edges there, no padding). One frame: STED_t = 0.
 *  - Positions are scaled by 1/d, d the exact diameter of original frame 0 (the spatial part
 *    is scale-free; d only enters the temporal lengths).
 *
 * Cost: KG is one pass. STED is O(frames x (verts + edges)) after a one-off topology pass,
 * whatever the valences: N(v) is never listed. The weighted sums over N(v) are assembled from
 * per-vertex star sums (star(u) = edges at u) over the closed ring R(v), minus the edges
 * counted twice, which are exactly the edges with both ends in R(v): the spokes of v and the
 * edges opposite v in the graph's triangles (listed once, in O(E^1.5) worst case, O(E) on
 * meshes). The squared deviations are re-centred per star so that nothing cancels
 * catastrophically (see star_sums). The diameter is exact: a farthest-point lower bound, then
 * all pairs that can still beat it under a centre-distance bound (see point_diameter).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"
#include "common/alloc.h"
#include "common/error.h"

/* The reference tool's defaults (method-notes, "Error metrics"). */
#define STED_DT 0.0003
#define STED_WINDOW 5
#define STED_C 9.144e-5

static int all_finite(const double *p, size_t count)
{
    for (size_t i = 0; i < count; i++)
        if (!isfinite(p[i])) return 0;
    return 1;
}

/* nframes * nverts * 3 without overflow. */
static int animation_size(size_t nframes, size_t nverts, size_t *out)
{
    if (nframes == 0 || nverts == 0) return 0;
    if (nverts > SIZE_MAX / 3 / nframes) return 0;
    *out = nframes * nverts * 3;
    return 1;
}

/* ----------------------------------------------------------------------------- KG */

sac_error sac_kg_error(size_t nframes, size_t nverts, const double *orig, const double *dec,
                       double *out_kg)
{
    size_t total;
    if (!orig || !dec || !out_kg) return SAC_ERROR_INVALID_ARGUMENT;
    if (!animation_size(nframes, nverts, &total)) return SAC_ERROR_INVALID_ARGUMENT;
    if (!all_finite(orig, total) || !all_finite(dec, total)) return SAC_ERROR_BAD_MESH;

    /* Sums per frame first: shorter running sums lose less. */
    double num = 0.0, den = 0.0;
    for (size_t f = 0; f < nframes; f++) {
        const double *o = orig + f * nverts * 3, *d = dec + f * nverts * 3;
        double c[3] = {0.0, 0.0, 0.0};
        for (size_t v = 0; v < nverts; v++)
            for (size_t k = 0; k < 3; k++) c[k] += o[3 * v + k];
        for (size_t k = 0; k < 3; k++) c[k] /= (double)nverts;
        double fn = 0.0, fd = 0.0;
        for (size_t v = 0; v < nverts; v++)
            for (size_t k = 0; k < 3; k++) {
                double e = o[3 * v + k] - d[3 * v + k], s = o[3 * v + k] - c[k];
                fn += e * e;
                fd += s * s;
            }
        num += fn;
        den += fd;
    }
    /* Every frame a single point: the measure has no scale. */
    if (den == 0.0) return SAC_ERROR_BAD_MESH;
    double kg = 100.0 * sqrt(num / den);
    if (!isfinite(kg)) return SAC_ERROR_NUMERICAL;
    *out_kg = kg;
    return SAC_OK;
}

/* ------------------------------------------------------------------- diameter */

typedef struct {
    double r;
    uint32_t i;
} radius_index;

static int by_radius_desc(const void *pa, const void *pb)
{
    const radius_index *a = pa, *b = pb;
    if (a->r != b->r) return a->r > b->r ? -1 : 1;
    return a->i < b->i ? -1 : (a->i > b->i);
}

static double dist2(const double *a, const double *b)
{
    double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
    return x * x + y * y + z * z;
}

/* The exact largest distance between two of n points (xyz interleaved).
 * A pair can only beat the current best L if r_i + r_j > L, r the distance to a centre c
 * (triangle inequality), so: (1) L from a few farthest-point sweeps (usually the answer
 * already), (2) keep the points with r_i + max r > L, sorted by r, (3) test, for each i, the
 * prefix of j whose r_j can still reach L. Elongated shapes keep a few hundred candidates;
 * a round shape (all r equal) degrades to all pairs, n^2/2 distance evaluations in a
 * branch-free inner loop (about 1 s for 50k points on one core). The pruning keeps a margin
 * of 1e-12 relative, so no pair longer than L is ever skipped for rounding. */
static sac_error point_diameter(const sac_allocator *a, size_t n, const double *p, double *out)
{
    const double margin = 1.0 - 1e-12;
    if (n < 2) {
        *out = 0.0;
        return SAC_OK;
    }
    /* (1) Farthest-point sweeps: each finds a longer chord or stops. */
    double best2 = 0.0;
    size_t from = 0;
    for (int it = 0; it < 16; it++) {
        size_t far = from;
        double far2 = 0.0;
        for (size_t j = 0; j < n; j++) {
            double d2 = dist2(p + 3 * from, p + 3 * j);
            if (d2 > far2) {
                far2 = d2;
                far = j;
            }
        }
        if (far2 <= best2) break;
        best2 = far2;
        from = far;
    }
    /* (2) Centre of the bounding box; radii; candidates. */
    double lo[3], hi[3], c[3];
    for (size_t k = 0; k < 3; k++) lo[k] = hi[k] = p[k];
    for (size_t j = 1; j < n; j++)
        for (size_t k = 0; k < 3; k++) {
            if (p[3 * j + k] < lo[k]) lo[k] = p[3 * j + k];
            if (p[3 * j + k] > hi[k]) hi[k] = p[3 * j + k];
        }
    for (size_t k = 0; k < 3; k++) c[k] = 0.5 * (lo[k] + hi[k]);
    double rmax = 0.0;
    for (size_t j = 0; j < n; j++) {
        double r = sqrt(dist2(p + 3 * j, c));
        if (r > rmax) rmax = r;
    }
    double L = sqrt(best2);
    size_t m = 0;
    for (size_t j = 0; j < n; j++)
        if (sqrt(dist2(p + 3 * j, c)) + rmax > L * margin) m++;

    radius_index *ri = sac__alloc(a, m, sizeof *ri);
    double *q = sac__alloc(a, m, 4 * sizeof(double)); /* x | y | z | r, sorted by r desc */
    if (!ri || !q) {
        sac__free(a, ri);
        sac__free(a, q);
        return SAC_ERROR_OUT_OF_MEMORY;
    }
    size_t t = 0;
    for (size_t j = 0; j < n; j++) {
        double r = sqrt(dist2(p + 3 * j, c));
        if (r + rmax > L * margin) {
            ri[t].r = r;
            ri[t].i = (uint32_t)j;
            t++;
        }
    }
    qsort(ri, m, sizeof *ri, by_radius_desc);
    double *qx = q, *qy = q + m, *qz = q + 2 * m, *qr = q + 3 * m;
    for (size_t j = 0; j < m; j++) {
        const double *pj = p + 3 * (size_t)ri[j].i;
        qx[j] = pj[0];
        qy[j] = pj[1];
        qz[j] = pj[2];
        qr[j] = ri[j].r;
    }
    sac__free(a, ri);

    /* (3) For each i, the j > i with qr[j] > L - qr[i] form a prefix (qr is descending). */
    for (size_t i = 0; i + 1 < m; i++) {
        double need = L * margin - qr[i];
        if (qr[i + 1] <= need) break; /* no later pair reaches L either */
        size_t b = i + 1, e = m;      /* first j with qr[j] <= need, by bisection */
        while (b < e) {
            size_t mid = b + (e - b) / 2;
            if (qr[mid] > need) b = mid + 1;
            else e = mid;
        }
        /* Four running maxima: no loop-carried dependence on one register. */
        double xi = qx[i], yi = qy[i], zi = qz[i];
        double m0 = best2, m1 = best2, m2 = best2, m3 = best2;
        size_t j = i + 1;
        for (; j + 4 <= b; j += 4) {
            double d0, d1, d2, d3, x, y, z;
            x = qx[j] - xi, y = qy[j] - yi, z = qz[j] - zi, d0 = x * x + y * y + z * z;
            x = qx[j + 1] - xi, y = qy[j + 1] - yi, z = qz[j + 1] - zi, d1 = x * x + y * y + z * z;
            x = qx[j + 2] - xi, y = qy[j + 2] - yi, z = qz[j + 2] - zi, d2 = x * x + y * y + z * z;
            x = qx[j + 3] - xi, y = qy[j + 3] - yi, z = qz[j + 3] - zi, d3 = x * x + y * y + z * z;
            m0 = d0 > m0 ? d0 : m0;
            m1 = d1 > m1 ? d1 : m1;
            m2 = d2 > m2 ? d2 : m2;
            m3 = d3 > m3 ? d3 : m3;
        }
        for (; j < b; j++) {
            double x = qx[j] - xi, y = qy[j] - yi, z = qz[j] - zi, d = x * x + y * y + z * z;
            m0 = d > m0 ? d : m0;
        }
        if (m1 > m0) m0 = m1;
        if (m3 > m2) m2 = m3;
        if (m2 > m0) m0 = m2;
        if (m0 > best2) {
            best2 = m0;
            L = sqrt(best2);
        }
    }
    sac__free(a, q);
    *out = sqrt(best2);
    return SAC_OK;
}

/* ------------------------------------------------------------------- topology */

/* Edges, vertex stars, and for each vertex the edges opposite it in graph triangles. */
typedef struct {
    size_t nedges;
    uint32_t *ev;       /* 2 per edge: lo, hi */
    size_t *star_off;   /* n + 1 */
    uint32_t *star_nbr; /* 2E: neighbour across each star edge */
    uint32_t *star_edge;
    size_t *opp_off;    /* n + 1 */
    uint32_t *opp_edge;
} sted_topology;

static void topology_free(const sac_allocator *a, sted_topology *t)
{
    sac__free(a, t->ev);
    sac__free(a, t->star_off);
    sac__free(a, t->star_nbr);
    sac__free(a, t->star_edge);
    sac__free(a, t->opp_off);
    sac__free(a, t->opp_edge);
    memset(t, 0, sizeof *t);
}

/* Lists the graph's triangles once each, lowest-ranked vertex first (rank: degree, then
 * index), following out-edges toward higher rank; a vertex's out-degree is then at most
 * sqrt(2E). count_only: only opp_off counts; else fills opp_edge at cursor. */
static void list_triangles(const sted_topology *t, size_t n, const size_t *out_off,
                           const uint32_t *out_nbr, const uint32_t *out_edge, uint32_t *stamp,
                           uint32_t *stamp_edge, size_t *cursor, int count_only)
{
    for (size_t a = 0; a < n; a++) {
        for (size_t s = out_off[a]; s < out_off[a + 1]; s++) {
            stamp[out_nbr[s]] = (uint32_t)a;
            stamp_edge[out_nbr[s]] = out_edge[s];
        }
        for (size_t s = out_off[a]; s < out_off[a + 1]; s++) {
            uint32_t b = out_nbr[s], eab = out_edge[s];
            for (size_t u = out_off[b]; u < out_off[b + 1]; u++) {
                uint32_t c = out_nbr[u], ebc = out_edge[u];
                if (stamp[c] != (uint32_t)a) continue; /* c is not a neighbour of a */
                uint32_t eac = stamp_edge[c];
                if (count_only) {
                    cursor[a]++;
                    cursor[b]++;
                    cursor[c]++;
                } else {
                    t->opp_edge[cursor[a]++] = ebc;
                    t->opp_edge[cursor[b]++] = eac;
                    t->opp_edge[cursor[c]++] = eab;
                }
            }
        }
    }
}

/* The edges (t->ev, t->nedges; lower end first, ordered by it) and the stars (CSR:
 * t->star_off, star_nbr, star_edge) of the faces. Undirected edges are bucketed by their
 * lower end and de-duplicated with a stamp per upper end: O(m + n), no sort; edges of a
 * repeated vertex (a degenerate face) are dropped. boff (n + 1, zeroed) and mark (n) are
 * the caller's scratch. Out of memory leaves t partly filled, for topology_free. */
static sac_error build_edges(const sac_allocator *a, size_t n, size_t m, const uint32_t *faces,
                             sted_topology *t, size_t *boff, uint32_t *mark)
{
    uint32_t *bhi = sac__alloc(a, 3 * m, sizeof *bhi);
    if (!bhi) return SAC_ERROR_OUT_OF_MEMORY;
    for (size_t j = 0; j < m; j++)
        for (size_t k = 0; k < 3; k++) {
            uint32_t u = faces[3 * j + k], v = faces[3 * j + (k + 1) % 3];
            if (u != v) boff[(u < v ? u : v) + 1]++;
        }
    for (size_t v = 0; v < n; v++) boff[v + 1] += boff[v];
    size_t *cur = t->star_off = sac__alloc(a, n + 1, sizeof *cur); /* borrowed as a cursor */
    if (!cur) {
        sac__free(a, bhi);
        return SAC_ERROR_OUT_OF_MEMORY;
    }
    memcpy(cur, boff, (n + 1) * sizeof *cur);
    for (size_t j = 0; j < m; j++)
        for (size_t k = 0; k < 3; k++) {
            uint32_t u = faces[3 * j + k], v = faces[3 * j + (k + 1) % 3];
            if (u < v) bhi[cur[u]++] = v;
            else if (v < u) bhi[cur[v]++] = u;
        }
    for (size_t v = 0; v < n; v++) mark[v] = UINT32_MAX;
    size_t ne = 0;
    for (size_t lo = 0; lo < n; lo++)
        for (size_t s = boff[lo]; s < boff[lo + 1]; s++)
            if (mark[bhi[s]] != (uint32_t)lo) {
                mark[bhi[s]] = (uint32_t)lo;
                ne++;
            }
    t->nedges = ne;
    t->ev = sac__alloc(a, 2 * ne, sizeof *t->ev);
    if (!t->ev) {
        sac__free(a, bhi);
        return SAC_ERROR_OUT_OF_MEMORY;
    }
    for (size_t v = 0; v < n; v++) mark[v] = UINT32_MAX;
    ne = 0;
    for (size_t lo = 0; lo < n; lo++)
        for (size_t s = boff[lo]; s < boff[lo + 1]; s++)
            if (mark[bhi[s]] != (uint32_t)lo) {
                mark[bhi[s]] = (uint32_t)lo;
                t->ev[2 * ne] = (uint32_t)lo;
                t->ev[2 * ne + 1] = bhi[s];
                ne++;
            }
    sac__free(a, bhi);

    /* Stars (CSR). */
    size_t *so = t->star_off;
    memset(so, 0, (n + 1) * sizeof *so);
    for (size_t e = 0; e < ne; e++) {
        so[t->ev[2 * e] + 1]++;
        so[t->ev[2 * e + 1] + 1]++;
    }
    for (size_t v = 0; v < n; v++) so[v + 1] += so[v];
    t->star_nbr = sac__alloc(a, 2 * ne, sizeof *t->star_nbr);
    t->star_edge = sac__alloc(a, 2 * ne, sizeof *t->star_edge);
    if (!t->star_nbr || !t->star_edge) return SAC_ERROR_OUT_OF_MEMORY;
    memcpy(boff, so, (n + 1) * sizeof *boff); /* boff reused as a cursor */
    for (size_t e = 0; e < ne; e++) {
        uint32_t u = t->ev[2 * e], v = t->ev[2 * e + 1];
        t->star_nbr[boff[u]] = v;
        t->star_edge[boff[u]++] = (uint32_t)e;
        t->star_nbr[boff[v]] = u;
        t->star_edge[boff[v]++] = (uint32_t)e;
    }
    return SAC_OK;
}

/* The opposite edges of each vertex (CSR: t->opp_off, opp_edge), from the triangles of the
 * edge graph (list_triangles over out-edges toward higher rank). Needs build_edges; boff
 * (n + 1) and mark (n) are the caller's scratch. Out of memory leaves t partly filled, for
 * topology_free. */
static sac_error build_opposites(const sac_allocator *a, size_t n, sted_topology *t, size_t *boff,
                                 uint32_t *mark)
{
    sac_error err = SAC_ERROR_OUT_OF_MEMORY;
    size_t ne = t->nedges;
    const size_t *so = t->star_off;
    size_t *out_off = sac__calloc(a, n + 1, sizeof *out_off);
    uint32_t *out_nbr = sac__alloc(a, ne, sizeof *out_nbr);
    uint32_t *out_edge = sac__alloc(a, ne, sizeof *out_edge);
    uint32_t *stamp_edge = sac__alloc(a, n, sizeof *stamp_edge);
    t->opp_off = sac__calloc(a, n + 1, sizeof *t->opp_off);
    if (!out_off || !out_nbr || !out_edge || !stamp_edge || !t->opp_off) goto done;
#define RANK_LESS(u, v) \
    ((so[(u) + 1] - so[u]) < (so[(v) + 1] - so[v]) || \
     ((so[(u) + 1] - so[u]) == (so[(v) + 1] - so[v]) && (u) < (v)))
    for (size_t e = 0; e < ne; e++) {
        uint32_t u = t->ev[2 * e], v = t->ev[2 * e + 1];
        out_off[(RANK_LESS(u, v) ? u : v) + 1]++;
    }
    for (size_t v = 0; v < n; v++) out_off[v + 1] += out_off[v];
    memcpy(boff, out_off, (n + 1) * sizeof *boff);
    for (size_t e = 0; e < ne; e++) {
        uint32_t u = t->ev[2 * e], v = t->ev[2 * e + 1];
        uint32_t from = RANK_LESS(u, v) ? u : v, to = from == u ? v : u;
        out_nbr[boff[from]] = to;
        out_edge[boff[from]++] = (uint32_t)e;
    }
#undef RANK_LESS
    for (size_t v = 0; v < n; v++) mark[v] = UINT32_MAX;
    /* Count, then fill, the opposite edges of each vertex. */
    memset(boff, 0, (n + 1) * sizeof *boff);
    list_triangles(t, n, out_off, out_nbr, out_edge, mark, stamp_edge, boff, 1);
    for (size_t v = 0; v < n; v++) t->opp_off[v + 1] = t->opp_off[v] + boff[v];
    t->opp_edge = sac__alloc(a, t->opp_off[n], sizeof *t->opp_edge);
    if (!t->opp_edge) goto done;
    for (size_t v = 0; v < n; v++) mark[v] = UINT32_MAX;
    memcpy(boff, t->opp_off, n * sizeof *boff);
    list_triangles(t, n, out_off, out_nbr, out_edge, mark, stamp_edge, boff, 0);
    err = SAC_OK;
done:
    sac__free(a, out_off);
    sac__free(a, out_nbr);
    sac__free(a, out_edge);
    sac__free(a, stamp_edge);
    return err;
}

/* The STED topology of the faces (n vertices, m faces, indices checked): edges, stars and
 * opposite edges, into t (the caller frees it with topology_free). Only out of memory fails,
 * and then t is empty. */
static sac_error topology_build(const sac_allocator *a, size_t n, size_t m,
                                const uint32_t *faces, sted_topology *t)
{
    sac_error err = SAC_ERROR_OUT_OF_MEMORY;
    memset(t, 0, sizeof *t);
    size_t *boff = sac__calloc(a, n + 1, sizeof *boff);
    uint32_t *mark = sac__alloc(a, n, sizeof *mark);
    if (boff && mark) err = build_edges(a, n, m, faces, t, boff, mark);
    if (err == SAC_OK) err = build_opposites(a, n, t, boff, mark);
    sac__free(a, boff);
    sac__free(a, mark);
    if (err != SAC_OK) topology_free(a, t);
    return err;
}

/* --------------------------------------------------------------------- STED_s */

/* Per-frame work arrays. */
typedef struct {
    double *w, *x;           /* per edge: original length, relative difference */
    double *W, *S, *M, *V, *R; /* per vertex, over its star */
} spatial_work;

/* Star sums of u: W = sum w, S = sum w x, M = S / W, V = sum w (x - M)^2, R = sum w (x - M)
 * (R is zero but for rounding; keeping it makes the re-centring below exact). A sum over a
 * star about another centre m is then V + 2 (M - m) R + (M - m)^2 W: all terms >= 0 save
 * the tiny R one, so sigma never comes from a difference of large sums. */
static void star_sums(const sted_topology *t, size_t n, spatial_work *s)
{
    for (size_t u = 0; u < n; u++) {
        double W = 0.0, S = 0.0;
        for (size_t k = t->star_off[u]; k < t->star_off[u + 1]; k++) {
            uint32_t e = t->star_edge[k];
            W += s->w[e];
            S += s->w[e] * s->x[e];
        }
        double M = W > 0.0 ? S / W : 0.0, V = 0.0, R = 0.0;
        for (size_t k = t->star_off[u]; k < t->star_off[u + 1]; k++) {
            uint32_t e = t->star_edge[k];
            double dev = s->x[e] - M;
            R += s->w[e] * dev;
            V += s->w[e] * dev * dev;
        }
        s->W[u] = W;
        s->S[u] = S;
        s->M[u] = M;
        s->V[u] = V;
        s->R[u] = R;
    }
}

/* Sum over the vertices some face uses of sigma_v for one frame. */
static double spatial_frame(const sted_topology *t, size_t n, const double *o, const double *d,
                            spatial_work *s)
{
    for (size_t e = 0; e < t->nedges; e++) {
        uint32_t a = t->ev[2 * e], b = t->ev[2 * e + 1];
        double lo = sqrt(dist2(o + 3 * (size_t)a, o + 3 * (size_t)b));
        double ld = sqrt(dist2(d + 3 * (size_t)a, d + 3 * (size_t)b));
        s->w[e] = lo;
        s->x[e] = lo > 0.0 ? (lo - ld) / lo : 0.0;
    }
    star_sums(t, n, s);
    double sum = 0.0;
    for (size_t v = 0; v < n; v++) {
        size_t s0 = t->star_off[v], s1 = t->star_off[v + 1];
        if (s0 == s1) continue; /* no face uses v */
        /* Weight and weighted sum over N(v): the stars of R(v), less the edges with both
         * ends in R(v) (counted twice there): v's spokes and its opposite edges. */
        double W = s->W[v], S = s->S[v];
        for (size_t k = s0; k < s1; k++) {
            uint32_t u = t->star_nbr[k], e = t->star_edge[k];
            W += s->W[u] - s->w[e];
            S += s->S[u] - s->w[e] * s->x[e];
        }
        for (size_t k = t->opp_off[v]; k < t->opp_off[v + 1]; k++) {
            uint32_t e = t->opp_edge[k];
            W -= s->w[e];
            S -= s->w[e] * s->x[e];
        }
        if (!(W > 0.0)) continue; /* all of N(v) has zero length: sigma_v = 0 */
        double mv = S / W;
        double dv = s->M[v] - mv;
        double Q = s->V[v] + 2.0 * dv * s->R[v] + dv * dv * s->W[v];
        for (size_t k = s0; k < s1; k++) {
            uint32_t u = t->star_nbr[k], e = t->star_edge[k];
            double du = s->M[u] - mv, de = s->x[e] - mv;
            Q += s->V[u] + 2.0 * du * s->R[u] + du * du * s->W[u] - s->w[e] * de * de;
        }
        for (size_t k = t->opp_off[v]; k < t->opp_off[v + 1]; k++) {
            uint32_t e = t->opp_edge[k];
            double de = s->x[e] - mv;
            Q -= s->w[e] * de * de;
        }
        sum += Q > 0.0 ? sqrt(Q / W) : 0.0;
    }
    return sum;
}

/* --------------------------------------------------------------------- STED_t */

/* Temporal length of vertex v's edge from frame k to k+1, positions scaled by 1/d. */
static double temporal_length(const double *frames, size_t nverts, size_t k, size_t v,
                              double inv_d2)
{
    const double *p0 = frames + (k * nverts + v) * 3, *p1 = p0 + nverts * 3;
    return sqrt(dist2(p1, p0) * inv_d2 + STED_DT * STED_DT);
}

/* Mean over vertices and temporal edges of |t_dist - t_orig| / (window mean of t_orig).
 * The original lengths live in a ring of 2*WINDOW+1 rows: edge k needs rows k-5..k+5 only. */
static sac_error temporal_part(const sac_allocator *a, size_t nframes, size_t n,
                               const double *orig, const double *dec, double inv_d2,
                               double *out)
{
    enum { RING = 2 * STED_WINDOW + 1 };
    if (nframes < 2) {
        *out = 0.0;
        return SAC_OK;
    }
    size_t K = nframes - 1;
    double *ring = sac__alloc(a, n, (RING + 1) * sizeof(double));
    if (!ring) return SAC_ERROR_OUT_OF_MEMORY;
    double *acc = ring + (size_t)RING * n;
    size_t filled = 0; /* rows 0..filled-1 computed */
    double total = 0.0;
    for (size_t k = 0; k < K; k++) {
        size_t lo = k > STED_WINDOW ? k - STED_WINDOW : 0;
        size_t hi = k + STED_WINDOW < K - 1 ? k + STED_WINDOW : K - 1;
        for (; filled <= hi; filled++) {
            double *row = ring + (filled % RING) * n;
            for (size_t v = 0; v < n; v++) row[v] = temporal_length(orig, n, filled, v, inv_d2);
        }
        memset(acc, 0, n * sizeof *acc);
        for (size_t j = lo; j <= hi; j++) {
            const double *row = ring + (j % RING) * n;
            for (size_t v = 0; v < n; v++) acc[v] += row[v];
        }
        const double *own = ring + (k % RING) * n;
        double inv_count = 1.0 / (double)(hi - lo + 1), sum = 0.0;
        for (size_t v = 0; v < n; v++) {
            double td = temporal_length(dec, n, k, v, inv_d2);
            sum += fabs(td - own[v]) / (acc[v] * inv_count);
        }
        total += sum;
    }
    sac__free(a, ring);
    *out = total / ((double)K * (double)n);
    return SAC_OK;
}

/* ----------------------------------------------------------------------- STED */

sac_error sac_sted(size_t nframes, size_t nverts, size_t ntris, const uint32_t *faces,
                   const double *orig, const double *dec, double *out_sted, double *out_spatial,
                   double *out_temporal)
{
    const sac_allocator *a = NULL; /* no context here: plain malloc */
    size_t total;
    if (!faces || !orig || !dec) return SAC_ERROR_INVALID_ARGUMENT;
    if (ntris == 0 || !animation_size(nframes, nverts, &total)) return SAC_ERROR_INVALID_ARGUMENT;
    /* Vertex and edge ids are uint32 internally. */
    if (nverts > UINT32_MAX || ntris > (UINT32_MAX - 1) / 3) return SAC_ERROR_INVALID_ARGUMENT;
    for (size_t j = 0; j < 3 * ntris; j++)
        if (faces[j] >= nverts) return SAC_ERROR_BAD_MESH;
    if (!all_finite(orig, total) || !all_finite(dec, total)) return SAC_ERROR_BAD_MESH;

    double diam;
    sac_error err = point_diameter(a, nverts, orig, &diam);
    if (err != SAC_OK) return err;
    if (!(diam > 0.0)) return SAC_ERROR_BAD_MESH; /* frame 0 is a single point: no scale */

    sted_topology topo;
    err = topology_build(a, nverts, ntris, faces, &topo);
    if (err != SAC_OK) return err;

    spatial_work s;
    double *edge_buf = sac__alloc(a, topo.nedges, 2 * sizeof(double));
    double *vert_buf = sac__alloc(a, nverts, 5 * sizeof(double));
    if (!edge_buf || !vert_buf) {
        err = SAC_ERROR_OUT_OF_MEMORY;
        goto done;
    }
    s.w = edge_buf;
    s.x = edge_buf + topo.nedges;
    s.W = vert_buf;
    s.S = vert_buf + nverts;
    s.M = vert_buf + 2 * nverts;
    s.V = vert_buf + 3 * nverts;
    s.R = vert_buf + 4 * nverts;

    size_t used = 0; /* vertices some face uses */
    for (size_t v = 0; v < nverts; v++) used += topo.star_off[v + 1] > topo.star_off[v];
    double ssum = 0.0;
    for (size_t f = 0; f < nframes; f++)
        ssum += spatial_frame(&topo, nverts, orig + f * nverts * 3, dec + f * nverts * 3, &s);
    /* used > 0: ntris > 0 and a face of one repeated vertex has no edges, so guard anyway. */
    double spatial = used ? ssum / ((double)nframes * (double)used) : 0.0;

    double temporal;
    err = temporal_part(a, nframes, nverts, orig, dec, 1.0 / (diam * diam), &temporal);
    if (err != SAC_OK) goto done;

    double sted = sqrt(spatial * spatial + STED_C * STED_C * temporal * temporal);
    if (!isfinite(sted) || !isfinite(spatial) || !isfinite(temporal)) {
        err = SAC_ERROR_NUMERICAL;
        goto done;
    }
    if (out_sted) *out_sted = sted;
    if (out_spatial) *out_spatial = spatial;
    if (out_temporal) *out_temporal = temporal;

done:
    sac__free(a, edge_buf);
    sac__free(a, vert_buf);
    topology_free(a, &topo);
    return err;
}
