/* mesh_traversal.c - connectivity coder that does not keep the order: the decoder rebuilds
 * the mesh in a canonical traversal order, so the gate edge is implicit (Edgebreaker /
 * cut-border-machine style). Encoder and decoder run the same function (code_mesh), so
 * their states cannot drift apart. All the state is in the NEW numbering.
 *
 * State
 *   - the decoded faces, in decode order; a decoded face's corner k is c = 3*f + k, its
 *     edge k is f[k] -> f[k+1] (indices mod 3);
 *   - next_id: new vertices are numbered 0, 1, 2, ... in order of first appearance;
 *   - per vertex, the corners of the decoded faces at it, newest first ("its corners");
 *   - per decoded edge, a flag "paired": a decoded face holds its twin (the reversed edge).
 *     When a face is decoded, each of its edges a -> b is looked up among the newest
 *     SCAN_MAX corners of b: every decoded edge b -> a found there and the new edge are
 *     flagged paired. (A face decoded across a gate pairs with the gate directly.) The cap
 *     keeps a hostile fan linear; beyond it an edge just counts as unpaired;
 *   - a stack of open edges, each a decoded corner (its edge x -> y and the opposite
 *     corner z), at most 3 * ntris;
 *   - a cache of the 16 most recently seen vertices (each corner of a decoded face, in
 *     corner order, enters it unless already in it; no move to front).
 *
 * Loop until ntris faces are decoded:
 *   - stack empty: a SEED face. Its corners are three vertices (the generic vertex code,
 *     roles seed 0, 1, 2; corner 1 may be a candidate among the neighbours of corner 0,
 *     corner 2 among those of corner 1 then corner 0). The face is decoded as coded, its
 *     edges 0, 1, 2 are pushed in that order (edge 2 is popped first).
 *     Encoder: the lowest-index input face not yet coded, in its input rotation.
 *   - else pop the top edge x -> y (opposite z). If it is paired, nothing is coded. Else a
 *     bit "a face follows" (context: the previous such bit). If 1, the face is (y, x, w):
 *     w is coded with the gate vertex code; then the edges x -> w and w -> y are pushed in
 *     that order (w -> y is popped next: the traversal turns around y first).
 *     Encoder: the face is the lowest-index input face not yet coded that holds the
 *     directed edge y -> x; none (a boundary, a face already coded, a non-manifold or
 *     flipped neighbour, which later become seeds): 0.
 *
 * Gate vertex code for w: a bit "new" (w = next_id++), with a context by hist (the classes
 * of the last two gate vertices, 4 * older + last; class 0 new, 1 candidate 0, 2 candidate
 * 1, 3 anything else; 0 at the start) and by the number of decoded corners at y and at x
 * counted before this face (each 0..7, saturating). Else the candidates (below): a bit "in
 * the list" (only if the list is not empty), then the index as a binary tree of width
 * ceil(log2(list size)) (0 bits for a list of one), contexts per (last gate class, width).
 * Else the generic code without its "new" bit.
 * Candidates for the gate x -> y (opposite z), most likely first, never x, y or z, each
 * vertex once (first place), at most CAND_MAX (the rest dropped); "the corners of v" are
 * its newest SCAN_MAX corners, newest first:
 *   1. "R": for each corner of y whose (outgoing) edge y -> u is unpaired: u;
 *   2. "L": for each corner of x whose incoming edge u -> x is unpaired: u;
 *   3. the border walk, WALK steps: r = y, l = x; each step r = succ(r), then l = pred(l),
 *      each listed when it exists; succ(v) is the target of the unpaired outgoing edge of
 *      the newest such corner of v, pred(v) the source of the unpaired incoming edge of
 *      the newest such corner; a side stops for good where it finds none;
 *   4. for each corner of y, then of x: the vertex after it in its face, then the one
 *      before it.
 * (On a manifold, 1 and 2 are Edgebreaker's R and L; 3 finds its S vertices along the
 * cut border; the adaptive index tree learns which comes first.)
 *
 * Generic vertex code (seed corners and escapes), each bit with a context per role:
 *   a bit "new" (not for an escape: already said); then, for seed corners 1 and 2 when
 *   there are candidates (phase 4 above for corner 0 as v, for corner 2 first corner 1
 *   then corner 0; never an earlier corner), "in the list" and the index as above
 *   (contexts of the role, class slot 0); then a bit "in the 16-entry cache" and the slot
 *   as a 4-bit tree (slot 0 = most recent entry); else adaptive Exp-Golomb (symbols.h,
 *   unsigned) of next_id - 1 - v. A decoder rejects a slot beyond the entries, a value
 *   >= next_id, a new vertex when next_id == nverts, and a repeated vertex in a face.
 *
 * Caps (part of the format: encoder and decoder must use the same): SCAN_MAX 64 corners
 * per vertex scanned, CAND_MAX 64 candidates, WALK 16 border steps per side.
 *
 * Vertices in no face get the ids after the last coded one (encoder: in input order); the
 * decoder needs nothing for them. */
#include "mesh_traversal.h"

#include <stdlib.h>

#include "common/alloc.h"
#include "coding/rc_dual.h"
#include "coding/symbols.h"

#define NONE UINT32_MAX
#define CACHE 16 /* power of two: slots are 4-bit symbols */
#define SLOT_BITS 4
#define SCAN_MAX 64 /* corners of a vertex looked at, newest first */
#define CAND_MAX 64
#define CAND_BITS 6 /* indices < CAND_MAX */
#define DEG_CTX 8   /* contexts by the number of corners at x, at y (saturating) */
#define HIST 16     /* contexts by the classes of the last two gate vertices */
#define WALK 16     /* border steps from y forward and from x backward */
enum { ROLE_GATE, ROLE_SEED0, ROLE_SEED1, ROLE_SEED2, ROLES };

typedef struct trav_models {
    sac_rc_bit follows[2];                 /* by the previous "follows" bit */
    sac_rc_bit gate_new[HIST][DEG_CTX][DEG_CTX]; /* by hist, corners at y, corners at x */
    sac_rc_bit seed_new[ROLES];            /* ROLE_SEED* */
    sac_rc_bit in_cand[ROLES];
    sac_rc_bit cand[ROLES][4][CAND_BITS + 1][1u << CAND_BITS]; /* by the last gate class (gate only), width */
    sac_rc_bit is_cached[ROLES];
    sac_rc_bit slot[ROLES][1u << SLOT_BITS];
    sac_eg_model back[ROLES];
} trav_models;

/* the encoder's view of the input: directed edges sorted by (from, to, face) */
typedef struct dir_edge {
    uint32_t from, to, face;
} dir_edge;

typedef struct trav {
    sac_rc_dual rc; /* exactly one of rc.e, rc.d */
    sac_message *msg;
    size_t nverts, ntris;
    trav_models *m;
    uint32_t *out;      /* ntris x 3 decoded faces (new numbering) */
    size_t nout;
    uint32_t *head;     /* nverts: newest corner at the vertex, NONE if none */
    uint32_t *cnext;    /* 3 ntris: the next older corner at the same vertex */
    uint32_t *ncorner;  /* nverts: corners at the vertex, saturating at DEG_CTX - 1 */
    uint8_t *paired;    /* 3 ntris: edge k of the face is paired */
    uint32_t *stack;    /* 3 ntris corners */
    size_t top;
    uint8_t *mark;      /* nverts scratch flags, all zero between uses */
    uint32_t cand[CAND_MAX];
    unsigned ncand;
    uint32_t cache[CACHE];
    unsigned cache_head, cache_count;
    uint32_t next_id;
    unsigned prev_follows;
    unsigned hist;       /* classes of the last two gate vertices: 4 * older + last */
    unsigned last_class; /* of the last code_vertex: 0 new, 1 candidate 0, 2 candidate 1, 3 other */
    /* encoder only */
    const uint32_t *in; /* input faces */
    uint32_t *newid;    /* nverts: input -> new, NONE until seen */
    uint32_t *oldid;    /* nverts: new -> input */
    uint8_t *visited;   /* ntris input faces coded */
    dir_edge *edges;    /* 3 ntris sorted */
    uint32_t *cursor;   /* 3 ntris: at a group's first entry, the first entry maybe unvisited */
    size_t seed;        /* input faces below are all visited */
} trav;

static unsigned width(unsigned n) /* bits for an index < n */
{
    unsigned w = 0;
    while (w < CAND_BITS && (1u << w) < n) w++;
    return w;
}

static uint32_t corner_vertex(const trav *c, uint32_t corner) { return c->out[corner]; }
static uint32_t succ_corner(uint32_t corner) { return corner - corner % 3 + (corner % 3 + 1) % 3; }
static uint32_t pred_corner(uint32_t corner) { return corner - corner % 3 + (corner % 3 + 2) % 3; }

/* ---- the cache of recent vertices */
static unsigned cache_pos(const trav *c, unsigned slot) { return (c->cache_head - slot) & (CACHE - 1); }

static int cache_find(const trav *c, uint32_t v)
{
    for (unsigned i = 0; i < c->cache_count; i++)
        if (c->cache[cache_pos(c, i)] == v) return (int)i;
    return -1;
}

/* ---- candidates */
static void cand_add(trav *c, uint32_t u)
{
    if (c->ncand >= CAND_MAX || c->mark[u]) return;
    c->mark[u] = 1;
    c->cand[c->ncand++] = u;
}

/* Phase 3 (and the seeds' lists): the successor and predecessor of each corner of v. */
static void cand_neighbours(trav *c, uint32_t v)
{
    unsigned n = 0;
    for (uint32_t k = c->head[v]; k != NONE && n < SCAN_MAX && c->ncand < CAND_MAX; k = c->cnext[k], n++) {
        cand_add(c, corner_vertex(c, succ_corner(k)));
        cand_add(c, corner_vertex(c, pred_corner(k)));
    }
}

/* Clears the marks of the list and of the excluded vertices. */
static void cand_unmark(trav *c, const uint32_t *excl, unsigned nexcl)
{
    for (unsigned i = 0; i < c->ncand; i++) c->mark[c->cand[i]] = 0;
    for (unsigned i = 0; i < nexcl; i++) c->mark[excl[i]] = 0;
}

/* The border successor of v (the target of its newest unpaired outgoing edge), or NONE. */
static uint32_t open_succ(const trav *c, uint32_t v)
{
    unsigned n = 0;
    for (uint32_t k = c->head[v]; k != NONE && n < SCAN_MAX; k = c->cnext[k], n++)
        if (!c->paired[k]) return corner_vertex(c, succ_corner(k));
    return NONE;
}

/* The border predecessor of v (the source of its newest unpaired incoming edge), or NONE. */
static uint32_t open_pred(const trav *c, uint32_t v)
{
    unsigned n = 0;
    for (uint32_t k = c->head[v]; k != NONE && n < SCAN_MAX; k = c->cnext[k], n++)
        if (!c->paired[pred_corner(k)]) return corner_vertex(c, pred_corner(k));
    return NONE;
}

static void border_walk(trav *c, uint32_t x, uint32_t y)
{
    uint32_t r = y, l = x;
    for (int s = 0; s < WALK && (r != NONE || l != NONE); s++) {
        if (r != NONE && (r = open_succ(c, r)) != NONE) cand_add(c, r);
        if (l != NONE && (l = open_pred(c, l)) != NONE) cand_add(c, l);
    }
}

static void gate_candidates(trav *c, uint32_t x, uint32_t y, uint32_t z)
{
    c->ncand = 0;
    c->mark[x] = c->mark[y] = c->mark[z] = 1;
    unsigned n = 0;
    for (uint32_t k = c->head[y]; k != NONE && n < SCAN_MAX; k = c->cnext[k], n++)
        if (!c->paired[k]) cand_add(c, corner_vertex(c, succ_corner(k))); /* R: open y -> u */
    n = 0;
    for (uint32_t k = c->head[x]; k != NONE && n < SCAN_MAX; k = c->cnext[k], n++) {
        uint32_t p = pred_corner(k); /* edge p -> x is edge pred_corner of the face */
        if (!c->paired[p]) cand_add(c, corner_vertex(c, p)); /* L: open u -> x */
    }
    border_walk(c, x, y);
    cand_neighbours(c, y);
    cand_neighbours(c, x);
    uint32_t excl[3] = {x, y, z};
    cand_unmark(c, excl, 3);
}

/* ---- vertices */

/* Codes (encoder: want, NONE for a new vertex) or decodes a vertex. role: ROLE_*; with the
 * candidates in c->cand. Returns the vertex, or NONE after filling the message when the
 * decoded vertex is impossible. A new vertex is numbered here. */
static uint32_t code_vertex(trav *c, unsigned role, sac_rc_bit *new_ctx, uint32_t want, size_t t)
{
    trav_models *m = c->m;
    const char *bad = NULL;
    uint32_t v = NONE;
    c->last_class = 3;
    if (new_ctx && sac__dual_bit(&c->rc, new_ctx, want == NONE)) {
        if (c->next_id >= c->nverts) {
            bad = "a new vertex beyond the vertex count";
        } else {
            v = c->next_id++;
            c->last_class = 0;
        }
        goto done;
    }
    if (c->ncand) {
        unsigned idx = 0;
        if (c->rc.e)
            while (idx < c->ncand && c->cand[idx] != want) idx++;
        if (sac__dual_bit(&c->rc, &m->in_cand[role], idx < c->ncand)) {
            unsigned w = width(c->ncand);
            idx = sac__dual_tree(&c->rc, m->cand[role][role == ROLE_GATE ? c->hist % 4 : 0][w], w, idx);
            if (idx >= c->ncand) bad = "candidate index out of range";
            else v = c->cand[idx];
            c->last_class = idx < 2 ? 1 + idx : 3;
            goto done;
        }
    }
    int slot = c->rc.e ? cache_find(c, want) : -1;
    if (sac__dual_bit(&c->rc, &m->is_cached[role], slot >= 0)) {
        unsigned s = sac__dual_tree(&c->rc, m->slot[role], SLOT_BITS, (unsigned)slot);
        if (s >= c->cache_count) bad = "vertex cache slot out of range";
        else v = c->cache[cache_pos(c, s)];
    } else {
        /* range check before the difference, which could otherwise wrap */
        uint64_t back = sac__dual_eg_unsigned(&c->rc, &m->back[role], c->rc.e ? (uint64_t)c->next_id - 1 - want : 0);
        if (back >= c->next_id) bad = "vertex not yet seen";
        else v = (uint32_t)(c->next_id - 1 - back);
    }
done:
    if (bad) {
        sac__fail(c->msg, SAC_ERROR_CORRUPT_STREAM, "mesh traversal: face %zu: %s", t, bad);
        return NONE;
    }
    return v;
}

/* ---- the decoded mesh */

/* Appends face (a, b, q); gate: the corner whose edge the face was decoded across (its
 * edge 0, b -> a, is that gate's twin), or NONE for a seed. */
static void add_face(trav *c, uint32_t a, uint32_t b, uint32_t q, uint32_t gate)
{
    uint32_t f = (uint32_t)c->nout++, base = 3 * f;
    uint32_t v[3] = {a, b, q};
    for (int k = 0; k < 3; k++) {
        c->out[base + (uint32_t)k] = v[k];
        c->paired[base + (uint32_t)k] = 0;
    }
    if (gate != NONE) {
        c->paired[gate] = 1;
        c->paired[base] = 1;
    }
    /* pair the other edges a -> b among the newest corners of b, before linking f in */
    for (int k = gate != NONE ? 1 : 0; k < 3; k++) {
        uint32_t from = v[k], to = v[(k + 1) % 3];
        unsigned n = 0;
        for (uint32_t j = c->head[to]; j != NONE && n < SCAN_MAX; j = c->cnext[j], n++)
            if (corner_vertex(c, succ_corner(j)) == from) {
                c->paired[j] = 1;
                c->paired[base + (uint32_t)k] = 1;
            }
    }
    for (int k = 0; k < 3; k++) {
        uint32_t corner = base + (uint32_t)k;
        c->cnext[corner] = c->head[v[k]];
        c->head[v[k]] = corner;
        if (c->ncorner[v[k]] < DEG_CTX - 1) c->ncorner[v[k]]++;
        if (cache_find(c, v[k]) >= 0) continue;
        c->cache_head = (c->cache_head + 1) & (CACHE - 1);
        c->cache[c->cache_head] = v[k];
        if (c->cache_count < CACHE) c->cache_count++;
    }
}

static void push(trav *c, uint32_t corner) { c->stack[c->top++] = corner; }

/* ---- the encoder's lookups in the input */
static int edge_cmp(const void *pa, const void *pb)
{
    const dir_edge *a = pa, *b = pb;
    if (a->from != b->from) return a->from < b->from ? -1 : 1;
    if (a->to != b->to) return a->to < b->to ? -1 : 1;
    return a->face < b->face ? -1 : a->face > b->face;
}

/* The lowest-index unvisited input face holding the directed edge from -> to, or NONE. */
static uint32_t find_face(trav *c, uint32_t from, uint32_t to)
{
    size_t lo = 0, hi = 3 * c->ntris;
    while (lo < hi) { /* first entry >= (from, to) */
        size_t mid = lo + (hi - lo) / 2;
        const dir_edge *d = &c->edges[mid];
        if (d->from < from || (d->from == from && d->to < to)) lo = mid + 1;
        else hi = mid;
    }
    if (lo == 3 * c->ntris || c->edges[lo].from != from || c->edges[lo].to != to) return NONE;
    /* faces ascend within the group and only get visited: a cursor keeps this linear */
    size_t i = c->cursor[lo];
    while (i < 3 * c->ntris && c->edges[i].from == from && c->edges[i].to == to && c->visited[c->edges[i].face]) i++;
    c->cursor[lo] = (uint32_t)i;
    if (i < 3 * c->ntris && c->edges[i].from == from && c->edges[i].to == to) return c->edges[i].face;
    return NONE;
}

static uint32_t enc_want(const trav *c, uint32_t input_vertex) { return c->newid[input_vertex]; }

static void enc_seen(trav *c, uint32_t input_vertex, uint32_t v)
{
    if (c->newid[input_vertex] == NONE) {
        c->newid[input_vertex] = v;
        c->oldid[v] = input_vertex;
    }
}

/* ---- the shared state machine */
static sac_error code_mesh(trav *c)
{
    trav_models *m = c->m;
    while (c->nout < c->ntris) {
        size_t t = c->nout;
        if (c->top == 0) {
            /* a seed face */
            const uint32_t *g = NULL;
            if (c->rc.e) {
                while (c->visited[c->seed]) c->seed++;
                g = c->in + 3 * c->seed;
                c->visited[c->seed] = 1;
            }
            uint32_t v[3];
            for (int k = 0; k < 3; k++) {
                c->ncand = 0;
                if (k >= 1) {
                    /* neighbours of the earlier corners: a face touching known geometry */
                    uint32_t excl[2] = {v[0], k == 2 ? v[1] : v[0]};
                    c->mark[v[0]] = 1;
                    if (k == 2) {
                        c->mark[v[1]] = 1;
                        cand_neighbours(c, v[1]);
                    }
                    cand_neighbours(c, v[0]);
                    cand_unmark(c, excl, 2);
                }
                uint32_t want = c->rc.e ? enc_want(c, g[k]) : 0;
                v[k] = code_vertex(c, ROLE_SEED0 + (unsigned)k, &m->seed_new[ROLE_SEED0 + k], want, t);
                if (v[k] == NONE) goto fail;
                if ((k >= 1 && v[k] == v[0]) || (k == 2 && v[k] == v[1])) {
                    sac__fail(c->msg, SAC_ERROR_CORRUPT_STREAM, "mesh traversal: face %zu: a repeated vertex", t);
                    goto fail;
                }
                if (c->rc.e) enc_seen(c, g[k], v[k]);
            }
            add_face(c, v[0], v[1], v[2], NONE);
            uint32_t base = 3 * (uint32_t)t;
            for (uint32_t k = 0; k < 3; k++) push(c, base + k);
        } else {
            uint32_t gate = c->stack[--c->top];
            if (c->paired[gate]) continue; /* the face across is decoded already */
            uint32_t x = c->out[gate], y = c->out[succ_corner(gate)], z = c->out[pred_corner(gate)];
            uint32_t gf = NONE;
            if (c->rc.e) gf = find_face(c, c->oldid[y], c->oldid[x]);
            unsigned follows = sac__dual_bit(&c->rc, &m->follows[c->prev_follows], gf != NONE);
            c->prev_follows = follows;
            if (follows) {
                uint32_t want = 0, wi = 0;
                if (c->rc.e) {
                    const uint32_t *g = c->in + 3 * (size_t)gf;
                    int j = 0;
                    while (g[j] != c->oldid[y]) j++; /* g[j] -> g[j+1] is y -> x */
                    wi = g[(j + 2) % 3];
                    want = enc_want(c, wi);
                    c->visited[gf] = 1;
                }
                gate_candidates(c, x, y, z);
                uint32_t w = code_vertex(c, ROLE_GATE, &m->gate_new[c->hist][c->ncorner[y]][c->ncorner[x]], want, t);
                if (w == NONE) goto fail;
                if (w == x || w == y) {
                    sac__fail(c->msg, SAC_ERROR_CORRUPT_STREAM, "mesh traversal: face %zu: a repeated vertex", t);
                    goto fail;
                }
                c->hist = (c->hist * 4 + c->last_class) % HIST;
                if (c->rc.e) enc_seen(c, wi, w);
                add_face(c, y, x, w, gate);
                uint32_t base = 3 * (uint32_t)t;
                push(c, base + 1); /* x -> w */
                push(c, base + 2); /* w -> y: popped next */
            }
        }
        /* a valid block is never read past its end: stop at once, not after ntris
         * garbage faces (the count comes from the header) */
        if (c->rc.d && sac__reader_failed(c->rc.d->in))
            return sac__fail(c->msg, SAC_ERROR_TRUNCATED_STREAM, "mesh traversal: the stream ends inside face %zu of %zu",
                             c->nout, c->ntris);
    }
    return SAC_OK;
fail:
    /* zeros fed past the end decode as garbage: name the real cause */
    if (c->rc.d && sac__reader_failed(c->rc.d->in))
        return sac__fail(c->msg, SAC_ERROR_TRUNCATED_STREAM, "mesh traversal: the stream ends inside face %zu of %zu",
                         c->nout, c->ntris);
    return SAC_ERROR_CORRUPT_STREAM;
}

static sac_error run(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, sac_rc_decoder *d, size_t nverts,
                     size_t ntris, const uint32_t *in, uint32_t *out, uint32_t *newid)
{
    trav c = {0};
    c.rc.e = e;
    c.rc.d = d;
    c.msg = msg;
    c.nverts = nverts;
    c.ntris = ntris;
    c.out = out;
    c.in = in;
    c.newid = newid;
    sac_error err = SAC_OK;
    /* corners and vertices are uint32 with NONE reserved */
    if (ntris >= (size_t)(NONE / 3) || nverts >= (size_t)NONE)
        return sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mesh traversal: too large (%zu vertices, %zu triangles)",
                         nverts, ntris);
    size_t nc = 3 * ntris + 1;
    c.m = sac__alloc(a, 1, sizeof *c.m);
    c.head = sac__alloc(a, nverts + 1, sizeof *c.head);
    c.ncorner = sac__calloc(a, nverts + 1, sizeof *c.ncorner);
    c.mark = sac__calloc(a, nverts + 1, 1);
    c.cnext = sac__alloc(a, nc, sizeof *c.cnext);
    c.paired = sac__alloc(a, nc, 1);
    c.stack = sac__alloc(a, nc, sizeof *c.stack);
    int ok = c.m && c.head && c.ncorner && c.mark && c.cnext && c.paired && c.stack;
    if (ok && e) {
        c.oldid = sac__alloc(a, nverts + 1, sizeof *c.oldid);
        c.visited = sac__calloc(a, ntris + 1, 1);
        c.edges = sac__alloc(a, nc, sizeof *c.edges);
        c.cursor = sac__alloc(a, nc, sizeof *c.cursor);
        ok = c.oldid && c.visited && c.edges && c.cursor;
    }
    if (!ok) {
        err = sac__fail(msg, SAC_ERROR_OUT_OF_MEMORY, "mesh traversal: out of memory (%zu triangles)", ntris);
        goto out;
    }
    for (size_t v = 0; v < nverts; v++) c.head[v] = NONE;
    if (e) {
        for (size_t v = 0; v < nverts; v++) newid[v] = NONE;
        for (size_t j = 0; j < 3 * ntris; j++) {
            c.edges[j].from = in[j];
            c.edges[j].to = in[j - j % 3 + (j % 3 + 1) % 3];
            c.edges[j].face = (uint32_t)(j / 3);
            c.cursor[j] = (uint32_t)j;
        }
        if (ntris) qsort(c.edges, 3 * ntris, sizeof *c.edges, edge_cmp);
    }
    trav_models *m = c.m;
    sac__rc_bits_init(m->follows, 2);
    sac__rc_bits_init(&m->gate_new[0][0][0], HIST * DEG_CTX * DEG_CTX);
    sac__rc_bits_init(m->seed_new, ROLES);
    sac__rc_bits_init(m->in_cand, ROLES);
    sac__rc_bits_init(&m->cand[0][0][0][0], sizeof m->cand / sizeof(sac_rc_bit));
    sac__rc_bits_init(m->is_cached, ROLES);
    sac__rc_bits_init(&m->slot[0][0], sizeof m->slot / sizeof(sac_rc_bit));
    for (int r = 0; r < ROLES; r++) sac__eg_model_init(&m->back[r]);
    err = code_mesh(&c);
    if (err == SAC_OK && e) {
        /* vertices in no face: the last ids, in input order */
        uint32_t id = c.next_id;
        for (size_t v = 0; v < nverts; v++)
            if (newid[v] == NONE) newid[v] = id++;
    }
out:
    sac__free(a, c.m);
    sac__free(a, c.head);
    sac__free(a, c.ncorner);
    sac__free(a, c.mark);
    sac__free(a, c.cnext);
    sac__free(a, c.paired);
    sac__free(a, c.stack);
    sac__free(a, c.oldid);
    sac__free(a, c.visited);
    sac__free(a, c.edges);
    sac__free(a, c.cursor);
    return err;
}

sac_error sac__traversal_encode(const sac_allocator *a, sac_message *msg, sac_rc_encoder *e, size_t nverts,
                                size_t ntris, const uint32_t *faces, uint32_t *faces_out, uint32_t *newid)
{
    return run(a, msg, e, NULL, nverts, ntris, faces, faces_out, newid);
}

sac_error sac__traversal_decode(const sac_allocator *a, sac_message *msg, sac_rc_decoder *d, size_t nverts,
                                size_t ntris, uint32_t *faces)
{
    return run(a, msg, NULL, d, nverts, ntris, NULL, faces, NULL);
}
