/* pool.c - the thread pool (pool.h): loops are jobs on a list guarded by one mutex; their
 * iterations are claimed one at a time with an atomic counter, so the lock is taken only to
 * join, leave or finish a job. */
#include "common/pool.h"

#include <pthread.h>
#include <stdint.h>

#include "common/alloc.h"

typedef struct pool_job {
    sac_pool_fn fn;
    void *arg;
    size_t count;
    size_t next;              /* the next unclaimed iteration (atomic) */
    size_t done;              /* iterations finished (atomic) */
    unsigned active;          /* pool threads inside the job (under the lock) */
    struct pool_job *link;    /* the pool's list of jobs with unclaimed iterations */
} pool_job;

typedef struct pool_worker {
    struct sac_pool *pool;
    unsigned id;              /* 1..threads-1; the callers are worker 0 */
    pthread_t thread;
} pool_worker;

struct sac_pool {
    const sac_allocator *alloc;
    unsigned threads;         /* workers, the caller included */
    unsigned started;         /* pool threads running */
    int stop;
    pthread_mutex_t lock;
    pthread_cond_t work;      /* a job was added, or stop */
    pthread_cond_t finished;  /* a job may have finished */
    pthread_key_t self;       /* worker id + 1 of a thread inside one of this pool's jobs */
    pool_job *jobs;
    pool_worker *workers;
};

/* Claims and runs iterations until none is left; wakes the job's submitter when it finished
 * the last one. */
static void run_items(sac_pool *p, pool_job *j, unsigned worker)
{
    for (;;) {
        size_t i = __atomic_fetch_add(&j->next, 1, __ATOMIC_RELAXED);
        if (i >= j->count) return;
        j->fn(j->arg, i, worker);
        if (__atomic_add_fetch(&j->done, 1, __ATOMIC_RELEASE) == j->count) {
            pthread_mutex_lock(&p->lock);
            pthread_cond_broadcast(&p->finished);
            pthread_mutex_unlock(&p->lock);
        }
    }
}

/* Under the lock: drops the jobs whose iterations are all claimed and returns the first
 * with some left, or NULL. */
static pool_job *take_job(sac_pool *p)
{
    while (p->jobs && __atomic_load_n(&p->jobs->next, __ATOMIC_RELAXED) >= p->jobs->count)
        p->jobs = p->jobs->link;
    return p->jobs;
}

static void unlink_job(sac_pool *p, pool_job *j)
{
    for (pool_job **q = &p->jobs; *q; q = &(*q)->link)
        if (*q == j) {
            *q = j->link;
            return;
        }
}

static void *worker_main(void *arg)
{
    pool_worker *w = arg;
    sac_pool *p = w->pool;
    pthread_setspecific(p->self, (void *)(uintptr_t)(w->id + 1));
    pthread_mutex_lock(&p->lock);
    for (;;) {
        pool_job *j;
        while (!p->stop && !(j = take_job(p))) pthread_cond_wait(&p->work, &p->lock);
        if (p->stop) break;
        j->active++;
        pthread_mutex_unlock(&p->lock);
        run_items(p, j, w->id);
        pthread_mutex_lock(&p->lock);
        /* the submitter returns (and its job goes out of scope) only once active is 0 */
        if (--j->active == 0) pthread_cond_broadcast(&p->finished);
    }
    pthread_mutex_unlock(&p->lock);
    return NULL;
}

sac_error sac__pool_create(const sac_allocator *a, sac_message *msg, unsigned threads, sac_pool **out)
{
    *out = NULL;
    if (threads < 1) return sac__fail(msg, SAC_ERROR_INVALID_ARGUMENT, "a pool needs at least 1 thread");
    sac_pool *p = sac__calloc(a, 1, sizeof *p);
    pool_worker *w = threads > 1 ? sac__calloc(a, threads - 1, sizeof *w) : NULL;
    if (!p || (threads > 1 && !w)) {
        sac__free(a, w);
        sac__free(a, p);
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "out of memory for a pool of %u threads", threads);
    }
    p->alloc = a;
    p->threads = threads;
    p->workers = w;
    if (pthread_key_create(&p->self, NULL) != 0) {
        sac__free(a, w);
        sac__free(a, p);
        return sac__fail(msg, SAC_ERROR_INTERNAL, "pthread_key_create failed");
    }
    pthread_mutex_init(&p->lock, NULL);
    pthread_cond_init(&p->work, NULL);
    pthread_cond_init(&p->finished, NULL);
    for (unsigned k = 0; k + 1 < threads; k++) {
        w[k].pool = p;
        w[k].id = k + 1;
        if (pthread_create(&w[k].thread, NULL, worker_main, &w[k]) != 0) {
            sac__pool_destroy(p);
            return sac__fail(msg, SAC_ERROR_INTERNAL, "the system refused thread %u of %u", k + 2, threads);
        }
        p->started++;
    }
    *out = p;
    return SAC_OK;
}

void sac__pool_destroy(sac_pool *p)
{
    if (!p) return;
    pthread_mutex_lock(&p->lock);
    p->stop = 1;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    for (unsigned k = 0; k < p->started; k++) pthread_join(p->workers[k].thread, NULL);
    pthread_cond_destroy(&p->finished);
    pthread_cond_destroy(&p->work);
    pthread_mutex_destroy(&p->lock);
    pthread_key_delete(p->self);
    sac__free(p->alloc, p->workers);
    sac__free(p->alloc, p);
}

unsigned sac__pool_threads(const sac_pool *p) { return p ? p->threads : 1; }

void sac__pool_for(sac_pool *p, size_t count, sac_pool_fn fn, void *arg)
{
    uintptr_t self = p ? (uintptr_t)pthread_getspecific(p->self) : 0;
    if (!p || p->threads == 1 || count <= 1 || self) {
        const unsigned worker = self ? (unsigned)(self - 1) : 0;
        for (size_t i = 0; i < count; i++) fn(arg, i, worker);
        return;
    }
    pool_job j = {fn, arg, count, 0, 0, 0, NULL};
    pthread_mutex_lock(&p->lock);
    j.link = p->jobs;
    p->jobs = &j;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);

    pthread_setspecific(p->self, (void *)(uintptr_t)1);
    run_items(p, &j, 0);
    pthread_setspecific(p->self, NULL);

    pthread_mutex_lock(&p->lock);
    while (__atomic_load_n(&j.done, __ATOMIC_ACQUIRE) < count || j.active > 0)
        pthread_cond_wait(&p->finished, &p->lock);
    unlink_job(p, &j);
    pthread_mutex_unlock(&p->lock);
}
