/* test_coding.c - the coding layer: byte I/O, CRC-32, range coder, binarizations, bit
 * packing, quantizers and the frame-0 mesh coder.
 *
 * Usage: test_coding [mesh.raw]. The optional file holds a real mesh to measure the mesh
 * coder on (little-endian u64 nverts, u64 ntris, ntris x 3 u32 faces, nverts x 3 f64
 * positions); tools that write it from an .npz live outside the test. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/bytes.h"
#include "common/crc32.h"
#include "common/error.h"
#include "coding/bitpack.h"
#include "coding/mesh_connectivity.h"
#include "coding/meshcoder.h"
#include "coding/quantize.h"
#include "coding/rangecoder.h"
#include "coding/symbols.h"
#include "test_rng.h"

static int failures = 0;

#define CHECK(cond, ...)                                                                   \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            failures++;                                                                    \
            printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);                          \
            printf(__VA_ARGS__);                                                           \
            printf("\n");                                                                  \
        }                                                                                  \
    } while (0)


/* ------------------------------------------------------------------ CRC */
static void test_crc32(void)
{
    const char *fox = "The quick brown fox jumps over the lazy dog";
    CHECK(sac__crc32("123456789", 9) == 0xCBF43926u, "got %08x", sac__crc32("123456789", 9));
    CHECK(sac__crc32("", 0) == 0u, "empty");
    CHECK(sac__crc32("a", 1) == 0xE8B7BE43u, "got %08x", sac__crc32("a", 1));
    CHECK(sac__crc32(fox, strlen(fox)) == 0x414FA339u, "got %08x", sac__crc32(fox, strlen(fox)));
    uint32_t c = 0;
    for (size_t i = 0; i < strlen(fox); i += 5) {
        size_t n = strlen(fox) - i < 5 ? strlen(fox) - i : 5;
        c = sac__crc32_update(c, fox + i, n);
    }
    CHECK(c == 0x414FA339u, "incremental %08x", c);
    printf("crc32: check vectors and incremental update\n");
}

/* ---------------------------------------------------------------- bytes */
typedef struct budget { int left; } budget;
static void *budget_alloc(void *user, size_t size)
{
    budget *b = user;
    if (b->left-- <= 0) return NULL;
    return malloc(size);
}
static void budget_free(void *user, void *p) { (void)user; free(p); }

static void test_bytes(void)
{
    sac_writer w;
    sac__writer_init(&w, NULL);
    sac__put_u8(&w, 0xAB);
    sac__put_u16(&w, 0x1234);
    sac__put_u32(&w, 0xDEADBEEFu);
    sac__put_u64(&w, 0x0102030405060708ull);
    sac__put_f32(&w, -1.5f);
    sac__put_f64(&w, 3.141592653589793);
    sac__put_bytes(&w, "xyz", 3);
    sac__put_u32(&w, 0);
    sac__patch_u32(&w, w.size - 4, 0xCAFEF00Du);
    CHECK(sac__writer_error(&w) == SAC_OK && w.size == 1 + 2 + 4 + 8 + 4 + 8 + 3 + 4, "size %zu", w.size);
    /* little-endian on the wire, whatever the host */
    CHECK(w.data[1] == 0x34 && w.data[2] == 0x12 && w.data[3] == 0xEF && w.data[7] == 0x08, "byte order");
    for (int i = 0; i < 2000; i++) sac__put_u8(&w, (uint8_t)i); /* growth */

    sac_reader r, sub;
    sac__reader_init(&r, w.data, w.size);
    CHECK(sac__get_u8(&r) == 0xAB, "u8");
    CHECK(sac__get_u16(&r) == 0x1234, "u16");
    CHECK(sac__get_u32(&r) == 0xDEADBEEFu, "u32");
    CHECK(sac__get_u64(&r) == 0x0102030405060708ull, "u64");
    CHECK(sac__get_f32(&r) == -1.5f, "f32");
    CHECK(sac__get_f64(&r) == 3.141592653589793, "f64");
    char abc[3];
    CHECK(sac__get_bytes(&r, abc, 3) && memcmp(abc, "xyz", 3) == 0, "bytes");
    CHECK(sac__get_u32(&r) == 0xCAFEF00Du, "patched");
    CHECK(sac__reader_sub(&r, 1000, &sub) && sac__reader_left(&sub) == 1000, "sub");
    CHECK(sac__get_u8(&sub) == 0 && sac__get_u8(&sub) == 1, "sub content");
    CHECK(!sac__reader_sub(&r, 1001, &sub) && sac__reader_failed(&r) && sac__reader_failed(&sub) &&
              sac__reader_left(&sub) == 0,
          "sub past the end fails");
    CHECK(sac__get_u8(&r) == 0, "sticky failure returns 0");
    sac__writer_free(&w);

    /* a read past the end returns 0 and sets the flag, and nothing is read out of bounds */
    uint8_t three[3] = {1, 2, 3};
    sac__reader_init(&r, three, 3);
    CHECK(sac__get_u32(&r) == 0 && sac__reader_failed(&r), "u32 from 3 bytes");
    sac__reader_init(&r, three, 3);
    CHECK(sac__get_span(&r, 3) == three && sac__get_span(&r, 0) != NULL && sac__get_span(&r, 1) == NULL, "span");
    sac__reader_init(&r, NULL, 0);
    CHECK(sac__get_span(&r, 0) != NULL && sac__get_f64(&r) == 0.0 && sac__reader_failed(&r), "empty reader");

    /* out of memory is sticky and reported once */
    budget b = {1};
    sac_allocator a = {budget_alloc, budget_free, &b};
    sac__writer_init(&w, &a);
    for (int i = 0; i < 1000; i++) sac__put_u32(&w, (uint32_t)i);
    size_t n = 1;
    CHECK(sac__writer_error(&w) == SAC_ERROR_OUT_OF_MEMORY, "oom");
    CHECK(sac__writer_release(&w, &n) == NULL && n == 0, "release after oom");
    printf("bytes: writer/reader round trip, bounds, sub-readers, out of memory\n");
}

/* ---------------------------------------------------------- range coder */
/* golden_encode()'s output; regenerate with `test_coding --print-golden` only on a
 * deliberate format change. */
static const uint8_t golden[] = {
    0x5A, 0x61, 0x57, 0x24, 0x1B, 0x1B, 0xFB, 0x1D, 0x56, 0x65, 0x79, 0x52,
    0x5A, 0xC9, 0x46, 0xB2, 0xBD, 0x61, 0x6B, 0x76, 0x67, 0x89, 0xE4, 0x87,
    0xB1, 0xE7, 0xC1, 0x43, 0x87, 0xF8, 0xD3, 0x3D, 0x38, 0xC3, 0xAB, 0x51,
    0xA4, 0x25, 0x2D, 0x5D, 0x8A, 0x65, 0xE4, 0x19, 0x0B, 0x0C, 0xF2, 0x9E,
    0x0F, 0x05, 0x25, 0xE8, 0xC1, 0x31, 0x39, 0x92, 0x96, 0x8E, 0x39, 0xAE,
    0x84, 0x85, 0x3C, 0x9D, 0x3A, 0xDF, 0x96, 0x1D, 0xDA, 0xF9, 0x58, 0x2D,
    0xE0, 0x42, 0x32, 0xE1, 0xA2, 0xFE, 0xBD, 0xEC, 0x63, 0x7F, 0x6F, 0x86,
    0x7E, 0xDE, 0x43, 0x86, 0x00, 0x00};

/* Integer arithmetic only (no libm), so the golden bytes are the same everywhere. */
static uint32_t golden_symbol(rng *r)
{
    return (uint32_t)(131072 - 600 + (int)(rng_next(r) % 601) + (int)(rng_next(r) % 601));
}

/* A fixed mix of every coder, for the golden bytes and the prefix test. */
static void golden_encode(sac_writer *w)
{
    sac_rc_encoder e;
    sac_rc_bit ctx[4];
    sac_uint_model um;
    sac_eg_model em;
    rng r = {7};
    sac__rc_bits_init(ctx, 4);
    sac__uint_model_init(&um, 18, 8);
    sac__eg_model_init(&em);
    sac__rc_enc_init(&e, w);
    for (int i = 0; i < 200; i++) sac__rc_enc_bit(&e, &ctx[i & 3], rng_unit(&r) < 0.1 + 0.2 * (i & 3));
    sac__rc_enc_raw(&e, 0x5A5A5u, 20);
    for (int i = 0; i < 20; i++) sac__uint_encode(&e, &um, golden_symbol(&r));
    for (int i = -10; i < 10; i++) sac__eg_encode_signed(&e, &em, (int64_t)i * i * i);
    sac__rc_enc_finish(&e);
}

static int golden_decode(sac_reader *in)
{
    sac_rc_decoder d;
    sac_rc_bit ctx[4];
    sac_uint_model um;
    sac_eg_model em;
    rng r = {7};
    int ok = 1;
    sac__rc_bits_init(ctx, 4);
    sac__uint_model_init(&um, 18, 8);
    sac__eg_model_init(&em);
    sac__rc_dec_init(&d, in);
    for (int i = 0; i < 200; i++) ok &= sac__rc_dec_bit(&d, &ctx[i & 3]) == (rng_unit(&r) < 0.1 + 0.2 * (i & 3));
    ok &= sac__rc_dec_raw(&d, 20) == 0x5A5A5u;
    for (int i = 0; i < 20; i++) ok &= sac__uint_decode(&d, &um) == golden_symbol(&r);
    for (int i = -10; i < 10; i++) ok &= sac__eg_decode_signed(&d, &em) == (int64_t)i * i * i;
    return ok && sac__rc_dec_status(&d) == SAC_OK;
}

static void test_rangecoder(int print_golden)
{
    /* round trip: many contexts with different skews, raw bits interleaved */
    enum { N = 100000, NCTX = 8 };
    static uint8_t bits[N];
    static uint32_t raws[N / 16];
    rng r = {1};
    for (int i = 0; i < N; i++) bits[i] = rng_unit(&r) < (double)((i % NCTX) + 1) / (NCTX + 2) * ((i / 1000) % 2 ? 0.1 : 1);
    for (int i = 0; i < N / 16; i++) raws[i] = (uint32_t)rng_next(&r);
    sac_writer w;
    sac__writer_init(&w, NULL);
    sac_rc_encoder e;
    sac_rc_bit ctx[NCTX];
    sac__rc_bits_init(ctx, NCTX);
    sac__rc_enc_init(&e, &w);
    for (int i = 0; i < N; i++) {
        sac__rc_enc_bit(&e, &ctx[i % NCTX], bits[i]);
        if (i % 16 == 0) sac__rc_enc_raw(&e, raws[i / 16], (unsigned)(i / 16) % 33);
    }
    sac__rc_enc_finish(&e);
    sac_reader in;
    sac__reader_init(&in, w.data, w.size);
    sac_rc_decoder d;
    sac__rc_bits_init(ctx, NCTX);
    sac__rc_dec_init(&d, &in);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        bad += sac__rc_dec_bit(&d, &ctx[i % NCTX]) != bits[i];
        if (i % 16 == 0) {
            unsigned nb = (unsigned)(i / 16) % 33;
            uint32_t want = nb == 32 ? raws[i / 16] : nb ? raws[i / 16] & ((1u << nb) - 1) : 0;
            bad += sac__rc_dec_raw(&d, nb) != want;
        }
    }
    CHECK(bad == 0, "%d mismatches", bad);
    CHECK(sac__rc_dec_status(&d) == SAC_OK && sac__reader_left(&in) == 0, "consumed exactly: %zu left",
          sac__reader_left(&in));
    sac__writer_free(&w);

    /* compression: a p = 0.05 source against its empirical entropy (stated tolerance 3 %) */
    double ps[] = {0.05, 0.5, 0.001};
    for (int k = 0; k < 3; k++) {
        const int M = 200000;
        int ones = 0;
        sac_rc_bit c;
        sac__rc_bit_init(&c);
        sac__writer_init(&w, NULL);
        sac__rc_enc_init(&e, &w);
        for (int i = 0; i < M; i++) {
            int b = rng_unit(&r) < ps[k];
            ones += b;
            sac__rc_enc_bit(&e, &c, (unsigned)b);
        }
        sac__rc_enc_finish(&e);
        double p = (double)ones / M;
        double h = -(p * log2(p) + (1 - p) * log2(1 - p)) * M;
        double ratio = 8.0 * (double)w.size / h;
        printf("rangecoder: p=%.3f source, %d bits: %.1f bits coded / %.1f entropy = %.4f\n", ps[k], M,
               8.0 * (double)w.size, h, ratio);
        if (k == 0) CHECK(ratio < 1.03, "p=0.05 costs %.4f x entropy", ratio);
        if (k == 1) CHECK(ratio < 1.01, "p=0.5 costs %.4f x entropy", ratio);
        if (k == 2) CHECK(ratio < 1.25, "p=0.001 costs %.4f x entropy", ratio);
        sac__writer_free(&w);
    }

    /* golden bytes: an accidental format change fails here */
    sac__writer_init(&w, NULL);
    golden_encode(&w);
    if (print_golden) {
        for (size_t i = 0; i < w.size; i++) printf("0x%02X,%s", w.data[i], i % 12 == 11 ? "\n" : " ");
        printf("\n");
    }
    CHECK(w.size == sizeof golden && memcmp(w.data, golden, w.size) == 0, "golden bytes differ (%zu vs %zu bytes)",
          w.size, sizeof golden);
    sac__reader_init(&in, w.data, w.size);
    CHECK(golden_decode(&in) && sac__reader_left(&in) == 0, "golden decode");

    /* every proper prefix: decodes without crashing (ASan/valgrind check reads), and
     * the decoder notices that the data ran out */
    int noticed = 0;
    for (size_t len = 0; len < w.size; len++) {
        uint8_t *copy = malloc(len ? len : 1); /* exact size, so ASan sees any overread */
        memcpy(copy, w.data, len);
        sac__reader_init(&in, copy, len);
        noticed += !golden_decode(&in) && sac__reader_failed(&in);
        free(copy);
    }
    CHECK(noticed == (int)w.size, "%d of %zu prefixes flagged", noticed, w.size);
    printf("rangecoder: round trip of %d adaptive + %d raw symbols, golden %zu bytes, %zu prefixes\n", N, N / 16,
           w.size, w.size);
    sac__writer_free(&w);
}

/* ------------------------------------------------------------- symbols */
static void test_symbols(void)
{
    enum { N = 20000 };
    static uint32_t u[N];
    static int64_t s[N];
    static uint64_t us[N];
    rng r = {2};
    const unsigned nbits_list[] = {1, 8, 18, 18, 24, 24};
    const unsigned tree_list[] = {1, 0, 8, 10, 10, 4};
    for (int t = 0; t < 6; t++) {
        unsigned nb = nbits_list[t];
        uint32_t mask = (1u << nb) - 1;
        for (int i = 0; i < N; i++) {
            if (t % 2) u[i] = (uint32_t)rng_next(&r) & mask; /* uniform */
            else u[i] = (uint32_t)((1u << (nb - 1)) + (int64_t)(rng_gauss(&r) * (1 << (nb / 2)))) & mask;
        }
        sac_writer w;
        sac__writer_init(&w, NULL);
        sac_rc_encoder e;
        sac_uint_model m;
        sac__uint_model_init(&m, nb, tree_list[t]);
        sac__rc_enc_init(&e, &w);
        for (int i = 0; i < N; i++) sac__uint_encode(&e, &m, u[i]);
        sac__rc_enc_finish(&e);
        sac_reader in;
        sac_rc_decoder d;
        sac__reader_init(&in, w.data, w.size);
        sac__uint_model_init(&m, nb, tree_list[t]);
        sac__rc_dec_init(&d, &in);
        int bad = 0;
        for (int i = 0; i < N; i++) bad += sac__uint_decode(&d, &m) != u[i];
        CHECK(bad == 0 && sac__rc_dec_status(&d) == SAC_OK, "uint %u/%u: %d bad", nb, tree_list[t], bad);
        printf("symbols: %u-bit (tree %u) %s: %.2f bits/symbol\n", nb, tree_list[t], t % 2 ? "uniform" : "gaussian",
               8.0 * (double)w.size / N);
        sac__writer_free(&w);
    }

    /* Exp-Golomb: small, large and extreme values, signed and unsigned */
    for (int i = 0; i < N; i++) {
        int kind = (int)(rng_next(&r) % 8);
        if (kind < 5) s[i] = (int64_t)llround(rng_gauss(&r) * 3);
        else if (kind < 7) s[i] = (int64_t)(rng_next(&r) >> (rng_next(&r) % 64));
        else s[i] = (int64_t)rng_next(&r);
        if ((rng_next(&r) & 1) && s[i] != INT64_MIN) s[i] = -s[i];
        us[i] = rng_next(&r) >> (rng_next(&r) % 65 == 64 ? 0 : rng_next(&r) % 64);
    }
    s[0] = INT64_MIN;
    s[1] = INT64_MAX;
    s[2] = 0;
    us[0] = UINT64_MAX;
    us[1] = 0;
    sac_writer w;
    sac__writer_init(&w, NULL);
    sac_rc_encoder e;
    sac_eg_model ms, mu;
    sac__eg_model_init(&ms);
    sac__eg_model_init(&mu);
    sac__rc_enc_init(&e, &w);
    for (int i = 0; i < N; i++) {
        sac__eg_encode_signed(&e, &ms, s[i]);
        sac__eg_encode_unsigned(&e, &mu, us[i]);
    }
    sac__rc_enc_finish(&e);
    sac_reader in;
    sac_rc_decoder d;
    sac__reader_init(&in, w.data, w.size);
    sac__eg_model_init(&ms);
    sac__eg_model_init(&mu);
    sac__rc_dec_init(&d, &in);
    int bad = 0;
    for (int i = 0; i < N; i++) {
        bad += sac__eg_decode_signed(&d, &ms) != s[i];
        bad += sac__eg_decode_unsigned(&d, &mu) != us[i];
    }
    CHECK(bad == 0 && sac__rc_dec_status(&d) == SAC_OK, "exp-golomb: %d bad", bad);
    sac__writer_free(&w);

    /* a geometric source: adaptive Exp-Golomb should be near its entropy */
    const double theta = 0.8; /* P(|v| = k) ~ theta^k */
    double hsum = 0;
    sac__writer_init(&w, NULL);
    sac__eg_model_init(&ms);
    sac__rc_enc_init(&e, &w);
    for (int i = 0; i < N; i++) {
        int64_t k = (int64_t)floor(log(rng_unit(&r) + 1e-300) / log(theta));
        hsum += -log2((1 - theta) * pow(theta, (double)k));
        sac__eg_encode_unsigned(&e, &ms, (uint64_t)k);
    }
    sac__rc_enc_finish(&e);
    double ratio = 8.0 * (double)w.size / hsum;
    printf("symbols: adaptive Exp-Golomb on a geometric(0.8) source: %.3f x its entropy\n", ratio);
    CHECK(ratio < 1.10, "geometric source costs %.3f x entropy", ratio);
    sac__writer_free(&w);

    /* fixed-width packing */
    static uint32_t vals[N];
    static unsigned widths[N];
    sac_bitwriter bw;
    sac__writer_init(&w, NULL);
    sac__bitw_init(&bw, &w);
    size_t total = 0;
    for (int i = 0; i < N; i++) {
        widths[i] = (unsigned)(rng_next(&r) % 33);
        vals[i] = widths[i] == 32 ? (uint32_t)rng_next(&r) : (uint32_t)rng_next(&r) & ((1u << widths[i]) - 1);
        sac__bitw_put(&bw, vals[i] | (widths[i] < 32 ? ~0u << widths[i] : 0), widths[i]); /* junk above */
        total += widths[i];
    }
    sac__bitw_flush(&bw);
    sac__put_u8(&w, 0x77);
    CHECK(w.size == (total + 7) / 8 + 1, "packed size %zu for %zu bits", w.size, total);
    sac_bitreader br;
    sac__reader_init(&in, w.data, w.size);
    sac__bitr_init(&br, &in);
    bad = 0;
    for (int i = 0; i < N; i++) bad += sac__bitr_get(&br, widths[i]) != vals[i];
    CHECK(bad == 0 && sac__get_u8(&in) == 0x77 && !sac__reader_failed(&in), "bitpack: %d bad", bad);
    CHECK(sac__bitr_get(&br, 32) == 0 && sac__reader_failed(&in), "bitpack past the end");
    sac__writer_free(&w);
    printf("symbols: uint trees, Exp-Golomb (extremes included), bit packing round trips\n");
}

/* ------------------------------------------------------------ quantize */
static void test_quantize(void)
{
    enum { N = 1000 };
    double v[N], back[N];
    uint32_t k[N];
    rng r = {3};
    for (int i = 0; i < N; i++) v[i] = rng_gauss(&r) * 5 + 1;
    const unsigned qs[] = {1, 2, 8, 18, 24, 31};
    for (int t = 0; t < 6; t++) {
        double lo, hi;
        unsigned q = qs[t];
        sac__quantize_minmax(v, N, q, k, &lo, &hi);
        sac__dequantize_minmax(k, N, q, lo, hi, back);
        double step = (hi - lo) / (double)((1ull << q) - 1), err = 0;
        int inrange = 1, ends = 0;
        for (int i = 0; i < N; i++) {
            err = fmax(err, fabs(back[i] - v[i]));
            inrange &= k[i] <= (uint32_t)((1ull << q) - 1);
            ends += (v[i] == lo && k[i] == 0) + (v[i] == hi && k[i] == (uint32_t)((1ull << q) - 1));
        }
        CHECK(inrange && ends == 2, "q=%u ends %d", q, ends);
        CHECK(err <= 0.5 * step * (1 + 1e-9) + 1e-12 * (hi - lo), "q=%u err %g step %g", q, err, step);
    }
    /* a constant block */
    for (int i = 0; i < N; i++) v[i] = -2.5;
    double lo, hi;
    sac__quantize_minmax(v, N, 18, k, &lo, &hi);
    sac__dequantize_minmax(k, N, 18, lo, hi, back);
    int same = 1;
    for (int i = 0; i < N; i++) same &= k[i] == 0 && back[i] == -2.5;
    CHECK(same && lo == -2.5 && hi == -2.5, "constant block");
    /* NaN is skipped by minmax and clamped to 0 */
    v[5] = NAN;
    v[6] = 1;
    sac__quantize_minmax(v, N, 4, k, &lo, &hi);
    CHECK(lo == -2.5 && hi == 1 && k[5] == 0 && k[6] == 15 && k[0] == 0, "NaN handling");

    /* dead-zone uniform quantizer, closed-form cases */
    CHECK(sac__quantize_step(0.49, 1, 0) == 0 && sac__quantize_step(0.51, 1, 0) == 1, "rounding");
    CHECK(sac__quantize_step(-0.51, 1, 0) == -1 && sac__quantize_step(-2.4, 1, 0) == -2, "negative");
    CHECK(sac__quantize_step(0.7, 1, 0.5) == 0 && sac__quantize_step(0.76, 1, 0.5) == 1, "dead zone 0.5");
    CHECK(sac__quantize_step(1.74, 1, 0.5) == 1 && sac__quantize_step(1.76, 1, 0.5) == 2, "shifted cells");
    CHECK(sac__quantize_step(1e300, 1e-3, 0) == INT32_MAX && sac__quantize_step(-1e300, 1, 0) == -INT32_MAX &&
              sac__quantize_step(NAN, 1, 0) == 0,
          "clamping");
    int32_t ki[3];
    double vi[3] = {0.3, -1.26, 10.0}, bi[3];
    sac__quantize_uniform(vi, 3, 0.25, 0, ki);
    sac__dequantize_uniform(ki, 3, 0.25, bi);
    CHECK(ki[0] == 1 && ki[1] == -5 && ki[2] == 40 && bi[1] == -1.25, "uniform %d %d %d", ki[0], ki[1], ki[2]);
    printf("quantize: min/max at q = 1..31 (error <= step/2), constant block, NaN, dead zone\n");
}

/* ---------------------------------------------------------- mesh coder */
typedef struct mesh {
    size_t nverts, ntris;
    uint32_t *faces;
    double *pos;
} mesh;

/* A torus grid, optionally with vertices and faces in a scrambled order. */
static mesh make_torus(size_t nu, size_t nv, int scramble, rng *r)
{
    mesh m = {nu * nv, 2 * nu * nv, NULL, NULL};
    m.faces = malloc(m.ntris * 3 * sizeof *m.faces);
    m.pos = malloc(m.nverts * 3 * sizeof *m.pos);
    uint32_t *perm = malloc(m.nverts * sizeof *perm);
    for (size_t i = 0; i < m.nverts; i++) perm[i] = (uint32_t)i;
    if (scramble)
        for (size_t i = m.nverts; i > 1; i--) {
            size_t j = rng_next(r) % i;
            uint32_t t = perm[i - 1];
            perm[i - 1] = perm[j];
            perm[j] = t;
        }
    for (size_t i = 0; i < nu; i++)
        for (size_t j = 0; j < nv; j++) {
            double a = 6.283185307179586 * (double)i / (double)nu, b = 6.283185307179586 * (double)j / (double)nv;
            double *p = m.pos + 3 * perm[i * nv + j];
            p[0] = (2 + 0.7 * cos(b)) * cos(a) + 0.01 * rng_gauss(r);
            p[1] = (2 + 0.7 * cos(b)) * sin(a);
            p[2] = 0.7 * sin(b) - 3;
            uint32_t v00 = perm[i * nv + j], v10 = perm[((i + 1) % nu) * nv + j];
            uint32_t v01 = perm[i * nv + (j + 1) % nv], v11 = perm[((i + 1) % nu) * nv + (j + 1) % nv];
            uint32_t *f = m.faces + 6 * (i * nv + j);
            f[0] = v00, f[1] = v10, f[2] = v11;
            f[3] = v00, f[4] = v11, f[5] = v01;
        }
    if (scramble)
        for (size_t t = m.ntris; t > 1; t--) {
            size_t j = rng_next(r) % t;
            for (int c = 0; c < 3; c++) {
                uint32_t x = m.faces[3 * (t - 1) + c];
                m.faces[3 * (t - 1) + c] = m.faces[3 * j + c];
                m.faces[3 * j + c] = x;
            }
        }
    free(perm);
    return m;
}

static void mesh_free(mesh *m)
{
    free(m->faces);
    free(m->pos);
}

/* Encode, decode, compare; returns the section size in bytes (0 on failure). */
static size_t mesh_roundtrip(const mesh *m, unsigned bits, const char *name, int prefixes)
{
    sac_message msg;
    sac_writer w;
    sac__writer_init(&w, NULL);
    double *dec_enc = malloc((m->nverts ? m->nverts : 1) * 3 * sizeof(double));
    double *dec = malloc((m->nverts ? m->nverts : 1) * 3 * sizeof(double));
    uint32_t *faces = malloc((m->ntris ? m->ntris : 1) * 3 * sizeof(uint32_t));
    sac_error err = sac__mesh_encode(NULL, &msg, m->nverts, m->ntris, m->faces, m->pos, bits, &w, dec_enc);
    CHECK(err == SAC_OK, "%s: encode %s", name, msg.text);
    sac__put_u8(&w, 0x5C); /* a byte after the section must be left in place */
    sac_reader in;
    sac__reader_init(&in, w.data, w.size);
    err = sac__mesh_decode(NULL, &msg, &in, m->nverts, m->ntris, faces, dec);
    CHECK(err == SAC_OK, "%s: decode %s", name, err ? msg.text : "");
    CHECK(sac__get_u8(&in) == 0x5C && sac__reader_left(&in) == 0, "%s: section not self-delimiting", name);
    int same_faces = !m->ntris || memcmp(faces, m->faces, m->ntris * 3 * sizeof *faces) == 0;
    int same_dec = !m->nverts || memcmp(dec, dec_enc, m->nverts * 3 * sizeof *dec) == 0;
    CHECK(same_faces, "%s: connectivity differs", name);
    CHECK(same_dec, "%s: encoder's decoded positions differ from the decoder's", name);
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0}, worst = 0;
    for (size_t v = 0; v < m->nverts; v++)
        for (int k = 0; k < 3; k++) {
            if (!v || m->pos[3 * v + k] < lo[k]) lo[k] = m->pos[3 * v + k];
            if (!v || m->pos[3 * v + k] > hi[k]) hi[k] = m->pos[3 * v + k];
        }
    for (size_t v = 0; v < m->nverts; v++)
        for (int k = 0; k < 3; k++) {
            double half = 0.5 * (hi[k] - lo[k]) / (double)((1u << bits) - 1);
            double e = fabs(dec[3 * v + k] - m->pos[3 * v + k]);
            if (half > 0) worst = fmax(worst, e / half);
            else CHECK(e == 0, "flat axis");
        }
    CHECK(worst <= 1 + 1e-6, "%s: position error %.4f half-steps", name, worst);
    size_t size = w.size - 1;

    if (prefixes) {
        /* every proper prefix must fail cleanly; random byte damage must not crash */
        int trunc = 0, corrupt = 0, ok = 0;
        for (size_t len = 0; len < size; len++) {
            uint8_t *copy = malloc(len ? len : 1);
            memcpy(copy, w.data, len);
            sac__reader_init(&in, copy, len);
            err = sac__mesh_decode(NULL, &msg, &in, m->nverts, m->ntris, faces, dec);
            trunc += err == SAC_ERROR_TRUNCATED_STREAM;
            corrupt += err == SAC_ERROR_CORRUPT_STREAM;
            ok += err == SAC_OK;
            free(copy);
        }
        CHECK(ok == 0 && trunc + corrupt == (int)size, "%s prefixes: %d truncated, %d corrupt, %d ok", name, trunc,
              corrupt, ok);
        printf("meshcoder: %s: %zu prefixes: %d truncated, %d corrupt\n", name, size, trunc, corrupt);
        rng r = {99};
        int flagged = 0;
        for (int t = 0; t < 300; t++) {
            uint8_t *copy = malloc(size);
            memcpy(copy, w.data, size);
            int nflip = 1 + (int)(rng_next(&r) % 3);
            for (int i = 0; i < nflip; i++) copy[rng_next(&r) % size] ^= (uint8_t)(1u << (rng_next(&r) % 8));
            sac__reader_init(&in, copy, size);
            err = sac__mesh_decode(NULL, &msg, &in, m->nverts, m->ntris, faces, dec);
            flagged += err != SAC_OK;
            CHECK(err == SAC_OK || err == SAC_ERROR_CORRUPT_STREAM || err == SAC_ERROR_TRUNCATED_STREAM,
                  "damaged: %d", err);
            free(copy);
        }
        printf("meshcoder: %s: 300 damaged copies decoded without crashing, %d flagged (the rest is the CRC's job)\n",
               name, flagged);
    }
    sac__writer_free(&w);
    free(dec_enc);
    free(dec);
    free(faces);
    return err == SAC_OK ? size : 0;
}

/* Bytes of the connectivity alone (coded by itself), to split the rate. */
static size_t connectivity_bytes(const mesh *m)
{
    sac_writer w;
    sac_rc_encoder e;
    sac__writer_init(&w, NULL);
    sac__rc_enc_init(&e, &w);
    CHECK(sac__connectivity_encode(NULL, NULL, &e, m->nverts, m->ntris, m->faces) == SAC_OK, "connectivity");
    sac__rc_enc_finish(&e);
    size_t n = w.size;
    sac__writer_free(&w);
    return n;
}

static void report_rate(const mesh *m, unsigned bits, const char *name)
{
    size_t total = mesh_roundtrip(m, bits, name, 0);
    size_t conn = connectivity_bytes(m);
    printf("meshcoder: %s, %zu v, %zu t, %u bits: %zu bytes; connectivity %.2f bpv, positions %.2f bpv, total %.2f bpv\n",
           name, m->nverts, m->ntris, bits, total, 8.0 * (double)conn / (double)m->nverts,
           8.0 * ((double)total - (double)conn) / (double)m->nverts, 8.0 * (double)total / (double)m->nverts);
}

/* The CRC of a small mesh's section, so a change of the mesh format fails a test. The
 * mesh is built without libm: the same bytes on every platform. */
#define MESH_GOLDEN_CRC 0x5EE22E62u
static void test_mesh_golden(int print)
{
    enum { G = 9 };
    uint32_t faces[2 * (G - 1) * (G - 1) * 3];
    double pos[G * G * 3];
    size_t nt = 0;
    for (int i = 0; i < G; i++)
        for (int j = 0; j < G; j++) {
            pos[3 * (i * G + j)] = i * 0.125;
            pos[3 * (i * G + j) + 1] = j * 0.125 - 0.5;
            pos[3 * (i * G + j) + 2] = (double)((i * j * 37 + i + 3 * j) % 17) / 64.0;
            if (i + 1 < G && j + 1 < G) {
                uint32_t v = (uint32_t)(i * G + j);
                uint32_t tri[6] = {v, v + G, v + G + 1, v, v + G + 1, v + 1};
                memcpy(faces + 3 * nt, tri, sizeof tri);
                nt += 2;
            }
        }
    sac_writer w;
    sac__writer_init(&w, NULL);
    CHECK(sac__mesh_encode(NULL, NULL, G * G, nt, faces, pos, 14, &w, NULL) == SAC_OK, "golden mesh");
    uint32_t crc = sac__crc32(w.data, w.size);
    if (print) printf("mesh golden: %zu bytes, crc 0x%08Xu\n", w.size, crc);
    CHECK(crc == MESH_GOLDEN_CRC, "mesh section changed: crc 0x%08X, %zu bytes", crc, w.size);
    sac__writer_free(&w);
    printf("meshcoder: golden section of a %d x %d grid (%zu triangles)\n", G, G, nt);
}

static void test_meshcoder(const char *raw_path)
{
    rng r = {4};
    sac_message msg;
    mesh t = make_torus(24, 16, 0, &r);
    mesh_roundtrip(&t, 12, "torus", 1);
    report_rate(&t, 12, "torus");
    for (unsigned b = 1; b <= 30; b += (b < 4 ? 1 : 13)) mesh_roundtrip(&t, b, "torus at all bit depths", 0);
    mesh s = make_torus(24, 16, 1, &r);
    mesh_roundtrip(&s, 16, "scrambled torus", 1);
    report_rate(&s, 16, "scrambled torus");

    /* odd inputs: empty, isolated vertices, a fan with degenerate triangles, a flat mesh */
    mesh empty = {0, 0, NULL, NULL};
    mesh_roundtrip(&empty, 10, "empty", 0);
    double lone_pos[6] = {1, 2, 3, 1, 2, 3};
    mesh lone = {2, 0, NULL, lone_pos};
    mesh_roundtrip(&lone, 10, "two equal isolated vertices", 1);
    enum { FAN = 200 };
    uint32_t fan_faces[3 * FAN];
    double fan_pos[3 * (FAN + 1)];
    for (int i = 0; i < FAN; i++) {
        fan_faces[3 * i] = 0;
        fan_faces[3 * i + 1] = (uint32_t)(1 + i);
        fan_faces[3 * i + 2] = (uint32_t)(i % 7 == 3 ? 1 + i : 1 + (i + 1) % FAN);
    }
    for (int i = 0; i <= FAN; i++) {
        fan_pos[3 * i] = i ? cos(i * 0.0314) : 0;
        fan_pos[3 * i + 1] = i ? sin(i * 0.0314) : 0;
        fan_pos[3 * i + 2] = 0; /* flat: a zero-extent axis */
    }
    mesh fan = {FAN + 1, FAN, fan_faces, fan_pos};
    mesh_roundtrip(&fan, 14, "degenerate fan", 1);

    /* bad inputs are refused */
    sac_writer w;
    sac__writer_init(&w, NULL);
    t.faces[7] = (uint32_t)t.nverts;
    CHECK(sac__mesh_encode(NULL, &msg, t.nverts, t.ntris, t.faces, t.pos, 12, &w, NULL) == SAC_ERROR_BAD_MESH,
          "index out of range");
    t.faces[7] = 0;
    t.pos[5] = NAN;
    CHECK(sac__mesh_encode(NULL, &msg, t.nverts, t.ntris, t.faces, t.pos, 12, &w, NULL) == SAC_ERROR_BAD_MESH,
          "NaN position");
    t.pos[5] = -1e308;
    t.pos[8] = 1e308;
    CHECK(sac__mesh_encode(NULL, &msg, t.nverts, t.ntris, t.faces, t.pos, 12, &w, NULL) == SAC_ERROR_BAD_MESH,
          "box extent overflows");
    t.pos[5] = t.pos[8] = 0;
    CHECK(w.size == 0, "nothing appended on failure");
    CHECK(sac__mesh_encode(NULL, &msg, t.nverts, t.ntris, t.faces, t.pos, 0, &w, NULL) == SAC_ERROR_INVALID_ARGUMENT &&
              sac__mesh_encode(NULL, &msg, t.nverts, t.ntris, t.faces, t.pos, 31, &w, NULL) ==
                  SAC_ERROR_INVALID_ARGUMENT,
          "bits out of range");
    /* a header with a bad bit count or box is refused with a message */
    uint8_t hdr[64] = {0};
    hdr[0] = 31;
    sac_reader in;
    sac__reader_init(&in, hdr, sizeof hdr);
    CHECK(sac__mesh_decode(NULL, &msg, &in, t.nverts, t.ntris, t.faces, t.pos) == SAC_ERROR_CORRUPT_STREAM,
          "bits 31 in stream");
    hdr[0] = 12;
    double nan = NAN;
    memcpy(hdr + 1, &nan, 8);
    sac__reader_init(&in, hdr, sizeof hdr);
    CHECK(sac__mesh_decode(NULL, &msg, &in, t.nverts, t.ntris, t.faces, t.pos) == SAC_ERROR_CORRUPT_STREAM,
          "NaN box in stream: %s", msg.text);
    double wide[2] = {-1e308, 1e308};
    memcpy(hdr + 1, &wide[0], 8);
    memcpy(hdr + 25, &wide[1], 8);
    sac__reader_init(&in, hdr, sizeof hdr);
    CHECK(sac__mesh_decode(NULL, &msg, &in, t.nverts, t.ntris, t.faces, t.pos) == SAC_ERROR_CORRUPT_STREAM,
          "overflowing box in stream");
    sac__reader_init(&in, hdr, 30);
    CHECK(sac__mesh_decode(NULL, &msg, &in, t.nverts, t.ntris, t.faces, t.pos) == SAC_ERROR_TRUNCATED_STREAM,
          "short header");
    sac__writer_free(&w);

    /* random payloads behind a valid header: any error, never a crash or a hang */
    int refused = 0;
    for (int trial = 0; trial < 200; trial++) {
        uint8_t junk[600];
        double box[6] = {-1, -1, -1, 1, 1, 1};
        junk[0] = 12;
        memcpy(junk + 1, box, sizeof box);
        for (size_t i = 49; i < sizeof junk; i++) junk[i] = (uint8_t)rng_next(&r);
        if (trial % 2) memset(junk + 49, trial % 4 == 1 ? 0x00 : 0xFF, 40); /* long runs */
        sac__reader_init(&in, junk, sizeof junk);
        sac_error err = sac__mesh_decode(NULL, &msg, &in, 50, 300, t.faces, t.pos);
        refused += err != SAC_OK;
        CHECK(err == SAC_OK || err == SAC_ERROR_CORRUPT_STREAM || err == SAC_ERROR_TRUNCATED_STREAM, "junk %d", err);
    }
    printf("meshcoder: 200 random payloads: %d refused\n", refused);

    /* out of memory at each allocation fails cleanly (ASan/valgrind: no leak) */
    int oom_ok = 1;
    for (int n = 0; n < 8; n++) {
        budget b = {n};
        sac_allocator a = {budget_alloc, budget_free, &b};
        sac__writer_init(&w, &a);
        sac_error err = sac__mesh_encode(&a, &msg, t.nverts, t.ntris, t.faces, t.pos, 12, &w, NULL);
        oom_ok &= err == SAC_ERROR_OUT_OF_MEMORY || (err == SAC_OK && n >= 4);
        sac__writer_free(&w);
    }
    CHECK(oom_ok, "out-of-memory paths");
    mesh_free(&t);
    mesh_free(&s);

    if (raw_path) {
        FILE *f = fopen(raw_path, "rb");
        uint64_t nv = 0, nt = 0;
        CHECK(f && fread(&nv, 8, 1, f) == 1 && fread(&nt, 8, 1, f) == 1, "cannot read %s", raw_path);
        if (f && nv && nt && nv < (1u << 28) && nt < (1u << 28)) {
            mesh h = {(size_t)nv, (size_t)nt, malloc(nt * 12), malloc(nv * 24)};
            CHECK(fread(h.faces, 12, nt, f) == nt && fread(h.pos, 24, nv, f) == nv, "short file %s", raw_path);
            unsigned bl[] = {12, 16, 20};
            for (int i = 0; i < 3; i++) report_rate(&h, bl[i], raw_path);
            mesh_roundtrip(&h, 12, raw_path, 0);
            mesh_free(&h);
        }
        if (f) fclose(f);
    }
}

int main(int argc, char **argv)
{
    int print_golden = argc > 1 && strcmp(argv[1], "--print-golden") == 0;
    test_crc32();
    test_bytes();
    test_rangecoder(print_golden);
    test_symbols();
    test_quantize();
    test_mesh_golden(print_golden);
    test_meshcoder(argc > 1 && !print_golden ? argv[1] : NULL);
    printf("%s: %d failure(s)\n", failures ? "FAILED" : "ok", failures);
    return failures != 0;
}
