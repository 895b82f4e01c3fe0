/* context.h - what a sac_context holds; shared by the codec and the stage dispatch. */
#ifndef SAC_BACKEND_CONTEXT_H
#define SAC_BACKEND_CONTEXT_H

#include <pthread.h>
#include "sac.h"
#include "common/error.h"
#include "backend/backend.h"
#include "backend/opencl.h"
#include "common/pool.h"

struct sac_context {
    sac_allocator allocator;   /* copy of the caller's hooks (or zeros: malloc) */
    const sac_allocator *alloc;/* &allocator when hooks were given, else NULL */
    pthread_mutex_t lock;      /* guards message */
    sac_message message;
    char backend[700];         /* "cpu" or "opencl:<device>" (and what runs on C, if any) */
    sac_opencl *cl;            /* the device the OpenCL table runs on; NULL on the C path */
    const sac_backend *be;     /* the stage table, chosen at creation: cpu, or opencl with cl */
    int pred_on_device;        /* the predictive decoder's pass 2 on cl: only where the caller named
                                  OpenCL ("opencl..."), since a frame gives a device only one
                                  narrow dependency level at a time (bench/README.md) */
    sac_pool *pool;            /* the decoders' threads (sac_context_options.threads); owned */
};

/* The most threads a context's pool has (sac_context_options.threads is capped there). */
#define SAC_MAX_THREADS 256
/* The online cores, 1..SAC_MAX_THREADS: the pool's size for threads = 0. */
unsigned sac__threads_online(void);

/* Records a failure in the context (thread-safe) and returns err. */
sac_error sac__ctx_fail(sac_context *ctx, sac_error err, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Copies a message that a stage wrote into a local sac_message into the context. */
sac_error sac__ctx_take(sac_context *ctx, sac_error err, const sac_message *msg);

#endif
