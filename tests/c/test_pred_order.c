/* test_pred_order.c - the predictive mode's vertex orders (predictive/order.c): each a
 * permutation, one component at a time from its lowest-numbered vertex, every other vertex
 * with a decoded neighbour when it comes; breadth-first against a queue written out here;
 * "most decoded first" against a plain O(n^2) reading of its definition (format 1.7). */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "predictive/order.h"

/* A g x g torus (the grid wrapped both ways: no boundary, every vertex of valence 6), two
 * triangles per cell, then `extra` separate triangles and a fan (their own components). */
#define FAN 20
static size_t torus(unsigned g, unsigned extra, uint32_t **faces, size_t *nverts)
{
    size_t m = 2 * (size_t)g * g + extra + FAN, j = 0;
    uint32_t *f = malloc(3 * m * sizeof *f);
    for (unsigned y = 0; y < g; y++)
        for (unsigned x = 0; x < g; x++) {
            const uint32_t a = y * g + x, b = y * g + (x + 1) % g, c = ((y + 1) % g) * g + (x + 1) % g,
                           d = ((y + 1) % g) * g + x;
            uint32_t t[6] = {a, b, c, a, c, d};
            memcpy(f + 3 * j, t, sizeof t);
            j += 2;
        }
    for (unsigned e = 0; e < extra; e++, j++)
        for (int k = 0; k < 3; k++) f[3 * j + (size_t)k] = g * g + 3 * e + (uint32_t)k;
    /* a closed fan of FAN triangles: a vertex of valence FAN, more than the counts' cap (the
     * order reaches its centre early, so the cap itself is not exercised here) */
    const uint32_t rim0 = g * g + 3 * extra, centre = rim0 + FAN;
    for (uint32_t i = 0; i < FAN; i++, j++) {
        uint32_t t[3] = {centre, rim0 + i, rim0 + (i + 1) % FAN};
        memcpy(f + 3 * j, t, sizeof t);
    }
    *faces = f;
    *nverts = (size_t)centre + 1;
    return m;
}

static void vertex_faces(size_t n, size_t m, const uint32_t *F, uint32_t **vs, uint32_t **vf)
{
    uint32_t *s = calloc(n + 1, sizeof *s), *f = malloc(3 * m * sizeof *f), *fill = calloc(n, sizeof *fill);
    for (size_t j = 0; j < 3 * m; j++) s[F[j] + 1]++;
    for (size_t v = 0; v < n; v++) s[v + 1] += s[v];
    for (size_t j = 0; j < m; j++)
        for (int k = 0; k < 3; k++) f[s[F[3 * j + (size_t)k]] + fill[F[3 * j + (size_t)k]]++] = (uint32_t)j;
    free(fill);
    *vs = s;
    *vf = f;
}

static int adjacent(const uint32_t *F, const uint32_t *vs, const uint32_t *vf, uint32_t v, uint32_t u)
{
    for (uint32_t s = vs[v]; s < vs[v + 1]; s++)
        for (int k = 0; k < 3; k++)
            if (u != v && F[3 * (size_t)vf[s] + (size_t)k] == u) return 1;
    return 0;
}

/* The definition, read plainly: at each step, among the undecoded vertices of the current
 * component with a decoded neighbour (or its seed), the most decoded neighbours (capped), then
 * the earliest to reach that count; "time" counts every increment, in the order the taken
 * vertex's faces and corners list its undecoded neighbours. */
static void most_decoded_slow(size_t n, const uint32_t *F, const uint32_t *vs, const uint32_t *vf, uint32_t *order)
{
    uint32_t *rank = malloc(n * sizeof *rank), *cnt = calloc(n, sizeof *cnt);
    size_t *when = calloc(n, sizeof *when), tick = 1, count = 0;
    for (size_t v = 0; v < n; v++) rank[v] = UINT32_MAX;
    for (size_t seed = 0; seed < n; seed++) {
        if (rank[seed] != UINT32_MAX) continue;
        when[seed] = tick++;
        for (;;) {
            size_t best = SIZE_MAX;
            for (size_t v = 0; v < n; v++) {
                if (rank[v] != UINT32_MAX || (v != seed && cnt[v] == 0) || when[v] == 0) continue;
                const uint32_t c = cnt[v] < SAC_PRED_ORDER_COUNT_MAX ? cnt[v] : SAC_PRED_ORDER_COUNT_MAX;
                const uint32_t cb = best == SIZE_MAX ? 0 : cnt[best] < SAC_PRED_ORDER_COUNT_MAX ? cnt[best] : SAC_PRED_ORDER_COUNT_MAX;
                if (best == SIZE_MAX || c > cb || (c == cb && when[v] < when[best])) best = v;
            }
            if (best == SIZE_MAX) break;
            rank[best] = (uint32_t)count;
            order[count++] = (uint32_t)best;
            for (uint32_t s = vs[best]; s < vs[best + 1]; s++)
                for (int k = 0; k < 3; k++) {
                    const uint32_t u = F[3 * (size_t)vf[s] + (size_t)k];
                    if (rank[u] != UINT32_MAX) continue;
                    int seen = 0;
                    for (uint32_t s2 = vs[best]; s2 < s && !seen; s2++)
                        for (int k2 = 0; k2 < 3; k2++) seen |= F[3 * (size_t)vf[s2] + (size_t)k2] == u;
                    if (seen) continue;
                    cnt[u]++;
                    /* the time it reached its (capped) count: past the cap it keeps the first */
                    if (cnt[u] <= SAC_PRED_ORDER_COUNT_MAX) when[u] = tick;
                    tick++;
                }
        }
    }
    free(rank);
    free(cnt);
    free(when);
}

static void check_order(const char *what, sac_pred_order_rule rule, size_t n, size_t m, const uint32_t *F,
                        const uint32_t *vs, const uint32_t *vf, unsigned hist[8])
{
    uint32_t *order = malloc(n * sizeof *order), *rank = malloc(n * sizeof *rank);
    sac_message msg;
    CHECK(sac__pred_order(NULL, &msg, rule, n, m, F, vs, vf, order, rank) == SAC_OK, "%s: %s", what, msg.text);
    unsigned char *seen = calloc(n, 1);
    memset(hist, 0, 8 * sizeof *hist);
    size_t comp_first = 0;
    for (size_t k = 0; k < n; k++) {
        const uint32_t v = order[k];
        CHECK(v < n && !seen[v] && rank[v] == k, "%s: position %zu holds %u twice or out of range", what, k, v);
        if (v >= n || seen[v]) break;
        seen[v] = 1;
        unsigned dec = 0;
        for (size_t i = comp_first; i < k; i++) dec += adjacent(F, vs, vf, v, order[i]);
        if (dec == 0) { /* a component's first vertex: the lowest-numbered one left */
            for (uint32_t u = 0; u < v; u++) CHECK(seen[u], "%s: component started at %u before %u", what, v, u);
            /* the component before is complete: nothing after it touches it */
            for (size_t i = comp_first; i < k; i++)
                CHECK(!adjacent(F, vs, vf, order[i], v), "%s: components interleave at %zu", what, k);
            comp_first = k;
        }
        hist[dec < 7 ? dec : 7]++;
    }
    free(seen);
    free(order);
    free(rank);
}

int main(void)
{
    uint32_t *F, *vs, *vf;
    size_t n;
    const size_t m = torus(24, 5, &F, &n);
    vertex_faces(n, m, F, &vs, &vf);
    unsigned bfs[8], most[8];
    check_order("breadth-first", SAC_PRED_ORDER_BREADTH_FIRST, n, m, F, vs, vf, bfs);
    check_order("most decoded", SAC_PRED_ORDER_MOST_DECODED, n, m, F, vs, vf, most);
    CHECK(bfs[0] == 7 && most[0] == 7, "one first vertex per component: %u, %u", bfs[0], most[0]);
    /* The histograms depend on the mesh: on this mesh most-decoded-first leaves 2 decoded
     * neighbours to 88 of its 612 vertices and breadth-first to 68; on pjump (15830 vertices, a
     * Python model of the rule) to 3 % against 17 % (bench/README.md): no property of them is
     * asserted. */
    /* against the plain reading of each definition */
    uint32_t *order = malloc(n * sizeof *order), *rank = malloc(n * sizeof *rank), *slow = malloc(n * sizeof *slow);
    sac_message msg;
    CHECK(sac__pred_order(NULL, &msg, SAC_PRED_ORDER_MOST_DECODED, n, m, F, vs, vf, order, rank) == SAC_OK, "order");
    most_decoded_slow(n, F, vs, vf, slow);
    CHECK(memcmp(order, slow, n * sizeof *order) == 0, "most decoded: the queues and the definition disagree");
    CHECK(sac__pred_order(NULL, &msg, SAC_PRED_ORDER_BREADTH_FIRST, n, m, F, vs, vf, order, rank) == SAC_OK, "order");
    size_t count = 0;
    for (uint32_t v = 0; v < n; v++) rank[v] = UINT32_MAX;
    for (uint32_t seed = 0; seed < n; seed++) { /* the queue of formats 1.0 to 1.6, written out */
        if (rank[seed] != UINT32_MAX) continue;
        rank[seed] = (uint32_t)count, slow[count++] = seed;
        for (size_t h = count - 1; h < count; h++)
            for (uint32_t s = vs[slow[h]]; s < vs[slow[h] + 1]; s++)
                for (int k = 0; k < 3; k++) {
                    const uint32_t u = F[3 * (size_t)vf[s] + (size_t)k];
                    if (rank[u] == UINT32_MAX) rank[u] = (uint32_t)count, slow[count++] = u;
                }
    }
    CHECK(memcmp(order, slow, n * sizeof *order) == 0, "breadth-first: not the queue's order");
    free(order);
    free(rank);
    free(slow);
    free(F);
    free(vs);
    free(vf);
    printf("pred_order: %s (most decoded: %u of %zu with 2 decoded neighbours, %u with 3; breadth-first %u, %u)\n",
           failures ? "FAILED" : "orders are consistent", most[2], n, most[3], bfs[2], bfs[3]);
    return failures != 0;
}
