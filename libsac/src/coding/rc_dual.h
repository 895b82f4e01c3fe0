/* rc_dual.h - one call site for both directions. A coder whose encoder and decoder run the
 * same function (the connectivity coders) holds exactly one of a range encoder and a decoder:
 * these code the value given (encoder) or return the value read (decoder; the value given is
 * ignored), so the two sides' states cannot drift apart. */
#ifndef SAC_CODING_RC_DUAL_H
#define SAC_CODING_RC_DUAL_H

#include <stdint.h>
#include "coding/rangecoder.h"
#include "coding/symbols.h"

typedef struct sac_rc_dual {
    sac_rc_encoder *e; /* exactly one of e, d */
    sac_rc_decoder *d;
} sac_rc_dual;

static inline unsigned sac__dual_bit(const sac_rc_dual *c, sac_rc_bit *ctx, unsigned b)
{
    if (c->e) {
        sac__rc_enc_bit(c->e, ctx, b);
        return b;
    }
    return sac__rc_dec_bit(c->d, ctx);
}

/* v < 2^nbits as a binary tree, one context per node (ctx: 2^nbits entries, heap order) */
static inline unsigned sac__dual_tree(const sac_rc_dual *c, sac_rc_bit *ctx, unsigned nbits, unsigned v)
{
    unsigned node = 1;
    for (unsigned i = nbits; i-- > 0;) node = (node << 1) | sac__dual_bit(c, &ctx[node], (v >> i) & 1u);
    return node - (1u << nbits);
}

static inline int64_t sac__dual_eg_signed(const sac_rc_dual *c, sac_eg_model *m, int64_t v)
{
    if (c->e) {
        sac__eg_encode_signed(c->e, m, v);
        return v;
    }
    return sac__eg_decode_signed(c->d, m);
}

static inline uint64_t sac__dual_eg_unsigned(const sac_rc_dual *c, sac_eg_model *m, uint64_t v)
{
    if (c->e) {
        sac__eg_encode_unsigned(c->e, m, v);
        return v;
    }
    return sac__eg_decode_unsigned(c->d, m);
}

#endif
