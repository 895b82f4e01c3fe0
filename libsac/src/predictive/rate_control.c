/* rate_control.c - the predictive encoder's search for the step that meets a target
 * (encode_pass.h). The error grows and the rate falls with the step (up to quantization
 * noise), about as a power of it, so a secant search on log(step) against log(error) reaches
 * a pass within 1.5 % below the target in a few passes; of the passes within 10 % the
 * smallest stream is kept (better_pass). */
#include "predictive/encode_pass.h"

#include <math.h>
#include <string.h>

#include "common/alloc.h"

#define MAX_PASSES 24
/* Rate control stops at a pass within 1.5 % below the target, or after SAC_RATE_PASSES passes
 * at one within 10 %: closer to the target is fewer bits for the same promise. */
#define SAC_RATE_TIGHT 0.985
#define SAC_RATE_PASSES 10
/* The next step is the one the last two passes' power law (error or rate against step, a line
 * in log-log) puts at SAC_RATE_AIM of the target, the middle of the window: a secant in
 * log-log, kept inside the bracket once there is one. Before two passes it assumes
 * SAC_RATE_SLOPE_ERROR (the errors grow about like the step) or SAC_RATE_SLOPE_BPVF. */
#define SAC_RATE_AIM 0.993
#define SAC_RATE_SLOPE_ERROR 1.0
#define SAC_RATE_SLOPE_BPVF (-1.5)
/* A search that has kept a pass inside the window ends once its bracket is this narrow:
 * closer, the error's noise (dead zones, fit choices: several percent within a tenth of a
 * percent of step) outweighs its slope, and a pass learns nothing (bench/README.md,
 * "Threads", the encoder's passes). */
#define SAC_RATE_BRACKET 1.02
/* A search moves by at most a factor 4 per pass until it brackets the target; one that starts
 * from a nearby search's step (another drift cap) by at most this factor. */
#define SAC_RATE_WARM_SPREAD 1.25

static sac_error measure(sac_message *msg, const sac_encode_options *o, size_t n, size_t m, size_t t, const uint32_t *faces,
                         const double *frames, const double *recon, pass_result *r)
{
    sac_error err = SAC_OK;
    r->kg = r->sted = 0;
    if (o->target_kg > 0) err = sac_kg_error(t, n, frames, recon, &r->kg);
    if (err == SAC_OK && o->target_sted > 0) err = sac_sted(t, n, m, faces, frames, recon, &r->sted, NULL, NULL);
    if (err != SAC_OK) return sac__fail(msg, err, "rate control: the error metric failed (%s)", sac_error_name(err));
    return SAC_OK;
}

/* How the pass compares with the target: value / target, where <= 1 meets it; with both
 * error targets the worse of the two (both errors grow with the step, so their maximum does,
 * and the search finds the largest step that meets both). */
static double ratio(const sac_encode_options *o, const pass_result *r, size_t n, size_t t)
{
    if (o->target_bpvf > 0) return 8.0 * (double)r->size / ((double)n * (double)t) / o->target_bpvf;
    const double kg = o->target_kg > 0 ? r->kg / o->target_kg : 0, sted = o->target_sted > 0 ? r->sted / o->target_sted : 0;
    return kg > sted ? kg : sted;
}

/* Rate control promises a pass within 10 % of the target (SAC_RATE_WINDOW): of two passes that
 * meet it, one inside the window beats one below it; else, for an error target the smaller
 * stream wins (the error is not quite monotonic in the step: dead zones, fit choices), for a
 * rate target the smaller step. */
#define SAC_RATE_WINDOW 0.9
static int better_pass(const sac_encode_options *o, const pass_result *cur, double s_cur, const pass_result *best,
                       double s_best, size_t n, size_t t)
{
    if (!best->data) return 1;
    const int in_cur = ratio(o, cur, n, t) >= SAC_RATE_WINDOW, in_best = ratio(o, best, n, t) >= SAC_RATE_WINDOW;
    if (in_cur != in_best) return in_cur;
    return o->target_bpvf <= 0 ? cur->size < best->size : s_cur < s_best;
}

/* log(r) against log(step) between two passes; 0 where they do not give a slope of the sign
 * the target's kind has (errors grow with the step, the rate falls). */
static double log_slope(double s0, double r0, double s1, double r1, int err_target)
{
    if (!(s0 > 0 && s1 > 0 && r0 > 0 && r1 > 0) || s0 == s1) return 0.0;
    const double k = log(r1 / r0) / log(s1 / s0);
    return isfinite(k) && (err_target ? k > 0 : k < 0) ? k : 0.0;
}

/* The next step inside the bracket (s_ok meets the target at r_ok, s_bad does not): the secant
 * in log-log toward SAC_RATE_AIM, kept within the bracket's inner 80 % (in log step) so that
 * every pass narrows it; the bracket's middle where the two give no slope. */
static double next_step_bracketed(double s_ok, double r_ok, double s_bad, double r_bad, int err_target)
{
    const double k = log_slope(s_ok, r_ok, s_bad, r_bad, err_target);
    double t = 0.5;
    if (k != 0.0) t = log(SAC_RATE_AIM / r_ok) / k / log(s_bad / s_ok);
    if (!(t >= 0.1)) t = 0.1;
    if (t > 0.9) t = 0.9;
    return s_ok * pow(s_bad / s_ok, t);
}

/* The next step before the target is bracketed: toward SAC_RATE_AIM along the slope of the
 * last two passes (s_prev 0: none yet, or no usable slope: the kind's typical slope), by at
 * least 2 % and at most a factor spread, in the direction that reaches the other side. */
static double next_step_open(double s, double r, double s_prev, double r_prev, int err_target, double spread)
{
    double k = log_slope(s_prev, r_prev, s, r, err_target);
    if (k == 0.0) k = err_target ? SAC_RATE_SLOPE_ERROR : SAC_RATE_SLOPE_BPVF;
    double f = r > 0 ? pow(SAC_RATE_AIM / r, 1.0 / k) : INFINITY; /* r 0: no error at all */
    if (!(f > 0)) f = 1.0;
    const int up = (r <= 1.0) == (err_target != 0); /* meets an error target: a larger step */
    if (up) f = f < 1.02 ? 1.02 : f > spread ? spread : f;
    else f = f > 1 / 1.02 ? 1 / 1.02 : f < 1 / spread ? 1 / spread : f;
    return s * f;
}

/* sac__rate_first_step's start (encode_pass.h): a typical step at these two targets */
#define SAC_RATE_FIRST_STEP 0.04
#define SAC_RATE_TYPICAL_STED 0.02
#define SAC_RATE_TYPICAL_KG 0.5
double sac__rate_first_step(const sac_encode_options *o)
{
    if (o->target_bpvf > 0) return SAC_PRED_DEFAULT_STEP;
    double f = INFINITY;
    if (o->target_kg > 0) f = o->target_kg / SAC_RATE_TYPICAL_KG;
    if (o->target_sted > 0 && o->target_sted / SAC_RATE_TYPICAL_STED < f) f = o->target_sted / SAC_RATE_TYPICAL_STED;
    return SAC_RATE_FIRST_STEP * f;
}

/* The rate control's search under o's targets and drift cap: best receives the stream of the
 * pass kept (best->data NULL if none met the target; better_pass), best_recon its
 * reconstruction, *best_s its step; adds its passes to st->rate_iterations. The step moves
 * along the secant (next_step_open, by at most a factor 4) until the target is bracketed,
 * from o->step (a guess; none: sac__rate_first_step) or, warm, by at most
 * SAC_RATE_WARM_SPREAD from a nearby search's step, which then is not kept without a look at
 * the other side (it meets the target, a step on the other side of its last one may too). */
sac_error sac__rate_search(pass_job *j, const sac_encode_options *o, int warm, double *best_recon, pass_result *best,
                           double *best_s)
{
    const double spread = warm ? SAC_RATE_WARM_SPREAD : 4.0;
    sac_error err = SAC_OK;
    const size_t n = j->n, t = j->t;
    /* Errors grow with the step, the rate falls: the side that meets the target is the
     * small steps for an error target and the large ones for a rate target. better_pass
     * decides which of the passes that meet it is kept. */
    const int err_target = o->target_bpvf <= 0;
    double s = o->step > 0 ? o->step : sac__rate_first_step(o), s_ok = 0, s_bad = 0, r_ok = 0, r_bad = 0, s_last = 0, r_last = 0;
    pass_result cur;
    unsigned passes = 0;
    while (passes < MAX_PASSES) {
        /* Trying every fit costs 2 SAC_PRED_FITS encodes per frame: a pass reuses the choices
         * of an earlier one of the same search within a factor 2 of its step, with the same
         * group size (the best fit depends on the motion far more than on the step), and one
         * that chooses after another did tries only the candidates near those choices. */
        const unsigned gop = sac__pass_gop(o, s);
        const int choose = !(j->chosen_step > 0 && s < 2 * j->chosen_step && s > j->chosen_step / 2 && gop == j->chosen_gop);
        if (choose) j->chosen_step = s, j->chosen_gop = gop;
        err = sac__encode_pass(j, o, s * j->unit, gop, !choose ? 0 : j->fits_chosen ? SAC_CHOOSE_NEAR : SAC_CHOOSE_ALL, &cur);
        if (err == SAC_OK && choose) j->fits_chosen = 1;
        if (err == SAC_OK) err = measure(j->msg, o, n, j->m, t, j->faces, j->frames, j->recon, &cur);
        passes++;
        if (err != SAC_OK) {
            sac__free(j->a, cur.data);
            break;
        }
        double r = ratio(o, &cur, n, t);
        int meets = r <= 1.0;
        if (meets && better_pass(o, &cur, s, best, *best_s, n, t)) {
            sac__free(j->a, best->data);
            *best = cur;
            *best_s = s;
            memcpy(best_recon, j->recon, t * 3 * n * sizeof(double));
        } else {
            sac__free(j->a, cur.data);
        }
        if (meets && r >= SAC_RATE_TIGHT && (passes > 1 || !warm)) break; /* a warm start brackets first */
        if (meets && r >= SAC_RATE_WINDOW && passes >= SAC_RATE_PASSES) break; /* enough after that many */
        const double s_prev = s_last, r_prev = r_last;
        s_last = s, r_last = r;
        if (meets) s_ok = s, r_ok = r;
        else s_bad = s, r_bad = r;
        if (s_ok > 0 && s_bad > 0) {
            const double width = fabs(log(s_bad / s_ok));
            if (width < 1e-3) break; /* as tight as a step can usefully be */
            /* narrow, with a pass kept inside the window: only the error's noise is left to chase */
            if (width < log(SAC_RATE_BRACKET) && best->data && ratio(o, best, n, t) >= SAC_RATE_WINDOW) break;
            s = next_step_bracketed(s_ok, r_ok, s_bad, r_bad, err_target);
        } else {
            s = next_step_open(s, r, s_prev, r_prev, err_target, spread);
        }
        if (s < 1e-6 || s > 1e4) break;
    }
    j->passes += passes;
    return err;
}

/* The rate control's search again with the alternative alt, its fits chosen afresh, starting
 * from the step best_s of the search that made best (if any); the better pass (better_pass)
 * ends in best, best_s, best_alt and best_recon (*best_recon swapped with scratch,
 * not copied). */
sac_error sac__rate_search_alt(pass_job *j, rate_alt alt_choice, double **best_recon, pass_result *best, double *best_s,
                               rate_alt *best_alt)
{
    const sac_encode_options *o = j->o;
    sac_encode_options alt_o = *o;
    alt_o.drift_max = alt_choice.cap;
    alt_o.vertex_steps = alt_choice.vertex_steps;
    /* the fits are chosen afresh under this cap: the default cap's choices cost bits here */
    j->chosen_step = 0;
    if (best->data) alt_o.step = *best_s; /* a nearby cap's step is close: bracket it finely */
    pass_result alt = {0};
    double alt_s = 0, *alt_recon = sac__alloc(j->a, j->t * 3 * j->n, sizeof(double));
    if (!alt_recon) return sac__fail(j->msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory");
    sac_error err = sac__rate_search(j, &alt_o, best->data != NULL, alt_recon, &alt, &alt_s);
    if (err == SAC_OK && alt.data && better_pass(o, &alt, alt_s, best, *best_s, j->n, j->t)) {
        sac__free(j->a, best->data);
        *best = alt;
        alt.data = NULL;
        *best_s = alt_s;
        *best_alt = alt_choice;
        double *swap = *best_recon;
        *best_recon = alt_recon;
        alt_recon = swap;
    }
    sac__free(j->a, alt.data);
    sac__free(j->a, alt_recon);
    return err;
}

/* Which of the two error targets binds in r: 1 if KG (its share of its target is the larger). */
int sac__rate_kg_binds(const sac_encode_options *o, const pass_result *r)
{
    return r->kg / o->target_kg > r->sted / o->target_sted;
}

