/* test_codec.c - the codec through the public C API: encode, frame-at-a-time decoding
 * equal to the encoder's reconstruction bit for bit, seeking to I-frames, determinism,
 * error codes, and decoding every prefix of a valid stream (never a crash, always an error,
 * the frames before the cut intact). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"

#include "check.h"

enum { G = 9, NV = G * G, NT = 2 * (G - 1) * (G - 1), NF = 7 };

static void make_animation(uint32_t *faces, float *frames)
{
    size_t t = 0;
    for (uint32_t y = 0; y + 1 < G; y++)
        for (uint32_t x = 0; x + 1 < G; x++) {
            uint32_t a = y * G + x, b = a + 1, c = a + G, d = c + 1;
            uint32_t f[6] = {a, b, d, a, d, c};
            memcpy(faces + 6 * t++, f, sizeof f);
        }
    for (int f = 0; f < NF; f++)
        for (int i = 0; i < NV; i++) {
            double u = (double)(i % G) / (G - 1), v = (double)(i / G) / (G - 1), k = 0.3 * f;
            float *p = frames + (size_t)(f * NV + i) * 3;
            p[0] = (float)(k > 0 ? sin(k * u) / k : u);
            p[1] = (float)(v + 0.02 * f * u);
            p[2] = (float)(k > 0 ? (1 - cos(k * u)) / k : 0);
        }
}

static sac_context *cpu_context(void)
{
    sac_context_options o;
    sac_context_options_init(&o);
    o.backend = "cpu";
    sac_context *ctx = NULL;
    if (sac_context_create(&o, &ctx) != SAC_OK) return NULL;
    return ctx;
}

static void test_round_trip_and_seek(sac_context *ctx, const uint32_t *faces, const float *frames, sac_mode mode)
{
    printf("mode %d\n", (int)mode);
    sac_encode_options o;
    sac_encode_options_init(&o);
    o.mode = mode;
    if (mode == SAC_MODE_PAPER) o.bases = 12;
    o.iframe_period = 3;
    float *recon = malloc(sizeof(float) * NF * NV * 3), *got = malloc(sizeof(float) * NV * 3);
    void *data = NULL, *data2 = NULL;
    size_t size = 0, size2 = 0;
    sac_encode_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    sac_error e = sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, recon, &st);
    CHECK(e == SAC_OK, "encode: %s", sac_error_name(e));
    CHECK(st.bytes_iframes > 0 && st.bytes_pframes > 0 && st.bases <= 12, "stats");
    CHECK(mode != SAC_MODE_PREDICTIVE || st.step == 0.02, "predictive default step %g", st.step);
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data2, &size2, NULL, NULL) == SAC_OK, "encode again");
    CHECK(size == size2 && memcmp(data, data2, size) == 0, "encoding twice differs");

    sac_stream_info info;
    info.struct_size = sizeof info;
    CHECK(sac_stream_info_get(data, size, &info, NULL, 0) == SAC_OK, "info");
    CHECK(info.nverts == NV && info.ntris == NT && info.nframes == NF && info.iframe_period == 3, "info counts");
    CHECK(info.bytes_total == size, "info size");

    sac_decoder *d = NULL;
    CHECK(sac_decoder_create(ctx, data, size, &d) == SAC_OK && d, "decoder");
    uint32_t *f2 = malloc(sizeof(uint32_t) * NT * 3);
    CHECK(sac_decoder_faces(d, f2, NT * 3 - 1) == SAC_ERROR_BUFFER_TOO_SMALL, "faces capacity");
    CHECK(sac_decoder_faces(d, f2, NT * 3) == SAC_OK && memcmp(f2, faces, sizeof(uint32_t) * NT * 3) == 0, "faces");
    CHECK(sac_decoder_next_frame(d, got, NV * 3 - 1) == SAC_ERROR_BUFFER_TOO_SMALL, "positions capacity");
    for (int f = 0; f < NF; f++) {
        CHECK(sac_decoder_position(d) == (size_t)f, "position");
        CHECK(sac_decoder_next_frame(d, got, NV * 3) == SAC_OK, "frame %d", f);
        CHECK(memcmp(got, recon + (size_t)f * NV * 3, sizeof(float) * NV * 3) == 0, "frame %d differs from the encoder's", f);
    }
    CHECK(sac_decoder_next_frame(d, got, NV * 3) == SAC_ERROR_END_OF_STREAM, "end of stream");
    for (int f = NF - 1; f >= 0; f -= 2) {
        CHECK(sac_decoder_seek(d, (size_t)f) == SAC_OK, "seek %d", f);
        CHECK(sac_decoder_next_frame(d, got, NV * 3) == SAC_OK, "after seek %d", f);
        CHECK(memcmp(got, recon + (size_t)f * NV * 3, sizeof(float) * NV * 3) == 0, "seek %d gives another frame", f);
    }
    CHECK(sac_decoder_seek(d, NF) == SAC_ERROR_INVALID_ARGUMENT, "seek past the end");
    char msg[256];
    CHECK(sac_decoder_last_error(d, msg, sizeof msg) > 0 && strstr(msg, "past the last frame"), "seek message: %s", msg);
    sac_decoder_destroy(d);

    float *all = malloc(sizeof(float) * NF * NV * 3);
    CHECK(sac_decode(ctx, data, size, all, NF * NV * 3 - 1, NULL, 0) == SAC_ERROR_BUFFER_TOO_SMALL, "decode capacity");
    CHECK(sac_decode(ctx, data, size, all, NF * NV * 3, NULL, 0) == SAC_OK, "decode");
    CHECK(memcmp(all, recon, sizeof(float) * NF * NV * 3) == 0, "sac_decode differs from the reconstruction");

    /* every prefix: never a crash, always an error, earlier frames intact */
    size_t opened = 0;
    for (size_t cut = 0; cut < size; cut++) {
        sac_decoder *p = NULL;
        e = sac_decoder_create(ctx, data, cut, &p);
        if (e != SAC_OK) {
            CHECK(p == NULL && (e == SAC_ERROR_TRUNCATED_STREAM || e == SAC_ERROR_UNSUPPORTED_VERSION), "prefix %zu: %s",
                  cut, sac_error_name(e));
            continue;
        }
        opened++;
        int f = 0;
        while ((e = sac_decoder_next_frame(p, got, NV * 3)) == SAC_OK) {
            CHECK(memcmp(got, recon + (size_t)f * NV * 3, sizeof(float) * NV * 3) == 0, "prefix %zu frame %d", cut, f);
            f++;
        }
        CHECK(e == SAC_ERROR_TRUNCATED_STREAM, "prefix %zu ends with %s after %d frames", cut, sac_error_name(e), f);
        /* all frames come out only when the cut is inside the END section (its last 16 bytes) */
        CHECK(f < NF || cut >= size - 16, "prefix %zu decoded every frame", cut);
        sac_decoder_destroy(p);
    }
    printf("prefixes: %zu of %zu opened (cut after the basis), all stopped with an error\n", opened, size);
    CHECK(opened > 0, "no prefix got past the basis");

    sac_free(ctx, data);
    sac_free(ctx, data2);
    free(recon);
    free(got);
    free(f2);
    free(all);
}

static void test_bad_input(sac_context *ctx, uint32_t *faces, float *frames)
{
    void *data = NULL;
    size_t size = 0;
    sac_encode_options o;
    sac_encode_options_init(&o);
    CHECK(o.mode == SAC_MODE_PREDICTIVE, "the default mode");
    o.mode = SAC_MODE_PAPER;
    o.bases = 5;
    char msg[512];
    faces[7] = NV + 3;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_BAD_MESH, "bad index");
    faces[7] = faces[6];
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_BAD_MESH, "repeated index");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "face 2") != NULL, "message names the face: %s", msg);
    faces[7] = faces[8] == 1 ? 2 : 1; /* restore below */
    make_animation(faces, frames);
    frames[NV * 3 * 2 + 5] = NAN;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_BAD_MESH, "NaN");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "frame 2") != NULL, "message names the frame: %s", msg);
    make_animation(faces, frames);
    o.bases = NV;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT, "bases");
    o.bases = 5;
    o.bits = 25;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT, "bits");
    CHECK(data == NULL && size == 0, "outputs on failure");
    sac_encode_options_init(&o);
    o.bases = 10; /* a paper-mode option in the predictive mode is an error naming it */
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "bases accepted in the predictive mode");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "bases") != NULL, "message names bases: %s", msg);
    sac_encode_options_init(&o);
    o.mode = SAC_MODE_PAPER;
    o.bases = 5;
    o.step = 0.05; /* and a predictive-mode option in the paper mode */
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "step accepted in the paper mode");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "step") != NULL, "message names step: %s", msg);
    sac_encode_options_init(&o);
    o.target_kg = 0.5;
    o.target_bpvf = 2.0;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "a rate target with an error target accepted");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "target_bpvf") != NULL, "message names target_bpvf: %s", msg);
    o.target_bpvf = 0;
    o.target_kg = 0;
    o.target_sted = -1;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "a negative target accepted");
    o.target_sted = 0;
    const struct {
        const char *name;
        int *field, bad[2], good;
    } ints[] = {{"component_links", &o.component_links, {-1, 2}, 1},
                {"temporal_filter", &o.temporal_filter, {-1, 2}, 1},
                {"vertex_steps", &o.vertex_steps, {-2, 2}, SAC_AUTO}};
    for (size_t f = 0; f < sizeof ints / sizeof ints[0]; f++)
        for (int bad = 0; bad < 2; bad++) {
            *ints[f].field = ints[f].bad[bad];
            CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
                  "%s %d accepted", ints[f].name, *ints[f].field);
            sac_context_last_error(ctx, msg, sizeof msg);
            CHECK(strstr(msg, ints[f].name) != NULL, "message names %s: %s", ints[f].name, msg);
            *ints[f].field = ints[f].good;
        }
    o.mixed_refs = 17;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "mixed_refs 17 accepted");
    o.mixed_refs = 8;
    o.fits = 0;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "fits 0 accepted");
    o.fits = 4;
    o.decode_speed = 5;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT,
          "decode_speed 5 accepted");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "decode_speed") != NULL, "message names decode_speed: %s", msg);
    o.decode_speed = 0;
    /* a newer major, a minor of 1.x past 1.9 and of 2.x past 2.1 */
    static const char junk[3][64] = {"\x89SAC\r\n\x1a\n\x03\x00\x00\x00 a newer major version",
                          "\x89SAC\r\n\x1a\n\x01\x00\x0a\x00 a minor 1.x never had",
                          "\x89SAC\r\n\x1a\n\x02\x00\x02\x00 a newer minor of 2"};
    sac_decoder *d = (sac_decoder *)1;
    for (int j = 0; j < 3; j++) {
        CHECK(sac_decoder_create(ctx, junk[j], sizeof junk[j], &d) == SAC_ERROR_UNSUPPORTED_VERSION && d == NULL, "version %d", j);
        d = (sac_decoder *)1;
    }
    d = NULL;
    CHECK(sac_decoder_create(ctx, "hello", 5, &d) == SAC_ERROR_TRUNCATED_STREAM, "short garbage");
}

static int stop_at_two(void *user, size_t done, size_t total)
{
    (void)total;
    ++*(int *)user;
    return done >= 2;
}

/* A progress callback that returns non-zero cancels: SAC_ERROR_CANCELLED, and nothing of
 * the caller's is written. */
static void test_cancel(sac_context *ctx, const uint32_t *faces, const float *frames, sac_mode mode)
{
    sac_encode_options o;
    sac_encode_options_init(&o);
    o.mode = mode;
    if (mode == SAC_MODE_PAPER) o.bases = 5;
    int calls = 0;
    o.progress = stop_at_two;
    o.progress_user = &calls;
    void *data = (void *)&calls;
    size_t size = 7;
    float *recon = malloc(sizeof(float) * NF * NV * 3);
    for (size_t i = 0; i < (size_t)NF * NV * 3; i++) recon[i] = -12345.0f;
    sac_encode_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    st.step = -1;
    CHECK(sac_encode(ctx, &o, NV, NT, NF, faces, frames, &data, &size, recon, &st) == SAC_ERROR_CANCELLED,
          "mode %d: cancel", (int)mode);
    CHECK(data == NULL && size == 0, "mode %d: no stream after a cancel", (int)mode);
    CHECK(calls == 2, "mode %d: the callback ran %d times, expected 2", (int)mode, calls);
    int untouched = st.step == -1;
    for (size_t i = 0; i < (size_t)NF * NV * 3; i++) untouched &= recon[i] == -12345.0f;
    CHECK(untouched, "mode %d: the reconstruction or stats were written by a cancelled encode", (int)mode);
    free(recon);
}

int main(void)
{
    uint32_t *faces = malloc(sizeof(uint32_t) * NT * 3);
    float *frames = malloc(sizeof(float) * NF * NV * 3);
    make_animation(faces, frames);
    sac_context *ctx = cpu_context();
    CHECK(ctx != NULL, "context");
    if (ctx) {
        test_round_trip_and_seek(ctx, faces, frames, SAC_MODE_PAPER);
        test_round_trip_and_seek(ctx, faces, frames, SAC_MODE_PREDICTIVE);
        test_bad_input(ctx, faces, frames);
        test_cancel(ctx, faces, frames, SAC_MODE_PAPER);
        test_cancel(ctx, faces, frames, SAC_MODE_PREDICTIVE);
    }
    sac_context_destroy(ctx);
    free(faces);
    free(frames);
    printf("%s\n", failures ? "FAILED" : "all codec checks passed");
    return failures != 0;
}
