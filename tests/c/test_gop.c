/* test_gop.c - the predictive mode's coding plan (predictive/gop.c): every frame coded once,
 * frame 0 first, every reference decoded before the frames that use it, B-frames bracketed
 * by their references, each segment contiguous and led by its anchor; gop 1 is format 1.0's
 * P-only order (frame order, each frame from the one before); where the residual models start
 * afresh (format 1.4); which B-frames no frame refers to; each frame's further references
 * (format 1.6) against a walk of the anchors written out here. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "predictive/gop.h"

static void check_plan(size_t t, unsigned gop, unsigned K)
{
    sac_gop_entry *plan = malloc(t * sizeof *plan);
    uint32_t *pos = malloc(t * sizeof *pos);
    unsigned char *seen = calloc(t, 1), *referenced = calloc(t, 1);
    sac__gop_plan(t, gop, K, plan, pos);
    for (size_t i = 0; i < t; i++) {
        const uint32_t refs[3] = {plan[i].ref_a, plan[i].ref_b, plan[i].ref_a2};
        for (int r = 0; r < 3; r++)
            if (refs[r] < t) referenced[refs[r]] = 1;
    }
    CHECK(plan[0].frame == 0 && plan[0].kind == SAC_GOP_INTRA, "t=%zu gop=%u K=%u: frame 0 first", t, gop, K);
    for (size_t i = 0; i < t; i++) {
        const sac_gop_entry *e = &plan[i];
        CHECK(e->frame < t && !seen[e->frame], "t=%zu gop=%u K=%u: frame %u twice or out of range", t, gop, K, e->frame);
        if (e->frame >= t) break;
        seen[e->frame] = 1;
        CHECK(pos[e->frame] == i, "pos of frame %u", e->frame);
        const int anchor = sac__gop_is_anchor(t, gop, K, e->frame);
        CHECK(anchor == (e->kind != SAC_GOP_B), "frame %u: anchor %d kind %u", e->frame, anchor, e->kind);
        CHECK((e->kind == SAC_GOP_INTRA) == sac__gop_is_intra(K, e->frame), "frame %u: intra", e->frame);
        if (e->kind != SAC_GOP_INTRA) CHECK(e->ref_a < e->frame && pos[e->ref_a] < i, "frame %u: ref a %u not before", e->frame, e->ref_a);
        if (e->kind == SAC_GOP_B) {
            CHECK(e->ref_b > e->frame && e->ref_b < t && pos[e->ref_b] < i, "frame %u: ref b %u", e->frame, e->ref_b);
            CHECK(e->seg_a <= e->ref_a && e->ref_b <= e->seg_b, "frame %u: refs inside the segment", e->frame);
        }
        /* the leaves (libsac 0.6.1's wider dead zone) are exactly the frames nothing refers to */
        CHECK(sac__gop_is_leaf(e) == (e->kind == SAC_GOP_B && !referenced[e->frame]), "t=%zu gop=%u K=%u: frame %u leaf %d",
              t, gop, K, e->frame, sac__gop_is_leaf(e));
        if (e->kind == SAC_GOP_P) {
            CHECK(e->ref_a == e->seg_a && e->frame == e->seg_b, "frame %u: a P-frame spans its segment", e->frame);
            CHECK(e->ref_a2 == SAC_GOP_NONE || (e->ref_a2 < e->ref_a && !sac__gop_is_intra(K, e->ref_a)),
                  "frame %u: ref a2 %u", e->frame, e->ref_a2);
        }
        /* format 1.4: a seeking decoder reaches every frame with the encoder's models: a P
         * set starts afresh after each frame coded on its own, a B set at each segment's first
         * B-frame in coding order (the one right after the anchor) and nowhere else */
        const int fresh = sac__gop_fresh_models(e, K);
        if (e->kind == SAC_GOP_P) CHECK(fresh == sac__gop_is_intra(K, e->ref_a), "frame %u: P fresh %d", e->frame, fresh);
        if (e->kind == SAC_GOP_B) CHECK(fresh == (i == pos[e->seg_b] + 1), "frame %u: B fresh %d", e->frame, fresh);
        if (i > 0) {
            CHECK(e->seg_a < e->frame && e->frame <= e->seg_b && e->seg_b - e->seg_a <= gop, "frame %u: segment", e->frame);
            /* contiguous: the segment's entries follow its anchor */
            CHECK(i >= pos[e->seg_b] && i - pos[e->seg_b] < e->seg_b - e->seg_a, "frame %u: segment contiguous", e->frame);
        }
    }
    for (size_t f = 0; f < t; f++) CHECK(seen[f], "t=%zu gop=%u K=%u: frame %zu never coded", t, gop, K, f);
    /* format 1.6: the further references, against the anchors listed from the definition:
     * a P-frame's are the anchors before its reference, back to the latest frame coded on its
     * own at or before it; a referenced B-frame's, its segment's anchors other than its
     * references, then those before the segment's first anchor in the same way */
    for (size_t i = 1; i < t; i++) {
        const sac_gop_entry *e = &plan[i];
        uint32_t got[20], want[20];
        const size_t max = 1 + i % 9; /* 1..9, and 16 for some */
        const size_t cap = i % 5 == 0 ? 16 : max;
        size_t n = sac__gop_more_refs(plan, pos, e, cap, got), m = 0;
        if (e->kind == SAC_GOP_B && !sac__gop_is_leaf(e)) {
            if (e->seg_a != e->ref_a && m < cap) want[m++] = e->seg_a;
            if (e->seg_b != e->ref_b && m < cap) want[m++] = e->seg_b;
        }
        if (e->kind == SAC_GOP_P || (e->kind == SAC_GOP_B && !sac__gop_is_leaf(e))) {
            const uint32_t from = e->kind == SAC_GOP_P ? e->ref_a : e->seg_a;
            /* every anchor below from, nearest first, down to the last intra frame <= from */
            uint32_t stop = from;
            while (!sac__gop_is_intra(K, stop)) stop--;
            for (uint32_t x = from; x-- > stop && m < cap;)
                if (sac__gop_is_anchor(t, gop, K, x)) want[m++] = x;
        }
        CHECK(n == m, "t=%zu gop=%u K=%u: frame %u has %zu further references, expected %zu", t, gop, K, e->frame, n, m);
        for (size_t j = 0; j < n && j < m; j++)
            CHECK(got[j] == want[j], "t=%zu gop=%u K=%u: frame %u further reference %zu is %u, expected %u", t, gop, K,
                  e->frame, j, got[j], want[j]);
        for (size_t j = 0; j < n; j++) /* a seeking decoder holds them: decoded before, never past an intra frame */
            CHECK(pos[got[j]] < i && got[j] != e->ref_a && got[j] != e->ref_b, "frame %u: reference %u", e->frame, got[j]);
    }
    if (gop == 1)
        for (size_t i = 1; i < t; i++) {
            CHECK(plan[i].frame == i, "gop 1: frame order");
            if (plan[i].kind == SAC_GOP_P) {
                CHECK(plan[i].ref_a == i - 1, "gop 1: from the frame before");
                /* format 1.0: a constant-velocity second reference whenever the first is inter-coded */
                CHECK(plan[i].ref_a2 == (sac__gop_is_intra(K, i - 1) ? SAC_GOP_NONE : (uint32_t)(i - 2)), "gop 1: ref a2 of %zu", i);
            }
        }
    free(plan);
    free(pos);
    free(seen);
    free(referenced);
}

int main(void)
{
    const size_t ts[] = {1, 2, 3, 9, 17, 64, 65, 200};
    const unsigned gops[] = {1, 2, 3, 8, 16, 64};
    const unsigned ks[] = {0, 1, 4, 7, 30};
    for (size_t a = 0; a < sizeof ts / sizeof *ts; a++)
        for (size_t b = 0; b < sizeof gops / sizeof *gops; b++)
            for (size_t c = 0; c < sizeof ks / sizeof *ks; c++) check_plan(ts[a], gops[b], ks[c]);
    /* the bisection order of one group of 8: 8, then 4, 2, 1, 3, 6, 5, 7 */
    sac_gop_entry plan[9];
    sac__gop_plan(9, 8, 0, plan, NULL);
    const uint32_t want[9] = {0, 8, 4, 2, 1, 3, 6, 5, 7};
    for (int i = 0; i < 9; i++) CHECK(plan[i].frame == want[i], "gop 8: entry %d is frame %u, expected %u", i, plan[i].frame, want[i]);
    CHECK(plan[2].ref_a == 0 && plan[2].ref_b == 8 && plan[4].ref_a == 0 && plan[4].ref_b == 2, "gop 8: references");
    printf("gop: %s\n", failures ? "FAILED" : "plans are consistent");
    return failures != 0;
}
