/* speed.h - the encoder's decode-speed levels (sac_encode_options.decode_speed): what each
 * caps of the work the decoder does per vertex and frame. Encoder only; a stream says what it
 * uses in its GRID section, so the decoder never sees the level. */
#ifndef SAC_PREDICTIVE_SPEED_H
#define SAC_PREDICTIVE_SPEED_H

#include "sac.h"

#define SAC_DECODE_SPEED_MAX 4

/* The further references a frame's prediction mixes in under o (o->mixed_refs capped by
 * o->decode_speed; o checked). */
unsigned sac__speed_mixed_refs(const sac_encode_options *o);
/* The post-filter's passes under o (GRID's filter byte: 0 with temporal_filter off). */
unsigned sac__speed_filter_passes(const sac_encode_options *o);
/* The fit families the encoder chooses from under o, a mask of SAC_FAMILY_ROTATION (fit
 * values 0..3) and SAC_FAMILY_IDENTITY (4..7, which the stream's version must allow:
 * predictive/encode_pass.c writes it): both at levels 0-3, the identity's alone at level 4,
 * which computes no rotation at all. */
#define SAC_FAMILY_ROTATION 1u
#define SAC_FAMILY_IDENTITY 2u
unsigned sac__speed_fit_families(const sac_encode_options *o);
/* Whether the ring's weights fall with distance (GRID's plan bit SAC_PRED_PLAN_DIST) under o
 * and the tuning's choice (tuned): at level 4 never, the fastest level sparing the decoder a
 * square root per ring point and frame. */
int sac__speed_distance_weight(const sac_encode_options *o, int tuned);

#endif
