/* order.c - the predictive mode's vertex order (see order.h). */
#include "predictive/order.h"

#include <string.h>

static void breadth_first(size_t n, const uint32_t *F, const uint32_t *vf_start, const uint32_t *vf, uint32_t *order,
                          uint32_t *rank)
{
    size_t count = 0;
    for (size_t seed = 0; seed < n; seed++) {
        if (rank[seed] != UINT32_MAX) continue;
        rank[seed] = (uint32_t)count;
        order[count++] = (uint32_t)seed;
        /* the order itself is the queue: the vertices after qh wait their turn */
        for (size_t qh = count - 1; qh < count; qh++) {
            const uint32_t v = order[qh];
            for (uint32_t s = vf_start[v]; s < vf_start[v + 1]; s++)
                for (int k = 0; k < 3; k++) {
                    const uint32_t u = F[3 * (size_t)vf[s] + (size_t)k];
                    if (rank[u] != UINT32_MAX) continue;
                    rank[u] = (uint32_t)count;
                    order[count++] = u;
                }
        }
    }
}

/* One FIFO queue per count of decoded neighbours, as linked lists over a pool of entries: a
 * vertex enters the queue of its count each time the count grows, so the entries of a queue
 * come in the order their vertices reached that count, and an entry whose vertex has since
 * been taken or has grown past the queue is skipped. Each decoded vertex adds at most one
 * entry per distinct neighbour: 6 ntris + nverts entries in all, at most. */
enum { NQ = SAC_PRED_ORDER_COUNT_MAX + 1 };

static sac_error most_decoded(const sac_allocator *a, sac_message *msg, size_t n, size_t m, const uint32_t *F,
                              const uint32_t *vf_start, const uint32_t *vf, uint32_t *order, uint32_t *rank)
{
    const size_t cap = 6 * m + n + 1;
    uint32_t *cnt = sac__calloc(a, n + 1, sizeof *cnt), *ent_v = sac__alloc(a, cap, sizeof *ent_v);
    uint32_t *ent_next = sac__alloc(a, cap, sizeof *ent_next), *stamp = sac__calloc(a, n + 1, sizeof *stamp);
    if (!cnt || !ent_v || !ent_next || !stamp) {
        sac__free(a, stamp);
        sac__free(a, cnt);
        sac__free(a, ent_v);
        sac__free(a, ent_next);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    }
    const uint32_t none = UINT32_MAX;
    uint32_t head[NQ], tail[NQ];
    size_t used = 0, count = 0;
    for (size_t seed = 0; seed < n; seed++) {
        if (rank[seed] != UINT32_MAX) continue;
        for (int q = 0; q < NQ; q++) head[q] = tail[q] = none;
        int top = 0;
        ent_v[used] = (uint32_t)seed, ent_next[used] = none;
        head[0] = tail[0] = (uint32_t)used++;
        for (;;) {
            while (top >= 0 && head[top] == none) top--;
            if (top < 0) break;
            const uint32_t e = head[top];
            head[top] = ent_next[e];
            if (head[top] == none) tail[top] = none;
            const uint32_t v = ent_v[e];
            if (rank[v] != UINT32_MAX || (int)(cnt[v] < NQ ? cnt[v] : NQ - 1) != top) continue; /* stale */
            rank[v] = (uint32_t)count;
            order[count++] = v;
            for (uint32_t s = vf_start[v]; s < vf_start[v + 1]; s++)
                for (int k = 0; k < 3; k++) {
                    const uint32_t u = F[3 * (size_t)vf[s] + (size_t)k];
                    /* v itself, decoded, or already counted for v (u counts v once, however many
                     * faces they share): the stamp is v's position + 1 */
                    if (rank[u] != UINT32_MAX || stamp[u] == (uint32_t)count) continue;
                    stamp[u] = (uint32_t)count;
                    cnt[u]++;
                    const int q = cnt[u] < NQ ? (int)cnt[u] : NQ - 1;
                    if (used >= cap) continue; /* cannot happen (see above); keeps the pool in bounds */
                    ent_v[used] = u, ent_next[used] = none;
                    if (tail[q] == none) head[q] = (uint32_t)used;
                    else ent_next[tail[q]] = (uint32_t)used;
                    tail[q] = (uint32_t)used++;
                    if (q > top) top = q;
                }
        }
    }
    sac__free(a, stamp);
    sac__free(a, cnt);
    sac__free(a, ent_v);
    sac__free(a, ent_next);
    if (count != n) return sac__fail(msg, SAC_ERROR_INTERNAL, "the vertex order covers %zu of %zu vertices", count, n);
    return SAC_OK;
}

sac_error sac__pred_order(const sac_allocator *a, sac_message *msg, sac_pred_order_rule rule, size_t nverts,
                          size_t ntris, const uint32_t *F, const uint32_t *vf_start, const uint32_t *vf,
                          uint32_t *order, uint32_t *rank)
{
    for (size_t v = 0; v < nverts; v++) rank[v] = UINT32_MAX;
    if (rule == SAC_PRED_ORDER_BREADTH_FIRST) {
        breadth_first(nverts, F, vf_start, vf, order, rank);
        return SAC_OK;
    }
    return most_decoded(a, msg, nverts, ntris, F, vf_start, vf, order, rank);
}
