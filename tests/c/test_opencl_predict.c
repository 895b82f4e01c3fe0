/* test_opencl_predict.c - the predictive decoder's pass 2 on the device (kernels/predict.cl
 * through the OpenCL table's pred_reconstruct) against its C reference, sac__pred_reconstruct.
 *
 * A mesh of two grid components (so that a component's first vertices take the fallbacks:
 * constant velocity, the neighbours' motion; the predictor faces' gradients are only reached
 * where a fit overflows and its faces do not, which no mesh here does), decoded with
 * every plan byte's options on and off and both fit arithmetics, as one call of eight frames:
 * P-frames with and without the frame before (whose reference a holds a vertex far away: built
 * stops there), a B-frame, mixes of further references with
 * and without b (each with its own fit, of either family: format 2.1's fits toward the identity too), a B-frame whose reference b holds a NaN (fits fail,
 * positions stop being finite: built < count), and a frame whose pass 1 stopped half way.
 * The same frames then go one call each, through a second state, so that a state's buffers
 * growing and shrinking is covered.
 *
 * Tolerance 0: built is the same, and every built vertex has the C path's bits (pass 2 is part
 * of the closed loop: a bit off would drift from frame to frame). Exits 77 (meson's "skipped")
 * where there is no OpenCL device with cl_khr_fp64, or libsac has no OpenCL. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "backend/context.h"
#include "predictive/batch.h"
#include "predictive/predictive.h"
#include "predictive/state.h"

#define W 13 /* a component's grid: W x H vertices */
#define H 11
#define NV (2 * W * H)
#define NT (2 * 2 * (W - 1) * (H - 1))
#define NFRAMES 8
#define NREFS 8

static double uniform(unsigned long long *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

static void make_mesh(uint32_t *faces, double *pos0)
{
    size_t t = 0;
    for (int c = 0; c < 2; c++) {
        const uint32_t base = (uint32_t)(c * W * H);
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                double *p = pos0 + 3 * (base + (uint32_t)(y * W + x));
                p[0] = x + 0.2 * (y % 2) + 30.0 * c, p[1] = y * 0.9, p[2] = 0.3 * sin(0.7 * x) * cos(0.5 * y);
            }
        for (int y = 0; y + 1 < H; y++)
            for (int x = 0; x + 1 < W; x++) {
                const uint32_t v = base + (uint32_t)(y * W + x);
                const uint32_t f[6] = {v, v + 1, v + W, v + 1, v + W + 1, v + W};
                memcpy(faces + 3 * t, f, sizeof f);
                t += 2;
            }
    }
}

/* Reference frame j: pos0 bent, twisted and moved a little more for every j, with noise. */
static void make_ref(unsigned long long *s, const double *pos0, int j, double *out)
{
    const double a = 0.05 * (j + 1);
    for (size_t v = 0; v < NV; v++) {
        const double *p = pos0 + 3 * v;
        const double c = cos(a * p[0] * 0.1), sn = sin(a * p[0] * 0.1);
        out[3 * v] = p[0] * (1.0 + 0.01 * j) + 0.003 * (uniform(s) - 0.5);
        out[3 * v + 1] = c * p[1] - sn * p[2] + 0.1 * j + 0.003 * (uniform(s) - 0.5);
        out[3 * v + 2] = sn * p[1] + c * p[2] + 0.02 * j * p[0] + 0.003 * (uniform(s) - 0.5);
    }
}


typedef struct case_frame {
    sac_pred_refs refs;
    sac_pred_frame fr;
} case_frame;

/* The eight frames over refs (NREFS frames), their fits every value of both families (from
 * major's shift); q and rabs random, pos each frame's own. */
static void make_frames(unsigned long long *s, unsigned major, double *const *refs, case_frame *cf, int64_t *q, uint32_t *rabs,
                        double *pos)
{
    memset(cf, 0, NFRAMES * sizeof *cf);
    for (int f = 0; f < NFRAMES; f++) {
        sac_pred_refs *r = &cf[f].refs;
        sac_pred_frame *fr = &cf[f].fr;
        fr->pos = pos + 3 * NV * (size_t)f;
        fr->q = q + 3 * NV * (size_t)f;
        fr->rabs = rabs + NV * (size_t)f;
        fr->count = NV;
        r->a = refs[0];
        r->fit = (unsigned)(f + (int)major * 3) % (2 * SAC_PRED_FITS); /* both families (2.1's fits 4..7 too) */
        switch (f) {
        case 0: break;                                            /* P, no frame before */
        case 1: r->a = refs[7], r->a2 = refs[1]; break;           /* P with the frame before, a far vertex */
        case 2: r->b = refs[2], r->alpha = 0.375; break;          /* B */
        case 3: r->b = refs[2], r->alpha = 0.25, r->nmore = 3; break;  /* a B mix */
        case 4: r->a2 = refs[1], r->nmore = 2; break;             /* a P mix */
        case 5: r->b = refs[6], r->alpha = 0.5; break;            /* b holds a NaN */
        case 6: r->b = refs[2], r->alpha = 0.625, r->nmore = 1; fr->count = NV / 2; break; /* pass 1 stopped */
        default: r->b = refs[3], r->alpha = 0.5, r->nmore = 4; break;
        }
        for (unsigned j = 0; j < r->nmore; j++) r->more[j] = refs[1 + (j + (unsigned)f) % 5];
        for (size_t v = 0; v < NV; v++) rabs[NV * (size_t)f + v] = 0;
        for (size_t k = 0; k < NV; k++)
            for (int c = 0; c < 3; c++) {
                const double u = uniform(s);
                q[3 * NV * (size_t)f + 3 * k + (size_t)c] = u < 0.6 ? 0 : u < 0.8 ? 1 : u < 0.95 ? -2 : 5;
            }
    }
}

static void sizes(const sac_pred *p, const uint32_t *order, case_frame *cf)
{
    (void)p;
    for (int f = 0; f < NFRAMES; f++)
        for (size_t k = 0; k < NV; k++) {
            uint32_t s = 0;
            for (int c = 0; c < 3; c++) s += (uint32_t)llabs(cf[f].fr.q[3 * k + (size_t)c]);
            cf[f].fr.rabs[order[k]] = s;
        }
}

static void to_device(const case_frame *c, sac_backend_pred_frame *d, double *pos)
{
    memset(d, 0, sizeof *d);
    d->a = c->refs.a, d->b = c->refs.b, d->a2 = c->refs.a2, d->nmore = c->refs.nmore;
    for (unsigned j = 0; j < c->refs.nmore; j++) d->more[j] = c->refs.more[j];
    d->fit = c->refs.fit, d->alpha = c->refs.alpha;
    d->count = c->fr.count, d->q = c->fr.q, d->rabs = c->fr.rabs, d->pos = pos;
}

/* Frame f's built vertices against the C path's: the count, then every built position's bits. */
static void compare(const char *what, int f, const uint32_t *order, size_t built_c, const double *pos_c, size_t built_d,
                    const double *pos_d)
{
    CHECK(built_c == built_d, "%s, frame %d: built %zu on the C path, %zu on the device", what, f, built_c, built_d);
    size_t off = 0;
    for (size_t k = 0; k < built_c && k < built_d; k++)
        if (memcmp(pos_c + 3 * (size_t)order[k], pos_d + 3 * (size_t)order[k], 3 * sizeof(double)) != 0) off++;
    CHECK(off == 0, "%s, frame %d: %zu of %zu built positions differ", what, f, off, built_c);
}

int main(void)
{
    sac_context_options co;
    sac_context_options_init(&co);
    char backend[256] = "opencl"; /* SAC_TEST_DEVICE: a device name's substring, as the other device tests take it */
    if (getenv("SAC_TEST_DEVICE")) snprintf(backend, sizeof backend, "opencl:%s", getenv("SAC_TEST_DEVICE"));
    co.backend = backend;
    co.threads = 1;
    sac_context *ctx = NULL;
    if (sac_context_create(&co, &ctx) != SAC_OK || !ctx->be->pred_create) {
        printf("test_opencl_predict: skipped (no OpenCL device, or libsac without OpenCL)\n");
        sac_context_destroy(ctx);
        return 77;
    }
    if (!sac__opencl_has_fp64(ctx->cl)) {
        printf("test_opencl_predict: skipped (the device has no cl_khr_fp64)\n");
        sac_context_destroy(ctx);
        return 77;
    }
    uint32_t faces[3 * NT];
    static double pos0[3 * NV], refbuf[NREFS][3 * NV], pos_c[NFRAMES][3 * NV], pos_d[NFRAMES][3 * NV], normal[3 * NV];
    static int64_t q[NFRAMES * 3 * NV];
    static uint32_t rabs[NFRAMES * NV];
    double *refs[NREFS];
    make_mesh(faces, pos0);
    const double origin[3] = {0, 0, 0};
    unsigned long long s = 2412;
    for (int j = 0; j < NREFS; j++) make_ref(&s, pos0, j, refs[j] = refbuf[j]);
    refbuf[6][3 * (W * H + 2 * W + 5) + 1] = NAN; /* in the second component */
    /* a vertex 1e155 away in frame 7: its normal overflows, so its position is not finite */
    refbuf[7][3 * (W * H / 2) + 0] += 1e155;
    static const unsigned plans[3] = {SAC_PRED_PLAN_ALL, 0, SAC_PRED_PLAN_ORDER | SAC_PRED_PLAN_DIST};
    size_t frames_run = 0;
    for (int pi = 0; pi < 3; pi++)
        for (unsigned major = 1; major <= 2; major++) {
            sac_message msg;
            msg.text[0] = 0;
            sac_pred *p = NULL;
            sac_error e = sac__pred_create(NULL, &msg, NV, NT, faces, origin, 0.01, plans[pi], &p);
            if (e == SAC_OK && (plans[pi] & SAC_PRED_PLAN_LINKS)) e = sac__pred_link(p, &msg, pos0);
            if (e == SAC_OK && (plans[pi] & SAC_PRED_PLAN_VSTEP)) e = sac__pred_scale(p, &msg, pos0);
            CHECK(e == SAC_OK, "sac__pred_create: %s", msg.text);
            if (e != SAC_OK) break;
            sac__pred_set_arith(p, major);
            char what[64];
            snprintf(what, sizeof what, "plan %#x, major %u", plans[pi], major);
            case_frame cf[NFRAMES];
            make_frames(&s, major, refs, cf, q, rabs, &pos_c[0][0]);
            const uint32_t *order = p->order;
            sizes(p, order, cf);
            size_t built_c[NFRAMES];
            for (int f = 0; f < NFRAMES; f++) built_c[f] = sac__pred_reconstruct(p, &cf[f].refs, &cf[f].fr, normal);
            CHECK(built_c[0] == NV && built_c[1] < NV && built_c[5] < NV && built_c[6] == NV / 2,
                  "%s: the C path built %zu, %zu, %zu, %zu", what, built_c[0], built_c[1], built_c[5], built_c[6]);
            /* one call for all eight, then one call each on a second state */
            for (int mode = 0; mode < 2; mode++) {
                sac_pred_device dev;
                e = sac__pred_device_open(&dev, p, ctx, &msg);
                CHECK(e == SAC_OK && dev.st, "%s: opening the device: %s", what, msg.text);
                if (e != SAC_OK || !dev.st) break;
                sac_backend_pred_frame df[NFRAMES];
                for (int f = 0; f < NFRAMES; f++) to_device(&cf[f], &df[f], pos_d[f]);
                memset(pos_d, 0, sizeof pos_d);
                if (mode == 0) {
                    e = dev.be->pred_reconstruct(dev.st, &msg, NFRAMES, df);
                } else {
                    for (int f = NFRAMES; f-- > 0 && e == SAC_OK;) e = dev.be->pred_reconstruct(dev.st, &msg, 1, &df[f]);
                }
                CHECK(e == SAC_OK, "%s: pred_reconstruct: %s", what, msg.text);
                for (int f = 0; f < NFRAMES && e == SAC_OK; f++, frames_run++)
                    compare(mode ? "one by one" : what, f, order, built_c[f], pos_c[f], df[f].built, pos_d[f]);
                sac__pred_device_close(&dev);
            }
            sac__pred_destroy(p);
        }
    sac_context_destroy(ctx);
    printf("test_opencl_predict: %zu frames compared, %d failures\n", frames_run, failures);
    return failures != 0;
}
