/*
 * player_ahead.c - playing a .sac animation with the decoding off the render thread. The
 * predictive decoder decodes a whole group of frames (the stream's gop) when it is asked for
 * the first frame of the group, so a sac_decoder_next_frame loop on the render thread costs
 * almost nothing on most frames and a group's work on one (examples/player.c shows it). Here
 * a worker thread owns the decoder and decodes the next group with sac_decoder_decode_range
 * into the one of two slots the render thread is not reading; the render thread only waits
 * for a slot (if the worker is behind) and copies each frame into its vertex buffer, at a
 * fixed frame rate. Only the public API (sac.h) and POSIX threads:
 *
 *   cc -std=c99 player_ahead.c $(pkg-config --cflags --libs libsac) -lpthread -o player_ahead
 *   ./player_ahead clip.sac [--backend cpu|opencl|auto] [--fps F] [--loops N] [--dump frames.f32] [--quiet]
 *
 * Playback starts once both slots are full (a pre-roll at load time). It reports the worker's
 * decode time per frame and the render thread's time per frame (the wait for a slot and the
 * copy), whose worst case is what an engine's frame budget sees.
 * --fps F paces the render thread at F frames per second (default 60; 0: as fast as the
 * worker decodes), --loops N plays the clip N times, --dump writes the render thread's frames
 * of the first loop as raw float32 (frames x vertices x 3, native byte order) so that a test
 * can compare them with another decoder. Exit status: 0 on success, 1 on a usage error, 2 on
 * a libsac error. Self-contained, like player.c, whose file reading, options and opening it
 * repeats, so that either file builds alone from the one cc line above.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <sac.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_until(double t)
{
    const double dt = t - now_s();
    if (dt <= 0) return;
    struct timespec ts = {(time_t)dt, (long)((dt - (double)(time_t)dt) * 1e9)};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

/* Reads a whole file into a malloc'd buffer; NULL (and errno) on failure. */
static void *read_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 1 << 16, n = 0;
    unsigned char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap) break;
        unsigned char *bigger = realloc(buf, cap * 2);
        if (!bigger) free(buf);
        buf = bigger;
        cap *= 2;
    }
    const int failed = buf == NULL || ferror(f);
    fclose(f);
    if (failed) {
        free(buf);
        return NULL;
    }
    *size = n;
    return buf;
}

/* The chunks the worker decodes: one group each (frames 1 .. gop, gop + 1 .. 2 gop, ...), the
 * unit the decoder works in, the first with frame 0 before it (so that a loop's restart is a
 * group ahead too, not one frame). */
static size_t chunk_first(size_t c, size_t gop) { return c == 0 ? 0 : 1 + c * gop; }

/* Two slots of up to gop + 1 frames. state: 0 free (the worker may fill it), 1 ready (the render
 * thread may read it). The worker writes a slot only while it is free, the render thread
 * reads it only while it is ready; the mutex orders the hand-overs. */
typedef struct shared {
    pthread_mutex_t lock;
    pthread_cond_t changed;
    sac_decoder *dec;          /* the worker's alone once the thread runs */
    size_t nverts, nframes, gop, chunks;
    long loops;
    float *slot[2];
    size_t first[2], count[2];
    int state[2];
    int stop;                  /* set by the render thread on its way out */
    sac_error err;             /* the worker's first error (SAC_OK: none) */
    char message[512];
    double decode_s;           /* the worker's time in sac_decoder_decode_range */
    size_t decoded;
} shared;

static void *worker(void *arg)
{
    shared *s = arg;
    size_t n = 0; /* chunks over all loops: they take the slots in turn */
    for (long loop = 0; loop < s->loops; loop++)
        for (size_t c = 0; c < s->chunks; c++) {
            const int k = (int)(n++ % 2);
            pthread_mutex_lock(&s->lock);
            while (s->state[k] != 0 && !s->stop) pthread_cond_wait(&s->changed, &s->lock);
            const int stop = s->stop;
            pthread_mutex_unlock(&s->lock);
            if (stop) return NULL;
            const size_t first = chunk_first(c, s->gop), end = c + 1 < s->chunks ? chunk_first(c + 1, s->gop) : s->nframes;
            const double t = now_s();
            const sac_error err = sac_decoder_decode_range(s->dec, first, end - first, s->slot[k], (end - first) * 3 * s->nverts);
            const double dt = now_s() - t;
            pthread_mutex_lock(&s->lock);
            if (err != SAC_OK) {
                s->err = err;
                sac_decoder_last_error(s->dec, s->message, sizeof s->message);
            } else {
                s->decode_s += dt;
                s->decoded += end - first;
                s->first[k] = first, s->count[k] = end - first, s->state[k] = 1;
            }
            pthread_cond_broadcast(&s->changed);
            pthread_mutex_unlock(&s->lock);
            if (err != SAC_OK) return NULL;
        }
    return NULL;
}

static void usage(void)
{
    fprintf(stderr, "usage: player_ahead FILE.sac [--backend cpu|opencl|auto|opencl:<name>] [--fps F] [--loops N] "
                    "[--dump FRAMES.f32] [--quiet]\n");
}

int main(int argc, char **argv)
{
    const char *path = NULL, *backend = "auto", *dump_path = NULL;
    long loops = 1;
    double fps = 60;
    int quiet = 0;
    for (int i = 1; i < argc; i++) {
        char *end = NULL;
        if (!strcmp(argv[i], "--backend") && i + 1 < argc) {
            backend = argv[++i];
        } else if (!strcmp(argv[i], "--loops") && i + 1 < argc) {
            loops = strtol(argv[++i], &end, 10);
            if (*end || loops < 1) return usage(), 1;
        } else if (!strcmp(argv[i], "--fps") && i + 1 < argc) {
            fps = strtod(argv[++i], &end);
            if (*end || !(fps >= 0)) return usage(), 1;
        } else if (!strcmp(argv[i], "--dump") && i + 1 < argc) {
            dump_path = argv[++i];
        } else if (!strcmp(argv[i], "--quiet")) {
            quiet = 1;
        } else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            return usage(), 0;
        } else if (argv[i][0] == '-' || path) {
            return usage(), 1;
        } else {
            path = argv[i];
        }
    }
    if (!path) return usage(), 1;

    size_t size = 0;
    void *data = read_file(path, &size);
    if (!data) {
        fprintf(stderr, "player_ahead: %s: %s\n", path, strerror(errno));
        return 2;
    }
    /* One decoding thread: the worker is the decoder's only caller (copts.threads more would
     * let it split each group across cores too). */
    char message[1024] = "";
    sac_context_options copts;
    sac_context_options_init(&copts);
    copts.backend = backend;
    copts.threads = 1;
    copts.error_message = message;
    copts.error_message_size = sizeof message;
    sac_context *ctx = NULL;
    sac_error err = sac_context_create(&copts, &ctx);
    if (err != SAC_OK) {
        fprintf(stderr, "player_ahead: sac_context_create: %s: %s\n", sac_error_name(err), message);
        free(data);
        return 2;
    }
    sac_decoder *dec = NULL;
    err = sac_decoder_create(ctx, data, size, &dec); /* at load time, on the loading thread */
    free(data);
    if (err != SAC_OK) {
        sac_context_last_error(ctx, message, sizeof message);
        fprintf(stderr, "player_ahead: %s: %s: %s\n", path, sac_error_name(err), message);
        sac_context_destroy(ctx);
        return 2;
    }
    sac_stream_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    if ((err = sac_decoder_info(dec, &info)) != SAC_OK) {
        fprintf(stderr, "player_ahead: sac_decoder_info: %s\n", sac_error_name(err));
        sac_decoder_destroy(dec);
        sac_context_destroy(ctx);
        return 2;
    }

    shared s;
    memset(&s, 0, sizeof s);
    pthread_mutex_init(&s.lock, NULL);
    pthread_cond_init(&s.changed, NULL);
    s.dec = dec;
    s.nverts = info.nverts, s.nframes = info.nframes, s.loops = loops;
    s.gop = info.mode == SAC_MODE_PREDICTIVE && info.gop > 0 ? info.gop : 8; /* paper mode: any span */
    s.chunks = info.nframes > 1 ? (info.nframes - 1 + s.gop - 1) / s.gop : 1;
    const size_t span = s.gop + 1;
    float *vertices = malloc(3 * info.nverts * sizeof *vertices); /* the engine's vertex buffer */
    s.slot[0] = malloc(span * 3 * info.nverts * sizeof(float));
    s.slot[1] = malloc(span * 3 * info.nverts * sizeof(float));
    FILE *dump = dump_path ? fopen(dump_path, "wb") : NULL;
    int status = 0;
    pthread_t th;
    int started = 0;
    if (!vertices || !s.slot[0] || !s.slot[1] || (dump_path && !dump)) {
        fprintf(stderr, "player_ahead: %s\n", dump_path && !dump ? strerror(errno) : "out of memory");
        status = 2;
        goto done;
    }
    printf("%s: %zu frames, %zu vertices, groups of %zu, backend %s, render at %g frames/s\n", path, info.nframes,
           info.nverts, s.gop, sac_context_backend(ctx), fps);
    if (pthread_create(&th, NULL, worker, &s) != 0) {
        fprintf(stderr, "player_ahead: pthread_create failed\n");
        status = 2;
        goto done;
    }
    started = 1;
    /* Pre-roll, at load time: both slots filled (frame 0 and the first two groups), so that
     * the render thread starts a group ahead of the worker. */
    const double t_pre = now_s();
    pthread_mutex_lock(&s.lock);
    while (s.err == SAC_OK && !(s.state[0] == 1 && (s.chunks < 2 || s.state[1] == 1)))
        pthread_cond_wait(&s.changed, &s.lock);
    pthread_mutex_unlock(&s.lock);
    printf("pre-roll: %.3f ms (frame 0 and the first two groups, at load time)\n", 1e3 * (now_s() - t_pre));

    double worst = 0, total = 0, start = now_s();
    size_t shown = 0, n = 0;
    for (long loop = 0; loop < loops && !status; loop++)
        for (size_t c = 0; c < s.chunks && !status; c++) {
            const int k = (int)(n++ % 2);
            const size_t first = chunk_first(c, s.gop), end = c + 1 < s.chunks ? chunk_first(c + 1, s.gop) : s.nframes;
            for (size_t f = first; f < end; f++) {
                if (fps > 0) sleep_until(start + (double)shown / fps); /* the render loop's tick */
                const double t = now_s();
                if (f == first) { /* this chunk's slot: ready unless the worker is behind */
                    pthread_mutex_lock(&s.lock);
                    while (s.state[k] != 1 && s.err == SAC_OK) pthread_cond_wait(&s.changed, &s.lock);
                    err = s.state[k] == 1 ? SAC_OK : s.err;
                    pthread_mutex_unlock(&s.lock);
                    if (err != SAC_OK) {
                        fprintf(stderr, "player_ahead: frame %zu: %s: %s\n", f, sac_error_name(err), s.message);
                        status = 2;
                        break;
                    }
                }
                memcpy(vertices, s.slot[k] + (f - first) * 3 * info.nverts, 3 * info.nverts * sizeof *vertices);
                if (f + 1 == end) { /* the slot goes back to the worker */
                    pthread_mutex_lock(&s.lock);
                    s.state[k] = 0;
                    pthread_cond_broadcast(&s.changed);
                    pthread_mutex_unlock(&s.lock);
                }
                const double dt = now_s() - t; /* an engine would upload `vertices` now */
                total += dt;
                worst = dt > worst ? dt : worst;
                shown++;
                if (!quiet) printf("frame %zu: render thread %.3f ms\n", f, 1e3 * dt);
                if (dump && loop == 0 && fwrite(vertices, sizeof *vertices, 3 * info.nverts, dump) != 3 * info.nverts) {
                    fprintf(stderr, "player_ahead: %s: write failed\n", dump_path);
                    status = 2;
                    break;
                }
            }
        }
    if (!status && shown)
        printf("played %zu frames: render thread %.3f ms/frame mean, %.3f max; worker %.3f ms/frame decoding\n", shown,
               1e3 * total / (double)shown, 1e3 * worst, 1e3 * s.decode_s / (double)(s.decoded ? s.decoded : 1));

done:
    if (started) {
        pthread_mutex_lock(&s.lock);
        s.stop = 1;
        pthread_cond_broadcast(&s.changed);
        pthread_mutex_unlock(&s.lock);
        pthread_join(th, NULL);
    }
    if (dump && fclose(dump) != 0 && !status) {
        fprintf(stderr, "player_ahead: %s: write failed\n", dump_path);
        status = 2;
    }
    free(vertices);
    free(s.slot[0]);
    free(s.slot[1]);
    pthread_cond_destroy(&s.changed);
    pthread_mutex_destroy(&s.lock);
    sac_decoder_destroy(dec);
    sac_context_destroy(ctx);
    return status;
}
