/* poisson.c - least-squares reconstruction of M'_i from M'_{i-1} and a target
 * deformation gradient field (eqs 1, 2, 12), in the area-weighted Poisson form.
 *
 * Row r of a triangle's deformation gradient, restricted to the triangle's plane, is
 * the gradient of the target coordinate x_r as a linear function on the source
 * triangle. Minimising sum_j area_j |grad_j x_r - J_j[r,:]|^2 gives K x_r = b_r, with K
 * the cotangent stiffness matrix of M'_{i-1} (per triangle K_kl = d_k.d_l / (2|c|),
 * d_k the edge opposite corner k, c = e1 x e2) and b_r the divergence of the rows of J:
 * b_r[v] = sum_j area_j grad_j(phi_v) . J_j[r,:], area*grad(phi_k) = (c x d_k)/(2|c|).
 * The anchors (one per component) move to the right-hand side. The unweighted form of
 * eq 1 (Sumner's fourth vertex free) is the same with each triangle divided by its area.
 *
 * K changes every frame, its pattern does not: the pattern and CHOLMOD's symbolic
 * analysis are built once, each solve only refills the values (in a fixed order) and
 * refactors numerically. The simplicial LDL' factorization is used because it does not
 * go through (possibly threaded) BLAS, so results are bit-reproducible. */
#include "solve/poisson.h"
#include "geometry/vec3.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <suitesparse/cholmod.h>

#include "common/alloc.h"

enum { V_FREE = 0, V_ANCHOR = 1, V_PINNED = 2 };

struct sac_poisson {
    const sac_allocator *alloc;
    size_t nverts, ntris, ncomp, nfree;
    uint32_t *faces;      /* ntris x 3, copied */
    uint32_t *comp;       /* nverts: component id */
    uint32_t *anchor;     /* ncomp: anchor vertex */
    int *fidx;            /* nverts: row of the vertex in the system, -1 if an anchor */
    int *slot;            /* ntris x 6: index in A->x of the (0,0),(1,1),(2,2),(0,1),
                             (1,2),(2,0) entries, -1 where an end is an anchor */
    unsigned char *state; /* nverts: V_FREE, V_ANCHOR, V_PINNED for this solve */
    unsigned char *degen; /* ntris: degenerate in this solve's prev */
    unsigned char *has_anchor; /* nverts: effective set rooted here holds an anchor */
    uint32_t *uf;         /* nverts: union-find over non-degenerate triangles */
    double *xfix;         /* nverts x 3: position of anchored and pinned vertices */
    sac_poisson_stats stats;
    sac_poisson_weighting weighting;
    int cm_started;
    cholmod_common cm;
    cholmod_sparse *A;    /* upper triangle (stype 1), nfree x nfree */
    cholmod_factor *L;
    cholmod_dense *B, *X, *Y, *E;
};

static sac_error cholmod_fail(sac_poisson *p, sac_message *msg, const char *what)
{
    if (p->cm.status == CHOLMOD_OUT_OF_MEMORY)
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "CHOLMOD %s: out of memory", what);
    return sac__fail(msg, SAC_ERROR_NUMERICAL, "CHOLMOD %s failed (status %d)", what,
                     p->cm.status);
}

void sac__poisson_destroy(sac_poisson *p)
{
    if (!p) return;
    const sac_allocator *a = p->alloc;
    if (p->cm_started) {
        cholmod_free_sparse(&p->A, &p->cm);
        cholmod_free_factor(&p->L, &p->cm);
        cholmod_free_dense(&p->B, &p->cm);
        cholmod_free_dense(&p->X, &p->cm);
        cholmod_free_dense(&p->Y, &p->cm);
        cholmod_free_dense(&p->E, &p->cm);
        cholmod_finish(&p->cm);
    }
    sac__free(a, p->faces);
    sac__free(a, p->comp);
    sac__free(a, p->anchor);
    sac__free(a, p->fidx);
    sac__free(a, p->slot);
    sac__free(a, p->state);
    sac__free(a, p->degen);
    sac__free(a, p->has_anchor);
    sac__free(a, p->uf);
    sac__free(a, p->xfix);
    sac__free(a, p);
}

static int cmp_u64(const void *pa, const void *pb)
{
    uint64_t a = *(const uint64_t *)pa, b = *(const uint64_t *)pb;
    return (a > b) - (a < b);
}

/* Index in A->x of entry (row, col), row <= col; the entry is in the pattern. */
static int find_slot(const cholmod_sparse *A, int row, int col)
{
    const int *Ap = A->p, *Ai = A->i;
    int lo = Ap[col], hi = Ap[col + 1] - 1;
    while (lo <= hi) {
        int mid = lo + (hi - lo) / 2;
        if (Ai[mid] < row) lo = mid + 1;
        else if (Ai[mid] > row) hi = mid - 1;
        else return mid;
    }
    return -1;
}

/* The pattern: the diagonal of every free vertex and every free-free pair of a face. */
static sac_error build_pattern(sac_poisson *p, sac_message *msg)
{
    const sac_allocator *a = p->alloc;
    size_t nf = p->nfree, m = p->ntris;
    size_t cap = nf + 3 * m;
    uint64_t *keys = sac__alloc(a, cap, sizeof *keys);
    if (!keys) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "pattern (%zu)", cap);
    size_t nk = 0;
    for (size_t i = 0; i < nf; i++) keys[nk++] = ((uint64_t)i << 32) | i;
    for (size_t j = 0; j < m; j++)
        for (int k = 0; k < 3; k++) {
            int r = p->fidx[p->faces[3 * j + k]], c = p->fidx[p->faces[3 * j + (k + 1) % 3]];
            if (r < 0 || c < 0) continue;
            if (r > c) { int t = r; r = c; c = t; }
            keys[nk++] = ((uint64_t)c << 32) | (uint64_t)r; /* column-major order */
        }
    qsort(keys, nk, sizeof *keys, cmp_u64);
    size_t nz = 0;
    for (size_t i = 0; i < nk; i++)
        if (nz == 0 || keys[i] != keys[nz - 1]) keys[nz++] = keys[i];
    if (nz > (size_t)INT32_MAX) {
        sac__free(a, keys);
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "system too large (%zu entries)", nz);
    }
    p->A = cholmod_allocate_sparse(nf, nf, nz, 1, 1, 1, CHOLMOD_REAL, &p->cm);
    if (!p->A) {
        sac__free(a, keys);
        return cholmod_fail(p, msg, "allocate_sparse");
    }
    int *Ap = p->A->p, *Ai = p->A->i;
    size_t col = 0;
    Ap[0] = 0;
    for (size_t i = 0; i < nz; i++) {
        size_t c = (size_t)(keys[i] >> 32);
        while (col < c) Ap[++col] = (int)i;
        Ai[i] = (int)(keys[i] & 0xffffffffu);
    }
    while (col < nf) Ap[++col] = (int)nz;
    memset(p->A->x, 0, nz * sizeof(double));
    sac__free(a, keys);

    static const int pair[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {1, 2}, {2, 0}};
    for (size_t j = 0; j < m; j++)
        for (int s = 0; s < 6; s++) {
            int r = p->fidx[p->faces[3 * j + pair[s][0]]];
            int c = p->fidx[p->faces[3 * j + pair[s][1]]];
            if (r < 0 || c < 0) { p->slot[6 * j + s] = -1; continue; }
            if (r > c) { int t = r; r = c; c = t; }
            p->slot[6 * j + s] = find_slot(p->A, r, c);
            if (p->slot[6 * j + s] < 0)
                return sac__fail(msg, SAC_ERROR_INTERNAL, "pattern misses (%d, %d)", r, c);
        }
    return SAC_OK;
}

sac_error sac__poisson_create(const sac_allocator *a, sac_message *msg, size_t nverts,
                              size_t ntris, const uint32_t *faces, const sac_topology *topo,
                              sac_poisson **out)
{
    if (!out) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "out is NULL");
    *out = NULL;
    if (!topo || (ntris > 0 && !faces))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "faces or topology is NULL");
    if (topo->nverts != nverts || topo->ntris != ntris)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT,
                         "topology built for %zu vertices, %zu triangles, not %zu, %zu",
                         topo->nverts, topo->ntris, nverts, ntris);
    if (nverts > (size_t)INT32_MAX || ntris > (size_t)INT32_MAX / 6)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mesh too large for the solver");
    sac_error err = sac__mesh_check_faces(msg, nverts, ntris, faces);
    if (err) return err;

    sac_poisson *p = sac__calloc(a, 1, sizeof *p);
    if (!p) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "poisson solver");
    p->alloc = a;
    p->nverts = nverts;
    p->ntris = ntris;
    p->ncomp = topo->ncomponents;
    p->faces = sac__alloc(a, 3 * ntris, sizeof *p->faces);
    p->comp = sac__alloc(a, nverts, sizeof *p->comp);
    p->anchor = sac__alloc(a, p->ncomp, sizeof *p->anchor);
    p->fidx = sac__alloc(a, nverts, sizeof *p->fidx);
    p->slot = sac__alloc(a, 6 * ntris, sizeof *p->slot);
    p->state = sac__alloc(a, nverts, 1);
    p->degen = sac__alloc(a, ntris, 1);
    p->has_anchor = sac__alloc(a, nverts, 1);
    p->uf = sac__alloc(a, nverts, sizeof *p->uf);
    p->xfix = sac__alloc(a, 3 * nverts, sizeof *p->xfix);
    if (!p->faces || !p->comp || !p->anchor || !p->fidx || !p->slot || !p->state ||
        !p->degen || !p->has_anchor || !p->uf || !p->xfix) {
        sac__poisson_destroy(p);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "poisson solver (%zu vertices)", nverts);
    }
    if (ntris) memcpy(p->faces, faces, 3 * ntris * sizeof *faces);
    memcpy(p->comp, topo->component, nverts * sizeof *p->comp);
    memcpy(p->anchor, topo->anchor, p->ncomp * sizeof *p->anchor);

    for (size_t v = 0; v < nverts; v++) p->fidx[v] = 0;
    for (size_t c = 0; c < p->ncomp; c++) p->fidx[p->anchor[c]] = -1;
    size_t nf = 0;
    for (size_t v = 0; v < nverts; v++)
        if (p->fidx[v] == 0) p->fidx[v] = (int)nf++;
    p->nfree = nf;

    if (!cholmod_start(&p->cm)) {
        sac__poisson_destroy(p);
        return sac__fail(msg, SAC_ERROR_INTERNAL, "cholmod_start failed");
    }
    p->cm_started = 1;
    p->cm.print = 0;                        /* report through sac_message, not stdout */
    p->cm.error_handler = NULL;
    p->cm.supernodal = CHOLMOD_SIMPLICIAL;  /* no BLAS: bit-reproducible */
    p->cm.nmethods = 1;                     /* AMD only: deterministic, no METIS */
    p->cm.method[0].ordering = CHOLMOD_AMD;
    p->cm.postorder = 1;
    p->cm.useGPU = 0;

    if (nf == 0) { /* every vertex is an anchor: nothing to solve */
        *out = p;
        return SAC_OK;
    }
    err = build_pattern(p, msg);
    if (err) {
        sac__poisson_destroy(p);
        return err;
    }
    p->L = cholmod_analyze(p->A, &p->cm);
    if (!p->L) {
        err = cholmod_fail(p, msg, "analyze");
        sac__poisson_destroy(p);
        return err;
    }
    p->B = cholmod_zeros(nf, 3, CHOLMOD_REAL, &p->cm);
    if (!p->B) {
        err = cholmod_fail(p, msg, "zeros");
        sac__poisson_destroy(p);
        return err;
    }
    *out = p;
    return SAC_OK;
}

sac_error sac__poisson_set_weighting(sac_poisson *p, sac_poisson_weighting w)
{
    if (!p || (w != SAC_POISSON_AREA && w != SAC_POISSON_UNWEIGHTED))
        return SAC_ERROR_INVALID_ARGUMENT;
    p->weighting = w;
    return SAC_OK;
}

sac_poisson_stats sac__poisson_stats(const sac_poisson *p)
{
    sac_poisson_stats s = {0, 0};
    return p ? p->stats : s;
}

/* Marks degenerate triangles and, when there are any, pins the lowest vertex of every
 * part of a component that they cut off from its anchor. */
static void mark_fixed(sac_poisson *p, const double *prev, const double *anchor_pos)
{
    size_t n = p->nverts, m = p->ntris, ndeg = 0, npin = 0;
    for (size_t j = 0; j < m; j++) {
        const uint32_t *f = p->faces + 3 * j;
        double e1[3], e2[3], c[3];
        /* the arithmetic of sac__gradient_one's test, so both stages agree exactly */
        sac__sub3(e1, prev + 3 * f[1], prev + 3 * f[0]);
        sac__sub3(e2, prev + 3 * f[2], prev + 3 * f[0]);
        sac__cross3(c, e1, e2);
        double cn = sqrt(sac__dot3(c, c));
        /* written so that NaN or 0/0 counts as degenerate */
        p->degen[j] = !(cn > SAC_DEGENERATE_EPS * (sac__dot3(e1, e1) + sac__dot3(e2, e2)));
        ndeg += p->degen[j];
    }
    memset(p->state, V_FREE, n);
    for (size_t c = 0; c < p->ncomp; c++) {
        uint32_t v = p->anchor[c];
        p->state[v] = V_ANCHOR;
        memcpy(p->xfix + 3 * v, anchor_pos + 3 * c, 3 * sizeof(double));
    }
    if (ndeg > 0) {
        sac__uf_init(p->uf, n);
        for (size_t j = 0; j < m; j++) {
            if (p->degen[j]) continue;
            const uint32_t *f = p->faces + 3 * j;
            sac__uf_union(p->uf, f[0], f[1]);
            sac__uf_union(p->uf, f[0], f[2]);
        }
        memset(p->has_anchor, 0, n);
        for (size_t c = 0; c < p->ncomp; c++)
            p->has_anchor[sac__uf_find(p->uf, p->anchor[c])] = 1;
        /* roots are the lowest vertex of their set (union by index) */
        for (size_t v = 0; v < n; v++) {
            if (sac__uf_find(p->uf, (uint32_t)v) != v || p->has_anchor[v]) continue;
            uint32_t c = p->comp[v], av = p->anchor[c];
            p->state[v] = V_PINNED;
            for (int r = 0; r < 3; r++)
                p->xfix[3 * v + r] = prev[3 * v + r] + (anchor_pos[3 * c + r] - prev[3 * av + r]);
            npin++;
        }
    }
    p->stats.ndegenerate = ndeg;
    p->stats.npinned = npin;
}

sac_error sac__poisson_solve(sac_poisson *p, sac_message *msg, const double *prev,
                             const double *J, const double *anchor_pos, double *out)
{
    if (!p || !prev || !J || !anchor_pos || !out)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "NULL argument to poisson_solve");
    size_t n = p->nverts, m = p->ntris, nf = p->nfree;
    for (size_t i = 0; i < 3 * n; i++)
        if (!isfinite(prev[i]))
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "previous frame: vertex %zu is not finite",
                             i / 3);
    for (size_t i = 0; i < 3 * p->ncomp; i++)
        if (!isfinite(anchor_pos[i]))
            return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT,
                             "anchor position of component %zu is not finite", i / 3);

    mark_fixed(p, prev, anchor_pos);
    for (size_t j = 0; j < m; j++) {
        if (p->degen[j]) continue;
        for (int i = 0; i < 9; i++)
            if (!isfinite(J[9 * j + i]))
                return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT,
                                 "deformation gradient of triangle %zu is not finite", j);
    }

    if (nf > 0) {
        double *Ax = p->A->x, *b = p->B->x;
        memset(Ax, 0, ((int *)p->A->p)[nf] * sizeof(double));
        memset(b, 0, 3 * nf * sizeof(double));
        for (size_t j = 0; j < m; j++) {
            if (p->degen[j]) continue;
            const uint32_t *f = p->faces + 3 * j;
            const double *Jj = J + 9 * j;
            double d[3][3], c[3], K[3][3], g[3][3];
            sac__sub3(d[0], prev + 3 * f[2], prev + 3 * f[1]);
            sac__sub3(d[1], prev + 3 * f[0], prev + 3 * f[2]);
            sac__sub3(d[2], prev + 3 * f[1], prev + 3 * f[0]);
            sac__cross3(c, d[2], d[1]);
            c[0] = -c[0], c[1] = -c[1], c[2] = -c[2]; /* (v1-v0) x (v2-v0) */
            double cn = sqrt(sac__dot3(c, c)), h = 0.5 / cn;
            if (p->weighting == SAC_POISSON_UNWEIGHTED) h = 1.0 / (cn * cn); /* / area */
            for (int k = 0; k < 3; k++) {
                for (int l = k; l < 3; l++) K[k][l] = K[l][k] = sac__dot3(d[k], d[l]) * h;
                sac__cross3(g[k], c, d[k]); /* 2|c| area grad(phi_k) */
                g[k][0] *= h, g[k][1] *= h, g[k][2] *= h;
            }
            static const int pk[6] = {0, 1, 2, 0, 1, 2}, pl[6] = {0, 1, 2, 1, 2, 0};
            for (int s = 0; s < 6; s++) {
                int sl = p->slot[6 * j + s];
                if (sl >= 0 && p->state[f[pk[s]]] == V_FREE && p->state[f[pl[s]]] == V_FREE)
                    Ax[sl] += K[pk[s]][pl[s]];
            }
            for (int k = 0; k < 3; k++) {
                uint32_t v = f[k];
                if (p->state[v] != V_FREE) continue;
                int row = p->fidx[v];
                for (int r = 0; r < 3; r++) {
                    double acc = sac__dot3(g[k], Jj + 3 * r);
                    for (int l = 0; l < 3; l++)
                        if (l != k && p->state[f[l]] != V_FREE)
                            acc -= K[k][l] * p->xfix[3 * f[l] + r];
                    b[(size_t)r * nf + row] += acc;
                }
            }
        }
        if (p->stats.npinned > 0) {
            /* pinned rows become x = xfix; their off-diagonal entries stayed zero */
            const int *Ap = p->A->p;
            for (size_t v = 0; v < n; v++) {
                if (p->state[v] != V_PINNED || p->fidx[v] < 0) continue;
                int row = p->fidx[v];
                Ax[Ap[row + 1] - 1] = 1.0; /* the diagonal is last in its column (upper) */
                for (int r = 0; r < 3; r++) b[(size_t)r * nf + row] = p->xfix[3 * v + r];
            }
        }
        if (!cholmod_factorize(p->A, p->L, &p->cm)) return cholmod_fail(p, msg, "factorize");
        if (p->cm.status == CHOLMOD_NOT_POSDEF)
            return sac__fail(msg, SAC_ERROR_NUMERICAL,
                             "reconstruction system not positive definite (column %d of %zu)",
                             (int)p->L->minor, nf);
        if (!cholmod_solve2(CHOLMOD_A, p->L, p->B, NULL, &p->X, NULL, &p->Y, &p->E, &p->cm))
            return cholmod_fail(p, msg, "solve");
        const double *x = p->X->x;
        for (size_t i = 0; i < 3 * nf; i++)
            if (!isfinite(x[i]))
                return sac__fail(msg, SAC_ERROR_NUMERICAL,
                                 "reconstruction is not finite (vertex row %zu)", i % nf);
    }
    /* all reads of prev are done: out may alias it */
    const double *x = nf > 0 ? p->X->x : NULL;
    for (size_t v = 0; v < n; v++) {
        if (p->state[v] == V_FREE) {
            int row = p->fidx[v];
            for (int r = 0; r < 3; r++) out[3 * v + r] = x[(size_t)r * nf + row];
        } else {
            memcpy(out + 3 * v, p->xfix + 3 * v, 3 * sizeof(double));
        }
    }
    return SAC_OK;
}
