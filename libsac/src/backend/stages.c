/* stages.c - the public stage API: checks arguments, then runs the stage of the context's
 * backend table (backend.h). */
#include <string.h>

#include "backend/backend.h"
#include "backend/context.h"

static sac_error check_faces(sac_context *ctx, size_t nverts, size_t ntris, const uint32_t *faces)
{
    for (size_t j = 0; j < ntris; j++)
        for (int k = 0; k < 3; k++)
            if (faces[3 * j + (size_t)k] >= nverts)
                return sac__ctx_fail(ctx, SAC_ERROR_BAD_MESH, "face %zu has vertex index %u, but there are %zu vertices",
                                     j, (unsigned)faces[3 * j + (size_t)k], nverts);
    return SAC_OK;
}

sac_error sac_deformation_gradients(sac_context *ctx, sac_precision precision, size_t nverts, size_t ntris,
                                    const uint32_t *faces, const double *src, const double *dst, double *out_J)
{
    if (!ctx) return SAC_ERROR_INVALID_ARGUMENT;
    if (!faces || !src || !dst || !out_J || nverts == 0 || ntris == 0)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT,
                             "sac_deformation_gradients: NULL array or zero count");
    if (precision != SAC_PRECISION_DOUBLE && precision != SAC_PRECISION_FLOAT)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "unknown precision %d", (int)precision);
    sac_error err = check_faces(ctx, nverts, ntris, faces);
    if (err != SAC_OK) return err;
    sac_message msg;
    msg.text[0] = 0;
    err = ctx->be->gradients(ctx, &msg, precision == SAC_PRECISION_DOUBLE, nverts, ntris, faces, src, dst, out_J);
    return sac__ctx_take(ctx, err, &msg);
}

/* Polar decomposition, rotation log and exp: the table's (the C reference computes in double
 * and rounds to float for FLOAT). */
static sac_error check_batch(sac_context *ctx, const char *fn, sac_precision precision, size_t count,
                             const void *in, const void *out1, const void *out2)
{
    if (!ctx) return SAC_ERROR_INVALID_ARGUMENT;
    if (!in || !out1 || !out2 || count == 0)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "%s: NULL array or zero count", fn);
    if (precision != SAC_PRECISION_DOUBLE && precision != SAC_PRECISION_FLOAT)
        return sac__ctx_fail(ctx, SAC_ERROR_INVALID_ARGUMENT, "%s: unknown precision %d", fn, (int)precision);
    return SAC_OK;
}

sac_error sac_polar_decompose(sac_context *ctx, sac_precision precision, size_t count, const double *J,
                              double *out_U, double *out_P)
{
    sac_error err = check_batch(ctx, "sac_polar_decompose", precision, count, J, out_U, out_P);
    if (err != SAC_OK) return err;
    sac_message msg;
    msg.text[0] = 0;
    err = ctx->be->polar(ctx, &msg, precision == SAC_PRECISION_DOUBLE, count, J, out_U, out_P);
    return sac__ctx_take(ctx, err, &msg);
}

sac_error sac_rotation_log(sac_context *ctx, sac_precision precision, size_t count, const double *U, double *out_a)
{
    sac_error err = check_batch(ctx, "sac_rotation_log", precision, count, U, out_a, out_a);
    if (err != SAC_OK) return err;
    sac_message msg;
    msg.text[0] = 0;
    err = ctx->be->rotation_log(ctx, &msg, precision == SAC_PRECISION_DOUBLE, count, U, out_a);
    return sac__ctx_take(ctx, err, &msg);
}

sac_error sac_rotation_exp(sac_context *ctx, sac_precision precision, size_t count, const double *a, double *out_U)
{
    sac_error err = check_batch(ctx, "sac_rotation_exp", precision, count, a, out_U, out_U);
    if (err != SAC_OK) return err;
    sac_message msg;
    msg.text[0] = 0;
    err = ctx->be->rotation_exp(ctx, &msg, precision == SAC_PRECISION_DOUBLE, count, a, out_U);
    return sac__ctx_take(ctx, err, &msg);
}
