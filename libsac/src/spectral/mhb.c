/* mhb.c - manifold harmonic bases: the lowest eigenpairs of L h = lambda M h (FEM cotangent
 * stiffness and mass, Vallet & Levy 2008), by ARPACK's shift-invert Lanczos on a CHOLMOD
 * factorization, made deterministic (fixed start vector, serialized ARPACK, fixed
 * orderings) and unique (basis_rule.c), because the decoder recomputes the very same basis
 * from the decoded first frame instead of receiving it.
 *
 * The null space of L is known exactly (component indicators) and is projected out of the
 * Lanczos operator: a character with 41 pieces has 41 equal zero eigenvalues, which a
 * single-vector Lanczos finds only slowly and unreliably. */
#include "spectral/mhb.h"

#include <arpack/arpack.h>
#include <math.h>
#include <pthread.h>
#include <string.h>

#include "common/alloc.h"
#include "mesh/laplacian.h"
#include "mesh/topology.h"
#include "spectral/basis_rule.h"
#include "spectral/symeig.h"


/* ARPACK (Fortran 77) keeps its reverse-communication state and its random-number seed in
 * SAVE variables: two threads inside dsaupd at once would corrupt each other. This mutex
 * serializes every ARPACK call of the process. It is the only global mutable state of
 * libsac, forced by the dependency. */
static pthread_mutex_t sac__arpack_lock = PTHREAD_MUTEX_INITIALIZER;

void sac__mhb_options_init(sac_mhb_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->cluster_tol = SAC_MHB_CLUSTER_TOL;
    opt->arpack_tol = 1e-13;
    opt->extra = 4;
    opt->ncv = 0;
    opt->lumped_mass = 0;
    opt->solver = 0;
    opt->start_seed = 0;
}

void sac__mhb_free(const sac_allocator *a, sac_mhb *b)
{
    if (!b) return;
    sac__free(a, b->H);
    sac__free(a, b->lambda);
    sac__free(a, b->cluster_sizes);
    sac__free(a, b->fingerprint);
    memset(b, 0, sizeof *b);
}

/* --------------------------------------------------------- the Lanczos operator */

typedef struct op_ctx {
    size_t n;                /* active rows */
    cholmod_sparse *M;
    cholmod_factor *F;       /* L - sigma M */
    cholmod_dense *X, *Y, *E;/* cholmod_solve2 workspace */
    const uint32_t *comp;    /* component of each row */
    const double *mlump;     /* M 1, per row */
    const double *carea;     /* area of each component */
    size_t ncomp;
    double *csum;            /* ncomp scratch */
    double *tmp;             /* n scratch */
    double *work;            /* n scratch */
    cholmod_common *cc;
    size_t nsolves;
} op_ctx;

/* y -= sum_c u_c (u_c^T M y), u_c the M-normalized indicator of component c: removes the
 * null space of L, exactly an M-orthogonal projection. */
static void deflate(op_ctx *o, double *y)
{
    for (size_t c = 0; c < o->ncomp; c++) o->csum[c] = 0.0;
    for (size_t i = 0; i < o->n; i++) o->csum[o->comp[i]] += o->mlump[i] * y[i];
    for (size_t c = 0; c < o->ncomp; c++) o->csum[c] /= o->carea[c];
    for (size_t i = 0; i < o->n; i++) y[i] -= o->csum[o->comp[i]];
}

/* y = (L - sigma M)^-1 b, then deflated */
static int op_solve(op_ctx *o, const double *b, double *y)
{
    cholmod_dense B;
    memset(&B, 0, sizeof B);
    B.nrow = o->n;
    B.ncol = 1;
    B.nzmax = o->n;
    B.d = o->n;
    B.x = (void *)b;
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, o->F, &B, NULL, &o->X, NULL, &o->Y, &o->E, o->cc)) return -1;
    memcpy(y, o->X->x, o->n * sizeof *y);
    deflate(o, y);
    o->nsolves++;
    return 0;
}

/* ARPACK, mode 3 (shift-invert, B = M): the ne eigenpairs of largest 1/(lambda - sigma).
 * Writes ascending eigenvalues into lam and their M-orthonormal vectors into V (n x ne).
 * Called with sac__arpack_lock held. */
static sac_error run_arpack(const sac_allocator *a, op_ctx *o, size_t ne, size_t ncv,
                            double sigma, double tol, const double *start, double *lam,
                            double *V, sac_message *msg)
{
    a_int n = (a_int)o->n, nev = (a_int)ne, ncva = (a_int)ncv, ido = 0, info = 1;
    a_int iparam[11] = {0}, ipntr[14] = {0};
    a_int lworkl = ncva * (ncva + 8);
    double *resid = sac__alloc(a, o->n, sizeof *resid);
    double *v = sac__alloc(a, o->n * ncv, sizeof *v);
    double *workd = sac__alloc(a, 3 * o->n, sizeof *workd);
    double *workl = sac__alloc(a, (size_t)lworkl, sizeof *workl);
    double *d = sac__alloc(a, ncv, sizeof *d);
    a_int *select = sac__calloc(a, ncv, sizeof *select);
    size_t *order = sac__alloc(a, ne, sizeof *order);
    sac_error err = SAC_OK;
    if (!resid || !v || !workd || !workl || !d || !select || !order) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mhb: out of memory (ARPACK workspace)");
        goto done;
    }
    memcpy(resid, start, o->n * sizeof *resid);
    iparam[0] = 1;    /* exact shifts */
    iparam[2] = 3000; /* restarts */
    iparam[6] = 3;    /* shift-invert, generalized */
    for (;;) {
        dsaupd_c(&ido, "G", n, "LM", nev, tol, resid, ncva, v, n, iparam, ipntr, workd, workl,
                 lworkl, &info);
        double *x = workd + ipntr[0] - 1, *y = workd + ipntr[1] - 1;
        if (ido == -1) {
            sac__sym_upper_matvec(o->M, x, o->tmp);
            if (op_solve(o, o->tmp, y)) break;
        } else if (ido == 1) {
            const double *bx = workd + ipntr[2] - 1; /* M x, given */
            memcpy(o->tmp, bx, o->n * sizeof *o->tmp);
            if (op_solve(o, o->tmp, y)) break;
        } else if (ido == 2) {
            sac__sym_upper_matvec(o->M, x, y);
        } else {
            break;
        }
    }
    if (ido == -1 || ido == 1) {
        err = sac__fail(msg, SAC_ERROR_NUMERICAL, "mhb: CHOLMOD solve failed (status %d)",
                        o->cc->status);
        goto done;
    }
    if (info != 0) {
        err = sac__fail(msg, SAC_ERROR_NUMERICAL,
                        "mhb: ARPACK dsaupd failed (info %d, %d of %d converged, ncv %d)",
                        (int)info, (int)iparam[4], (int)nev, (int)ncva);
        goto done;
    }
    {
        a_int rinfo = 0;
        /* the Lanczos residual enters the Ritz vectors (dseupd's purification step): keep
         * it, and then the vectors, free of the null space to rounding */
        deflate(o, resid);
        dseupd_c(1, "A", select, d, v, n, sigma, "G", n, "LM", nev, tol, resid, ncva, v, n,
                 iparam, ipntr, workd, workl, lworkl, &rinfo);
        if (rinfo != 0 || iparam[4] < nev) {
            err = sac__fail(msg, SAC_ERROR_NUMERICAL,
                            "mhb: ARPACK dseupd failed (info %d, %d of %d converged)", (int)rinfo,
                            (int)iparam[4], (int)nev);
            goto done;
        }
    }
    /* ascending order, ties kept in ARPACK's order (insertion sort: deterministic) */
    for (size_t k = 0; k < ne; k++) {
        size_t j = k;
        while (j > 0 && d[order[j - 1]] > d[k]) {
            order[j] = order[j - 1];
            j--;
        }
        order[j] = k;
    }
    for (size_t k = 0; k < ne; k++) {
        lam[k] = d[order[k]];
        memcpy(V + k * o->n, v + order[k] * o->n, o->n * sizeof *V);
        deflate(o, V + k * o->n);
    }
done:
    sac__free(a, resid);
    sac__free(a, v);
    sac__free(a, workd);
    sac__free(a, workl);
    sac__free(a, d);
    sac__free(a, select);
    sac__free(a, order);
    return err;
}

/* Dense fallback: all eigenpairs of the active problem, keeping the ne lowest nonzero ones
 * (indices ncomp..ncomp+ne-1; the first ncomp are the null space, replaced by indicators),
 * deflated and in V (n x ne). */
static sac_error run_dense(const sac_allocator *a, op_ctx *o, const cholmod_sparse *L, size_t ne,
                           double *lam, double *V, sac_message *msg)
{
    size_t n = o->n;
    double *K = sac__calloc(a, n * n, sizeof *K);
    double *B = sac__calloc(a, n * n, sizeof *B);
    double *w = sac__alloc(a, n, sizeof *w);
    double *Hd = sac__alloc(a, n * n, sizeof *Hd);
    sac_error err = SAC_OK;
    if (!K || !B || !w || !Hd) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mhb: out of memory (dense solver)");
        goto done;
    }
    for (int m = 0; m < 2; m++) {
        const cholmod_sparse *S = m == 0 ? L : o->M;
        double *D = m == 0 ? K : B;
        const int *Sp = (const int *)S->p, *Si = (const int *)S->i;
        const double *Sx = (const double *)S->x;
        for (size_t j = 0; j < n; j++)
            for (int p = Sp[j]; p < Sp[j + 1]; p++) {
                size_t i = (size_t)Si[p];
                D[i * n + j] = Sx[p];
                D[j * n + i] = Sx[p];
            }
    }
    err = sac__symeig_generalized(a, n, K, B, w, Hd);
    if (err != SAC_OK) {
        err = sac__fail(msg, err, "mhb: dense eigensolver failed");
        goto done;
    }
    for (size_t k = 0; k < ne; k++) {
        size_t src = o->ncomp + k;
        lam[k] = w[src];
        double *col = V + k * n;
        for (size_t i = 0; i < n; i++) col[i] = Hd[i * n + src];
        deflate(o, col);
    }
done:
    sac__free(a, K);
    sac__free(a, B);
    sac__free(a, w);
    sac__free(a, Hd);
    return err;
}

static double diag_trace(const cholmod_sparse *A)
{
    const int *Ap = (const int *)A->p, *Ai = (const int *)A->i;
    const double *Ax = (const double *)A->x;
    double t = 0.0;
    for (size_t j = 0; j < A->ncol; j++)
        for (int p = Ap[j]; p < Ap[j + 1]; p++)
            if ((size_t)Ai[p] == j) t += Ax[p];
    return t;
}

/* The number of eigenvalues of L h = lambda M h below tau (Sylvester's law of inertia: the
 * negative pivots of an LDL' factorization of L - tau M, with the same ordering and plain-C
 * simplicial code as the solves). Checks that the Lanczos run missed no eigenvalue, as a
 * single-vector Lanczos can where eigenvalues repeat. Returns -1 if the factorization fails
 * (a zero pivot: tau on an eigenvalue, or breakdown without pivoting). */
static long count_below(const cholmod_sparse *L, const cholmod_sparse *M, double tau,
                        cholmod_common *cc)
{
    double alpha[2] = {1.0, 0.0}, beta[2] = {-tau, 0.0};
    cholmod_sparse *K =
        cholmod_add((cholmod_sparse *)L, (cholmod_sparse *)M, alpha, beta, 1, 1, cc);
    if (!K) return -1;
    long count = -1;
    cholmod_factor *F = cholmod_analyze(K, cc);
    if (F && cholmod_factorize(K, F, cc) && cc->status == CHOLMOD_OK && !F->is_ll && !F->is_super) {
        const int *Fp = (const int *)F->p;
        const double *Fx = (const double *)F->x;
        count = 0;
        for (size_t j = 0; j < F->n; j++) {
            double dj = Fx[Fp[j]]; /* simplicial LDL': D is the first entry of each column */
            if (!(dj == dj) || dj == 0.0) {
                count = -1;
                break;
            }
            if (dj < 0.0) count++;
        }
    }
    cholmod_free_factor(&F, cc);
    cholmod_free_sparse(&K, cc);
    return count;
}

/* The shift: sigma = -q/2, q the smallest Rayleigh quotient x^T L x / x^T M x of the three
 * coordinate functions with the null space projected out. Any such quotient is >= lambda_1,
 * and for a round shape about lambda_1 (a sphere's coordinates are exact eigenfunctions), so
 * sigma is of the order of -lambda_1: L - sigma M is SPD and well conditioned, and the wanted
 * values 1/(lambda_k - sigma) keep their separation at the top of the range (where ARPACK
 * converges slowest). A tiny sigma (say -1e-8 lambda_max) converges no faster and costs
 * accuracy: the Lanczos recurrence lets rounding-level null-space components of its vectors
 * grow (they are deflated from every operator output, not from the basis), and these end up
 * in the Ritz vectors, the more the closer sigma is to the null eigenvalue (bench/README.md,
 * "The eigen solve's Lanczos vectors"). */
static double shift(op_ctx *o, const cholmod_sparse *L, const double *positions,
                    const uint32_t *vmap, size_t nverts)
{
    double q = 0.0;
    int have = 0;
    double *Mx = o->tmp; /* M x, then L x */
    double *x = o->work;
    for (int d = 0; d < 3; d++) {
        for (size_t i = 0; i < nverts; i++)
            if (vmap[i] != UINT32_MAX) x[vmap[i]] = positions[3 * i + d];
        sac__sym_upper_matvec(o->M, x, Mx);
        double x0 = 0.0;
        for (size_t i = 0; i < o->n; i++) x0 += x[i] * Mx[i];
        deflate(o, x);
        sac__sym_upper_matvec(o->M, x, Mx);
        double xm = 0.0, xl = 0.0;
        for (size_t i = 0; i < o->n; i++) xm += x[i] * Mx[i];
        sac__sym_upper_matvec(L, x, Mx);
        for (size_t i = 0; i < o->n; i++) xl += x[i] * Mx[i];
        /* a coordinate constant on every component (a flat sheet's normal axis) leaves only
         * rounding noise, whose quotient means nothing */
        if (xm > 1e-12 * x0 && xl > 0.0) {
            double r = xl / xm;
            if (!have || r < q) q = r;
            have = 1;
        }
    }
    /* floor: far below any lambda_1 (tr L / tr M is about the mean eigenvalue), far above
     * the rounding of L's entries */
    double floor = 1e-6 * diag_trace(L) / diag_trace(o->M);
    if (!have || q < floor) q = floor;
    return -0.5 * q;
}

/* The partition of the computed eigenvalues (ncomp zeros, then ne ascending) and the cut:
 * given (the decoder) or by sac__mhb_clusters (the encoder), keeping whole clusters only: a
 * cluster that reaches past l_target, or the last computed one when eigenpairs remain
 * uncomputed (it may continue), is dropped with all after it; the null cluster (0) is always
 * kept whole. Writes sizes (room for ncomp + ne), returns the cluster count, sets *l. */
static size_t partition_cut(size_t ncomp, size_t ne, const double *lam, size_t n, double tol,
                            size_t l_target, const uint32_t *given, size_t ngiven,
                            uint32_t *sizes, size_t *l)
{
    if (given) {
        memcpy(sizes, given, ngiven * sizeof *sizes);
        *l = l_target;
        return ngiven;
    }
    size_t total = ncomp + ne, nc = 0;
    if (ncomp) sizes[nc++] = (uint32_t)ncomp;
    nc += sac__mhb_clusters(ne, lam + ncomp, tol, sizes + nc);
    size_t acc = 0, keep = 0;
    for (size_t c = 0; c < nc; c++) {
        int open_end = c + 1 == nc && total < n;
        if (c > 0 && (acc + sizes[c] > l_target || open_end)) break;
        acc += sizes[c];
        keep = c + 1;
        if (acc >= l_target) break;
    }
    *l = acc;
    return keep;
}

/* ------------------------------------------------------------------ the driver */

typedef struct cc_saved {
    int supernodal, nmethods, postorder, final_ll, ordering0;
} cc_saved;

static void cc_setup(cholmod_common *cc, cc_saved *s)
{
    s->supernodal = cc->supernodal;
    s->nmethods = cc->nmethods;
    s->postorder = cc->postorder;
    s->final_ll = cc->final_ll;
    s->ordering0 = cc->method[0].ordering;
    cc->supernodal = CHOLMOD_SIMPLICIAL; /* plain C: no BLAS inside the factor or solves */
    cc->nmethods = 1;
    cc->method[0].ordering = CHOLMOD_AMD;
    cc->postorder = 1;
    cc->final_ll = 0;
}

static void cc_restore(cholmod_common *cc, const cc_saved *s)
{
    cc->supernodal = s->supernodal;
    cc->nmethods = s->nmethods;
    cc->postorder = s->postorder;
    cc->final_ll = s->final_ll;
    cc->method[0].ordering = s->ordering0;
}

/* The working state of one sac__mhb_compute call: the mesh it was given, the active
 * problem's rows and components, the operators and the computed eigenpairs. Every pointer
 * is owned here and released by work_free, whatever stage failed. */
typedef struct mhb_work {
    size_t nverts, ntris;
    const uint32_t *faces;
    const double *positions;
    sac_mhb_options opt;
    size_t l_req;
    const uint32_t *given;   /* the decoder's partition, or NULL */
    size_t ngiven;
    uint32_t *parent, *vmap, *label; /* vmap: vertex -> row or UINT32_MAX; label: root -> comp */
    unsigned char *active;
    uint32_t *comp, *sizes;
    double *mlump, *carea, *ones, *csum, *tmp, *work;
    double *lam, *Hrow, *Hfull, *MH, *start;
    cholmod_sparse *L, *M, *K;
    op_ctx o;
    size_t n, ncomp;         /* active rows, components */
    size_t rest;             /* nonzero eigenpairs the problem has */
    size_t l_target, ne, total;
} mhb_work;

static sac_error mhb_oom(sac_message *msg)
{
    return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mhb: out of memory");
}

/* Releases every array and CHOLMOD object of w (NULLs are fine); cc is the one they came
 * from. */
static void work_free(const sac_allocator *a, cholmod_common *cc, mhb_work *w)
{
    if (w->o.X) cholmod_free_dense(&w->o.X, cc);
    if (w->o.Y) cholmod_free_dense(&w->o.Y, cc);
    if (w->o.E) cholmod_free_dense(&w->o.E, cc);
    if (w->o.F) cholmod_free_factor(&w->o.F, cc);
    cholmod_free_sparse(&w->K, cc);
    cholmod_free_sparse(&w->L, cc);
    cholmod_free_sparse(&w->M, cc);
    sac__free(a, w->parent);
    sac__free(a, w->vmap);
    sac__free(a, w->label);
    sac__free(a, w->active);
    sac__free(a, w->comp);
    sac__free(a, w->sizes);
    sac__free(a, w->mlump);
    sac__free(a, w->carea);
    sac__free(a, w->ones);
    sac__free(a, w->csum);
    sac__free(a, w->tmp);
    sac__free(a, w->work);
    sac__free(a, w->lam);
    sac__free(a, w->Hrow);
    sac__free(a, w->Hfull);
    sac__free(a, w->MH);
    sac__free(a, w->start);
}

/* The active vertices (those of non-degenerate triangles), their rows (vmap, n) and their
 * components (comp, ncomp; numbered by smallest vertex). Needs w's mesh; fills w.
 * SAC_ERROR_BAD_MESH when no triangle is non-degenerate. */
static sac_error find_components(const sac_allocator *a, mhb_work *w, sac_message *msg)
{
    size_t nverts = w->nverts;
    w->parent = sac__alloc(a, nverts, sizeof *w->parent);
    w->vmap = sac__alloc(a, nverts, sizeof *w->vmap);
    w->label = sac__alloc(a, nverts, sizeof *w->label);
    w->active = sac__calloc(a, nverts, 1);
    if (!w->parent || !w->vmap || !w->label || !w->active) return mhb_oom(msg);
    uint32_t *parent = w->parent, *vmap = w->vmap, *label = w->label;
    unsigned char *active = w->active;

    sac__uf_init(parent, nverts);
    for (size_t t = 0; t < w->ntris; t++) {
        const uint32_t *f = w->faces + 3 * t;
        const double *p = w->positions;
        if (sac__triangle_degenerate(p + 3 * (size_t)f[0], p + 3 * (size_t)f[1],
                                     p + 3 * (size_t)f[2]))
            continue;
        active[f[0]] = active[f[1]] = active[f[2]] = 1;
        sac__uf_union(parent, f[0], f[1]);
        sac__uf_union(parent, f[0], f[2]);
    }
    size_t n = 0, ncomp = 0;
    for (size_t i = 0; i < nverts; i++) label[i] = UINT32_MAX;
    for (size_t i = 0; i < nverts; i++) {
        vmap[i] = UINT32_MAX;
        if (!active[i]) continue;
        vmap[i] = (uint32_t)n++;
        uint32_t r = sac__uf_find(parent, (uint32_t)i);
        if (label[r] == UINT32_MAX) label[r] = (uint32_t)ncomp++; /* by smallest vertex */
    }
    w->n = n;
    w->ncomp = ncomp;
    if (n == 0)
        return sac__fail(msg, SAC_ERROR_BAD_MESH, "mhb: the mesh has no non-degenerate triangle");
    w->comp = sac__alloc(a, n, sizeof *w->comp);
    if (!w->comp) return mhb_oom(msg);
    for (size_t i = 0; i < nverts; i++)
        if (active[i]) w->comp[vmap[i]] = label[sac__uf_find(parent, (uint32_t)i)];
    return SAC_OK;
}

/* The FEM stiffness L and mass M of the active problem, each component's area and the
 * Lanczos operator's context (w->o, without its factor). Needs find_components; errors are
 * sac__fem_matrices' or out of memory. */
static sac_error assemble_operators(const sac_allocator *a, cholmod_common *cc, mhb_work *w,
                                    sac_message *msg)
{
    size_t n = w->n, ncomp = w->ncomp;
    sac_error err = sac__fem_matrices(w->nverts, w->ntris, w->faces, w->positions, w->vmap, n,
                                      w->opt.lumped_mass, &w->L, &w->M, cc, msg);
    if (err != SAC_OK) return err;

    w->mlump = sac__alloc(a, n, sizeof *w->mlump);
    w->ones = sac__alloc(a, n, sizeof *w->ones);
    w->carea = sac__calloc(a, ncomp, sizeof *w->carea);
    w->csum = sac__alloc(a, ncomp, sizeof *w->csum);
    w->tmp = sac__alloc(a, n, sizeof *w->tmp);
    w->work = sac__alloc(a, n, sizeof *w->work);
    if (!w->mlump || !w->ones || !w->carea || !w->csum || !w->tmp || !w->work)
        return mhb_oom(msg);
    for (size_t i = 0; i < n; i++) w->ones[i] = 1.0;
    sac__sym_upper_matvec(w->M, w->ones, w->mlump);
    for (size_t i = 0; i < n; i++) w->carea[w->comp[i]] += w->mlump[i];
    op_ctx *o = &w->o;
    o->n = n;
    o->M = w->M;
    o->comp = w->comp;
    o->mlump = w->mlump;
    o->carea = w->carea;
    o->ncomp = ncomp;
    o->csum = w->csum;
    o->tmp = w->tmp;
    o->work = w->work;
    o->cc = cc;
    return SAC_OK;
}

/* How many eigenpairs to compute (ne nonzero ones, total with the null space) and the cut's
 * target; checks the decoder's partition against this mesh (SAC_ERROR_BASIS_MISMATCH). The
 * solve is sized by l_req alone, in both modes, so that the decoder (given the partition)
 * runs exactly the encoder's computation. Allocates lam and Hrow. */
static sac_error size_solve(const sac_allocator *a, mhb_work *w, sac_message *msg)
{
    size_t n = w->n, ncomp = w->ncomp;
    w->rest = n - ncomp;
    size_t l_target = w->l_req < n ? w->l_req : n, ne;
    size_t extra = w->opt.extra ? w->opt.extra : 1;
    ne = l_target > ncomp ? l_target - ncomp : 0;
    if (ne > 0) ne = ne + extra < w->rest ? ne + extra : w->rest;
    if (w->given) {
        size_t sum = 0;
        for (size_t c = 0; c < w->ngiven; c++) {
            if (w->given[c] == 0)
                return sac__fail(msg, SAC_ERROR_BASIS_MISMATCH, "mhb: cluster %zu is empty", c);
            sum += w->given[c];
        }
        size_t most = l_target > ncomp ? l_target : ncomp;
        if (w->given[0] != ncomp || sum > ncomp + ne || sum > most)
            return sac__fail(msg, SAC_ERROR_BASIS_MISMATCH,
                             "mhb: the stream's basis (%zu bases, null space %u, %zu asked) does "
                             "not fit this mesh (%zu active vertices, %zu components)",
                             sum, (unsigned)w->given[0], w->l_req, n, ncomp);
        l_target = sum;
    }
    w->l_target = l_target;
    w->ne = ne;
    w->total = ncomp + ne;

    w->lam = sac__alloc(a, w->total, sizeof *w->lam);
    w->Hrow = sac__alloc(a, n * (ne ? ne : 1), sizeof *w->Hrow);
    if (!w->lam || !w->Hrow) return mhb_oom(msg);
    for (size_t c = 0; c < ncomp; c++) w->lam[c] = 0.0;
    return SAC_OK;
}

/* Shift-invert Lanczos: factors L - sigma M, runs ARPACK (under sac__arpack_lock) from the
 * rule's start vector, then the inertia check at the cut; if an eigenvalue below it was
 * missed, again with twice the Lanczos vectors (deterministically, so the decoder retries
 * exactly like the encoder). Fills lam, Hrow, w->sizes and out's inertia, retries, nsolves;
 * SAC_ERROR_NUMERICAL when the factorization fails or eigenvalues stay missed. */
static sac_error solve_lanczos(const sac_allocator *a, cholmod_common *cc, mhb_work *w,
                               size_t ncv, sac_mhb *out, sac_message *msg)
{
    size_t n = w->n, ncomp = w->ncomp, ne = w->ne, total = w->total;
    double *lam = w->lam;
    op_ctx *o = &w->o;
    double sigma = shift(o, w->L, w->positions, w->vmap, w->nverts);
    double alpha[2] = {1.0, 0.0}, beta[2] = {-sigma, 0.0};
    w->K = cholmod_add(w->L, w->M, alpha, beta, 1, 1, cc);
    if (!w->K) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mhb: cholmod_add failed");
    o->F = cholmod_analyze(w->K, cc);
    if (!o->F || !cholmod_factorize(w->K, o->F, cc) || cc->status != CHOLMOD_OK)
        return sac__fail(msg, SAC_ERROR_NUMERICAL,
                         "mhb: factorization of L - sigma M failed (CHOLMOD status %d)",
                         cc->status);
    w->start = sac__alloc(a, n, sizeof *w->start);
    w->sizes = sac__alloc(a, total, sizeof *w->sizes);
    if (!w->start || !w->sizes) return mhb_oom(msg);
    for (size_t i = 0; i < w->nverts; i++)
        if (w->active[i])
            w->start[w->vmap[i]] = sac__probe(SAC_PROBE_START + w->opt.start_seed, i);
    deflate(o, w->start);
    for (int attempt = 0;; attempt++) {
        pthread_mutex_lock(&sac__arpack_lock);
        sac_error err = run_arpack(a, o, ne, ncv, sigma, w->opt.arpack_tol, w->start,
                                   lam + ncomp, w->Hrow, msg);
        pthread_mutex_unlock(&sac__arpack_lock);
        if (err != SAC_OK) return err;
        size_t lc;
        partition_cut(ncomp, ne, lam, n, w->opt.cluster_tol, w->l_target, w->given, w->ngiven,
                      w->sizes, &lc);
        if (lc >= total) break; /* every eigenpair computed: nothing to miss */
        double tau = 0.5 * (lam[lc - 1] + lam[lc]);
        long below = lam[lc] > lam[lc - 1] ? count_below(w->L, w->M, tau, cc) : -1;
        out->inertia = below;
        if (below < 0 || (size_t)below == lc) break; /* verified (or unverifiable) */
        if (attempt == 2 || ncv >= w->rest)
            return sac__fail(msg, SAC_ERROR_NUMERICAL,
                             "mhb: ARPACK missed eigenvalues: %ld below %.9g, %zu found", below,
                             tau, lc);
        ncv = 2 * ncv < w->rest ? 2 * ncv : w->rest;
        out->retries++;
    }
    out->nsolves = o->nsolves;
    return SAC_OK;
}

/* The ne nonzero eigenpairs into lam + ncomp and Hrow: the dense solver for small problems
 * (or when asked), else solve_lanczos. Needs size_solve; sets out->dense. Errors are the
 * solvers', or SAC_ERROR_INVALID_ARGUMENT for an ncv too small. */
static sac_error eigen_solve(const sac_allocator *a, cholmod_common *cc, mhb_work *w,
                             sac_mhb *out, sac_message *msg)
{
    size_t ne = w->ne;
    if (ne == 0) return SAC_OK;
    size_t ncv = w->opt.ncv;
    /* nev + max(20, nev/4): ARPACK's cost is its Level-2 orthogonalization against ncv
     * vectors; more than this converges in no fewer solves */
    if (ncv == 0) ncv = ne + (ne / 4 > 20 ? ne / 4 : 20);
    if (ncv > w->rest) ncv = w->rest;
    int solver = w->opt.solver;
    int dense = solver == 2 || (solver == 0 && (w->rest < 3 * ncv || ncv <= ne));
    if (!dense && ncv <= ne)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mhb: ncv %zu too small for %zu pairs",
                         ncv, ne);
    out->dense = dense;
    if (dense) return run_dense(a, &w->o, w->L, ne, w->lam + w->ncomp, w->Hrow, msg);
    return solve_lanczos(a, cc, w, ncv, out, msg);
}

/* The cut (partition_cut, into w->sizes: *nc clusters, *l bases), the full-size,
 * vertex-indexed bases (w->Hfull: null space first, then the nonzero ones; w->MH = M H)
 * and the basis rule on every nonzero cluster. Needs eigen_solve; errors are out of memory
 * or the rule's. */
static sac_error assemble_basis(const sac_allocator *a, mhb_work *w, size_t *nc, size_t *l_out,
                                sac_message *msg)
{
    size_t nverts = w->nverts, n = w->n, ncomp = w->ncomp;
    if (!w->sizes) w->sizes = sac__alloc(a, w->total, sizeof *w->sizes);
    if (!w->sizes) return mhb_oom(msg);
    size_t l;
    *nc = partition_cut(ncomp, w->ne, w->lam, n, w->opt.cluster_tol, w->l_target, w->given,
                        w->ngiven, w->sizes, &l);
    *l_out = l;

    w->Hfull = sac__calloc(a, nverts * (l ? l : 1), sizeof *w->Hfull);
    w->MH = sac__calloc(a, nverts * (l ? l : 1), sizeof *w->MH);
    if (!w->Hfull || !w->MH) return mhb_oom(msg);
    double *Hfull = w->Hfull, *MH = w->MH;
    const unsigned char *active = w->active;
    const uint32_t *vmap = w->vmap;
    for (size_t i = 0; i < nverts; i++) {
        if (!active[i]) continue;
        uint32_t r = vmap[i], c = w->comp[r];
        if (c < l) Hfull[(size_t)c * nverts + i] = 1.0 / sqrt(w->carea[c]);
        for (size_t k = ncomp; k < l; k++)
            Hfull[k * nverts + i] = w->Hrow[(k - ncomp) * n + r];
    }
    for (size_t k = ncomp; k < l; k++) {
        for (size_t i = 0; i < nverts; i++)
            if (active[i]) w->ones[vmap[i]] = Hfull[k * nverts + i];
        sac__sym_upper_matvec(w->M, w->ones, w->tmp);
        for (size_t i = 0; i < nverts; i++)
            if (active[i]) MH[k * nverts + i] = w->tmp[vmap[i]];
    }
    size_t k0 = 0;
    for (size_t c = 0; c < *nc; c++) {
        if (k0 >= ncomp) {
            sac_error err = sac__mhb_canonicalize(a, nverts, w->sizes[c], k0,
                                                  Hfull + k0 * nverts, MH + k0 * nverts);
            if (err != SAC_OK)
                return sac__fail(msg, err, "mhb: basis rule failed on cluster %zu (size %u)", c,
                                 (unsigned)w->sizes[c]);
        }
        k0 += w->sizes[c];
    }
    return SAC_OK;
}

/* Moves the basis, its eigenvalues and partition from w into out and computes its
 * fingerprint. Needs assemble_basis (nc clusters, l bases); only out of memory fails. */
static sac_error fill_output(const sac_allocator *a, mhb_work *w, size_t nc, size_t l,
                             sac_mhb *out, sac_message *msg)
{
    out->nverts = w->nverts;
    out->l = l;
    out->H = w->Hfull;
    w->Hfull = NULL;
    out->lambda = sac__alloc(a, l ? l : 1, sizeof *out->lambda);
    out->cluster_sizes = w->sizes;
    w->sizes = NULL;
    out->nclusters = nc;
    out->ncomponents = w->ncomp;
    out->lumped_mass = w->opt.lumped_mass;
    out->computed = w->total;
    out->fingerprint = sac__alloc(a, SAC_FINGERPRINT_LEN(l ? l : 1), sizeof(float));
    if (!out->lambda || !out->fingerprint) return mhb_oom(msg);
    memcpy(out->lambda, w->lam, l * sizeof *w->lam);
    sac_error err = sac__mhb_fingerprint(a, w->nverts, w->ntris, w->faces, w->positions,
                                         w->opt.lumped_mass, l, out->H, out->lambda,
                                         out->fingerprint);
    if (err != SAC_OK) return mhb_oom(msg);
    return SAC_OK;
}

sac_error sac__mhb_compute(const sac_allocator *a, cholmod_common *cc, size_t nverts,
                           size_t ntris, const uint32_t *faces, const double *positions,
                           size_t l_req, const uint32_t *cluster_sizes, size_t nclusters,
                           const sac_mhb_options *opt_in, sac_mhb *out, sac_message *msg)
{
    if (!out) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mhb: out is NULL");
    memset(out, 0, sizeof *out);
    out->inertia = -1;
    if (!cc || !faces || !positions || nverts == 0 || ntris == 0 ||
        l_req == 0 || (cluster_sizes && nclusters == 0))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mhb: bad arguments");
    if (nverts >= (size_t)INT32_MAX || ntris >= (size_t)INT32_MAX / 6)
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mhb: mesh too large");
    mhb_work w;
    memset(&w, 0, sizeof w);
    if (opt_in) w.opt = *opt_in;
    else sac__mhb_options_init(&w.opt);
    if (!(w.opt.cluster_tol >= 0.0) || !(w.opt.arpack_tol >= 0.0))
        return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "mhb: bad options");
    sac_error checked = sac__mesh_check_input(nverts, ntris, faces, positions, msg);
    if (checked != SAC_OK) return checked;
    w.nverts = nverts;
    w.ntris = ntris;
    w.faces = faces;
    w.positions = positions;
    w.l_req = l_req;
    w.given = cluster_sizes;
    w.ngiven = nclusters;

    cc_saved saved;
    cc_setup(cc, &saved);
    size_t nc = 0, l = 0;
    sac_error err = find_components(a, &w, msg);
    if (err == SAC_OK) err = assemble_operators(a, cc, &w, msg);
    if (err == SAC_OK) err = size_solve(a, &w, msg);
    if (err == SAC_OK) err = eigen_solve(a, cc, &w, out, msg);
    if (err == SAC_OK) err = assemble_basis(a, &w, &nc, &l, msg);
    if (err == SAC_OK) err = fill_output(a, &w, nc, l, out, msg);
    if (err != SAC_OK) sac__mhb_free(a, out);
    work_free(a, cc, &w);
    cc_restore(cc, &saved);
    return err;
}
