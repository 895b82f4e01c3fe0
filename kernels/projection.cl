/* projection.cl - the dense MHB operators applied to the nine per-triangle fields.
 *
 * Both directions compute Y[f*rows + r] = sum_c A[r][c] X[f*cols + c] for f = 0..8: nine
 * right-hand sides, fields-major planes as everywhere in libsac.
 *   project:     A = Pm (l x m), X = fields (9 x m), Y = descriptors (9 x l).
 *                Wide: every output is a length-m dot product. sac_project_partial gives each
 *                work-group SAC_PROJ_ROWS rows of A and one chunk of `chunk` columns; its 64
 *                work-items stride the chunk (coalesced reads of A's rows and of the field
 *                planes, each field value reused for SAC_PROJ_ROWS rows from registers), then
 *                a fixed tree in local memory sums the 64 lanes. sac_project_finish adds the
 *                chunks' partial sums in chunk order.
 *   reconstruct: A = R (m x l), X = descriptors (9 x l), Y = fields (9 x m).
 *                Tall: one work-item per output row j. A is stored transposed, At[k*m + j],
 *                so that neighbouring work-items read neighbouring addresses; the descriptors
 *                go through local memory in tiles of 64 columns. Each row is a sequential sum
 *                over k = 0..l-1, the order of a plain C loop.
 * Deterministic: the summation order depends only on (rows, cols, chunk) and the fixed local
 * size 64 (required by reqd_work_group_size; every OpenCL device supports 64), never on
 * scheduling, and FP_CONTRACT OFF rules out fused multiply-adds that a compiler could place
 * differently. So the same input gives the same bits on a given device, and, as + and * are
 * correctly rounded, the same bits on any device that honours FP_CONTRACT OFF (in float,
 * up to a device's flushing of denormals, below 1e-38). The reconstruction's order is the C
 * path's (sac__reconstruct): in double they agree bit for bit (on PoCL; the tests ask for less).
 *
 * Precision. project is encoder-only: in float (a device without fp64) the descriptors carry
 * ~sqrt(m) FLT_EPSILON relative error, below the 18-bit quantization step (2^-18 ~ 4e-6 of
 * the range) for the sizes libsac handles, and the decoder reproduces what was quantized.
 * reconstruct is decoder-side: encoder and decoder must agree, so the codec should run it in
 * double on every backend (the float kernel exists for devices without fp64; the codec
 * decides whether its drift is acceptable). OpenCL C 1.2; no printf. */
#ifndef SAC_CL_PRELUDE
#define SAC_CL_PRELUDE
#ifdef SAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif
#pragma OPENCL FP_CONTRACT OFF
#ifndef REAL
#define REAL float
#define REAL3 float3
#endif
typedef REAL real;
#ifdef SAC_FP64
#define K(x) (x)
#define SAC_EPS 2.220446049250313e-16
#else
#define K(x) (x##f)
#define SAC_EPS 1.1920928955078125e-7f
#endif
#endif /* SAC_CL_PRELUDE */

#define SAC_PROJ_WG 64  /* work-group size of every kernel here (the launcher's local size) */
#define SAC_PROJ_ROWS 4 /* rows of A per project work-group: 36 accumulators per work-item */
#define SAC_NF 9

/* Global size (64 * nchunks, ceil(rows / SAC_PROJ_ROWS)), local (64, 1).
 * partial[(f*rows + r) * nchunks + c] = sum over chunk c of A[r][j] X[f][j]. */
__kernel __attribute__((reqd_work_group_size(SAC_PROJ_WG, 1, 1)))
void sac_project_partial(const uint rows, const uint cols, const uint chunk, __global const real *A,
                         __global const real *X, __global real *partial)
{
    __local real red[SAC_NF * SAC_PROJ_WG];
    const uint i = get_local_id(0);
    const uint c = get_group_id(0), nchunks = get_num_groups(0);
    const uint r0 = get_group_id(1) * SAC_PROJ_ROWS;
    real acc[SAC_PROJ_ROWS][SAC_NF];
    for (int r = 0; r < SAC_PROJ_ROWS; r++)
        for (int f = 0; f < SAC_NF; f++) acc[r][f] = 0;
    const uint begin = c * chunk;
    const uint end = min(cols, begin + chunk);
    for (uint j = begin + i; j < end; j += SAC_PROJ_WG) {
        real x[SAC_NF];
        for (int f = 0; f < SAC_NF; f++) x[f] = X[(size_t)f * cols + j];
        for (int r = 0; r < SAC_PROJ_ROWS; r++) {
            /* rows past the end read row rows-1 again (uniform in the group) and are never stored */
            const uint row = min(r0 + (uint)r, rows - 1u);
            const real a = A[(size_t)row * cols + j];
            for (int f = 0; f < SAC_NF; f++) acc[r][f] += a * x[f];
        }
    }
    for (int r = 0; r < SAC_PROJ_ROWS; r++) {
        for (int f = 0; f < SAC_NF; f++) red[f * SAC_PROJ_WG + i] = acc[r][f];
        barrier(CLK_LOCAL_MEM_FENCE);
        for (uint s = SAC_PROJ_WG / 2; s > 0; s >>= 1) {
            if (i < s)
                for (int f = 0; f < SAC_NF; f++) red[f * SAC_PROJ_WG + i] += red[f * SAC_PROJ_WG + i + s];
            barrier(CLK_LOCAL_MEM_FENCE);
        }
        /* lanes 0..8 store one field each */
        if (i < SAC_NF && r0 + (uint)r < rows)
            partial[((size_t)i * rows + r0 + (uint)r) * nchunks + c] = red[i * SAC_PROJ_WG];
        barrier(CLK_LOCAL_MEM_FENCE);
    }
}

/* One work-item per output (9 * rows): Y[o] = sum_c partial[o * nchunks + c], c ascending. */
__kernel void sac_project_finish(const uint n, const uint nchunks, __global const real *partial,
                                 __global real *Y)
{
    const uint o = get_global_id(0);
    if (o >= n) return;
    real s = 0;
    for (uint c = 0; c < nchunks; c++) s += partial[(size_t)o * nchunks + c];
    Y[o] = s;
}

/* Global size rows rounded up to 64, local 64. At[k*rows + j] = A[j][k]. */
__kernel __attribute__((reqd_work_group_size(SAC_PROJ_WG, 1, 1)))
void sac_reconstruct(const uint rows, const uint cols, __global const real *At, __global const real *X,
                     __global real *Y)
{
    __local real tile[SAC_NF * SAC_PROJ_WG];
    const uint i = get_local_id(0);
    const uint j = get_global_id(0);
    const uint jj = min(j, rows - 1u); /* work-items past the end compute row rows-1, store nothing */
    real acc[SAC_NF];
    for (int f = 0; f < SAC_NF; f++) acc[f] = 0;
    for (uint k0 = 0; k0 < cols; k0 += SAC_PROJ_WG) {
        const uint n = min((uint)SAC_PROJ_WG, cols - k0);
        if (i < n)
            for (int f = 0; f < SAC_NF; f++) tile[f * SAC_PROJ_WG + i] = X[(size_t)f * cols + k0 + i];
        barrier(CLK_LOCAL_MEM_FENCE);
        for (uint kk = 0; kk < n; kk++) {
            const real a = At[(size_t)(k0 + kk) * rows + jj];
            for (int f = 0; f < SAC_NF; f++) acc[f] += a * tile[f * SAC_PROJ_WG + kk];
        }
        barrier(CLK_LOCAL_MEM_FENCE);
    }
    if (j < rows)
        for (int f = 0; f < SAC_NF; f++) Y[(size_t)f * rows + j] = acc[f];
}
