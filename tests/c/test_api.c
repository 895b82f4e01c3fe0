/* test_api.c - the C API conventions: version, error names, contexts, backends, and the
 * deformation-gradient stage on every backend against the C reference. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sac.h"
#include "geometry/gradient.h"

#include "check.h"

static unsigned long long rng = 88172645463325252ULL;
static double urand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static size_t counting_allocs = 0;
static void *count_alloc(void *user, size_t n) { (void)user; counting_allocs++; return malloc(n); }
static void count_free(void *user, void *p) { (void)user; free(p); }

static void test_version_and_errors(void)
{
    CHECK(sac_version_number() == SAC_VERSION_NUMBER, "version number %u", sac_version_number());
    char expect[32];
    snprintf(expect, sizeof expect, "%d.%d.%d", SAC_VERSION_MAJOR, SAC_VERSION_MINOR, SAC_VERSION_PATCH);
    CHECK(strcmp(sac_version_string(), expect) == 0, "version string %s", sac_version_string());
    /* pinned values */
    CHECK(SAC_ERROR_BAD_MESH == 4 && SAC_ERROR_BASIS_MISMATCH == 9 && SAC_ERROR_INTERNAL == 16, "enum values moved");
    CHECK(strcmp(sac_error_name(SAC_OK), "SAC_OK") == 0, "name of SAC_OK");
    CHECK(strcmp(sac_error_name(SAC_ERROR_CHECKSUM_MISMATCH), "SAC_ERROR_CHECKSUM_MISMATCH") == 0, "name");
    CHECK(strcmp(sac_error_name((sac_error)9999), "SAC_ERROR_UNKNOWN") == 0, "unknown name");
    for (int e = 0; e <= SAC_ERROR_INTERNAL; e++)
        CHECK(strncmp(sac_error_name((sac_error)e), "SAC_", 4) == 0 && strcmp(sac_error_name((sac_error)e), "SAC_ERROR_UNKNOWN") != 0,
              "error %d has no name", e);
}

/* An options struct of an older sac.h (a prefix of today's): the init writes exactly its size,
 * and sac_encode takes the library's defaults for the fields it lacks; one from a newer sac.h
 * (larger than the library's) is refused by name. */
static void test_struct_sizes(void)
{
    const size_t older = offsetof(sac_encode_options, reorder);
    unsigned char buf[sizeof(sac_encode_options) + 16];
    memset(buf, 0xA5, sizeof buf);
    sac_encode_options_init_sized((sac_encode_options *)(void *)buf, older);
    size_t got;
    memcpy(&got, buf, sizeof got);
    CHECK(got == older, "struct_size %zu, expected %zu", got, older);
    for (size_t i = older; i < sizeof buf; i++) CHECK(buf[i] == 0xA5, "byte %zu past the caller's struct written", i);
    memset(buf, 0xA5, sizeof buf);
    sac_context_options_init_sized((sac_context_options *)(void *)buf, sizeof(size_t) - 1);
    for (size_t i = 0; i < sizeof buf; i++) CHECK(buf[i] == 0xA5, "a size below struct_size's wrote byte %zu", i);

    sac_context *ctx = NULL;
    CHECK(sac_context_create(NULL, &ctx) == SAC_OK, "context");
    const uint32_t faces[3] = {0, 1, 2};
    const float frames[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1.1f, 0};
    sac_encode_options full;
    sac_encode_options_init(&full);
    void *a = NULL, *b = NULL;
    size_t na = 0, nb = 0;
    sac_encode_options_init_sized((sac_encode_options *)(void *)buf, older);
    CHECK(sac_encode(ctx, (const sac_encode_options *)(const void *)buf, 3, 1, 2, faces, frames, &a, &na, NULL, NULL) == SAC_OK,
          "an older options struct refused");
    CHECK(sac_encode(ctx, &full, 3, 1, 2, faces, frames, &b, &nb, NULL, NULL) == SAC_OK, "encode");
    CHECK(na == nb && memcmp(a, b, na) == 0, "an older struct's encode differs from the defaults'");
    sac_free(ctx, a);
    sac_free(ctx, b);
    unsigned char big[sizeof(sac_encode_options) + 16];
    memset(big, 0, sizeof big);
    sac_encode_options_init_sized((sac_encode_options *)(void *)big, sizeof big);
    CHECK(sac_encode(ctx, (const sac_encode_options *)(const void *)big, 3, 1, 2, faces, frames, &a, &na, NULL, NULL) ==
              SAC_ERROR_INVALID_ARGUMENT,
          "a struct larger than the library's accepted");
    char msg[256];
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "newer") != NULL, "message: %s", msg);
    sac_context_destroy(ctx);
}

static void test_contexts(void)
{
    sac_context *ctx = NULL;
    CHECK(sac_context_create(NULL, NULL) == SAC_ERROR_INVALID_ARGUMENT, "NULL out");
    CHECK(sac_context_create(NULL, &ctx) == SAC_OK && ctx, "default context");
    printf("default backend: %s\n", sac_context_backend(ctx));
    sac_context_destroy(ctx);

    sac_context_options opt;
    sac_context_options_init(&opt);
    char err[512] = "";
    opt.backend = "no-such-backend";
    opt.error_message = err;
    opt.error_message_size = sizeof err;
    ctx = (sac_context *)1;
    CHECK(sac_context_create(&opt, &ctx) == SAC_ERROR_INVALID_ARGUMENT && ctx == NULL, "bad backend accepted");
    CHECK(strstr(err, "no-such-backend") != NULL, "message does not name the backend: %s", err);

    opt.backend = "opencl:there-is-no-such-device";
    sac_error e = sac_context_create(&opt, &ctx);
    CHECK(e == SAC_ERROR_NO_DEVICE || e == SAC_ERROR_UNSUPPORTED, "missing device gave %s", sac_error_name(e));

    sac_allocator a = {count_alloc, count_free, NULL};
    opt.backend = "cpu";
    opt.allocator = &a;
    counting_allocs = 0;
    CHECK(sac_context_create(&opt, &ctx) == SAC_OK, "cpu context with allocator");
    CHECK(counting_allocs > 0, "allocator hooks not used");
    CHECK(strcmp(sac_context_backend(ctx), "cpu") == 0, "backend %s", sac_context_backend(ctx));
    /* a failing call leaves its message in the context */
    double J[9];
    CHECK(sac_deformation_gradients(ctx, SAC_PRECISION_DOUBLE, 3, 0, NULL, NULL, NULL, J) == SAC_ERROR_INVALID_ARGUMENT,
          "zero triangles accepted");
    char msg[256];
    size_t len = sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(len > 0 && strstr(msg, "sac_deformation_gradients"), "message: %s", msg);
    uint32_t bad[3] = {0, 1, 7};
    double pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    CHECK(sac_deformation_gradients(ctx, SAC_PRECISION_DOUBLE, 3, 1, bad, pos, pos, J) == SAC_ERROR_BAD_MESH,
          "out-of-range face index accepted");
    sac_context_last_error(ctx, msg, sizeof msg);
    CHECK(strstr(msg, "face 0") != NULL, "message does not name the face: %s", msg);
    sac_context_destroy(ctx);

    size_t needed = 0;
    CHECK(sac_list_backends(NULL, 0, &needed) == SAC_OK && needed >= 5, "list length %zu", needed);
    char *list = malloc(needed);
    CHECK(sac_list_backends(list, needed, NULL) == SAC_OK && strncmp(list, "cpu\n", 4) == 0, "list starts with cpu");
    printf("backends:\n%s", list);
    free(list);
}

/* A wavy grid and a deformed copy: gradients from every backend against the reference. */
static void test_gradients_backends(void)
{
    const size_t g = 40, nverts = g * g, ntris = 2 * (g - 1) * (g - 1);
    uint32_t *faces = malloc(ntris * 3 * sizeof *faces);
    double *src = malloc(nverts * 3 * sizeof *src), *dst = malloc(nverts * 3 * sizeof *dst);
    double *ref = malloc(ntris * 9 * sizeof *ref), *got = malloc(ntris * 9 * sizeof *got);
    size_t t = 0;
    for (size_t y = 0; y + 1 < g; y++)
        for (size_t x = 0; x + 1 < g; x++) {
            uint32_t a = (uint32_t)(y * g + x), b = a + 1, c = a + (uint32_t)g, d = c + 1;
            uint32_t f[6] = {a, b, d, a, d, c};
            memcpy(faces + 6 * t++, f, sizeof f);
        }
    for (size_t i = 0; i < nverts; i++) {
        double u = (double)(i % g) / g, v = (double)(i / g) / g;
        src[3 * i] = u;
        src[3 * i + 1] = v;
        src[3 * i + 2] = 0.1 * sin(6 * u) * cos(5 * v);
        dst[3 * i] = u + 0.05 * v * v + 0.01 * urand();
        dst[3 * i + 1] = 0.9 * v + 0.01 * urand();
        dst[3 * i + 2] = src[3 * i + 2] + 0.2 * u * v;
    }
    sac__gradients(ntris, faces, src, dst, ref);

    size_t needed = 0;
    sac_list_backends(NULL, 0, &needed);
    char *list = malloc(needed);
    sac_list_backends(list, needed, NULL);
    for (char *line = strtok(list, "\n"); line; line = strtok(NULL, "\n")) {
        sac_context_options opt;
        sac_context_options_init(&opt);
        opt.backend = line;
        sac_context *ctx = NULL;
        if (sac_context_create(&opt, &ctx) != SAC_OK) {
            CHECK(0, "cannot open listed backend %s", line);
            continue;
        }
        for (int p = 0; p < 2; p++) {
            sac_error e = sac_deformation_gradients(ctx, p ? SAC_PRECISION_FLOAT : SAC_PRECISION_DOUBLE, nverts, ntris,
                                                    faces, src, dst, got);
            char msg[8192];
            sac_context_last_error(ctx, msg, sizeof msg);
            CHECK(e == SAC_OK, "%s: %s: %s", line, sac_error_name(e), msg);
            double num = 0, den = 0;
            for (size_t i = 0; i < 9 * ntris; i++) {
                num += (got[i] - ref[i]) * (got[i] - ref[i]);
                den += ref[i] * ref[i];
            }
            double rel = sqrt(num / den);
            double tol = p ? 1e-5 : 1e-12;
            printf("gradients on %s (%s): relative error %.3g (tolerance %g)\n", line, p ? "float" : "double", rel, tol);
            CHECK(rel < tol, "%s: relative error %g", line, rel);
        }
        sac_context_destroy(ctx);
    }
    free(list);
    free(faces);
    free(src);
    free(dst);
    free(ref);
    free(got);
}

int main(void)
{
    test_version_and_errors();
    test_struct_sizes();
    test_contexts();
    test_gradients_backends();
    printf("%s\n", failures ? "FAILED" : "all API checks passed");
    return failures != 0;
}
