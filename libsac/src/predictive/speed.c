/* speed.c - the decode-speed levels (speed.h). The two caps are the decoder's largest costs
 * after the local fits themselves: every further reference is one more fit per vertex, every
 * post-filter pass six more; at levels 0-3 the fits toward the identity, which need no
 * rotation, are candidates beside the rotation's, and at level 4 the only ones, with ring
 * weights that do not fall with distance. bench/README.md ("Decode-speed levels") gives each
 * level's bits and decode time. */
#include "predictive/speed.h"

#include "predictive/postfilter.h"

/* Per level: the caps, the fit families the encoder chooses from (where a ring turns little
 * the identity's fits cost no more bits and skip the rotation; level 4 gives up the rotation's
 * everywhere), and whether the ring's weights may fall with distance (a square root per ring
 * point and frame, which level 4 spares the decoder). */
#define BOTH (SAC_FAMILY_ROTATION | SAC_FAMILY_IDENTITY)
static const struct {
    unsigned mixed_refs, passes, families;
    int distance;
} levels[SAC_DECODE_SPEED_MAX + 1] = {
    {16, SAC_POSTFILTER_PASSES, BOTH, 1}, {4, 1, BOTH, 1}, {2, 1, BOTH, 1}, {0, 0, BOTH, 1}, {0, 0, SAC_FAMILY_IDENTITY, 0},
};

unsigned sac__speed_mixed_refs(const sac_encode_options *o)
{
    const unsigned cap = levels[o->decode_speed].mixed_refs;
    return o->mixed_refs < cap ? o->mixed_refs : cap;
}

unsigned sac__speed_filter_passes(const sac_encode_options *o) { return o->temporal_filter ? levels[o->decode_speed].passes : 0; }

unsigned sac__speed_fit_families(const sac_encode_options *o) { return levels[o->decode_speed].families; }

int sac__speed_distance_weight(const sac_encode_options *o, int tuned) { return tuned && levels[o->decode_speed].distance; }
