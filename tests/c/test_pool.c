/* test_pool.c - the thread pool (common/pool.c): every index of a loop runs exactly once, on
 * a worker id below the pool's size, no two at once on one id; several threads submitting
 * at once; loops nested in a loop's body (inline); a pool of 1 and a NULL pool run inline
 * on worker 0; a context's pool follows sac_context_options.threads (0 = the cores, capped). */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "backend/context.h"
#include "common/pool.h"

typedef struct loop {
    unsigned *hits;          /* per index */
    unsigned threads;
    unsigned bad_worker;     /* iterations given a worker id out of range */
    unsigned busy[300];      /* per worker id: iterations running now */
    unsigned overlap;        /* an id running two iterations at once */
    sac_pool *pool;          /* for nested loops */
    unsigned nested_count;
} loop;

static void body(void *arg, size_t i, unsigned worker)
{
    loop *l = arg;
    __atomic_add_fetch(&l->hits[i], 1, __ATOMIC_RELAXED);
    if (worker >= l->threads) {
        __atomic_add_fetch(&l->bad_worker, 1, __ATOMIC_RELAXED);
        return;
    }
    if (__atomic_add_fetch(&l->busy[worker], 1, __ATOMIC_RELAXED) != 1) __atomic_add_fetch(&l->overlap, 1, __ATOMIC_RELAXED);
    volatile unsigned spin = 0; /* uneven work, so that the workers interleave */
    for (unsigned k = 0; k < (i % 7) * 50; k++) spin = spin + k;
    (void)spin;
    __atomic_sub_fetch(&l->busy[worker], 1, __ATOMIC_RELAXED);
}

typedef struct inner {
    unsigned outer_worker;
    unsigned wrong;          /* nested iterations not on the outer iteration's thread id */
    unsigned sum;
} inner;

static void inner_body(void *arg, size_t i, unsigned worker)
{
    inner *in = arg;
    if (worker != in->outer_worker) in->wrong++;
    in->sum += (unsigned)i + 1;
}

static void outer_body(void *arg, size_t i, unsigned worker)
{
    loop *l = arg;
    inner in = {worker, 0, 0};
    sac__pool_for(l->pool, l->nested_count, inner_body, &in);
    const unsigned want = l->nested_count * (l->nested_count + 1) / 2;
    __atomic_add_fetch(&l->hits[i], in.sum == want && !in.wrong ? 1u : 100u, __ATOMIC_RELAXED);
}

static void check_loop(sac_pool *p, size_t count, const char *what)
{
    loop l;
    memset(&l, 0, sizeof l);
    l.hits = calloc(count ? count : 1, sizeof *l.hits);
    l.threads = sac__pool_threads(p);
    sac__pool_for(p, count, body, &l);
    size_t wrong = 0;
    for (size_t i = 0; i < count; i++) wrong += l.hits[i] != 1;
    CHECK(wrong == 0, "%s: %zu of %zu indices not run exactly once", what, wrong, count);
    CHECK(l.bad_worker == 0, "%s: %u worker ids >= %u", what, l.bad_worker, l.threads);
    CHECK(l.overlap == 0, "%s: a worker id ran two iterations at once %u times", what, l.overlap);
    free(l.hits);
}

typedef struct submitter {
    sac_pool *pool;
    unsigned seed;
    unsigned wrong;
} submitter;

static void *submit_many(void *arg)
{
    submitter *s = arg;
    for (unsigned round = 0; round < 16; round++) {
        const size_t count = 1 + (s->seed * 7919u + round * 104729u) % 3000u;
        loop l;
        memset(&l, 0, sizeof l);
        l.hits = calloc(count, sizeof *l.hits);
        l.threads = sac__pool_threads(s->pool);
        sac__pool_for(s->pool, count, body, &l);
        for (size_t i = 0; i < count; i++) s->wrong += l.hits[i] != 1;
        s->wrong += l.bad_worker + l.overlap;
        free(l.hits);
    }
    return NULL;
}

static void check_concurrent(sac_pool *p, unsigned submitters)
{
    pthread_t th[8];
    submitter s[8];
    for (unsigned k = 0; k < submitters; k++) {
        s[k].pool = p;
        s[k].seed = k + 1;
        s[k].wrong = 0;
        CHECK(pthread_create(&th[k], NULL, submit_many, &s[k]) == 0, "pthread_create");
    }
    for (unsigned k = 0; k < submitters; k++) {
        pthread_join(th[k], NULL);
        CHECK(s[k].wrong == 0, "submitter %u of %u: %u wrong iterations", k, submitters, s[k].wrong);
    }
}

static void check_nested(sac_pool *p)
{
    loop l;
    memset(&l, 0, sizeof l);
    const size_t count = 500;
    l.hits = calloc(count, sizeof *l.hits);
    l.pool = p;
    l.nested_count = 37;
    sac__pool_for(p, count, outer_body, &l);
    size_t wrong = 0;
    for (size_t i = 0; i < count; i++) wrong += l.hits[i] != 1;
    CHECK(wrong == 0, "nested loops on %u threads: %zu outer iterations wrong", sac__pool_threads(p), wrong);
    free(l.hits);
}

static void check_context(unsigned requested, unsigned want_min, unsigned want_max)
{
    sac_context_options opt;
    sac_context_options_init(&opt);
    opt.backend = "cpu";
    opt.threads = requested;
    sac_context *ctx = NULL;
    CHECK(sac_context_create(&opt, &ctx) == SAC_OK, "context with threads=%u", requested);
    if (!ctx) return;
    const unsigned n = sac__pool_threads(ctx->pool);
    CHECK(n >= want_min && n <= want_max, "threads=%u: pool of %u, want %u..%u", requested, n, want_min, want_max);
    check_loop(ctx->pool, 1000, "context pool");
    sac_context_destroy(ctx);
}

int main(void)
{
    check_loop(NULL, 100, "NULL pool");
    check_loop(NULL, 0, "NULL pool, empty loop");
    const unsigned sizes[] = {1, 2, 3, 7};
    for (unsigned s = 0; s < sizeof sizes / sizeof *sizes; s++) {
        sac_pool *p = NULL;
        sac_message msg;
        CHECK(sac__pool_create(NULL, &msg, sizes[s], &p) == SAC_OK && p, "pool of %u", sizes[s]);
        if (!p) continue;
        CHECK(sac__pool_threads(p) == sizes[s], "pool of %u says %u", sizes[s], sac__pool_threads(p));
        const size_t counts[] = {0, 1, 2, 5, 1000, 20000};
        for (unsigned c = 0; c < sizeof counts / sizeof *counts; c++) check_loop(p, counts[c], "pool");
        check_concurrent(p, 4);
        check_nested(p);
        sac__pool_destroy(p);
    }
    sac_pool *p = NULL;
    CHECK(sac__pool_create(NULL, NULL, 0, &p) == SAC_ERROR_INVALID_ARGUMENT && !p, "a pool of 0 threads is refused");
    CHECK(sac__pool_threads(NULL) == 1, "NULL pool: 1 thread");
    check_context(1, 1, 1);
    check_context(3, 3, 3);
    check_context(0, 1, 256);
    check_context(100000, 256, 256); /* the cap */
    return failures != 0;
}
