/* mhb.h - manifold harmonic bases (Vallet & Levy 2008): the l lowest eigenpairs of the FEM
 * Laplacian, L h = lambda M h, made unique by a deterministic basis rule. */
#ifndef SAC_SPECTRAL_MHB_H
#define SAC_SPECTRAL_MHB_H

#include <stddef.h>
#include <stdint.h>
#include <suitesparse/cholmod.h>

#include "sac.h"
#include "common/error.h"
#include "spectral/fingerprint.h"

/* Default relative eigenvalue gap below which neighbouring eigenpairs form one cluster. */
#define SAC_MHB_CLUSTER_TOL 1e-4

typedef struct sac_mhb_options {
    double cluster_tol;   /* relative gap of sac__mhb_clusters; default SAC_MHB_CLUSTER_TOL */
    double arpack_tol;    /* ARPACK's relative Ritz tolerance; default 1e-13 */
    size_t extra;         /* eigenpairs computed past the cut; default 4 (at least 1 is used) */
    size_t ncv;           /* Lanczos vectors; 0: chosen from the number of eigenpairs */
    int lumped_mass;      /* 0 (default): consistent FEM mass; 1: lumped (diagonal) */
    int solver;           /* 0 auto (default), 1 force ARPACK, 2 force the dense solver */
    uint64_t start_seed;  /* test only: 0 (the rule) or another ARPACK start vector; the
                           * canonical basis must not depend on it */
} sac_mhb_options;

void sac__mhb_options_init(sac_mhb_options *opt);

/* A computed basis. All arrays are allocated with the allocator passed to sac__mhb_compute. */
typedef struct sac_mhb {
    size_t nverts;          /* n */
    size_t l;               /* effective number of bases (see sac__mhb_compute) */
    double *H;              /* n x l column-major: basis k at H[k*n + i]; H^T M H = I */
    double *lambda;         /* l eigenvalues, ascending (exact 0 for the null space) */
    size_t nclusters;
    uint32_t *cluster_sizes;/* nclusters sizes, summing to l; cluster 0 is the null space */
    size_t ncomponents;     /* connected components (through non-degenerate triangles) */
    float *fingerprint;     /* SAC_FINGERPRINT_LEN(l) floats (sac__mhb_fingerprint) */
    int lumped_mass;        /* the mass matrix H is orthonormal for */
    /* diagnostics */
    int dense;              /* 1 if the dense solver ran, 0 if ARPACK */
    size_t nsolves;         /* factor solves ARPACK asked for */
    size_t computed;        /* eigenpairs computed (l plus the extra ones) */
    long inertia;           /* eigenvalues below the cut by Sylvester's law (-1: not checked) */
    int retries;            /* ARPACK reruns after a failed inertia check */
} sac_mhb;

/* Computes the manifold harmonic bases of a triangle mesh.
 *
 * Method. Vertices held by no non-degenerate triangle (isolated ones, or only in zero-area
 * triangles) are left out of the eigenproblem: their rows of H are 0. The null space of L
 * (one zero eigenvalue per connected component c, through non-degenerate triangles) is
 * known exactly: it is the first cluster, basis j = the M-normalized indicator of the j-th
 * component, components ordered by their smallest vertex index, lambda = 0. The remaining
 * eigenpairs come from ARPACK (dsaupd/dseupd, mode 3: shift-invert with a CHOLMOD
 * factorization of L - sigma M, sigma about -lambda_1/2 (half the smallest Rayleigh quotient
 * of the coordinate functions), so it is SPD and well conditioned), the known null space
 * projected out of every operator application (so the repeated zero eigenvalue never enters
 * the Lanczos iteration), and a deterministic start vector (ARPACK's own random one depends
 * on a Fortran SAVE seed). Sylvester's law of inertia (an LDL' factorization of
 * L - tau M, tau in the gap at the cut) then checks that no eigenvalue below the cut was
 * missed; if one was, ARPACK reruns with twice the Lanczos vectors (at most twice), else
 * SAC_ERROR_NUMERICAL. Problems with fewer than 3 ncv nonzero eigenpairs (small meshes) use
 * the dense solver of symeig.h instead.
 *
 * Basis rule. Eigenvalues are grouped into clusters (sac__mhb_clusters, relative gap <=
 * opt->cluster_tol); each cluster of nonzero eigenvalues is rotated to its canonical basis
 * and sign (sac__mhb_canonicalize). Inside a cluster the bases span the eigenspace but are
 * eigenvectors only where the eigenvalues are exactly equal; lambda[k] is the k-th
 * eigenvalue (ascending), which they are ordered by.
 *
 * The cut. cluster_sizes == NULL: the encoder's case. l_req bases are asked for (capped at
 * the number of active vertices); a few more eigenpairs are computed; if the cluster holding
 * basis l_req-1 continues past it, that whole cluster is dropped (l = its start), except the
 * null-space cluster, which is kept whole (l = c when l_req < c). The resulting partition is
 * returned (out->cluster_sizes); the encoder stores it in the stream.
 * cluster_sizes != NULL: the decoder's case. l_req must be the encoder's l_req (it sizes the
 * eigen-solve, which must be the same computation on both sides to give the same bytes); l =
 * the sum of the nclusters sizes; the partition is used as given (no clustering of its own),
 * so both sides rotate the same groups even where a gap lies near the tolerance. Its first
 * size must be c, and l must not exceed what l_req computes (SAC_ERROR_BASIS_MISMATCH).
 * The options that change the computation (arpack_tol, extra, ncv, lumped_mass, solver) must
 * be equal on both sides too: keep the defaults, or store them in the stream.
 *
 * Determinism. Same input, same output bytes: every call, from any thread. ARPACK keeps its
 * state in Fortran SAVE variables, so it is not re-entrant: calls into it are serialized by a
 * process-wide mutex (the one piece of global state in libsac, forced by the dependency).
 * CHOLMOD runs with AMD ordering only (no METIS, whose ordering can depend on a seed) and a
 * simplicial factorization; the rest is plain C in a fixed order. ARPACK calls BLAS: its
 * results, and so the bases, are bit-identical for one BLAS library, kernel and thread
 * count (OpenBLAS with 1 or 2 threads, or another CPU's kernel, gives other bytes: the
 * bases then differ by about 1e-11 in M-norm, and the fingerprints still agree).
 *
 * cc: an initialized cholmod_common (its ordering and factorization settings are changed
 * during the call and restored). opt may be NULL (defaults). On failure *out is zeroed.
 * Errors: SAC_ERROR_INVALID_ARGUMENT, SAC_ERROR_BAD_MESH (face index, NaN, no
 * non-degenerate triangle), SAC_ERROR_NUMERICAL (factorization, ARPACK, inertia),
 * SAC_ERROR_BASIS_MISMATCH (a partition that does not fit), SAC_ERROR_OUT_OF_MEMORY. */
sac_error sac__mhb_compute(const sac_allocator *a, cholmod_common *cc, size_t nverts,
                           size_t ntris, const uint32_t *faces, const double *positions,
                           size_t l_req, const uint32_t *cluster_sizes, size_t nclusters,
                           const sac_mhb_options *opt, sac_mhb *out, sac_message *msg);

/* Frees what sac__mhb_compute allocated (a the same allocator) and zeroes *b. */
void sac__mhb_free(const sac_allocator *a, sac_mhb *b);

#endif
