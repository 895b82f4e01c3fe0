/* pool.h - a fixed pool of pthreads that runs parallel loops for the codec.
 *
 * A pool belongs to a sac_context and is created with it: nothing a stream says can start
 * a thread. Its threads wait on a condition variable between loops (no spinning). */
#ifndef SAC_COMMON_POOL_H
#define SAC_COMMON_POOL_H

#include <stddef.h>
#include "sac.h"
#include "common/error.h"

typedef struct sac_pool sac_pool;

/* Creates a pool of threads workers, the caller of sac__pool_for counting as one: 1 starts
 * no thread (every loop then runs inline). threads must be >= 1. The pool's memory comes
 * from a (may be NULL: malloc). On failure (SAC_ERROR_OUT_OF_MEMORY, or SAC_ERROR_INTERNAL
 * when the system refuses a thread) *out is NULL, nothing is left running and msg (may be
 * NULL) says why. */
sac_error sac__pool_create(const sac_allocator *a, sac_message *msg, unsigned threads, sac_pool **out);
/* Stops and joins the threads and frees the pool. p may be NULL. No sac__pool_for call may
 * be in flight. */
void sac__pool_destroy(sac_pool *p);
/* The workers a loop may run on (the caller included); 1 for a NULL pool. */
unsigned sac__pool_threads(const sac_pool *p);

/* One iteration of a loop: index i of the loop, worker the id of the thread running it,
 * < sac__pool_threads(p). Two iterations of one loop that run at the same time have
 * different worker ids, so fn may index per-worker scratch by worker. */
typedef void (*sac_pool_fn)(void *arg, size_t i, unsigned worker);

/* Runs fn(arg, i, worker) once for every i in [0, count), in no fixed order, on the pool's
 * threads and the caller's (worker 0), and returns when every call has returned (their
 * writes are then visible to the caller). p may be NULL (runs inline, worker 0). Several
 * threads may call it on one pool at once: their loops share the threads, each caller
 * working on its own loop too, so none waits on a loop nobody runs. A call from inside fn
 * (a nested loop) runs inline on the calling thread, with that thread's worker id. fn must
 * not fail: it records its own errors in arg. */
void sac__pool_for(sac_pool *p, size_t count, sac_pool_fn fn, void *arg);

#endif
