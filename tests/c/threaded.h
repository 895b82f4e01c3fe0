/* threaded.h - what the threaded tests (test_decode_threads.c, test_encode_threads.c) share. */
#ifndef SAC_TESTS_THREADED_H
#define SAC_TESTS_THREADED_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

/* The process's threads (Linux: /proc/self/status), 0 where unknown. */
static unsigned process_threads(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    unsigned t = 0;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "Threads: %u", &t) == 1) break;
    if (f) fclose(f);
    return t;
}

/* A bumpy side x side sheet under a travelling wave, twisting, over nframes frames. The arrays
 * are malloc'ed; the caller frees them. */
static void make_sheet_of(uint32_t side, size_t nframes, uint32_t **faces_out, size_t *ntris, float **frames_out)
{
    const size_t n = (size_t)side * side, m = 2 * (size_t)(side - 1) * (side - 1);
    uint32_t *F = malloc(3 * m * sizeof *F);
    float *X = malloc(nframes * 3 * n * sizeof *X);
    size_t j = 0;
    for (uint32_t y = 0; y + 1 < side; y++)
        for (uint32_t x = 0; x + 1 < side; x++) {
            const uint32_t v = y * side + x;
            F[3 * j] = v, F[3 * j + 1] = v + 1, F[3 * j + 2] = v + side, j++;
            F[3 * j] = v + 1, F[3 * j + 1] = v + side + 1, F[3 * j + 2] = v + side, j++;
        }
    for (size_t f = 0; f < nframes; f++)
        for (size_t v = 0; v < n; v++) {
            const double u = (double)(v % side) / side, w = (double)(v / side) / side, t = 0.07 * (double)f;
            const double c = cos(0.8 * t * u), s = sin(0.8 * t * u);
            const double z = 0.15 * sin(6.0 * u - 2.0 * t) + 0.05 * cos(9.0 * w + t) + 0.02 * sin(31.0 * u * w);
            float *p = X + 3 * (f * n + v);
            p[0] = (float)u, p[1] = (float)(c * w - s * z), p[2] = (float)(s * w + c * z);
        }
    *faces_out = F, *ntris = m, *frames_out = X;
}

#endif
