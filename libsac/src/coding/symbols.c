/* symbols.c - integer binarizations over the adaptive binary range coder (see symbols.h). */
#include "symbols.h"

void sac__uint_model_init(sac_uint_model *m, unsigned nbits, unsigned treebits)
{
    if (nbits < 1) nbits = 1;
    if (nbits > SAC_UINT_MAX_BITS) nbits = SAC_UINT_MAX_BITS;
    if (treebits > nbits) treebits = nbits;
    if (treebits > SAC_UINT_MAX_TREE) treebits = SAC_UINT_MAX_TREE;
    m->nbits = nbits;
    m->treebits = treebits;
    sac__rc_bits_init(m->tree, sizeof m->tree / sizeof m->tree[0]);
    sac__rc_bits_init(m->low, SAC_UINT_MAX_BITS);
}

void sac__uint_encode(sac_rc_encoder *e, sac_uint_model *m, uint32_t v)
{
    unsigned low_bits = m->nbits - m->treebits;
    uint32_t node = 1;
    for (unsigned i = m->nbits; i-- > low_bits;) {
        unsigned bit = (v >> i) & 1u;
        sac__rc_enc_bit(e, &m->tree[node], bit);
        node = (node << 1) | bit;
    }
    for (unsigned i = low_bits; i-- > 0;) sac__rc_enc_bit(e, &m->low[i], (v >> i) & 1u);
}

uint32_t sac__uint_decode(sac_rc_decoder *d, sac_uint_model *m)
{
    unsigned low_bits = m->nbits - m->treebits;
    uint32_t node = 1;
    for (unsigned i = 0; i < m->treebits; i++) node = (node << 1) | sac__rc_dec_bit(d, &m->tree[node]);
    uint32_t v = node - (1u << m->treebits); /* strip the heap's leading 1 */
    for (unsigned i = low_bits; i-- > 0;) v = (v << 1) | sac__rc_dec_bit(d, &m->low[i]);
    return v;
}

void sac__eg_model_init(sac_eg_model *m)
{
    sac__rc_bit_init(&m->zero);
    sac__rc_bit_init(&m->sign);
    sac__rc_bits_init(m->cls, SAC_EG_CLASSES);
    sac__rc_bits_init(&m->mant[0][0], SAC_EG_CLASSES * 3);
}

static void enc_raw64(sac_rc_encoder *e, uint64_t v, unsigned nbits)
{
    if (nbits > 32) {
        sac__rc_enc_raw(e, (uint32_t)(v >> 32), nbits - 32);
        nbits = 32;
    }
    sac__rc_enc_raw(e, (uint32_t)v, nbits);
}

static uint64_t dec_raw64(sac_rc_decoder *d, unsigned nbits)
{
    uint64_t hi = 0;
    if (nbits > 32) {
        hi = sac__rc_dec_raw(d, nbits - 32);
        nbits = 32;
    }
    return (hi << nbits) | sac__rc_dec_raw(d, nbits);
}

/* mag >= 1 */
static void enc_magnitude(sac_rc_encoder *e, sac_eg_model *m, uint64_t mag)
{
    unsigned k = 0;
    while (k < 63 && (mag >> (k + 1)) != 0) k++;
    for (unsigned i = 0; i < k; i++) sac__rc_enc_bit(e, &m->cls[i], 1);
    if (k < 63) sac__rc_enc_bit(e, &m->cls[k], 0); /* class 63 needs no terminator */
    if (k == 0) return;
    unsigned b1 = (unsigned)(mag >> (k - 1)) & 1u;
    sac__rc_enc_bit(e, &m->mant[k][0], b1);
    if (k == 1) return;
    sac__rc_enc_bit(e, &m->mant[k][1 + b1], (unsigned)(mag >> (k - 2)) & 1u);
    enc_raw64(e, mag, k - 2); /* enc_raw takes the low bits only */
}

static uint64_t dec_magnitude(sac_rc_decoder *d, sac_eg_model *m)
{
    unsigned k = 0;
    while (k < 63 && sac__rc_dec_bit(d, &m->cls[k])) k++;
    uint64_t mag = 1;
    if (k == 0) return mag;
    unsigned b1 = sac__rc_dec_bit(d, &m->mant[k][0]);
    mag = (mag << 1) | b1;
    if (k == 1) return mag;
    mag = (mag << 1) | sac__rc_dec_bit(d, &m->mant[k][1 + b1]);
    return (mag << (k - 2)) | dec_raw64(d, k - 2);
}

void sac__eg_encode_unsigned(sac_rc_encoder *e, sac_eg_model *m, uint64_t v)
{
    sac__rc_enc_bit(e, &m->zero, v != 0);
    if (v) enc_magnitude(e, m, v);
}

uint64_t sac__eg_decode_unsigned(sac_rc_decoder *d, sac_eg_model *m)
{
    if (!sac__rc_dec_bit(d, &m->zero)) return 0;
    return dec_magnitude(d, m);
}

void sac__eg_encode_signed(sac_rc_encoder *e, sac_eg_model *m, int64_t v) { sac__eg_encode_signed_ctx(e, m, &m->sign, v); }

int64_t sac__eg_decode_signed(sac_rc_decoder *d, sac_eg_model *m) { return sac__eg_decode_signed_ctx(d, m, &m->sign); }

void sac__eg_encode_signed_ctx(sac_rc_encoder *e, sac_eg_model *m, sac_rc_bit *sign, int64_t v)
{
    sac__rc_enc_bit(e, &m->zero, v != 0);
    if (!v) return;
    sac__rc_enc_bit(e, sign, v < 0);
    /* |INT64_MIN| = 2^63 is representable as uint64 */
    uint64_t mag = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    enc_magnitude(e, m, mag);
}

int64_t sac__eg_decode_signed_ctx(sac_rc_decoder *d, sac_eg_model *m, sac_rc_bit *sign)
{
    if (!sac__rc_dec_bit(d, &m->zero)) return 0;
    unsigned neg = sac__rc_dec_bit(d, sign);
    uint64_t mag = dec_magnitude(d, m);
    if (mag > (uint64_t)INT64_MAX + (neg ? 1u : 0u)) {
        d->corrupt = 1;
        return 0;
    }
    if (!neg) return (int64_t)mag;
    if (mag == (uint64_t)INT64_MAX + 1u) return INT64_MIN;
    return -(int64_t)mag;
}
