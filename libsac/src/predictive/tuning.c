/* tuning.c - the predictive encoder's constants (sac_tuning, sac.h's experimental section).
 * Why each value: bench/README.md, "The encoder's constants". Encoder only. */
#include "sac.h"

#include <string.h>

void sac_tuning_init(sac_tuning *t)
{
    if (!t) return;
    memset(t, 0, sizeof *t);
    t->struct_size = sizeof *t;
    /* above half a step the dead zone trades a little error for far fewer non-zero residuals */
    t->dead_zone = 0.6;
    t->dead_zone_normal = 0.75; /* STED barely sees an error along the normal */
    /* B-frames are predicted from both sides and few frames refer to them: their error feeds
     * back little, those no frame refers to least */
    t->b_dead_zone_scale = 2.5;
    t->leaf_dead_zone_scale = 3.5;
    /* STED measures each neighbourhood's shape, not where it lies: a shared error costs little */
    t->drift_follow = 0.85;
    t->drift_max = 3.0; /* a hard error bound at a few percent of the rate */
    t->intra_shift = 2; /* each halving of the intra grid costs about one bit per coordinate, once */
    t->residual_coder = 1;
    t->most_decoded_order = 1;
    t->near_weight = 1;
    t->distance_weight = 1;
    t->keep_orders_traversal = 1;
}
