/* reorder.c - the traversal order of an order-free stream (see reorder.h). */
#include "mesh/reorder.h"

#include "common/alloc.h"

#define UNSET UINT32_MAX

/* The corner k of face f whose edge (f[k], f[k+1]) joins a and b, or -1. */
static int edge_corner(const uint32_t *f, uint32_t a, uint32_t b)
{
    for (int k = 0; k < 3; k++) {
        uint32_t x = f[k], y = f[(k + 1) % 3];
        if ((x == a && y == b) || (x == b && y == a)) return k;
    }
    return -1;
}

sac_error sac__mesh_traversal_order(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                    const uint32_t *faces, uint32_t *faces_out, uint32_t *newid)
{
    uint32_t *vf_start = sac__calloc(a, nverts + 1, sizeof *vf_start), *vf = sac__alloc(a, 3 * ntris + 1, sizeof *vf);
    uint32_t *fill = sac__calloc(a, nverts, sizeof *fill);
    uint8_t *done = sac__calloc(a, ntris + 1, 1);
    uint32_t *stack = sac__alloc(a, 6 * ntris + 1, sizeof *stack); /* open edges (a, b); each face pushes at most 3 */
    sac_error err = SAC_OK;
    if (!vf_start || !vf || !fill || !done || !stack) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "reorder: out of memory (%zu triangles)", ntris);
        goto out;
    }
    for (size_t j = 0; j < 3 * ntris; j++) vf_start[faces[j] + 1]++;
    for (size_t v = 0; v < nverts; v++) vf_start[v + 1] += vf_start[v];
    for (size_t j = 0; j < ntris; j++)
        for (int k = 0; k < 3; k++) {
            uint32_t v = faces[3 * j + (size_t)k];
            vf[vf_start[v] + fill[v]++] = (uint32_t)j;
        }
    size_t nout = 0;
    for (size_t v = 0; v < nverts; v++) newid[v] = UNSET;
    uint32_t next_id = 0;
    for (size_t seed = 0; seed < ntris; seed++) {
        if (done[seed]) continue;
        size_t top = 0;
        uint32_t cur = (uint32_t)seed;
        int rot = 0, first = 1;
        for (;;) {
            /* emit cur, rotated to start at corner rot, and open its other edges */
            const uint32_t *f = faces + 3 * (size_t)cur;
            done[cur] = 1;
            for (int k = 0; k < 3; k++) {
                uint32_t v = f[(rot + k) % 3];
                if (newid[v] == UNSET) newid[v] = next_id++;
                faces_out[3 * nout + (size_t)k] = v; /* renumbered below */
            }
            nout++;
            for (int k = first ? 0 : 1; k < 3; k++) {
                /* the first face of a seed opens all three edges, later ones the two new ones */
                stack[2 * top] = f[(rot + k) % 3];
                stack[2 * top + 1] = f[(rot + k + 1) % 3];
                top++;
            }
            /* the next face: across the most recently opened edge that has an undone face */
            uint32_t found = UNSET;
            while (top > 0 && found == UNSET) {
                top--;
                uint32_t x = stack[2 * top], y = stack[2 * top + 1];
                for (uint32_t s = vf_start[x]; s < vf_start[x + 1]; s++) {
                    uint32_t g = vf[s];
                    if (done[g]) continue;
                    int k = edge_corner(faces + 3 * (size_t)g, x, y);
                    if (k < 0) continue;
                    found = g;
                    rot = k;
                    break;
                }
            }
            if (found == UNSET) break;
            cur = found;
            first = 0;
        }
    }
    for (size_t v = 0; v < nverts; v++)
        if (newid[v] == UNSET) newid[v] = next_id++;
    for (size_t j = 0; j < 3 * ntris; j++) faces_out[j] = newid[faces_out[j]];
out:
    sac__free(a, vf_start);
    sac__free(a, vf);
    sac__free(a, fill);
    sac__free(a, done);
    sac__free(a, stack);
    return err;
}
