/* context.c - context lifetime, backend choice, version and backend listing. */
#include "backend/context.h"
#include "common/abi.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/alloc.h"

unsigned sac_version_number(void) { return SAC_VERSION_NUMBER; }

#define SAC_STR2(x) #x
#define SAC_STR(x) SAC_STR2(x)
const char *sac_version_string(void)
{
    return SAC_STR(SAC_VERSION_MAJOR) "." SAC_STR(SAC_VERSION_MINOR) "." SAC_STR(SAC_VERSION_PATCH);
}

void sac_context_options_init_sized(sac_context_options *options, size_t size)
{
    sac_context_options d;
    memset(&d, 0, sizeof d);
    sac__struct_init(options, size, &d, sizeof d);
}

unsigned sac__threads_online(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1 : n > SAC_MAX_THREADS ? SAC_MAX_THREADS : (unsigned)n;
}

/* The pool size for options.threads: 0 = the online cores; capped at SAC_MAX_THREADS. */
static unsigned pool_threads(unsigned requested)
{
    if (requested == 0) return sac__threads_online();
    return requested > SAC_MAX_THREADS ? SAC_MAX_THREADS : requested;
}

/* SAC_OPENCL=0 (or off/no/false) keeps "auto" on the C path. */
static int opencl_disabled_by_env(void)
{
    const char *v = getenv("SAC_OPENCL");
    if (!v) return 0;
    return strcmp(v, "0") == 0 || strcmp(v, "off") == 0 || strcmp(v, "no") == 0 || strcmp(v, "false") == 0;
}

sac_error sac_context_create(const sac_context_options *options, sac_context **out)
{
    if (!out) return SAC_ERROR_INVALID_ARGUMENT;
    *out = NULL;
    sac_context_options opt;
    sac_context_options_init(&opt);
    if (options) {
        if (options->struct_size < sizeof(size_t) || options->struct_size > sizeof opt)
            return SAC_ERROR_INVALID_ARGUMENT;
        memcpy(&opt, options, options->struct_size);
    }
    if (opt.allocator && (!opt.allocator->alloc || !opt.allocator->free)) return SAC_ERROR_INVALID_ARGUMENT;
    sac_context *ctx = sac__calloc(opt.allocator, 1, sizeof *ctx);
    if (!ctx) return SAC_ERROR_OUT_OF_MEMORY;
    if (opt.allocator) {
        ctx->allocator = *opt.allocator;
        ctx->alloc = &ctx->allocator;
    }
    pthread_mutex_init(&ctx->lock, NULL);
    snprintf(ctx->backend, sizeof ctx->backend, "cpu");

    const char *b = opt.backend ? opt.backend : "auto";
    sac_error err = SAC_OK;
    if (strcmp(b, "cpu") == 0) {
        /* the C path */
    } else if (strcmp(b, "auto") == 0) {
        if (!opencl_disabled_by_env() && sac__opencl_create(ctx->alloc, NULL, NULL, &ctx->cl) != SAC_OK)
            ctx->cl = NULL; /* no device: the C path, by design */
    } else if (strcmp(b, "opencl") == 0 || strncmp(b, "opencl:", 7) == 0) {
        err = sac__opencl_create(ctx->alloc, &ctx->message, b[6] == ':' ? b + 7 : NULL, &ctx->cl);
    } else {
        err = sac__fail(&ctx->message, SAC_ERROR_INVALID_ARGUMENT,
                        "unknown backend \"%s\" (expected cpu, opencl, auto or opencl:<device>)", b);
    }
    if (err == SAC_OK) err = sac__pool_create(ctx->alloc, &ctx->message, pool_threads(opt.threads), &ctx->pool);
    if (err != SAC_OK) {
        /* There is no context to ask afterwards: hand the message to the caller's buffer. */
        if (opt.error_message && opt.error_message_size)
            snprintf(opt.error_message, opt.error_message_size, "%s", ctx->message.text);
        sac_context_destroy(ctx);
        return err;
    }
    ctx->be = &sac__backend_cpu;
#ifdef SAC_HAVE_OPENCL
    if (ctx->cl) {
        ctx->be = &sac__backend_opencl;
        ctx->pred_on_device = sac__opencl_has_fp64(ctx->cl) && strcmp(b, "auto") != 0;
        snprintf(ctx->backend, sizeof ctx->backend, "opencl:%s%s", sac__opencl_device_name(ctx->cl),
                 !sac__opencl_has_fp64(ctx->cl)
                     ? " (no cl_khr_fp64: the paper mode's reconstruction, the post-filter and the predictive decoder run on the C path)"
                 : !ctx->pred_on_device ? " (auto: the predictive decoder runs on the C path)"
                                        : "");
    }
#endif
    *out = ctx;
    return SAC_OK;
}

void sac_context_destroy(sac_context *ctx)
{
    if (!ctx) return;
    sac__pool_destroy(ctx->pool);
    sac__opencl_destroy(ctx->cl);
    pthread_mutex_destroy(&ctx->lock);
    sac__free(ctx->alloc, ctx);
}

size_t sac_context_last_error(sac_context *ctx, char *buf, size_t size)
{
    if (!ctx) return 0;
    pthread_mutex_lock(&ctx->lock);
    size_t len = strlen(ctx->message.text);
    if (buf && size) {
        size_t n = len < size - 1 ? len : size - 1;
        memcpy(buf, ctx->message.text, n);
        buf[n] = 0;
    }
    pthread_mutex_unlock(&ctx->lock);
    return len;
}

const char *sac_context_backend(const sac_context *ctx) { return ctx ? ctx->backend : ""; }

void sac_free(sac_context *ctx, void *ptr) { sac__free(ctx ? ctx->alloc : NULL, ptr); }

sac_error sac__ctx_fail(sac_context *ctx, sac_error err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    pthread_mutex_lock(&ctx->lock);
    sac__vfail(&ctx->message, err, fmt, ap);
    pthread_mutex_unlock(&ctx->lock);
    va_end(ap);
    return err;
}

sac_error sac__ctx_take(sac_context *ctx, sac_error err, const sac_message *msg)
{
    if (err == SAC_OK) return err;
    pthread_mutex_lock(&ctx->lock);
    memcpy(ctx->message.text, msg->text, sizeof msg->text);
    pthread_mutex_unlock(&ctx->lock);
    return err;
}

sac_error sac_list_backends(char *buf, size_t size, size_t *needed)
{
    if (!buf && size) return SAC_ERROR_INVALID_ARGUMENT;
    const char *cpu = "cpu\n";
    size_t pos = 0;
    for (const char *c = cpu; *c; c++, pos++)
        if (buf && pos + 1 < size) buf[pos] = *c;
    sac__opencl_list(buf, size, &pos);
    if (buf && size) buf[pos < size ? pos : size - 1] = 0;
    if (needed) *needed = pos + 1;
    return (buf && pos + 1 > size) ? SAC_ERROR_BUFFER_TOO_SMALL : SAC_OK;
}
