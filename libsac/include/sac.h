/*
 * sac.h - libsac, Spectral Animation Compression for triangle-mesh animations.
 *
 * This is the only public header. Every exported symbol carries the sac_ prefix.
 *
 * Conventions (fixed for the whole API):
 *  - Every function that can fail returns a sac_error. SAC_OK is 0; the numeric
 *    values of the enum are pinned and never reused.
 *  - A human-readable message for the last failure is kept in the object the call
 *    was made on (context, decoder); read it with sac_context_last_error() /
 *    sac_decoder_last_error().
 *  - Output arrays are caller-owned unless a function says it allocates; memory
 *    that libsac allocates for the caller is released with sac_free().
 *  - No global mutable state, but one lock: the paper mode's eigen solver (ARPACK) keeps
 *    Fortran SAVE state, so its calls are serialized process-wide. A sac_context may be
 *    shared between threads: its OpenCL program cache, thread pool and error message are
 *    guarded. A sac_decoder is used by one thread at a time.
 *  - Arrays: faces are uint32 triples (0-based, m x 3, row-major); positions are
 *    x,y,z triples per vertex; an animation is frame-major (t x n x 3).
 */
#ifndef SAC_H
#define SAC_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && defined(SAC_BUILDING_DLL)
#define SAC_API __declspec(dllexport)
#elif defined(__GNUC__) || defined(__clang__)
#define SAC_API __attribute__((visibility("default")))
#else
#define SAC_API
#endif

/* ---------------------------------------------------------------- version */

#define SAC_VERSION_MAJOR 1
#define SAC_VERSION_MINOR 4
#define SAC_VERSION_PATCH 0
/* MAJOR*10000 + MINOR*100 + PATCH */
#define SAC_VERSION_NUMBER (SAC_VERSION_MAJOR * 10000 + SAC_VERSION_MINOR * 100 + SAC_VERSION_PATCH)

/* The version the library was built as (compare with SAC_VERSION_NUMBER). */
SAC_API unsigned sac_version_number(void);
/* "MAJOR.MINOR.PATCH" */
SAC_API const char *sac_version_string(void);

/* ----------------------------------------------------------------- errors */

/* Pinned values: new codes are appended, none is renumbered. */
typedef enum sac_error {
    SAC_OK = 0,
    SAC_ERROR_INVALID_ARGUMENT = 1,   /* a NULL pointer, a zero count, an option out of range */
    SAC_ERROR_OUT_OF_MEMORY = 2,
    SAC_ERROR_BUFFER_TOO_SMALL = 3,   /* a caller-owned output buffer is too small */
    SAC_ERROR_BAD_MESH = 4,           /* invalid input mesh: indices, NaN, degenerate input */
    SAC_ERROR_CORRUPT_STREAM = 5,     /* the bitstream is malformed */
    SAC_ERROR_TRUNCATED_STREAM = 6,   /* the bitstream ends early */
    SAC_ERROR_CHECKSUM_MISMATCH = 7,  /* a section's checksum does not match */
    SAC_ERROR_UNSUPPORTED_VERSION = 8,/* not a libsac stream, or a newer format version */
    SAC_ERROR_BASIS_MISMATCH = 9,     /* the decoder's spectral basis differs from the encoder's */
    SAC_ERROR_NUMERICAL = 10,         /* a factorization or eigen solve failed */
    SAC_ERROR_NO_DEVICE = 11,         /* the requested OpenCL device does not exist */
    SAC_ERROR_OPENCL = 12,            /* an OpenCL call failed */
    SAC_ERROR_KERNEL_BUILD = 13,      /* an OpenCL program failed to build (log in the message) */
    SAC_ERROR_UNSUPPORTED = 14,       /* a feature this build does not have */
    SAC_ERROR_END_OF_STREAM = 15,     /* frame-at-a-time decoding has no more frames */
    SAC_ERROR_INTERNAL = 16,          /* a bug in libsac: please report it */
    SAC_ERROR_CANCELLED = 17          /* the caller's progress callback asked to stop */
} sac_error;

/* The enumerator's name, e.g. "SAC_ERROR_BAD_MESH"; "SAC_ERROR_UNKNOWN" for other values. */
SAC_API const char *sac_error_name(sac_error err);

/* -------------------------------------------------------------- allocator */

/* Optional allocator hooks. alloc returns NULL on failure; free accepts NULL.
 * Memory from alloc must be suitably aligned for double. */
typedef struct sac_allocator {
    void *(*alloc)(void *user, size_t size);
    void (*free)(void *user, void *ptr);
    void *user;
} sac_allocator;

/* ---------------------------------------------------------------- context */

typedef struct sac_context sac_context;

typedef struct sac_context_options {
    /* Set by sac_context_options_init(): lets the struct grow without breaking the ABI. */
    size_t struct_size;
    /* NULL: malloc/free. Copied into the context; must outlive it. */
    const sac_allocator *allocator;
    /* "cpu", "opencl" (the default OpenCL device), "auto" (OpenCL if a device is
     * present, else cpu; the default when NULL), or a device name: "opencl:<substring>".
     * The environment variable SAC_OPENCL=0 makes "auto" choose cpu. */
    const char *backend;
    /* Optional: where sac_context_create writes its error message when it fails (there is
     * then no context to ask). NUL-terminated, truncated to error_message_size. */
    char *error_message;
    size_t error_message_size;
    /* Threads the context's decoders and predictive-mode encodes may run on, the calling
     * thread included: 0 (the default) = one per online core, 1 = none started (everything on
     * the caller's thread); at most 256 (larger values are capped). They are started by
     * sac_context_create and stopped by sac_context_destroy, never elsewhere: nothing a
     * stream says can start a thread. Every thread count decodes the same bits and encodes
     * the same bytes. */
    unsigned threads;
} sac_context_options;

/* Sets every field of *options to its default and struct_size to size, writing exactly size
 * bytes (a program built against an older sac.h passes its smaller struct's size and gets
 * that struct's fields). Call it as sac_context_options_init(&options). */
SAC_API void sac_context_options_init_sized(sac_context_options *options, size_t size);
static inline void sac_context_options_init(sac_context_options *options)
{
    sac_context_options_init_sized(options, sizeof *options);
}

/* Creates a context. options may be NULL (defaults). On failure *out is NULL. */
SAC_API sac_error sac_context_create(const sac_context_options *options, sac_context **out);
SAC_API void sac_context_destroy(sac_context *ctx);

/* Copies the last error message (NUL-terminated, truncated to size) into buf and returns
 * the full message length. buf may be NULL when size is 0. */
SAC_API size_t sac_context_last_error(sac_context *ctx, char *buf, size_t size);

/* The backend the context runs on: "cpu" or "opencl:<device name>". */
SAC_API const char *sac_context_backend(const sac_context *ctx);

/* Releases memory that libsac allocated for the caller (streams from sac_encode). */
SAC_API void sac_free(sac_context *ctx, void *ptr);

/* Lists the available backends, one per line: "cpu" first, then "opencl:<device name>"
 * for each OpenCL device. Writes at most size bytes (NUL-terminated) and sets *needed
 * (if not NULL) to the full length including the NUL. */
SAC_API sac_error sac_list_backends(char *buf, size_t size, size_t *needed);

/* ------------------------------------------------------------ stage API */
/* The per-frame stages, exposed so that callers and tests can check each backend
 * against the plain C reference. They run on the context's backend. */

typedef enum sac_precision {
    SAC_PRECISION_DOUBLE = 0, /* falls back to float on OpenCL devices without cl_khr_fp64 */
    SAC_PRECISION_FLOAT = 1
} sac_precision;

/* Deformation gradient per triangle from src to dst (Sumner & Popovic 2004): a fourth
 * vertex v4 = v1 + (e1 x e2) / sqrt(|e1 x e2|) is added to each triangle, and
 * J = [dst edges] [src edges]^-1. out_J holds ntris row-major 3x3 matrices (9 doubles).
 * A triangle that is degenerate in src (zero area) gets the identity.
 * Preconditions: every face index < nverts. */
SAC_API sac_error sac_deformation_gradients(sac_context *ctx, sac_precision precision,
                                            size_t nverts, size_t ntris, const uint32_t *faces,
                                            const double *src, const double *dst, double *out_J);

/* Polar decomposition J = U P of count row-major 3x3 matrices: U in SO(3), P symmetric.
 * When det J < 0 (a triangle turned inside out) U stays a rotation and P has one
 * negative eigenvalue, so U P = J still holds. out_U and out_P hold count x 9 doubles. */
SAC_API sac_error sac_polar_decompose(sac_context *ctx, sac_precision precision, size_t count,
                                      const double *J, double *out_U, double *out_P);

/* Rotation log in the skew basis of the paper's eq 7, A = a1 e1 + a2 e2 + a3 e3 with
 * A[0][1] = a1, A[0][2] = a2, A[1][2] = a3 (A antisymmetric). out_a holds count x 3. */
SAC_API sac_error sac_rotation_log(sac_context *ctx, sac_precision precision, size_t count,
                                   const double *U, double *out_a);

/* The inverse of sac_rotation_log: U = exp(A). out_U holds count x 9 doubles. */
SAC_API sac_error sac_rotation_exp(sac_context *ctx, sac_precision precision, size_t count,
                                   const double *a, double *out_U);

/* ---------------------------------------------------------------- metrics */

/* KG error (Karni & Gotsman 2004), in percent:
 *   100 ||A - A'||_F / ||A - E(A)||_F, E(A) holding each frame's centroid.
 * orig and dec are nframes x nverts x 3. */
SAC_API sac_error sac_kg_error(size_t nframes, size_t nverts, const double *orig,
                               const double *dec, double *out_kg);

/* STED (Vasa & Skala 2011) with the reference tool's defaults (dt = 0.0003, window of
 * 5 frames, c = 9.144e-5, positions scaled by 1 / the diameter of original frame 0).
 * Any of out_sted, out_spatial, out_temporal may be NULL. */
SAC_API sac_error sac_sted(size_t nframes, size_t nverts, size_t ntris, const uint32_t *faces,
                           const double *orig, const double *dec, double *out_sted,
                           double *out_spatial, double *out_temporal);

/* ------------------------------------------------------------------ codec */

typedef enum sac_mode {
    SAC_MODE_PAPER = 0,      /* the method of the paper's section 3, faithful (bitstream mode 0) */
    SAC_MODE_PREDICTIVE = 1  /* the default: every frame on one grid, each vertex predicted by the
                              * deformation gradient of its decoded neighbourhood (mode 1) */
} sac_mode;

/* Called after each coded frame (for a rate search, after each pass's frames): done of total.
 * A non-zero return cancels the encode: sac_encode returns SAC_ERROR_CANCELLED and writes
 * nothing to *out_data, *out_size, reconstruction or stats. */
typedef int (*sac_progress_fn)(void *user, size_t done, size_t total);

/* For the options that the encoder can choose itself. */
#define SAC_AUTO (-1)

/* sac_encode_options_init() sets every field to its default; change only what you need.
 * An option of the other mode left changed is an error naming it (SAC_ERROR_INVALID_ARGUMENT),
 * so that no setting is silently ignored. */
typedef struct sac_encode_options {
    size_t struct_size;       /* set by sac_encode_options_init() */
    sac_mode mode;            /* SAC_MODE_PREDICTIVE (default) or SAC_MODE_PAPER */

    /* ---- both modes */
    /* A random-access frame every K frames (seeking restarts there); 0 (default): frame 0 only. */
    unsigned iframe_period;
    /* 0 (default): the stream keeps the input's vertex and face order exactly. 1: the encoder
     * renumbers the vertices and reorders the faces (orientation kept) into the order its
     * connectivity coder is cheapest in; the decoder, and reconstruction, give that order, and
     * vertex_map (nverts entries, caller-owned, may be NULL) receives each input vertex's new
     * index. 2 (predictive mode): only the faces are reordered; the vertex order is kept. */
    int reorder;
    uint32_t *vertex_map;
    sac_progress_fn progress; /* optional */
    void *progress_user;

    /* ---- predictive mode (SAC_MODE_PREDICTIVE) */
    /* The grid step, in mean edge lengths of frame 0 (default 0.02), or a target instead:
     * target_kg (percent) and/or target_sted (both: the largest step meeting both), or
     * target_bpvf alone; the encoder then searches the step that meets it from below.
     * Error bound (any frame, any vertex, in steps): drift_max plus the dead zone, 1.14 steps
     * in P-frames, 2.84 in B-frames, 3.97 in B-frames no frame refers to; a quarter step per
     * coordinate in frame 0 and random-access frames coded on their own. */
    double step;
    double target_kg;
    double target_sted;
    double target_bpvf;
    /* Frames per group, 1..64 (1: P-frames only); 0 (default): the encoder chooses by the step. */
    unsigned gop;
    /* Local fits tried per inter-coded frame and family (the ring's rotation's, and the
     * identity's), the smallest kept: 1 (the rigid fit and the translation
     * alone, the fastest encode) .. 4 (default). */
    unsigned fits;
    /* How far, in steps, the encoder may follow the error its decoded neighbours share (STED
     * hardly sees it; following it saves bits). >= 0, INFINITY: no cap. SAC_AUTO (default): 3,
     * and with both error targets the encoder also tries no cap and 1.5 and keeps the smallest
     * stream (the error bound above then does not hold: set 3 to keep it). */
    double drift_max;
    /* Past anchors an inter-coded frame may mix into its prediction, 0 (none) .. 16; default 8.
     * The decoder holds that many past frames. */
    unsigned mixed_refs;
    /* 1 (default): a connected component's first vertices are predicted from the nearest
     * surface decoded before it; 0: from their own component alone. */
    int component_links;
    /* 1 (default): the decoder filters each group's output toward its nearby frames, as far as
     * the encoder says per frame (a byte each); predictions use the frames as decoded. 0: off. */
    int temporal_filter;
    /* 1: each vertex's step follows its edge lengths in frame 0 (finer where triangles are
     * small); 0: a uniform step; SAC_AUTO (default): with target_sted, the encoder tries both
     * and keeps the smaller stream, else uniform. */
    int vertex_steps;
    /* Decode speed against bits, 0 .. 4, 1 (default): each level caps the decoder's work per
     * vertex, 0: none (the fewest bits), 1: at most 4 mixed references (of mixed_refs) and one
     * post-filter pass, 2: 2 and one, 3: no mixed references and no post-filter, 4: as 3 and
     * no rotation (the fits toward the identity alone), the ring's weights not by distance
     * (sac_tuning.distance_weight taken as 0). At levels 0-3 the encoder
     * chooses, per frame, between the local fits by the ring's rotation and those toward the
     * identity, which need none (doc/format.md: the stream's version says it may use
     * them). The stream says what it uses. bench/README.md gives each level's bits and
     * decode time. */
    unsigned decode_speed;

    /* ---- paper mode (SAC_MODE_PAPER) */
    unsigned bases;           /* l, manifold harmonic bases, 1..min(nverts-1, 4096); default 100 */
    unsigned bits;            /* descriptor quantization bits, 1..24; default 18 */
    unsigned frame0_bits;     /* position bits of frame 0 and I-frames, 1..30; default 16 */
    int polar;                /* 1 (default): polar decomposition; 0: code J's 9 entries (Fig 5) */
    int entropy_coding;       /* 1 (default): adaptive arithmetic coding; 0: fixed-width (Fig 9) */
    /* The closed loop can diverge on some animations. The encoder measures each frame's error
     * (KG error of the frame, percent) against its reconstruction; sac_encode_stats reports the
     * worst. error_bound (> 0; default 10) is the bound past which sac_encode_stats counts a
     * frame (Python warns). error_iframes 1: a frame whose error passes the bound is coded
     * again as an I-frame (which resets the loop); 0 (default, the paper's method): never. */
    double error_bound;
    int error_iframes;

    /* ---- experimental (SAC_EXPERIMENTAL below): NULL (default) or the encoder's constants */
    const struct sac_tuning *tuning;
} sac_encode_options;

/* As sac_context_options_init_sized: every default, writing exactly size bytes. Call it as
 * sac_encode_options_init(&options). */
SAC_API void sac_encode_options_init_sized(sac_encode_options *options, size_t size);
static inline void sac_encode_options_init(sac_encode_options *options)
{
    sac_encode_options_init_sized(options, sizeof *options);
}

/* Where the encoder spent its time (seconds, summed over frames) and its bytes. The step
 * names follow the paper's outline (section 3.7). */
typedef struct sac_encode_stats {
    size_t struct_size;
    double t_frame0;       /* step 1: code and decode M_0 */
    double t_basis;        /* step 2: Laplacian, eigen solve, projection operators */
    double t_gradient;     /* 3a */
    double t_polar;        /* 3b (and log) */
    double t_project;      /* 3c: spectral descriptors */
    double t_code;         /* 3d: quantization and entropy coding */
    double t_restore;      /* 3e: descriptors -> fields -> J */
    double t_solve;        /* 3f: least-squares reconstruction */
    size_t bytes_header;   /* preamble + header */
    size_t bytes_mesh;     /* frame 0 (MESH section) */
    size_t bytes_basis;    /* paper mode: the BASIS section */
    size_t bytes_pframes;  /* the inter-coded frames' sections (predictive mode: with FILTER's) */
    size_t bytes_iframes;  /* IFRAME sections after frame 0 */
    size_t bases;          /* l actually used */
    size_t flipped;        /* triangles with det J < 0, over all frames */
    size_t degenerate;     /* triangles degenerate in M'_{i-1}, over all frames */
    double step;           /* predictive mode: the grid step used, in units of the mean edge length */
    unsigned rate_iterations; /* predictive mode with a target: encodes the search needed */
    double kg, sted;       /* predictive mode with a target: the error reached */
    size_t bytes_grid;     /* predictive mode: the GRID section */
    /* paper mode: the largest frame error (KG error of one frame, percent) and its frame, the
     * frames past options.error_bound, and those coded again as I-frames (error_iframes) */
    double worst_frame_error;
    size_t worst_frame, frames_over_bound, iframes_added;
} sac_encode_stats;

/* Encodes nframes frames (frames: nframes x nverts x 3 floats) of a mesh with fixed
 * connectivity (faces: ntris x 3). On success *out_data (free with sac_free) holds
 * *out_size bytes. Optional: reconstruction (nframes x nverts x 3 floats, caller-owned)
 * receives exactly what a decoder will output; stats (struct_size set) the step times.
 * Preconditions: nverts >= 3, ntris >= 1, nframes >= 1, indices < nverts, finite input. */
SAC_API sac_error sac_encode(sac_context *ctx, const sac_encode_options *options, size_t nverts,
                             size_t ntris, size_t nframes, const uint32_t *faces,
                             const float *frames, void **out_data, size_t *out_size,
                             float *reconstruction, sac_encode_stats *stats);

/* What a stream holds, from its header and GRID section (nothing decoded). Fields of the other
 * mode are 0. doc/format.md defines each. */
typedef struct sac_stream_info {
    size_t struct_size;
    unsigned version_major, version_minor; /* the stream's format version */
    size_t nverts, ntris, nframes, ncomponents;
    sac_mode mode;
    /* paper mode */
    unsigned bases, bases_requested, bits, frame0_bits, iframe_period;
    int polar, entropy_coding;
    /* section sizes, as in sac_encode_stats; bytes_basis is the paper mode's BASIS section */
    size_t bytes_header, bytes_mesh, bytes_basis, bytes_pframes, bytes_iframes, bytes_total;
    /* predictive mode */
    double grid_step;         /* the inter-coded frames' grid step (absolute units) */
    unsigned gop;             /* frames per group (1: P-frames only) */
    int order_free;           /* 1: vertices and faces in the coder's order; 2: faces only; 0: the input's */
    unsigned intra_shift;     /* frame 0 and I-frames on grid_step / 2^intra_shift */
    unsigned residual_coder;  /* 1: models carried between frames, sign contexts; 0: afresh per frame */
    unsigned connectivity;    /* how frame 0 holds the faces: 0 list, 1 traversal, 2 + numbering, 3 + face order */
    unsigned mixed_refs;      /* past anchors a frame may mix into its prediction (the decoder holds them) */
    unsigned component_links; /* 1: components' first vertices predicted from the surface nearest them */
    unsigned coding_order;    /* 1: vertices coded most-decoded-neighbours first; 0: breadth-first */
    unsigned near_weight;     /* 1: a ring's decoded neighbours weigh more in the local fits */
    unsigned distance_weight; /* 1: ring weights fall with distance */
    unsigned temporal_filter; /* the output post-filter's passes (0: none) */
    unsigned vertex_steps;    /* 1: each vertex's step follows its edge lengths in frame 0 */
    size_t bytes_grid;        /* the GRID section */
} sac_stream_info;

/* Reads the header and the section table of a stream without decoding it (cheap). */
SAC_API sac_error sac_stream_info_get(const void *data, size_t size, sac_stream_info *info,
                                      char *error_message, size_t error_message_size);

typedef struct sac_decoder sac_decoder;

/* Checks the framing of the whole stream, decodes frame 0 (paper mode: rebuilds the basis too)
 * and keeps its own copy of data. On failure *out is NULL and the context holds the message.
 * A stream damaged after frame 0 opens; decoding stops at the damage with its error. Memory:
 * sac_decoder_estimate_memory. Predictive mode with a temporal filter: a frame's output needs
 * its whole group decoded (a seek decodes it). */
SAC_API sac_error sac_decoder_create(sac_context *ctx, const void *data, size_t size,
                                     sac_decoder **out);
SAC_API void sac_decoder_destroy(sac_decoder *dec);
SAC_API sac_error sac_decoder_info(const sac_decoder *dec, sac_stream_info *info);
/* Copies the connectivity: capacity is in uint32 entries (>= 3 ntris). */
SAC_API sac_error sac_decoder_faces(sac_decoder *dec, uint32_t *faces, size_t capacity);
/* Decodes the next frame into positions (capacity in floats, >= 3 nverts). The first call
 * gives frame 0. SAC_ERROR_END_OF_STREAM after the last frame. A damaged frame returns its
 * error; the frames before it stay valid. */
SAC_API sac_error sac_decoder_next_frame(sac_decoder *dec, float *positions, size_t capacity);
/* Whether the decoder applies the stream's output post-filter (enabled 1, the default) or
 * returns its frames as decoded (0): less decode time for rougher frames, bench/README.md
 * measures both. The filter shapes only the output, never a later frame's prediction, so a
 * switch at any time gives the frames a decoder created with that setting gives, and nothing
 * drifts. With it off, a predictive decoder on one thread decodes a group's frames (in
 * coding order) only as far as a request needs, not the whole group. No effect on a stream
 * without the filter or in the paper mode. SAC_ERROR_INVALID_ARGUMENT for a NULL dec or
 * enabled other than 0 and 1. */
SAC_API sac_error sac_decoder_set_postfilter(sac_decoder *dec, int enabled);
/* The index of the frame the next sac_decoder_next_frame call returns. */
SAC_API size_t sac_decoder_position(const sac_decoder *dec);
/* Makes frame the next one returned: decoding restarts at the I-frame at or before it. */
SAC_API sac_error sac_decoder_seek(sac_decoder *dec, size_t frame);
SAC_API size_t sac_decoder_last_error(sac_decoder *dec, char *buf, size_t size);
/* Where the decoder's per-vertex predictions (the predictive mode's pass 2) and its
 * post-filter run: the context's "opencl:<device>" where they run on its device (a context
 * whose backend names OpenCL, "opencl" or "opencl:<device>", on a device with cl_khr_fp64;
 * "auto" keeps them on the C path), else "cpu", with the reason in parentheses where a device refused or failed
 * (decoding goes on on the C path: both give the same bits). A paper-mode stream: the
 * context's backend. The string lives in dec until the next call or sac_decoder_destroy. */
SAC_API const char *sac_decoder_backend(sac_decoder *dec);

/* Decodes frames first .. first + count - 1 into positions (capacity in floats, >= count x
 * nverts x 3; frame first + i at positions + 3 nverts i), as that many sac_decoder_next_frame
 * calls after sac_decoder_seek(dec, first) would, and leaves the decoder there: the next
 * frame-at-a-time call returns frame first + count. Predictive mode: the frames decode on the
 * context's threads (sac_context_options.threads), the same bits for every thread count.
 * Errors: SAC_ERROR_INVALID_ARGUMENT (NULL dec or positions, count 0, frames past the last),
 * SAC_ERROR_BUFFER_TOO_SMALL; a damaged frame returns its error, the frames before it in
 * positions stay valid. Allocates nothing beyond the decoder's own memory. */
SAC_API sac_error sac_decoder_decode_range(sac_decoder *dec, size_t first, size_t count, float *positions,
                                           size_t capacity);

/* The most bytes a decoder of the stream info describes (from sac_stream_info_get) allocates
 * through the context's allocator, from sac_decoder_create to sac_decoder_destroy, on a
 * context of threads threads (as sac_context_options.threads; 0: the online cores), the
 * stream's own copy included; the context's own memory is not. Predictive mode only: 0 for a
 * paper-mode stream (its basis and factorization are not bounded here) or an info that is
 * NULL or not filled in. */
SAC_API size_t sac_decoder_estimate_memory(const sac_stream_info *info, unsigned threads);

/* Decodes a whole stream into frames (capacity in floats, >= nframes x nverts x 3) and,
 * if faces is not NULL, the connectivity (faces_capacity uint32 entries), on the context's
 * threads. */
SAC_API sac_error sac_decode(sac_context *ctx, const void *data, size_t size, float *frames,
                             size_t capacity, uint32_t *faces, size_t faces_capacity);

/* ------------------------------------------------------------ experimental
 * Not part of the stable API: these may change or go in any release. Define SAC_EXPERIMENTAL
 * before including sac.h to see them. They tune the predictive encoder only: every stream
 * they produce is an ordinary stream that any decoder reads. */
#ifdef SAC_EXPERIMENTAL
typedef struct sac_tuning {
    size_t struct_size;            /* set by sac_tuning_init() */
    double dead_zone;              /* P-frames: |residual| below this (steps) codes as 0, tangent axes */
    double dead_zone_normal;       /* the same along the vertex normal */
    double b_dead_zone_scale;      /* B-frames' dead zone over the P-frames' */
    double leaf_dead_zone_scale;   /* the same for B-frames no frame refers to */
    double drift_follow;           /* the part of the decoded neighbours' shared error the encoder follows */
    double drift_max;              /* the cap (steps) that drift_max SAC_AUTO starts from */
    unsigned intra_shift;          /* frame 0 and I-frames on a grid 2^intra_shift times finer (0..8) */
    unsigned residual_coder;       /* 1: models carried between frames and sign contexts; 0: afresh per frame */
    int most_decoded_order;        /* 1: vertices coded most-decoded-neighbours first; 0: breadth-first */
    int near_weight;               /* 1: a ring's decoded neighbours weigh more in the local fits */
    int distance_weight;           /* 1: ring weights fall with distance */
    int keep_orders_traversal;     /* 1: reorder 0 may code both orders through the traversal coder */
} sac_tuning;
SAC_API void sac_tuning_init(sac_tuning *tuning);
#endif

#ifdef __cplusplus
}
#endif

#endif /* SAC_H */
