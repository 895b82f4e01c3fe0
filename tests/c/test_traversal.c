/* test_traversal.c - the traversal connectivity coder (coding/mesh_traversal.h): round trips
 * on awkward triangle lists, the rate on manifolds against the order-keeping coder, and
 * hostile streams.
 *
 * Usage: test_traversal [faces.raw ...]. Each optional file holds a real mesh to measure
 * (little-endian u64 nverts, u64 ntris, ntris x 3 u32 faces); tools that write it from an
 * .npz live outside the test. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "common/alloc.h"
#include "common/bytes.h"
#include "common/error.h"
#include "coding/mesh_connectivity.h"
#include "coding/mesh_traversal.h"
#include "coding/rangecoder.h"
#include "mesh/reorder.h"
#include "test_rng.h"


typedef struct mesh {
    size_t nverts, ntris, cap;
    uint32_t *faces;
} mesh;

static void add_tri(mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (m->ntris == m->cap) {
        m->cap = m->cap ? 2 * m->cap : 64;
        m->faces = realloc(m->faces, m->cap * 3 * sizeof *m->faces);
    }
    uint32_t *f = m->faces + 3 * m->ntris++;
    f[0] = a, f[1] = b, f[2] = c;
}

/* nu x nv vertex grid; wrap_u / wrap_v close it into a cylinder or a torus */
static mesh grid(size_t nu, size_t nv, int wrap_u, int wrap_v)
{
    mesh m = {0};
    m.nverts = nu * nv;
    size_t iu = wrap_u ? nu : nu - 1, iv = wrap_v ? nv : nv - 1;
    for (size_t i = 0; i < iu; i++)
        for (size_t j = 0; j < iv; j++) {
            uint32_t v00 = (uint32_t)(i * nv + j), v10 = (uint32_t)(((i + 1) % nu) * nv + j);
            uint32_t v01 = (uint32_t)(i * nv + (j + 1) % nv), v11 = (uint32_t)(((i + 1) % nu) * nv + (j + 1) % nv);
            add_tri(&m, v00, v10, v11);
            add_tri(&m, v00, v11, v01);
        }
    return m;
}

/* UV sphere: nu longitudes, nr rings of vertices between the two poles (closed genus 0) */
static mesh uv_sphere(size_t nu, size_t nr)
{
    mesh m = {0};
    m.nverts = nu * nr + 2;
    uint32_t north = (uint32_t)(nu * nr), south = north + 1;
    for (size_t i = 0; i < nu; i++) {
        uint32_t i1 = (uint32_t)((i + 1) % nu);
        add_tri(&m, north, (uint32_t)i, i1);
        for (size_t r = 0; r + 1 < nr; r++) {
            uint32_t a = (uint32_t)(r * nu + i), b = (uint32_t)((r + 1) * nu + i);
            uint32_t c = (uint32_t)(r * nu + i1), d = (uint32_t)((r + 1) * nu + i1);
            add_tri(&m, a, b, d);
            add_tri(&m, a, d, c);
        }
        add_tri(&m, (uint32_t)((nr - 1) * nu + i), south, (uint32_t)((nr - 1) * nu + i1));
    }
    return m;
}

/* icosahedron subdivided levels times (closed genus 0, valences 5 and 6) */
static mesh icosphere(int levels)
{
    static const uint32_t ico[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                        {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                        {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                        {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    mesh m = {0};
    m.nverts = 12;
    for (int i = 0; i < 20; i++) add_tri(&m, ico[i][0], ico[i][1], ico[i][2]);
    for (int l = 0; l < levels; l++) {
        /* midpoints by a (min, max) -> id table over the old vertex pairs */
        size_t nv = m.nverts;
        uint32_t *mid = malloc(nv * nv * sizeof *mid);
        for (size_t i = 0; i < nv * nv; i++) mid[i] = UINT32_MAX;
        mesh n = {0};
        for (size_t t = 0; t < m.ntris; t++) {
            uint32_t *f = m.faces + 3 * t, e[3];
            for (int k = 0; k < 3; k++) {
                uint32_t a = f[k], b = f[(k + 1) % 3], lo = a < b ? a : b, hi = a ^ b ^ lo;
                if (mid[lo * nv + hi] == UINT32_MAX) mid[lo * nv + hi] = (uint32_t)m.nverts++;
                e[k] = mid[lo * nv + hi];
            }
            add_tri(&n, f[0], e[0], e[2]);
            add_tri(&n, f[1], e[1], e[0]);
            add_tri(&n, f[2], e[2], e[1]);
            add_tri(&n, e[0], e[1], e[2]);
        }
        free(mid);
        free(m.faces);
        n.nverts = m.nverts;
        m = n;
    }
    return m;
}

static void permute_vertices(mesh *m, rng *r)
{
    uint32_t *perm = malloc((m->nverts + 1) * sizeof *perm);
    for (size_t i = 0; i < m->nverts; i++) perm[i] = (uint32_t)i;
    for (size_t i = m->nverts; i > 1; i--) {
        size_t j = rng_next(r) % i;
        uint32_t t = perm[i - 1];
        perm[i - 1] = perm[j];
        perm[j] = t;
    }
    for (size_t j = 0; j < 3 * m->ntris; j++) m->faces[j] = perm[m->faces[j]];
    free(perm);
}

static void shuffle_faces(mesh *m, rng *r)
{
    for (size_t t = m->ntris; t > 1; t--) {
        size_t j = rng_next(r) % t;
        for (int c = 0; c < 3; c++) {
            uint32_t x = m->faces[3 * (t - 1) + c];
            m->faces[3 * (t - 1) + c] = m->faces[3 * j + c];
            m->faces[3 * j + c] = x;
        }
        int rot = (int)(rng_next(r) % 3); /* and rotate each face */
        uint32_t *f = m->faces + 3 * (t - 1), a = f[0], b = f[1], c = f[2];
        if (rot == 1) f[0] = b, f[1] = c, f[2] = a;
        if (rot == 2) f[0] = c, f[1] = a, f[2] = b;
    }
}

/* ---- face multisets up to rotation */
static void canon(uint32_t *f) /* rotate the smallest index first (orientation kept) */
{
    while (f[0] > f[1] || f[0] > f[2]) {
        uint32_t t = f[0];
        f[0] = f[1], f[1] = f[2], f[2] = t;
    }
}

static int tri_cmp(const void *pa, const void *pb)
{
    const uint32_t *a = pa, *b = pb;
    for (int k = 0; k < 3; k++)
        if (a[k] != b[k]) return a[k] < b[k] ? -1 : 1;
    return 0;
}

static int valid_faces(const uint32_t *f, size_t ntris, size_t nverts)
{
    for (size_t t = 0; t < ntris; t++) {
        const uint32_t *g = f + 3 * t;
        if (g[0] >= nverts || g[1] >= nverts || g[2] >= nverts || g[0] == g[1] || g[1] == g[2] || g[0] == g[2])
            return 0;
    }
    return 1;
}

typedef struct coded {
    uint8_t *data;
    size_t size;
    uint32_t *faces_out, *newid;
} coded;

static coded encode(const mesh *m)
{
    coded c = {0};
    sac_writer w;
    sac_rc_encoder e;
    sac_message msg;
    sac__writer_init(&w, NULL);
    sac__rc_enc_init(&e, &w);
    c.faces_out = malloc((3 * m->ntris + 1) * sizeof *c.faces_out);
    c.newid = malloc((m->nverts + 1) * sizeof *c.newid);
    sac_error err = sac__traversal_encode(NULL, &msg, &e, m->nverts, m->ntris, m->faces, c.faces_out, c.newid);
    CHECK(err == SAC_OK, "encode: %s", msg.text);
    sac__rc_enc_finish(&e);
    CHECK(sac__writer_error(&w) == SAC_OK, "writer");
    c.data = sac__writer_release(&w, &c.size);
    return c;
}

static void coded_free(coded *c)
{
    sac__free(NULL, c->data);
    free(c->faces_out);
    free(c->newid);
}

/* Decodes data[0..size); returns the error (faces filled on SAC_OK). */
static sac_error decode(const uint8_t *data, size_t size, size_t nverts, size_t ntris, uint32_t *faces,
                        sac_message *msg)
{
    sac_reader in;
    sac_rc_decoder d;
    sac__reader_init(&in, data, size);
    sac__rc_dec_init(&d, &in);
    sac_error err = sac__traversal_decode(NULL, msg, &d, nverts, ntris, faces);
    if (err == SAC_OK) err = sac__rc_dec_status(&d);
    return err;
}

/* Encode, check the invariant, decode; returns the stream size in bytes. */
static size_t roundtrip(const mesh *m, const char *name)
{
    coded c = encode(m);
    /* newid: a permutation; vertices in no face last, in input order */
    uint8_t *seen = calloc(m->nverts + 1, 1), *used = calloc(m->nverts + 1, 1);
    int perm_ok = 1;
    for (size_t v = 0; v < m->nverts; v++) {
        if (c.newid[v] >= m->nverts || seen[c.newid[v]]) perm_ok = 0;
        else seen[c.newid[v]] = 1;
    }
    CHECK(perm_ok, "%s: newid is not a permutation", name);
    size_t nused = 0;
    for (size_t j = 0; j < 3 * m->ntris; j++) used[m->faces[j]] = 1;
    for (size_t v = 0; v < m->nverts; v++) nused += used[v];
    uint32_t expect = (uint32_t)nused;
    int unused_ok = 1;
    for (size_t v = 0; v < m->nverts && perm_ok; v++) {
        if (used[v] && c.newid[v] >= nused) unused_ok = 0;
        if (!used[v] && c.newid[v] != expect++) unused_ok = 0;
    }
    CHECK(unused_ok, "%s: unused vertices not last in input order", name);
    /* faces_out == the input renumbered, rotated, as a multiset */
    if (perm_ok && m->ntris) {
        uint32_t *a = malloc(3 * m->ntris * sizeof *a), *b = malloc(3 * m->ntris * sizeof *b);
        for (size_t j = 0; j < 3 * m->ntris; j++) a[j] = c.newid[m->faces[j]];
        memcpy(b, c.faces_out, 3 * m->ntris * sizeof *b);
        for (size_t t = 0; t < m->ntris; t++) canon(a + 3 * t), canon(b + 3 * t);
        qsort(a, m->ntris, 3 * sizeof *a, tri_cmp);
        qsort(b, m->ntris, 3 * sizeof *b, tri_cmp);
        CHECK(memcmp(a, b, 3 * m->ntris * sizeof *a) == 0, "%s: faces_out is not the input renumbered", name);
        free(a);
        free(b);
    }
    /* the decoder rebuilds faces_out exactly */
    uint32_t *dec = malloc((3 * m->ntris + 1) * sizeof *dec);
    sac_message msg;
    sac_error err = decode(c.data, c.size, m->nverts, m->ntris, dec, &msg);
    CHECK(err == SAC_OK, "%s: decode: %s", name, err ? msg.text : "");
    CHECK(err || !m->ntris || memcmp(dec, c.faces_out, 3 * m->ntris * sizeof *dec) == 0, "%s: decoded faces differ",
          name);
    size_t size = c.size;
    free(dec);
    free(seen);
    free(used);
    coded_free(&c);
    return size;
}

/* Decodes a damaged stream (copy: len bytes, freed here): the only acceptable outcomes are a
 * stream error or valid faces. what and i name the case in a failure. */
static sac_error decode_damaged(const mesh *m, const char *name, const char *what, size_t i, uint8_t *copy,
                                size_t len, uint32_t *dec)
{
    sac_message msg;
    sac_error err = decode(copy, len, m->nverts, m->ntris, dec, &msg);
    CHECK(err == SAC_OK || err == SAC_ERROR_TRUNCATED_STREAM || err == SAC_ERROR_CORRUPT_STREAM, "%s: %s %zu: %d",
          name, what, i, err);
    CHECK(err || valid_faces(dec, m->ntris, m->nverts), "%s: %s %zu: invalid faces", name, what, i);
    free(copy);
    return err;
}

/* Prefixes, tries random byte strings and tries bit-flipped copies: an error or valid
 * faces, never a crash. */
static void hostile(const mesh *m, const char *name, int tries)
{
    coded c = encode(m);
    uint32_t *dec = malloc((3 * m->ntris + 1) * sizeof *dec);
    int trunc = 0, corrupt = 0, ok = 0;
    for (size_t len = 0; len < c.size; len++) {
        uint8_t *copy = malloc(len ? len : 1);
        memcpy(copy, c.data, len);
        sac_error err = decode_damaged(m, name, "prefix", len, copy, len, dec);
        trunc += err == SAC_ERROR_TRUNCATED_STREAM;
        corrupt += err == SAC_ERROR_CORRUPT_STREAM;
        ok += err == SAC_OK;
    }
    printf("traversal: %s: %zu prefixes: %d truncated, %d corrupt, %d ok\n", name, c.size, trunc, corrupt, ok);
    rng r = {1234};
    int flagged = 0;
    for (int t = 0; t < tries; t++) {
        size_t len = 1 + rng_next(&r) % (2 * c.size + 8);
        uint8_t *copy = malloc(len);
        for (size_t i = 0; i < len; i++) copy[i] = (uint8_t)rng_next(&r);
        flagged += decode_damaged(m, name, "random string", (size_t)t, copy, len, dec) != SAC_OK;
    }
    printf("traversal: %s: %d random streams, %d flagged\n", name, tries, flagged);
    flagged = 0;
    for (int t = 0; t < tries && c.size; t++) {
        uint8_t *copy = malloc(c.size);
        memcpy(copy, c.data, c.size);
        int nflip = 1 + (int)(rng_next(&r) % 3);
        for (int i = 0; i < nflip; i++) copy[rng_next(&r) % c.size] ^= (uint8_t)(1u << (rng_next(&r) % 8));
        flagged += decode_damaged(m, name, "bit-flipped copy", (size_t)t, copy, c.size, dec) != SAC_OK;
    }
    printf("traversal: %s: %d damaged copies, %d flagged\n", name, tries, flagged);
    free(dec);
    coded_free(&c);
}

/* Bits per vertex of the order-keeping coder on the mesh in traversal order. */
static double old_coder_bpv(const mesh *m)
{
    uint32_t *f = malloc((3 * m->ntris + 1) * sizeof *f), *id = malloc((m->nverts + 1) * sizeof *id);
    sac_message msg;
    CHECK(sac__mesh_traversal_order(NULL, &msg, m->nverts, m->ntris, m->faces, f, id) == SAC_OK, "reorder");
    sac_writer w;
    sac_rc_encoder e;
    sac__writer_init(&w, NULL);
    sac__rc_enc_init(&e, &w);
    CHECK(sac__connectivity_encode(NULL, &msg, &e, m->nverts, m->ntris, f) == SAC_OK, "connectivity");
    sac__rc_enc_finish(&e);
    double bpv = 8.0 * (double)w.size / (double)m->nverts;
    sac__writer_free(&w);
    free(f);
    free(id);
    return bpv;
}

/* Round trip, rate against the old coder; bound: the largest b/v accepted (0: none). */
static void rate(const mesh *m, const char *name, double bound)
{
    size_t bytes = roundtrip(m, name);
    double bpv = 8.0 * (double)bytes / (double)m->nverts, old = old_coder_bpv(m);
    printf("traversal: %s: %zu v, %zu t: %zu bytes, %.3f b/v (order-keeping coder in traversal order: %.3f b/v)\n",
           name, m->nverts, m->ntris, bytes, bpv, old);
    if (bound > 0) {
        CHECK(bpv < bound, "%s: %.3f b/v, bound %.2f", name, bpv, bound);
        CHECK(bpv < old, "%s: %.3f b/v, not below the order-keeping coder's %.3f", name, bpv, old);
    }
}

static void measure_file(const char *path)
{
    FILE *fp = fopen(path, "rb");
    CHECK(fp != NULL, "cannot open %s", path);
    if (!fp) return;
    uint64_t hdr[2];
    mesh m = {0};
    if (fread(hdr, sizeof hdr, 1, fp) == 1) {
        m.nverts = (size_t)hdr[0];
        m.ntris = m.cap = (size_t)hdr[1];
        m.faces = malloc((3 * m.ntris + 1) * sizeof *m.faces);
        CHECK(fread(m.faces, sizeof *m.faces, 3 * m.ntris, fp) == 3 * m.ntris, "%s: short file", path);
        rate(&m, path, 0);
    }
    fclose(fp);
    free(m.faces);
}

int main(int argc, char **argv)
{
    rng r = {42};

    /* rates on manifolds; bounds about 1.5-4x the measured 0.12, 0.15, 0.37, 0.43, 0.56 b/v
     * (the order-keeping coder: about 4.4-5.4) */
    mesh ico = icosphere(4);
    rate(&ico, "icosphere 4", 0.5);
    hostile(&ico, "icosphere 4", 2000);
    mesh uv = uv_sphere(48, 31);
    rate(&uv, "uv sphere", 0.5);
    mesh g64 = grid(64, 64, 0, 0);
    rate(&g64, "grid 64x64", 0.8);
    mesh g64s = grid(64, 64, 0, 0);
    permute_vertices(&g64s, &r);
    shuffle_faces(&g64s, &r);
    rate(&g64s, "grid 64x64 permuted, shuffled", 0.8);
    mesh torus = grid(40, 24, 1, 1);
    permute_vertices(&torus, &r);
    shuffle_faces(&torus, &r);
    rate(&torus, "torus", 1.0);

    /* awkward triangle lists: lossless up to renumbering */
    mesh two = grid(8, 8, 0, 0);
    mesh other = uv_sphere(8, 5);
    for (size_t t = 0; t < other.ntris; t++)
        add_tri(&two, (uint32_t)two.nverts + other.faces[3 * t], (uint32_t)two.nverts + other.faces[3 * t + 1],
                (uint32_t)two.nverts + other.faces[3 * t + 2]);
    two.nverts += other.nverts;
    shuffle_faces(&two, &r);
    roundtrip(&two, "two components");
    hostile(&two, "two components", 2000);

    mesh iso = grid(6, 6, 0, 0);
    /* vertices 36..44 unused, and the grid's ids moved up so some unused ones come first */
    for (size_t j = 0; j < 3 * iso.ntris; j++) iso.faces[j] += 5;
    iso.nverts += 5 + 4;
    roundtrip(&iso, "isolated vertices");

    mesh nm = grid(6, 6, 0, 0);
    add_tri(&nm, 0, 7, (uint32_t)nm.nverts); /* a third face on edge 0-7 (either direction) */
    add_tri(&nm, 7, 0, (uint32_t)nm.nverts + 1);
    add_tri(&nm, 0, 7, (uint32_t)nm.nverts + 2);
    nm.nverts += 3;
    shuffle_faces(&nm, &r);
    roundtrip(&nm, "non-manifold edge");
    hostile(&nm, "non-manifold edge", 2000);

    mesh flip = grid(6, 6, 0, 0);
    for (size_t t = 5; t < flip.ntris; t += 7) {
        uint32_t x = flip.faces[3 * t];
        flip.faces[3 * t] = flip.faces[3 * t + 1];
        flip.faces[3 * t + 1] = x;
    }
    roundtrip(&flip, "flipped faces");

    mesh bowtie = {0};
    bowtie.nverts = 9;
    for (uint32_t k = 0; k < 4; k++) add_tri(&bowtie, 0, 1 + k, 2 + k); /* fan 0; 1..5 */
    for (uint32_t k = 0; k < 2; k++) add_tri(&bowtie, 0, 6 + k, 7 + k); /* fan 0; 6..8 */
    roundtrip(&bowtie, "bowtie");

    mesh dup = {0}; /* a duplicated face, a pillow (both orientations) and a lone fan */
    dup.nverts = 7;
    add_tri(&dup, 0, 1, 2);
    add_tri(&dup, 0, 1, 2);
    add_tri(&dup, 1, 0, 2);
    add_tri(&dup, 3, 4, 5);
    add_tri(&dup, 4, 3, 5);
    add_tri(&dup, 6, 2, 4);
    roundtrip(&dup, "duplicates and pillows");
    hostile(&dup, "duplicates and pillows", 2000);

    mesh one = {0};
    one.nverts = 3;
    add_tri(&one, 2, 0, 1);
    roundtrip(&one, "single triangle");
    hostile(&one, "single triangle", 2000);

    mesh none = {0};
    none.nverts = 4;
    roundtrip(&none, "zero triangles");
    none.nverts = 0;
    roundtrip(&none, "zero triangles, zero vertices");

    /* random triangle soup: every kind of awkwardness at once */
    mesh soup = {0};
    soup.nverts = 60;
    for (int t = 0; t < 300; t++) {
        uint32_t a = (uint32_t)(rng_next(&r) % 60), b = (uint32_t)(rng_next(&r) % 60), c = (uint32_t)(rng_next(&r) % 60);
        if (a != b && b != c && a != c) add_tri(&soup, a, b, c);
    }
    roundtrip(&soup, "random soup");
    hostile(&soup, "random soup", 2000);

    /* a hostile fan: one vertex in every face */
    mesh fan = {0};
    fan.nverts = 20002;
    for (uint32_t k = 0; k < 20000; k++) add_tri(&fan, 0, 1 + k, 2 + k);
    shuffle_faces(&fan, &r);
    roundtrip(&fan, "big fan");
    hostile(&fan, "big fan", 200);

    for (int i = 1; i < argc; i++) measure_file(argv[i]);

    mesh all[] = {ico, uv, g64, g64s, torus, two, other, iso, nm, flip, bowtie, dup, one, soup, fan};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) free(all[i].faces);
    if (failures) printf("%d failures\n", failures);
    return failures != 0;
}
