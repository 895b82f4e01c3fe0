/* gop.c - the predictive mode's coding order (see gop.h). */
#include "predictive/gop.h"

int sac__gop_is_anchor(size_t t, unsigned gop, unsigned iframe_period, size_t f)
{
    return f == 0 || f + 1 == t || f % gop == 0 || (iframe_period && f % iframe_period == 0);
}

int sac__gop_is_intra(unsigned iframe_period, size_t f) { return f == 0 || (iframe_period && f % iframe_period == 0); }

int sac__gop_fresh_models(const sac_gop_entry *e, unsigned iframe_period)
{
    if (e->kind == SAC_GOP_P) return sac__gop_is_intra(iframe_period, e->ref_a);
    if (e->kind == SAC_GOP_B) return e->ref_a == e->seg_a && e->ref_b == e->seg_b;
    return 1;
}

int sac__gop_is_leaf(const sac_gop_entry *e)
{
    return e->kind == SAC_GOP_B && e->frame - e->ref_a == 1 && e->ref_b - e->frame == 1;
}

void sac__gop_plan(size_t t, unsigned gop, unsigned iframe_period, sac_gop_entry *plan, uint32_t *pos)
{
    if (gop < 1) gop = 1;
    size_t k = 0;
    plan[k++] = (sac_gop_entry){0, SAC_GOP_INTRA, SAC_GOP_NONE, SAC_GOP_NONE, SAC_GOP_NONE, 0, 0};
    size_t a = 0, a_before = SAC_GOP_NONE; /* the last anchor, and the one before it */
    while (a + 1 < t) {
        size_t b = a + 1;
        while (!sac__gop_is_anchor(t, gop, iframe_period, b)) b++;
        sac_gop_entry e = {(uint32_t)b, SAC_GOP_P, (uint32_t)a, SAC_GOP_NONE, SAC_GOP_NONE, (uint32_t)a, (uint32_t)b};
        if (sac__gop_is_intra(iframe_period, b)) e.kind = SAC_GOP_INTRA, e.ref_a = SAC_GOP_NONE;
        else if (!sac__gop_is_intra(iframe_period, a)) e.ref_a2 = (uint32_t)a_before;
        plan[k++] = e;
        /* bisection, left half first: an explicit stack (depth <= log2(gop) + 1) */
        uint32_t stack[2 * 8 * sizeof(unsigned)][2];
        int sp = 0;
        stack[sp][0] = (uint32_t)a, stack[sp][1] = (uint32_t)b, sp++;
        while (sp > 0) {
            sp--;
            uint32_t lo = stack[sp][0], hi = stack[sp][1];
            if (hi - lo < 2) continue;
            uint32_t mid = lo + (hi - lo) / 2;
            plan[k++] = (sac_gop_entry){mid, SAC_GOP_B, lo, hi, SAC_GOP_NONE, (uint32_t)a, (uint32_t)b};
            stack[sp][0] = mid, stack[sp][1] = hi, sp++;
            stack[sp][0] = lo, stack[sp][1] = mid, sp++;
        }
        a_before = a;
        a = b;
    }
    if (pos)
        for (size_t i = 0; i < t; i++) pos[plan[i].frame] = (uint32_t)i;
}

size_t sac__gop_more_refs(const sac_gop_entry *plan, const uint32_t *pos, const sac_gop_entry *e, size_t max,
                          uint32_t *out)
{
    size_t c = 0;
    uint32_t x;
    if (e->kind == SAC_GOP_P) {
        x = e->ref_a;
    } else if (e->kind == SAC_GOP_B && !sac__gop_is_leaf(e)) {
        if (e->seg_a != e->ref_a && c < max) out[c++] = e->seg_a;
        if (e->seg_b != e->ref_b && c < max) out[c++] = e->seg_b;
        x = e->seg_a;
    } else {
        return 0;
    }
    /* the anchor chain before x, back to the frame coded on its own that starts it */
    while (c < max) {
        const sac_gop_entry *ex = &plan[pos[x]];
        if (ex->kind != SAC_GOP_P) break;
        x = ex->ref_a;
        out[c++] = x;
    }
    return c;
}
