/* fuzz_roundtrip.c - libFuzzer target: encode -> decode round trips of small animations
 * derived from the input bytes (cpu backend).
 *
 * The first bytes choose a mesh (a grid of up to 6 x 6 vertices, or a fan, open or
 * closed; optionally a second copy as another connected component, a non-manifold flap, a
 * repeated triangle, an isolated vertex), a scale (10^-32 .. 10^31), the frame count and
 * every encoder option (paper or predictive mode); the rest perturb the vertex positions
 * of each frame (up to a whole grid step, so triangles can collapse or flip). The encoder
 * may refuse the input only with SAC_ERROR_NUMERICAL or SAC_ERROR_BAD_MESH; when it
 * accepts it, the decoder must open the stream and give back exactly the encoder's reconstruction, bit for bit. */
#include <math.h>
#include <stdlib.h>

#include "fuzz_common.h"

typedef struct byte_source {
    const uint8_t *p;
    size_t left;
} byte_source;

static unsigned next_byte(byte_source *b)
{
    if (!b->left) return 0;
    b->left--;
    return *b->p++;
}

/* Builds faces; returns the vertex count. Vertex positions of the rest pose go to rest. */
static size_t build_mesh(byte_source *b, uint32_t *faces, size_t *ntris, double *rest)
{
    unsigned shape = next_byte(b), s1 = next_byte(b), s2 = next_byte(b);
    size_t n = 0, m = 0;
    if (shape & 1) { /* fan around vertex 0: k triangles, closed if s2 is odd */
        unsigned k = 3 + s1 % 10, closed = s2 & 1;
        unsigned rim = closed ? k : k + 1;
        rest[0] = rest[1] = rest[2] = 0;
        for (unsigned i = 0; i < rim; i++) {
            double a = 2 * 3.14159265358979 * i / (closed ? k : k + 0.5);
            rest[3 * (1 + i)] = cos(a);
            rest[3 * (1 + i) + 1] = sin(a);
            rest[3 * (1 + i) + 2] = 0.1 * (i % 2);
        }
        for (unsigned i = 0; i < k; i++) {
            faces[3 * m] = 0;
            faces[3 * m + 1] = 1 + i;
            faces[3 * m + 2] = 1 + (i + 1) % rim;
            m++;
        }
        n = 1 + rim;
    } else { /* gx x gy grid */
        unsigned gx = 2 + s1 % 5, gy = 2 + s2 % 5;
        for (unsigned y = 0; y < gy; y++)
            for (unsigned x = 0; x < gx; x++) {
                rest[3 * n] = (double)x / (gx - 1);
                rest[3 * n + 1] = (double)y / (gy - 1);
                rest[3 * n + 2] = 0;
                n++;
            }
        for (unsigned y = 0; y + 1 < gy; y++)
            for (unsigned x = 0; x + 1 < gx; x++) {
                uint32_t a = y * gx + x, c = a + gx;
                uint32_t f[6] = {a, a + 1, c + 1, a, c + 1, c};
                if (shape & 4) { /* the other diagonal */
                    f[2] = c;
                    f[3] = a + 1;
                }
                memcpy(faces + 3 * m, f, sizeof f);
                m += 2;
            }
    }
    if (shape & 2) { /* a second component: a shifted copy */
        for (size_t i = 0; i < 3 * m; i++) faces[3 * m + i] = faces[i] + (uint32_t)n;
        for (size_t i = 0; i < n; i++) {
            rest[3 * (n + i)] = rest[3 * i] + 2.5;
            rest[3 * (n + i) + 1] = rest[3 * i + 1];
            rest[3 * (n + i) + 2] = rest[3 * i + 2] + 0.5;
        }
        n *= 2;
        m *= 2;
    }
    if (shape & 8) { /* a non-manifold flap: a third triangle on edge (faces[0], faces[1]) */
        for (int k = 0; k < 3; k++) rest[3 * n + (size_t)k] = 0.5 * (rest[3 * faces[0] + (size_t)k] + rest[3 * faces[1] + (size_t)k]);
        rest[3 * n + 2] += 0.4;
        faces[3 * m] = faces[0];
        faces[3 * m + 1] = faces[1];
        faces[3 * m + 2] = (uint32_t)n;
        n++;
        m++;
    }
    if (shape & 16) { /* the first triangle twice */
        memcpy(faces + 3 * m, faces, 3 * sizeof *faces);
        m++;
    }
    if (shape & 32) { /* an isolated vertex, in no triangle */
        rest[3 * n] = -0.5;
        rest[3 * n + 1] = rest[3 * n + 2] = 0.25;
        n++;
    }
    *ntris = m;
    return n;
}

#define MAXV 74
#define MAXT 102
#define MAXF 5

static int face_cmp(const void *x, const void *y)
{
    const uint32_t *a = x, *b = y;
    for (int k = 0; k < 3; k++)
        if (a[k] != b[k]) return a[k] < b[k] ? -1 : 1;
    return 0;
}

/* Each face rotated to start at its smallest index (orientation kept), then the faces sorted. */
static void canonical_faces(uint32_t *f, size_t m)
{
    for (size_t j = 0; j < m; j++) {
        uint32_t *t = f + 3 * j;
        int k = t[0] <= t[1] && t[0] <= t[2] ? 0 : t[1] <= t[2] ? 1 : 2;
        uint32_t r[3] = {t[k], t[(k + 1) % 3], t[(k + 2) % 3]};
        memcpy(t, r, sizeof r);
    }
    qsort(f, m, 3 * sizeof *f, face_cmp);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    byte_source b = {data, size};
    uint32_t faces[3 * MAXT];
    double rest[3 * MAXV];
    size_t m = 0;
    const size_t n = build_mesh(&b, faces, &m, rest);
    sac_encode_options o;
    sac_encode_options_init(&o);
    const size_t t = 1 + next_byte(&b) % MAXF;
    size_t maxb = n - 1 < 10 ? n - 1 : 10;
    /* the choice bytes are read in one order for both modes; each mode takes its own options */
    const unsigned bases = 1 + next_byte(&b) % (unsigned)maxb, bits = 1 + next_byte(&b) % 24,
                   frame0_bits = 1 + next_byte(&b) % 30;
    o.iframe_period = next_byte(&b) % 4;
    unsigned fl = next_byte(&b);
    o.mode = fl & 8 ? SAC_MODE_PREDICTIVE : SAC_MODE_PAPER;
    if (o.mode == SAC_MODE_PREDICTIVE) {
        o.step = 0.001 + 0.2 * (fl >> 4) / 15.0;
        o.gop = bases; /* 1..10: P-only, and B-frames of every depth up to MAXF frames */
        o.fits = bits % 5 ? bits % 5 : 4; /* 1 (the rigid fit alone) .. 4 (all local fits) */
        o.vertex_steps = frame0_bits & 4 ? 1 : 0; /* each vertex's own step, half the time */
    } else {
        o.bases = bases;
        o.bits = bits;
        o.frame0_bits = frame0_bits;
        o.polar = fl & 1;
        o.entropy_coding = (fl >> 1) & 1;
    }
    uint32_t vmap[MAXV];
    o.reorder = (frame0_bits & 1) != 0; /* both modes: an order-free stream, half the time */
    if (o.reorder && o.mode == SAC_MODE_PREDICTIVE && (frame0_bits & 2)) o.reorder = 2; /* the vertex order kept */
    o.vertex_map = vmap;
    const double amp = 0.3 * next_byte(&b) / 255.0 * (fl & 4 ? 3 : 1);
    /* with bit 6, the whole animation scaled by 10^(-32..31): the size limits of the
     * float32 fingerprint and of the grids */
    const unsigned sb = next_byte(&b);
    const double scale = sb & 64 ? pow(10.0, (double)((int)(sb & 63) - 32)) : 1.0;
    float frames[MAXF * MAXV * 3], recon[MAXF * MAXV * 3], got[MAXV * 3];
    for (size_t f = 0; f < t; f++) {
        double ang = 0.3 * (double)f * (int8_t)next_byte(&b) / 128.0;
        for (size_t i = 0; i < n; i++) {
            double x = rest[3 * i], y = rest[3 * i + 1], z = rest[3 * i + 2];
            double p[3] = {cos(ang) * x - sin(ang) * z, y + 0.1 * (double)f, sin(ang) * x + cos(ang) * z};
            for (int k = 0; k < 3; k++)
                frames[(f * n + i) * 3 + (size_t)k] = (float)(scale * (p[k] + amp * (int8_t)next_byte(&b) / 128.0));
        }
    }

#ifdef FUZZ_VERBOSE /* for reading a crash: what the input chose */
    fprintf(stderr, "fuzz: n %zu, m %zu, t %zu, mode %d, bases %u, bits %u, frame0_bits %u, iframes %u, polar %d, "
            "entropy %d, step %g, fits %u, amplitude %g, scale %g\n", n, m, t, (int)o.mode, o.bases, o.bits, o.frame0_bits,
            o.iframe_period, o.polar, o.entropy_coding, o.step, o.fits, amp, scale);
#endif
    sac_context *ctx = fuzz_context();
    if (!ctx) abort();
    void *stream = NULL;
    size_t ssize = 0;
    sac_encode_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    sac_error e = sac_encode(ctx, &o, n, m, t, faces, frames, &stream, &ssize, recon, &st);
    if (e != SAC_OK) {
        char text[256] = "";
        sac_context_last_error(ctx, text, sizeof text);
        /* a build without the predictive mode yet refuses it (temporary, while it lands) */
        int no_mode = e == SAC_ERROR_INVALID_ARGUMENT && o.mode != SAC_MODE_PAPER && strstr(text, "unknown mode");
        if (e != SAC_ERROR_NUMERICAL && e != SAC_ERROR_BAD_MESH && !no_mode) fuzz_fail(ctx, e, "the encoder failed");
        if (stream || ssize) fuzz_fail(ctx, e, "outputs set on failure");
        sac_context_destroy(ctx);
        return 0;
    }
    sac_decoder *d = NULL;
    e = sac_decoder_create(ctx, stream, ssize, &d);
    if (e != SAC_OK) fuzz_fail(ctx, e, "the decoder refuses the encoder's stream");
    uint32_t f2[3 * MAXT];
    if (sac_decoder_faces(d, f2, 3 * m) != SAC_OK) fuzz_fail(ctx, SAC_OK, "no decoded faces");
    if (!o.reorder && memcmp(f2, faces, 3 * m * sizeof *faces) != 0) fuzz_fail(ctx, SAC_OK, "decoded faces differ");
    if (o.reorder) { /* the same faces renumbered by the map, each rotated, in another order */
        uint32_t f1[3 * MAXT];
        for (size_t j = 0; j < 3 * m; j++) f1[j] = vmap[faces[j]];
        canonical_faces(f1, m);
        canonical_faces(f2, m);
        if (memcmp(f1, f2, 3 * m * sizeof *f1) != 0) fuzz_fail(ctx, SAC_OK, "reordered faces are not the input's renumbered");
    }
    for (size_t f = 0; f < t; f++) {
        if ((e = sac_decoder_next_frame(d, got, 3 * n)) != SAC_OK) fuzz_fail(ctx, e, "a frame does not decode");
        if (memcmp(got, recon + f * n * 3, 3 * n * sizeof *got) != 0) /* bit for bit */
            fuzz_fail(ctx, SAC_OK, "a decoded frame differs from the encoder's reconstruction");
    }
    if ((e = sac_decoder_next_frame(d, got, 3 * n)) != SAC_ERROR_END_OF_STREAM) fuzz_fail(ctx, e, "no end of stream");
    sac_decoder_destroy(d);
    sac_free(ctx, stream);
    sac_context_destroy(ctx);
    return 0;
}
