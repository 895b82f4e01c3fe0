/* postfilter.cl - the estimate of the temporal post-filter (predictive/postfilter.c,
 * sac__postfilter_estimate_range), one work-item per vertex.
 *
 * The estimate is part of the bitstream's arithmetic, so this kernel repeats the C
 * reference operation for operation: the same loops in the same order, only + - * / and
 * comparisons (correctly rounded in double in OpenCL C), FP_CONTRACT OFF so that no
 * multiply-add is fused. On a device that honours that (PoCL does), the result is the C
 * path's bit for bit. Double only: the host builds it only for a device with cl_khr_fp64
 * (-DSAC_FP64) and runs the C reference otherwise. The embedded program "postfilter" is
 * local_fit.cl followed by this file (kernels/meson.build): lf_inverse3 is local_fit.cl's.
 * OpenCL C 1.2; no printf.
 *
 * Layout: positions and normals n x 3 doubles (x y z per vertex); refs and nrefs hold the
 * k reference frames one after the other (k x n x 3); the 1-ring as CSR (start: n + 1,
 * ring: start[n] indices, at most SAC_PF_RING per vertex, ascending). */
#ifdef SAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF

#define SAC_PF_RING 16          /* SAC_POSTFILTER_RING */
#define SAC_PF_RIDGE 0.3        /* SAC_POSTFILTER_RIDGE */
#define SAC_PF_MAX_STRETCH 4.0  /* SAC_LOCAL_FIT_MAX_STRETCH */

/* ring_fit of postfilter.c: v's fit from frame p (normal np) to the gathered ring (centroid
 * qc, offsets d) of the current frame (normal nq); writes the image of p_v into out. */
static int pf_ring_fit(uint v, uint r0, uint count, __global const uint *ring, __global const double *p,
                       const double qc[3], const double *d, const double np[3], const double nq[3], double out[3])
{
    double a[3 * SAC_PF_RING], pc[3] = {0, 0, 0};
    for (uint i = 0; i < count; i++)
        for (int r = 0; r < 3; r++) {
            a[3 * i + (uint)r] = p[3 * (size_t)ring[r0 + i] + (size_t)r];
            pc[r] += a[3 * i + (uint)r];
        }
    for (int r = 0; r < 3; r++) pc[r] /= (double)count;
    double P[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, H[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (uint i = 0; i < count; i++) {
        const double da[3] = {a[3 * i] - pc[0], a[3 * i + 1] - pc[1], a[3 * i + 2] - pc[2]};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                P[3 * r + c] += da[r] * da[c];
                H[3 * r + c] += d[3 * i + (uint)r] * da[c];
            }
    }
    const double lambda = SAC_PF_RIDGE * (P[0] + P[4] + P[8]) / 3.0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            P[3 * r + c] += lambda * np[r] * np[c];
            H[3 * r + c] += lambda * nq[r] * np[c];
        }
    double M[9], J[9], norm2 = 0;
    if (!lf_inverse3(P, M)) return 0;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            J[3 * r + c] = H[3 * r] * M[c] + H[3 * r + 1] * M[3 + c] + H[3 * r + 2] * M[6 + c];
            norm2 += J[3 * r + c] * J[3 * r + c];
        }
    if (!(norm2 <= 3.0 * SAC_PF_MAX_STRETCH * SAC_PF_MAX_STRETCH)) return 0;
    const double dv[3] = {p[3 * (size_t)v] - pc[0], p[3 * (size_t)v + 1] - pc[1], p[3 * (size_t)v + 2] - pc[2]};
    for (int r = 0; r < 3; r++) out[r] = qc[r] + J[3 * r] * dv[0] + J[3 * r + 1] * dv[1] + J[3 * r + 2] * dv[2];
    return 1;
}

__kernel void sac_postfilter_estimate(uint n, uint k, __global const uint *start, __global const uint *ring,
                                      __global const double *cur, __global const double *ncur,
                                      __global const double *refs, __global const double *nrefs,
                                      __global double *est)
{
    const uint v = (uint)get_global_id(0);
    if (v >= n) return;
    const uint r0 = start[v], count = start[v + 1] - r0;
    double acc[3] = {0, 0, 0}, o[3], qc[3], d[3 * SAC_PF_RING];
    uint used = 0;
    if (count >= 3) { /* ring_gather */
        for (int r = 0; r < 3; r++) qc[r] = 0;
        for (uint i = 0; i < count; i++)
            for (int r = 0; r < 3; r++) qc[r] += cur[3 * (size_t)ring[r0 + i] + (size_t)r];
        for (int r = 0; r < 3; r++) qc[r] /= (double)count;
        for (uint i = 0; i < count; i++)
            for (int r = 0; r < 3; r++) d[3 * i + (uint)r] = cur[3 * (size_t)ring[r0 + i] + (size_t)r] - qc[r];
        const double nq[3] = {ncur[3 * (size_t)v], ncur[3 * (size_t)v + 1], ncur[3 * (size_t)v + 2]};
        for (uint j = 0; j < k; j++) {
            const size_t off = (size_t)j * 3 * (size_t)n;
            const double np[3] = {nrefs[off + 3 * (size_t)v], nrefs[off + 3 * (size_t)v + 1],
                                  nrefs[off + 3 * (size_t)v + 2]};
            if (!pf_ring_fit(v, r0, count, ring, refs + off, qc, d, np, nq, o)) continue;
            for (int r = 0; r < 3; r++) acc[r] += o[r];
            used++;
        }
    }
    for (int r = 0; r < 3; r++) {
        const double c = cur[3 * (size_t)v + (size_t)r];
        const double e = used ? acc[r] / (double)used : c;
        est[3 * (size_t)v + (size_t)r] = isfinite(e) ? e : c;
    }
}
#endif
