/* error.c - error names (pinned with the enum) and message formatting. */
#include "error.h"

#include <stdio.h>

const char *sac_error_name(sac_error err)
{
    switch (err) {
    case SAC_OK: return "SAC_OK";
    case SAC_ERROR_INVALID_ARGUMENT: return "SAC_ERROR_INVALID_ARGUMENT";
    case SAC_ERROR_OUT_OF_MEMORY: return "SAC_ERROR_OUT_OF_MEMORY";
    case SAC_ERROR_BUFFER_TOO_SMALL: return "SAC_ERROR_BUFFER_TOO_SMALL";
    case SAC_ERROR_BAD_MESH: return "SAC_ERROR_BAD_MESH";
    case SAC_ERROR_CORRUPT_STREAM: return "SAC_ERROR_CORRUPT_STREAM";
    case SAC_ERROR_TRUNCATED_STREAM: return "SAC_ERROR_TRUNCATED_STREAM";
    case SAC_ERROR_CHECKSUM_MISMATCH: return "SAC_ERROR_CHECKSUM_MISMATCH";
    case SAC_ERROR_UNSUPPORTED_VERSION: return "SAC_ERROR_UNSUPPORTED_VERSION";
    case SAC_ERROR_BASIS_MISMATCH: return "SAC_ERROR_BASIS_MISMATCH";
    case SAC_ERROR_NUMERICAL: return "SAC_ERROR_NUMERICAL";
    case SAC_ERROR_NO_DEVICE: return "SAC_ERROR_NO_DEVICE";
    case SAC_ERROR_OPENCL: return "SAC_ERROR_OPENCL";
    case SAC_ERROR_KERNEL_BUILD: return "SAC_ERROR_KERNEL_BUILD";
    case SAC_ERROR_UNSUPPORTED: return "SAC_ERROR_UNSUPPORTED";
    case SAC_ERROR_END_OF_STREAM: return "SAC_ERROR_END_OF_STREAM";
    case SAC_ERROR_INTERNAL: return "SAC_ERROR_INTERNAL";
    case SAC_ERROR_CANCELLED: return "SAC_ERROR_CANCELLED";
    }
    return "SAC_ERROR_UNKNOWN";
}

sac_error sac__vfail(sac_message *msg, sac_error err, const char *fmt, va_list ap)
{
    if (msg) vsnprintf(msg->text, sizeof msg->text, fmt, ap);
    return err;
}

sac_error sac__fail(sac_message *msg, sac_error err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    sac__vfail(msg, err, fmt, ap);
    va_end(ap);
    return err;
}
