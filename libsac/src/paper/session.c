/* session.c - the state both sides derive from M'_0: topology (components and anchors),
 * the basis and its operators, the Poisson solver, the position grid, scratch arrays. */
#include "paper/session.h"

#include <math.h>
#include <string.h>
#include <time.h>

#include "backend/context.h"
#include "common/alloc.h"

double sac__now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void sac__session_destroy(sac_session *s)
{
    if (!s) return;
    const sac_allocator *a = s->a;
    sac__free(a, s->faces);
    sac__topology_free(s->topo);
    sac__codec_basis_free(a, &s->basis);
    sac__poisson_destroy(s->poisson);
    if (s->be_state) s->be->paper_destroy(s->be_state);
    sac__free(a, s->anchor_q);
    sac__free(a, s->fields);
    sac__free(a, s->desc);
    sac__free(a, s->qk);
    sac__free(a, s->J);
    sac__free(a, s->anchor_pos);
    sac__free(a, s);
}

sac_error sac__session_create(const sac_allocator *a, sac_message *msg, sac_header *h, const uint32_t *faces,
                              const double *pos0, const uint16_t *clusters, size_t nclusters, sac_context *ctx,
                              int encoder, sac_session **out)
{
    *out = NULL;
    sac_session *s = sac__calloc(a, 1, sizeof *s);
    if (!s) return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    s->a = a;
    const size_t n = h->nverts, m = h->ntris;
    sac_error err = SAC_OK;
    s->faces = sac__alloc(a, 3 * m, sizeof *s->faces);
    if (!s->faces) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto fail;
    }
    memcpy(s->faces, faces, 3 * m * sizeof *faces);
    if ((err = sac__topology_create(a, msg, n, m, faces, &s->topo)) != SAC_OK) goto fail;
    if ((err = sac__codec_basis_build(a, msg, n, m, faces, pos0, h->bases_requested, clusters, nclusters, &s->basis)) != SAC_OK)
        goto fail;
    if (s->basis.l > SAC_MAX_BASES) { /* the null-space cluster alone can be this large */
        err = sac__fail(msg, SAC_ERROR_BAD_MESH, "the mesh needs %zu bases (one per connected component through "
                        "non-degenerate triangles, at least); a stream holds at most %d", s->basis.l, SAC_MAX_BASES);
        goto fail;
    }
    if ((err = sac__poisson_create(a, msg, n, m, faces, s->topo, &s->poisson)) != SAC_OK) goto fail;
    h->bases = (uint16_t)s->basis.l;
    h->ncomponents = (uint32_t)s->topo->ncomponents;
    s->h = *h;

    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            double x = pos0[3 * i + (size_t)k];
            if (x < lo[k]) lo[k] = x;
            if (x > hi[k]) hi[k] = x;
        }
    double extent = 0;
    for (int k = 0; k < 3; k++) {
        s->grid_min[k] = lo[k];
        if (hi[k] - lo[k] > extent) extent = hi[k] - lo[k];
    }
    if (!(extent > 0) || !isfinite(extent)) extent = 1;
    s->grid_step = extent / (double)((1u << h->frame0_bits) - 1u);

    const size_t l = s->basis.l, nc = s->topo->ncomponents;
    s->anchor_q = sac__calloc(a, 3 * nc, sizeof *s->anchor_q);
    s->anchor_pos = sac__alloc(a, 3 * nc, sizeof *s->anchor_pos);
    s->fields = sac__alloc(a, 9 * m, sizeof *s->fields);
    s->J = sac__alloc(a, 9 * m, sizeof *s->J);
    s->desc = sac__alloc(a, 9 * l, sizeof *s->desc);
    s->qk = sac__alloc(a, 9 * l, sizeof *s->qk);
    if (!s->anchor_q || !s->anchor_pos || !s->fields || !s->J || !s->desc || !s->qk) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
        goto fail;
    }
    sac__session_reset_anchors(s, pos0);
    s->be = ctx ? ctx->be : &sac__backend_cpu;
    const sac_backend_paper_mesh mesh = {n, m, l, s->faces, &s->basis, s->J, s->fields};
    if ((err = s->be->paper_create(ctx, msg, &mesh, encoder, &s->be_state)) != SAC_OK) goto fail;
    *out = s;
    return SAC_OK;
fail:
    sac__session_destroy(s);
    return err;
}
