/* symbols.h - binarizations of integers on top of the binary range coder.
 *
 * Each model is a plain struct of adaptive contexts that the caller owns and initializes,
 * so a codec can keep one model per field, per frequency band, per coordinate. */
#ifndef SAC_CODING_SYMBOLS_H
#define SAC_CODING_SYMBOLS_H

#include <stdint.h>
#include "coding/rangecoder.h"

/* ---- unsigned n-bit symbols (n = 1..24): the top treebits bits (up to 10) are coded as
 * a binary tree with one context per node, so any distribution of the high part is
 * learned exactly; each lower bit has one context per bit position. This suits the
 * 18-bit min/max-quantized descriptors, whose values cluster in a few high-part cells. */
#define SAC_UINT_MAX_BITS 24
#define SAC_UINT_MAX_TREE 10

typedef struct sac_uint_model {
    unsigned nbits;
    unsigned treebits;
    sac_rc_bit tree[1u << SAC_UINT_MAX_TREE]; /* node i (1-based heap order), i < 2^treebits */
    sac_rc_bit low[SAC_UINT_MAX_BITS];        /* bit position below the tree */
} sac_uint_model;

/* nbits in 1..24; treebits is clamped to [0, min(nbits, 10)]. */
void sac__uint_model_init(sac_uint_model *m, unsigned nbits, unsigned treebits);
/* v must be < 2^nbits (higher bits are ignored). */
void sac__uint_encode(sac_rc_encoder *e, sac_uint_model *m, uint32_t v);
uint32_t sac__uint_decode(sac_rc_decoder *d, sac_uint_model *m);

/* ---- adaptive Exp-Golomb, for residuals and deltas: a zero flag, a sign, the magnitude's
 * class k = floor(log2 |v|) in unary (one context per position), then the k bits below
 * the leading one: the top two with contexts per class, the rest equiprobable. */
#define SAC_EG_CLASSES 64

typedef struct sac_eg_model {
    sac_rc_bit zero;
    sac_rc_bit sign;
    sac_rc_bit cls[SAC_EG_CLASSES];
    sac_rc_bit mant[SAC_EG_CLASSES][3]; /* 2-bit tree over the top mantissa bits */
} sac_eg_model;

void sac__eg_model_init(sac_eg_model *m);
/* Any int64 value (INT64_MIN included). */
void sac__eg_encode_signed(sac_rc_encoder *e, sac_eg_model *m, int64_t v);
/* A magnitude beyond int64 (only in a corrupt stream) sets d->corrupt and gives 0. */
int64_t sac__eg_decode_signed(sac_rc_decoder *d, sac_eg_model *m);
/* As sac__eg_encode_signed, with the sign coded in the context sign (not m->sign). */
void sac__eg_encode_signed_ctx(sac_rc_encoder *e, sac_eg_model *m, sac_rc_bit *sign, int64_t v);
int64_t sac__eg_decode_signed_ctx(sac_rc_decoder *d, sac_eg_model *m, sac_rc_bit *sign);
/* Any uint64 value; the sign context is unused. */
void sac__eg_encode_unsigned(sac_rc_encoder *e, sac_eg_model *m, uint64_t v);
uint64_t sac__eg_decode_unsigned(sac_rc_decoder *d, sac_eg_model *m);

#endif
