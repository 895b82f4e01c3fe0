/*
 * sac_web.c - the two helpers the WebAssembly module adds to libsac's C API, so that the
 * JavaScript wrapper (sac_decoder.js) need not know the layout of sac_context_options or
 * sac_stream_info (which may grow): a context on the calling thread only, and the stream's
 * counts as a flat array.
 */
#include <stddef.h>
#include <sac.h>

/* sac_context_create with threads = 1 (the module has no shared memory, so it can start no
 * thread) and the cpu backend; on failure *out is NULL and message (size bytes, may be NULL
 * when size is 0) says why. */
__attribute__((used, visibility("default")))
sac_error sacweb_context_create(sac_context **out, char *message, unsigned size)
{
    sac_context_options o;
    sac_context_options_init(&o);
    o.threads = 1;
    o.backend = "cpu";
    o.error_message = message;
    o.error_message_size = size;
    return sac_context_create(&o, out);
}

/* The fields sacweb_info writes, in this order (sac_decoder.js names them the same way). */
enum {
    SACWEB_NVERTS, SACWEB_NTRIS, SACWEB_NFRAMES, SACWEB_MODE, SACWEB_VERSION_MAJOR,
    SACWEB_VERSION_MINOR, SACWEB_GOP, SACWEB_IFRAME_PERIOD, SACWEB_NCOMPONENTS,
    SACWEB_BYTES_TOTAL, SACWEB_TEMPORAL_FILTER, SACWEB_GRID_STEP, SACWEB_FIELDS
};

/* Writes the decoder's stream info into out[0 .. SACWEB_FIELDS-1] as doubles (counts are
 * exact below 2^53). n is out's length in doubles and must be >= SACWEB_FIELDS; the return
 * is sac_decoder_info's error, or SAC_ERROR_BUFFER_TOO_SMALL / INVALID_ARGUMENT. */
__attribute__((used, visibility("default")))
sac_error sacweb_info(const sac_decoder *dec, double *out, unsigned n)
{
    sac_stream_info info;
    sac_error err;
    if (!dec || !out)
        return SAC_ERROR_INVALID_ARGUMENT;
    if (n < SACWEB_FIELDS)
        return SAC_ERROR_BUFFER_TOO_SMALL;
    info.struct_size = sizeof info;
    err = sac_decoder_info(dec, &info);
    if (err != SAC_OK)
        return err;
    out[SACWEB_NVERTS] = (double)info.nverts;
    out[SACWEB_NTRIS] = (double)info.ntris;
    out[SACWEB_NFRAMES] = (double)info.nframes;
    out[SACWEB_MODE] = (double)info.mode;
    out[SACWEB_VERSION_MAJOR] = info.version_major;
    out[SACWEB_VERSION_MINOR] = info.version_minor;
    out[SACWEB_GOP] = info.gop;
    out[SACWEB_IFRAME_PERIOD] = info.iframe_period;
    out[SACWEB_NCOMPONENTS] = (double)info.ncomponents;
    out[SACWEB_BYTES_TOTAL] = (double)info.bytes_total;
    out[SACWEB_TEMPORAL_FILTER] = info.temporal_filter;
    out[SACWEB_GRID_STEP] = info.grid_step;
    return SAC_OK;
}
