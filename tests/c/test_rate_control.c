/* test_rate_control.c - the predictive encoder's choices that make its rate control cheap
 * (predictive/encode_frames.h, encode_pass.h): which fits a pass that chooses them tries
 * (every one, or those near the recorded choice), how the candidates are compared (the mix
 * handicapped), and where a search without a guess starts. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "predictive/encode_frames.h"
#include "predictive/speed.h"

static int has(const uint8_t *c, unsigned n, uint8_t b)
{
    for (unsigned i = 0; i < n; i++)
        if (c[i] == b) return 1;
    return 0;
}

static void check_candidates(void)
{
    uint8_t c[SAC_FIT_CANDIDATES_MAX];
    const uint8_t MIX = SAC_PRED_FIT_MIX;
    const unsigned ROT = SAC_FAMILY_ROTATION, ID = SAC_FAMILY_IDENTITY;
    /* every fit, mixing first, then every fit without the mix */
    unsigned n = sac__fit_candidates(SAC_CHOOSE_ALL, SAC_PRED_FITS, ROT, 3, 0, c);
    CHECK(n == 2 * SAC_PRED_FITS, "ALL with further references: %u candidates", n);
    for (unsigned k = 0; k < SAC_PRED_FITS && n == 2 * SAC_PRED_FITS; k++)
        CHECK(c[k] == (k | MIX) && c[SAC_PRED_FITS + k] == k, "ALL: candidate %u is %x, %x", k, c[k], c[SAC_PRED_FITS + k]);
    n = sac__fit_candidates(SAC_CHOOSE_ALL, SAC_PRED_FITS, ROT, 0, MIX | 2, c);
    CHECK(n == SAC_PRED_FITS, "ALL without further references: %u candidates", n);
    for (unsigned k = 0; k < n; k++) CHECK(c[k] == k, "ALL without mix: candidate %u is %x", k, c[k]);
    /* near the recorded byte: itself first, the mix toggled, the two neighbouring fits */
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT, 2, MIX | 2, c);
    CHECK(n == 4 && c[0] == (MIX | 2) && has(c, n, 2) && has(c, n, MIX | 1) && has(c, n, MIX | 3),
          "NEAR around mix|2: %u candidates, first %x", n, c[0]);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT, 2, 0, c);
    CHECK(n == 3 && c[0] == 0 && has(c, n, MIX) && has(c, n, 1), "NEAR around 0: %u candidates", n);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT, 2, SAC_PRED_FITS - 1, c);
    CHECK(n == 3 && has(c, n, MIX | (SAC_PRED_FITS - 1)) && has(c, n, SAC_PRED_FITS - 2), "NEAR around the last fit: %u", n);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT, 0, MIX | 1, c);
    CHECK(n == 3 && c[0] == 1 && has(c, n, 0) && has(c, n, 2), "NEAR without further references: no mix, %u", n);
    /* a recorded fit that this encode's choices do not hold: every candidate */
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, 2, ROT, 1, 3, c);
    CHECK(n == 4 && c[0] == MIX && c[1] == (MIX | 1) && c[2] == 0 && c[3] == 1, "NEAR from fit 3 of 2: %u", n);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, 1, ROT, 0, 0, c);
    CHECK(n == 1 && c[0] == 0, "one fit, no mix: %u", n);
    /* whatever it was given, every candidate is a fit below choices, the mix only with nmore */
    for (unsigned choices = 1; choices <= SAC_PRED_FITS; choices++)
        for (unsigned nmore = 0; nmore < 3; nmore++)
            for (unsigned rec = 0; rec < 256; rec++)
                for (int mode = SAC_CHOOSE_ALL; mode <= SAC_CHOOSE_NEAR; mode++) {
                    for (unsigned fam = 1; fam <= 3; fam++) { /* the masks: rotation, identity, both */
                        const unsigned nfam = fam == 3 ? 2 : 1;
                        n = sac__fit_candidates(mode, choices, fam, nmore, (uint8_t)rec, c);
                        CHECK(n >= 1 && n <= 2 * nfam * SAC_PRED_FITS, "mode %d choices %u: %u candidates", mode, choices, n);
                        for (unsigned i = 0; i < n; i++) {
                            const unsigned f = c[i] & 0x0F, in = f >= SAC_PRED_FIT_IDENTITY ? ID : ROT;
                            CHECK(f % SAC_PRED_FIT_IDENTITY < choices && f < 2 * SAC_PRED_FIT_IDENTITY && (fam & in) &&
                                      (c[i] & ~(0x0F | MIX)) == 0 && (nmore || !(c[i] & MIX)),
                                  "mode %d choices %u families %u nmore %u recorded %x: candidate %x", mode, choices, fam, nmore, rec,
                                  c[i]);
                            for (unsigned k = 0; k < i; k++) CHECK(c[k] != c[i], "candidate %x twice", c[i]);
                        }
                    }
                }
    /* two families (format 2.1, the speed levels): ALL takes both, the rotation's first */
    n = sac__fit_candidates(SAC_CHOOSE_ALL, SAC_PRED_FITS, ROT | ID, 0, 0, c);
    CHECK(n == 2 * SAC_PRED_FITS, "ALL, two families, no mix: %u candidates", n);
    for (unsigned k = 0; k < SAC_PRED_FITS && n == 2 * SAC_PRED_FITS; k++)
        CHECK(c[k] == k && c[SAC_PRED_FITS + k] == SAC_PRED_FIT_IDENTITY + k, "ALL, two families: candidate %u is %x, %x", k, c[k],
              c[SAC_PRED_FITS + k]);
    n = sac__fit_candidates(SAC_CHOOSE_ALL, SAC_PRED_FITS, ROT | ID, 3, 0, c);
    CHECK(n == 3 * SAC_PRED_FITS && c[0] == MIX && c[SAC_PRED_FITS] == 0 && c[2 * SAC_PRED_FITS] == SAC_PRED_FIT_IDENTITY &&
              !has(c, n, MIX | SAC_PRED_FIT_IDENTITY),
          "ALL, two families, with the mix: %u candidates (the identity's without it)", n);
    /* NEAR: the recorded fit, its neighbours in its family, its fit in the other family */
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT | ID, 0, SAC_PRED_FIT_IDENTITY + 1, c);
    CHECK(n == 4 && c[0] == SAC_PRED_FIT_IDENTITY + 1 && has(c, n, SAC_PRED_FIT_IDENTITY) && has(c, n, SAC_PRED_FIT_IDENTITY + 2) &&
              has(c, n, 1),
          "NEAR around identity fit 1: %u candidates", n);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT | ID, 2, MIX | 3, c);
    CHECK(n == 4 && c[0] == (MIX | 3) && has(c, n, 3) && has(c, n, MIX | 2) && has(c, n, MIX | (SAC_PRED_FIT_IDENTITY + 3)),
          "NEAR around mix|3, two families: %u candidates", n);
    /* the identity's alone (level 4): its fits, never mixing in ALL, never the rotation's */
    n = sac__fit_candidates(SAC_CHOOSE_ALL, SAC_PRED_FITS, ID, 3, 0, c);
    CHECK(n == SAC_PRED_FITS && c[0] == SAC_PRED_FIT_IDENTITY && c[SAC_PRED_FITS - 1] == SAC_PRED_FIT_IDENTITY + SAC_PRED_FITS - 1,
          "ALL, the identity alone: %u candidates, first %x", n, c[0]);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ID, 0, 2, c);
    CHECK(n == SAC_PRED_FITS && c[0] == SAC_PRED_FIT_IDENTITY, "NEAR, the identity alone, a rotation fit recorded: %u", n);
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ID, 0, SAC_PRED_FIT_IDENTITY + 1, c);
    CHECK(n == 3 && c[0] == SAC_PRED_FIT_IDENTITY + 1 && has(c, n, SAC_PRED_FIT_IDENTITY) && has(c, n, SAC_PRED_FIT_IDENTITY + 2),
          "NEAR around identity fit 1, the identity alone: %u candidates", n);
    /* one family never proposes the identity's fits; a recorded one of them means ALL */
    n = sac__fit_candidates(SAC_CHOOSE_NEAR, SAC_PRED_FITS, ROT, 0, SAC_PRED_FIT_IDENTITY + 2, c);
    CHECK(n == SAC_PRED_FITS && c[0] == 0 && c[SAC_PRED_FITS - 1] == SAC_PRED_FITS - 1, "NEAR, one family, identity recorded: %u", n);
}

static void check_candidate_cost(void)
{
    /* a mixing candidate is taken only where it saves more than SAC_PRED_MIX_HANDICAP % */
    CHECK(sac__candidate_cost(1000, 0) == 100000 && sac__candidate_cost(1000, 1) == 100000 + 1000 * SAC_PRED_MIX_HANDICAP,
          "cost of 1000 bytes: %llu, mixing %llu", (unsigned long long)sac__candidate_cost(1000, 0),
          (unsigned long long)sac__candidate_cost(1000, 1));
    const size_t plain = 1000, a_bit_smaller = plain - 10 * SAC_PRED_MIX_HANDICAP + 1, smaller = plain - 10 * SAC_PRED_MIX_HANDICAP - 1;
    CHECK(sac__candidate_cost(a_bit_smaller, 1) > sac__candidate_cost(plain, 0), "a mix %zu bytes against %zu wins", a_bit_smaller, plain);
    CHECK(sac__candidate_cost(smaller, 1) < sac__candidate_cost(plain, 0), "a mix %zu bytes against %zu loses", smaller, plain);
    CHECK(sac__candidate_cost(999, 0) < sac__candidate_cost(1000, 0) && sac__candidate_cost(999, 1) < sac__candidate_cost(1000, 1),
          "without the mix, or both mixing, the smaller wins");
    /* no overflow for the largest frame a stream can hold */
    CHECK(sac__candidate_cost((size_t)UINT32_MAX, 1) > sac__candidate_cost((size_t)UINT32_MAX, 0), "4 GiB frames");
}

static void check_first_step(void)
{
    sac_encode_options o;
    sac_encode_options_init(&o);
    o.target_sted = 0.02, o.target_kg = 0.5;
    CHECK(fabs(sac__rate_first_step(&o) - 0.04) < 1e-12, "the default targets: %g", sac__rate_first_step(&o));
    o.target_kg = 0.125; /* the tighter target rules */
    CHECK(fabs(sac__rate_first_step(&o) - 0.01) < 1e-12, "KG a quarter: %g", sac__rate_first_step(&o));
    o.target_kg = 0, o.target_sted = 0.04;
    CHECK(fabs(sac__rate_first_step(&o) - 0.08) < 1e-12, "STED alone, twice: %g", sac__rate_first_step(&o));
    o.target_sted = 0, o.target_bpvf = 2.0;
    CHECK(sac__rate_first_step(&o) == SAC_PRED_DEFAULT_STEP, "a rate target: %g", sac__rate_first_step(&o));
}

int main(void)
{
    check_candidates();
    check_candidate_cost();
    check_first_step();
    printf("rate_control: %s\n", failures ? "FAILED" : "candidates and first steps as documented");
    return failures != 0;
}
