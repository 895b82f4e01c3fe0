/* test_face_order.c - the face order coder (coding/face_order.h, format 1.5): exact round
 * trips of permuted and rotated triangle lists (awkward ones included), its rate on orders
 * that follow the surface against a random order, every prefix of a stream and damaged
 * streams (an error or a valid face order, never more), and the encoder's refusal of faces
 * that are not a permutation of the known ones. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "common/bytes.h"
#include "common/error.h"
#include "coding/face_order.h"
#include "coding/rangecoder.h"
#include "test_rng.h"

typedef struct mesh {
    size_t nverts, ntris;
    uint32_t *faces;
} mesh;

/* nu x nv grid, row by row, each quad split in two: the order meshes are usually written in */
static mesh grid(size_t nu, size_t nv)
{
    mesh m = {nu * nv, 2 * (nu - 1) * (nv - 1), NULL};
    m.faces = malloc(3 * m.ntris * sizeof *m.faces);
    uint32_t *f = m.faces;
    for (size_t i = 0; i + 1 < nu; i++)
        for (size_t j = 0; j + 1 < nv; j++) {
            uint32_t a = (uint32_t)(i * nv + j), b = a + 1, c = a + (uint32_t)nv, d = c + 1;
            f[0] = a, f[1] = c, f[2] = d, f[3] = a, f[4] = d, f[5] = b;
            f += 6;
        }
    return m;
}

/* grid plus a non-manifold edge, a duplicate face, its flipped copy, a bowtie and a lone triangle */
static mesh awkward(void)
{
    mesh g = grid(6, 7);
    const uint32_t n = (uint32_t)g.nverts, a = g.faces[0], b = g.faces[1], c = g.faces[2];
    const uint32_t extra[][3] = {{a, b, n}, {b, a, n + 1}, {a, b, c}, {c, b, a}, {n + 2, n + 3, a}, {n + 4, n + 5, a}, {n + 6, n + 7, n + 8}};
    const size_t k = sizeof extra / sizeof extra[0];
    g.faces = realloc(g.faces, 3 * (g.ntris + k) * sizeof *g.faces);
    memcpy(g.faces + 3 * g.ntris, extra, sizeof extra);
    g.ntris += k;
    g.nverts = n + 10; /* one vertex in no face */
    return g;
}

/* a copy with the faces shuffled (if shuffle) and each rotated at random */
static uint32_t *scramble(const mesh *m, rng *r, int shuffle)
{
    uint32_t *f = malloc(3 * m->ntris * sizeof *f);
    memcpy(f, m->faces, 3 * m->ntris * sizeof *f);
    for (size_t t = m->ntris; shuffle && t > 1; t--) {
        size_t j = rng_next(r) % t;
        for (int k = 0; k < 3; k++) {
            uint32_t x = f[3 * (t - 1) + (size_t)k];
            f[3 * (t - 1) + (size_t)k] = f[3 * j + (size_t)k];
            f[3 * j + (size_t)k] = x;
        }
    }
    for (size_t t = 0; t < m->ntris; t++) {
        int rot = (int)(rng_next(r) % 3);
        uint32_t x[3] = {f[3 * t], f[3 * t + 1], f[3 * t + 2]};
        for (int k = 0; k < 3; k++) f[3 * t + (size_t)k] = x[(k + rot) % 3];
    }
    return f;
}

static void canon(uint32_t *f) /* the smallest index first, orientation kept */
{
    while (f[0] > f[1] || f[0] > f[2]) {
        uint32_t x = f[0];
        f[0] = f[1], f[1] = f[2], f[2] = x;
    }
}

static int tri_cmp(const void *pa, const void *pb)
{
    const uint32_t *a = pa, *b = pb;
    for (int k = 0; k < 3; k++)
        if (a[k] != b[k]) return a[k] < b[k] ? -1 : 1;
    return 0;
}

/* faces is known's faces in some order and rotation */
static int same_faces(const uint32_t *faces, const uint32_t *known, size_t ntris)
{
    uint32_t *a = malloc(3 * ntris * sizeof *a), *b = malloc(3 * ntris * sizeof *b);
    memcpy(a, faces, 3 * ntris * sizeof *a);
    memcpy(b, known, 3 * ntris * sizeof *b);
    for (size_t t = 0; t < ntris; t++) canon(a + 3 * t), canon(b + 3 * t);
    qsort(a, ntris, 3 * sizeof *a, tri_cmp);
    qsort(b, ntris, 3 * sizeof *b, tri_cmp);
    int same = memcmp(a, b, 3 * ntris * sizeof *a) == 0;
    free(a);
    free(b);
    return same;
}

typedef struct coded {
    uint8_t *data;
    size_t size;
} coded;

static coded encode(const mesh *m, const uint32_t *known, const uint32_t *faces, sac_error *err)
{
    sac_writer w;
    sac__writer_init(&w, NULL);
    sac_rc_encoder e;
    sac__rc_enc_init(&e, &w);
    sac_message msg;
    msg.text[0] = 0;
    *err = sac__face_order_encode(NULL, &msg, &e, m->nverts, m->ntris, known, faces);
    sac__rc_enc_finish(&e);
    coded c = {malloc(w.size + 1), w.size};
    memcpy(c.data, w.data, w.size);
    sac__writer_free(&w);
    return c;
}

static sac_error decode(const mesh *m, const uint32_t *known, const uint8_t *data, size_t size, uint32_t *out)
{
    sac_reader r;
    sac__reader_init(&r, data, size);
    sac_rc_decoder d;
    sac__rc_dec_init(&d, &r);
    sac_message msg;
    msg.text[0] = 0;
    sac_error err = sac__face_order_decode(NULL, &msg, &d, m->nverts, m->ntris, known, out);
    if (err == SAC_OK) err = sac__rc_dec_status(&d);
    return err;
}

/* Round trip of faces against known; returns the bits per vertex. */
static double roundtrip(const mesh *m, const uint32_t *known, const uint32_t *faces, const char *name)
{
    sac_error err;
    coded c = encode(m, known, faces, &err);
    CHECK(err == SAC_OK, "%s: encode: %d", name, err);
    uint32_t *out = calloc(3 * m->ntris, sizeof *out);
    err = decode(m, known, c.data, c.size, out);
    CHECK(err == SAC_OK, "%s: decode: %d", name, err);
    CHECK(memcmp(out, faces, 3 * m->ntris * sizeof *out) == 0, "%s: decoded faces differ (order or rotation)", name);
    free(out);
    free(c.data);
    return 8.0 * (double)c.size / (double)m->nverts;
}

/* Every prefix, and damaged copies: an error, or a valid order of the known faces. */
static void hostile(const mesh *m, const uint32_t *known, const uint32_t *faces, const char *name)
{
    sac_error err;
    coded c = encode(m, known, faces, &err);
    uint32_t *out = calloc(3 * m->ntris, sizeof *out);
    uint8_t *copy = malloc(c.size + 64);
    for (size_t len = 0; len < c.size; len++) {
        memcpy(copy, c.data, len);
        err = decode(m, known, copy, len, out);
        CHECK(err == SAC_OK || err == SAC_ERROR_TRUNCATED_STREAM || err == SAC_ERROR_CORRUPT_STREAM, "%s: prefix %zu: %d",
              name, len, err);
        CHECK(err != SAC_OK || same_faces(out, known, m->ntris), "%s: prefix %zu decodes to other faces", name, len);
    }
    rng r = {99};
    for (int i = 0; i < 400; i++) {
        size_t len = i < 200 ? c.size : 1 + rng_next(&r) % (c.size + 32);
        if (i < 200) {
            memcpy(copy, c.data, c.size);
            copy[rng_next(&r) % c.size] ^= (uint8_t)(1u << (rng_next(&r) % 8));
        } else {
            for (size_t j = 0; j < len; j++) copy[j] = (uint8_t)rng_next(&r);
        }
        err = decode(m, known, copy, len, out);
        CHECK(err == SAC_OK || err == SAC_ERROR_TRUNCATED_STREAM || err == SAC_ERROR_CORRUPT_STREAM, "%s: damaged %d: %d",
              name, i, err);
        CHECK(err != SAC_OK || same_faces(out, known, m->ntris), "%s: damaged %d decodes to other faces", name, i);
    }
    free(copy);
    free(out);
    free(c.data);
}

int main(void)
{
    rng r = {7};
    mesh g = grid(40, 50), w = awkward();
    uint32_t *known = scramble(&g, &r, 1), *rows = g.faces, *random = scramble(&g, &r, 1);
    /* the input's own order: a strip of quads per row costs a few bits per vertex; a random
     * order and rotation cannot cost less than (log2(ntris!) + ntris log2 3) / nverts, 23 bits
     * per vertex here (measured: 0.27 and 25.8) */
    double bpv_rows = roundtrip(&g, known, rows, "grid in rows");
    double bpv_random = roundtrip(&g, known, random, "grid in random order");
    printf("grid 40 x 50: %.2f bits per vertex in rows, %.2f in a random order\n", bpv_rows, bpv_random);
    CHECK(bpv_rows < 4.0, "rows: %.2f bits per vertex", bpv_rows);
    CHECK(bpv_random > 23.0 && bpv_random < 28.0, "random order: %.2f bits per vertex", bpv_random);
    /* the known faces in the input's own order too (the identity permutation) */
    roundtrip(&g, rows, rows, "grid against itself");

    uint32_t *wk = scramble(&w, &r, 1), *wf = scramble(&w, &r, 1), *wr = scramble(&w, &r, 0);
    roundtrip(&w, wk, wf, "awkward, shuffled");
    roundtrip(&w, wk, wr, "awkward, rotated only");
    hostile(&w, wk, wf, "awkward");
    mesh small = grid(5, 6);
    uint32_t *sk = scramble(&small, &r, 1);
    hostile(&small, sk, small.faces, "small grid");

    /* not a permutation of the known faces: the encoder refuses it */
    uint32_t *bad = malloc(3 * small.ntris * sizeof *bad);
    memcpy(bad, small.faces, 3 * small.ntris * sizeof *bad);
    uint32_t x = bad[3];
    bad[3] = bad[4], bad[4] = x; /* face 1 flipped */
    sac_error err;
    coded c = encode(&small, sk, bad, &err);
    CHECK(err == SAC_ERROR_INTERNAL, "a flipped face: %d", err);
    free(c.data);
    memcpy(bad, small.faces, 3 * small.ntris * sizeof *bad);
    memcpy(bad + 3, bad, 3 * sizeof *bad); /* face 0 twice, face 1 never */
    c = encode(&small, sk, bad, &err);
    CHECK(err == SAC_ERROR_INTERNAL, "a face twice: %d", err);
    free(c.data);

    free(bad), free(sk), free(small.faces), free(wk), free(wf), free(wr), free(w.faces);
    free(known), free(random), free(g.faces);
    if (!failures) printf("face_order: all checks passed\n");
    return failures != 0;
}
