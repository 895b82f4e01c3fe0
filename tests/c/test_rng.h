/* test_rng.h - the C tests' random numbers: splitmix64 from a fixed seed, so every run tests
 * the same data, with uniform and Gaussian doubles on top. One header, included once per test
 * translation unit. */
#ifndef SAC_TESTS_RNG_H
#define SAC_TESTS_RNG_H

#include <math.h>
#include <stdint.h>

typedef struct rng { uint64_t s; } rng;

static inline uint64_t rng_next(rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* in [0, 1), 53 bits */
static inline double rng_unit(rng *r) { return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0); }

/* standard normal (Box-Muller) */
static inline double rng_gauss(rng *r)
{
    double u = rng_unit(r), v = rng_unit(r);
    return sqrt(-2.0 * log(u + 1e-300)) * cos(6.283185307179586 * v);
}

#endif
