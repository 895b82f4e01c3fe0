/* fuzz_decode.c - libFuzzer target: the decoder on arbitrary bytes (fuzz_backend(): cpu, or
 * $SAC_FUZZ_BACKEND, where a predictive stream's pass 2 must then run on the device).
 *
 * Each input is decoded twice: with its checksums repaired (fuzz_common.h), so that the
 * mutations reach the section parsers, the mesh decoder and the frame decoders; and, when
 * the repair changed it, as given, so that the crc paths run too. Every API call on the
 * decoder is exercised: info, faces, frame-at-a-time decoding to the end, seeking back
 * and forth, ranges, whole-stream decoding, on a context of 3 threads. The only
 * acceptable outcomes are stream errors (stream_error below); the sanitizers turn anything
 * else into a crash. */
#include <stdlib.h>

#include "fuzz_common.h"

/* Larger outputs are skipped for whole-stream decoding (a frame loop already ran). */
#define FUZZ_MAX_FLOATS (1u << 22)

/* A damaged stream may give any stream error; an argument, memory or internal error means
 * the decoder lost track of what it read, and BAD_MESH is the encoder's error. */
static sac_error stream_error(sac_context *ctx, sac_decoder *d, sac_error e, const char *where)
{
    if (e == SAC_ERROR_INVALID_ARGUMENT || e == SAC_ERROR_OUT_OF_MEMORY || e == SAC_ERROR_BUFFER_TOO_SMALL ||
        e == SAC_ERROR_BAD_MESH || e == SAC_ERROR_INTERNAL || e > SAC_ERROR_INTERNAL) {
        char text[1024] = "";
        if (d) sac_decoder_last_error(d, text, sizeof text);
        else sac_context_last_error(ctx, text, sizeof text);
        fprintf(stderr, "fuzz: %s gives %s: %s\n", where, sac_error_name(e), text);
        abort();
    }
    return e;
}

static void decode_all(sac_context *ctx, const uint8_t *data, size_t size)
{
    sac_stream_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    char text[256];
    sac_error ie = sac_stream_info_get(data, size, &info, text, sizeof text);

    sac_decoder *d = NULL;
    sac_error e = stream_error(ctx, NULL, sac_decoder_create(ctx, data, size, &d), "sac_decoder_create");
    if (e != SAC_OK) {
        if (d) abort(); /* *out must be NULL on failure */
        return;
    }
    if (ie != SAC_OK) abort(); /* a stream the decoder opens has readable info */
    if (strncmp(fuzz_backend(), "opencl", 6) == 0 && info.mode == SAC_MODE_PREDICTIVE &&
        strncmp(sac_decoder_backend(d), "opencl:", 7) != 0) {
        fprintf(stderr, "fuzz: a predictive stream decodes on %s, not on the device\n", sac_decoder_backend(d));
        abort();
    }
    sac_stream_info di;
    di.struct_size = sizeof di;
    if (sac_decoder_info(d, &di) != SAC_OK || di.nverts != info.nverts || di.nframes != info.nframes) abort();
    const size_t n3 = 3 * di.nverts, t = di.nframes;
    uint32_t *faces = malloc(3 * di.ntris * sizeof *faces);
    float *pos = malloc(n3 * sizeof *pos);
    if (!faces || !pos) abort();
    if (sac_decoder_faces(d, faces, 3 * di.ntris) != SAC_OK) abort();
    for (size_t i = 0; i < 3 * di.ntris; i++)
        if (faces[i] >= di.nverts) abort(); /* the decoder validates every index */
    size_t good = 0;
    while ((e = stream_error(ctx, d, sac_decoder_next_frame(d, pos, n3), "sac_decoder_next_frame")) == SAC_OK) good++;
    if (good > t) abort();
    if (good == t && e != SAC_ERROR_END_OF_STREAM && e != SAC_ERROR_TRUNCATED_STREAM && e != SAC_ERROR_CORRUPT_STREAM &&
        e != SAC_ERROR_CHECKSUM_MISMATCH)
        abort();
    sac_decoder_last_error(d, text, sizeof text);
    /* seek to the last frame, then back to the first */
    if (sac_decoder_seek(d, t - 1) == SAC_OK) (void)sac_decoder_next_frame(d, pos, n3);
    if (sac_decoder_seek(d, 0) == SAC_OK && sac_decoder_next_frame(d, pos, n3) != SAC_OK) abort();
    if (t > 2 && sac_decoder_seek(d, t / 2) == SAC_OK) (void)sac_decoder_next_frame(d, pos, n3);
    if (sac_decoder_seek(d, t) != SAC_ERROR_INVALID_ARGUMENT) abort();
    /* a range of the frames that decoded one by one decodes, its last frame as a seek gives it */
    if (good > 1 && n3 * good <= FUZZ_MAX_FLOATS) {
        float *range = malloc(n3 * good * sizeof *range), *one = malloc(n3 * sizeof *one);
        if (!range || !one) abort();
        const size_t first = good / 3, count = good - first;
        if (stream_error(ctx, d, sac_decoder_decode_range(d, first, count, range, n3 * count), "sac_decoder_decode_range") != SAC_OK)
            abort();
        if (sac_decoder_seek(d, good - 1) != SAC_OK || sac_decoder_next_frame(d, one, n3) != SAC_OK ||
            memcmp(one, range + (count - 1) * n3, n3 * sizeof *one) != 0)
            abort();
        free(range);
        free(one);
    }
    sac_decoder_destroy(d);

    if (n3 * t <= FUZZ_MAX_FLOATS) {
        float *all = malloc(n3 * t * sizeof *all);
        if (!all) abort();
        e = stream_error(ctx, NULL, sac_decode(ctx, data, size, all, n3 * t, faces, 3 * di.ntris), "sac_decode");
        if (e == SAC_OK && good != t) abort(); /* whole-stream decoding agrees with the frame loop */
        free(all);
    }
    free(faces);
    free(pos);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sac_context *ctx = fuzz_context();
    if (!ctx) abort();
    uint8_t *fixed = malloc(size ? size : 1);
    if (!fixed) abort();
    memcpy(fixed, data, size);
    int changed = fuzz_fix_crcs(fixed, size);
    decode_all(ctx, fixed, size);
    if (changed) decode_all(ctx, data, size);
    free(fixed);
    sac_context_destroy(ctx);
    return 0;
}
