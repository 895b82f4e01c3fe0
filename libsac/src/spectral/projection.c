/* projection.c - dense operators between per-triangle fields and spectral descriptors:
 * Pm (l x m, fields -> descriptors, eqs 6, 8, 9) and R = C H (m x l, descriptors -> fields,
 * eqs 10, 11). They are precomputed once per animation, so the per-frame work is two dense
 * products for nine fields at once; the loops are plain C with a fixed summation order,
 * because the encoder's closed loop and the decoder must reconstruct bit-identical frames. */
#include "spectral/projection.h"

#include <math.h>
#include <string.h>

#include "common/alloc.h"
#include "common/cholesky.h"
#include "mesh/laplacian.h"

void sac__projection_free(const sac_allocator *a, sac_projection *p)
{
    if (!p) return;
    sac__free(a, p->PmT);
    sac__free(a, p->Rt);
    memset(p, 0, sizeof *p);
}

static void put(cholmod_triplet *T, uint32_t i, uint32_t j, double x)
{
    int *ti = (int *)T->i, *tj = (int *)T->j;
    double *tx = (double *)T->x;
    size_t k = T->nnz++;
    ti[k] = (int)(i < j ? i : j);
    tj[k] = (int)(i < j ? j : i);
    tx[k] = x;
}

/* C^T C + eps U, upper triangle (stype = 1): per triangle 1/9 for each vertex pair, plus the
 * graph Laplacian U of its three edges; 1 on the diagonal of a vertex in no triangle. */
static cholmod_sparse *build_ctc(const sac_allocator *a, size_t nverts, size_t ntris,
                                 const uint32_t *faces, cholmod_common *cc)
{
    const double eps = SAC_PROJECTION_REG;
    unsigned char *used = sac__calloc(a, nverts, 1);
    cholmod_triplet *T = cholmod_allocate_triplet(nverts, nverts, 6 * ntris + nverts, 1,
                                                  CHOLMOD_REAL, cc);
    cholmod_sparse *A = NULL;
    if (used && T) {
        for (size_t t = 0; t < ntris; t++) {
            const uint32_t *f = faces + 3 * t;
            for (int c = 0; c < 3; c++) {
                used[f[c]] = 1;
                put(T, f[c], f[c], 1.0 / 9.0 + 2.0 * eps);
                put(T, f[c], f[(c + 1) % 3], 1.0 / 9.0 - eps);
            }
        }
        for (size_t i = 0; i < nverts; i++)
            if (!used[i]) put(T, (uint32_t)i, (uint32_t)i, 1.0);
        A = cholmod_triplet_to_sparse(T, T->nnz, cc);
    }
    cholmod_free_triplet(&T, cc);
    sac__free(a, used);
    return A;
}

/* Cholesky of the l x l SPD matrix G in place (lower triangle, row-major); -1 if not SPD */
static sac_error build_vertex(const sac_allocator *a, cholmod_common *cc, size_t nverts,
                              size_t ntris, const uint32_t *faces, const double *positions,
                              const sac_mhb *basis, double *PmT, sac_message *msg)
{
    size_t n = nverts, l = basis->l;
    sac_error err = SAC_OK;
    cholmod_sparse *M = NULL, *A = NULL;
    cholmod_factor *F = NULL;
    cholmod_dense *B = NULL, *Y = NULL;
    err = sac__fem_matrices(nverts, ntris, faces, positions, NULL, nverts, basis->lumped_mass, NULL,
                            &M, cc, msg);
    if (err != SAC_OK) return err;
    A = build_ctc(a, nverts, ntris, faces, cc);
    B = cholmod_allocate_dense(n, l, n, CHOLMOD_REAL, cc);
    if (!A || !B) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "projection: out of memory");
        goto done;
    }
    for (size_t k = 0; k < l; k++)
        sac__sym_upper_matvec(M, basis->H + k * n, (double *)B->x + k * n);
    F = cholmod_analyze(A, cc);
    if (!F || !cholmod_factorize(A, F, cc) || cc->status != CHOLMOD_OK) {
        err = sac__fail(msg, SAC_ERROR_NUMERICAL, "projection: factorization of C^T C failed (%d)",
                        cc->status);
        goto done;
    }
    Y = cholmod_solve(CHOLMOD_A, F, B, cc);
    if (!Y) {
        err = sac__fail(msg, SAC_ERROR_NUMERICAL, "projection: solve failed (%d)", cc->status);
        goto done;
    }
    {
        const double *y = (const double *)Y->x;
        size_t ld = Y->d;
        for (size_t j = 0; j < ntris; j++) {
            const uint32_t *f = faces + 3 * j;
            double *row = PmT + j * l;
            for (size_t k = 0; k < l; k++) {
                const double *yk = y + k * ld;
                row[k] = (yk[f[0]] + yk[f[1]] + yk[f[2]]) / 3.0;
            }
        }
    }
done:
    cholmod_free_dense(&Y, cc);
    cholmod_free_dense(&B, cc);
    cholmod_free_factor(&F, cc);
    cholmod_free_sparse(&A, cc);
    cholmod_free_sparse(&M, cc);
    return err;
}

static sac_error build_lsq(const sac_allocator *a, size_t ntris, size_t l, const double *Rt,
                           double *PmT, sac_message *msg)
{
    size_t m = ntris;
    double *G = sac__alloc(a, l * l, sizeof *G);
    double *x = sac__alloc(a, l, sizeof *x);
    if (!G || !x) {
        sac__free(a, G);
        sac__free(a, x);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "projection: out of memory");
    }
    for (size_t k1 = 0; k1 < l; k1++)
        for (size_t k2 = 0; k2 <= k1; k2++) {
            const double *r1 = Rt + k1 * m, *r2 = Rt + k2 * m;
            double s = 0.0;
            for (size_t j = 0; j < m; j++) s += r1[j] * r2[j];
            G[k1 * l + k2] = G[k2 * l + k1] = s;
        }
    sac_error err = SAC_OK;
    if (sac__chol_dense(l, G)) {
        err = sac__fail(msg, SAC_ERROR_NUMERICAL, "projection: (C H)^T (C H) is singular");
    } else {
        /* row j of Pm^T = G^-1 (row j of R) */
        for (size_t j = 0; j < m; j++) {
            for (size_t i = 0; i < l; i++) x[i] = Rt[i * m + j];
            sac__chol_solve(l, G, x);
            memcpy(PmT + j * l, x, l * sizeof *x);
        }
    }
    sac__free(a, G);
    sac__free(a, x);
    return err;
}

sac_error sac__projection_create(const sac_allocator *a, cholmod_common *cc, size_t nverts,
                                 size_t ntris, const uint32_t *faces, const double *positions,
                                 const sac_mhb *basis, int kind, sac_projection *out,
                                 sac_message *msg)
{
    if (!out) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "projection: out is NULL");
    memset(out, 0, sizeof *out);
    if (!cc || !faces || !positions || !basis || !basis->H || basis->l == 0 || ntris == 0 ||
        basis->nverts != nverts || (kind != SAC_PROJECTION_VERTEX && kind != SAC_PROJECTION_LSQ))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "projection: bad arguments");
    if (nverts >= (size_t)INT32_MAX || ntris >= (size_t)INT32_MAX / 6)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "projection: mesh too large");
    for (size_t t = 0; t < 3 * ntris; t++)
        if (faces[t] >= nverts)
            return sac__fail(msg, SAC_ERROR_BAD_MESH, "face %zu: vertex index %u >= %zu", t / 3,
                             (unsigned)faces[t], nverts);
    size_t l = basis->l, m = ntris, n = nverts;
    double *Rt = sac__alloc(a, l * m, sizeof *Rt);
    double *PmT = sac__alloc(a, m * l, sizeof *PmT);
    if (!Rt || !PmT) {
        sac__free(a, Rt);
        sac__free(a, PmT);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "projection: out of memory");
    }
    for (size_t k = 0; k < l; k++) {
        const double *h = basis->H + k * n;
        double *r = Rt + k * m;
        for (size_t j = 0; j < m; j++) {
            const uint32_t *f = faces + 3 * j;
            r[j] = (h[f[0]] + h[f[1]] + h[f[2]]) / 3.0;
        }
    }
    /* CHOLMOD: AMD only and simplicial (plain C, no seeded ordering, no BLAS) */
    int s_super = cc->supernodal, s_nm = cc->nmethods, s_ord = cc->method[0].ordering;
    cc->supernodal = CHOLMOD_SIMPLICIAL;
    cc->nmethods = 1;
    cc->method[0].ordering = CHOLMOD_AMD;
    sac_error err = kind == SAC_PROJECTION_VERTEX
                        ? build_vertex(a, cc, nverts, ntris, faces, positions, basis, PmT, msg)
                        : build_lsq(a, ntris, l, Rt, PmT, msg);
    cc->supernodal = s_super;
    cc->nmethods = s_nm;
    cc->method[0].ordering = s_ord;
    if (err != SAC_OK) {
        sac__free(a, Rt);
        sac__free(a, PmT);
        return err;
    }
    out->ntris = m;
    out->l = l;
    out->kind = kind;
    out->PmT = PmT;
    out->Rt = Rt;
    return SAC_OK;
}

/* The two products are register-blocked: 8 accumulators live in registers while a block of
 * rows streams past (the block stays in L2 for the nine fields). Every output is still one
 * sum in ascending order of its index (j for descriptors, k for fields), started at 0, so
 * the result equals the naive loop bit for bit, whatever the blocking. */
#define ROW_BLOCK 256

/* acc[0..7] += sum over i < count of r[i * stride + 0..7] * x[i], in ascending i: the one
 * inner kernel of both products (static inline, so the eight sums stay in registers). */
static inline void accumulate8(double *restrict acc, const double *restrict r, size_t stride,
                               const double *restrict x, size_t count)
{
    double a0 = acc[0], a1 = acc[1], a2 = acc[2], a3 = acc[3];
    double a4 = acc[4], a5 = acc[5], a6 = acc[6], a7 = acc[7];
    for (size_t i = 0; i < count; i++, r += stride) {
        double xi = x[i];
        a0 += r[0] * xi;
        a1 += r[1] * xi;
        a2 += r[2] * xi;
        a3 += r[3] * xi;
        a4 += r[4] * xi;
        a5 += r[5] * xi;
        a6 += r[6] * xi;
        a7 += r[7] * xi;
    }
    acc[0] = a0;
    acc[1] = a1;
    acc[2] = a2;
    acc[3] = a3;
    acc[4] = a4;
    acc[5] = a5;
    acc[6] = a6;
    acc[7] = a7;
}

void sac__project_n(const sac_projection *p, size_t nfields, const double *fields, double *desc)
{
    size_t m = p->ntris, l = p->l;
    for (size_t i = 0; i < nfields * l; i++) desc[i] = 0.0;
    for (size_t j0 = 0; j0 < m; j0 += ROW_BLOCK) {
        size_t jb = m - j0 < ROW_BLOCK ? m - j0 : ROW_BLOCK;
        const double *block = p->PmT + j0 * l;
        for (size_t f = 0; f < nfields; f++) {
            const double *restrict x = fields + f * m + j0;
            double *restrict acc = desc + f * l;
            size_t k = 0;
            for (; k + 8 <= l; k += 8) accumulate8(acc + k, block + k, l, x, jb);
            for (; k < l; k++) {
                double a = acc[k];
                const double *restrict r = block + k;
                for (size_t j = 0; j < jb; j++, r += l) a += r[0] * x[j];
                acc[k] = a;
            }
        }
    }
}

void sac__reconstruct_n(const sac_projection *p, size_t nfields, const double *desc,
                        double *fields)
{
    size_t m = p->ntris, l = p->l;
    for (size_t j0 = 0; j0 < m; j0 += ROW_BLOCK) {
        size_t jb = m - j0 < ROW_BLOCK ? m - j0 : ROW_BLOCK;
        for (size_t f = 0; f < nfields; f++) {
            const double *restrict d = desc + f * l;
            double *restrict out = fields + f * m + j0;
            size_t j = 0;
            for (; j + 8 <= jb; j += 8) {
                double acc[8] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
                accumulate8(acc, p->Rt + j0 + j, m, d, l);
                for (int i = 0; i < 8; i++) out[j + (size_t)i] = acc[i];
            }
            for (; j < jb; j++) {
                double a = 0.0;
                const double *restrict r = p->Rt + j0 + j;
                for (size_t k = 0; k < l; k++, r += m) a += r[0] * d[k];
                out[j] = a;
            }
        }
    }
}

void sac__project(const sac_projection *p, const double *fields, double *desc)
{
    sac__project_n(p, SAC_NFIELDS, fields, desc);
}

void sac__reconstruct(const sac_projection *p, const double *desc, double *fields)
{
    sac__reconstruct_n(p, SAC_NFIELDS, desc, fields);
}
