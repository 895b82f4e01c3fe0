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
 *  - There is no global mutable state. A sac_context may be shared between threads:
 *    its OpenCL program cache and its error message are guarded by a lock.
 *    A sac_decoder is used by one thread at a time.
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

#define SAC_VERSION_MAJOR 0
#define SAC_VERSION_MINOR 10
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
    SAC_ERROR_INTERNAL = 16           /* a bug in libsac: please report it */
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
    /* Threads the context's decoders may run on, the calling thread included: 0 (the
     * default) = one per online core, 1 = none started (everything on the caller's thread);
     * at most 256 (larger values are capped). They are started by sac_context_create and
     * stopped by sac_context_destroy, never elsewhere: nothing a stream says can start a
     * thread. Every thread count decodes the same bits. */
    unsigned threads;
} sac_context_options;

SAC_API void sac_context_options_init(sac_context_options *options);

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

/* Called after each frame: done frames of total. A non-zero return is ignored for now. */
typedef int (*sac_progress_fn)(void *user, size_t done, size_t total);

typedef struct sac_encode_options {
    size_t struct_size;       /* set by sac_encode_options_init() */
    sac_mode mode;            /* SAC_MODE_PREDICTIVE (default) or SAC_MODE_PAPER */
    unsigned bases;           /* paper mode: l, manifold harmonic bases, 1..min(nverts-1, 4096); default 100 */
    unsigned bits;            /* paper mode: descriptor quantization bits, 1..24; default 18 */
    unsigned frame0_bits;     /* paper mode: position bits of I-frames, 1..30; default 16 */
    unsigned iframe_period;   /* a random-access frame every K frames; 0 = frame 0 only. Predictive
                                 mode: coded on its own or from frame 0, whichever is smaller */
    int polar;                /* 1: polar decomposition (default); 0: code J's 9 entries (Fig 5) */
    int entropy_coding;       /* 1: adaptive arithmetic coding (default); 0: fixed-width (Fig 9) */
    sac_progress_fn progress; /* optional */
    void *progress_user;
    /* Predictive mode. The grid step, in units of frame 0's mean edge length (default 0.02).
     * Every decoded vertex lies within 4.2 steps of its input in P-frames, 5.9 in B-frames
     * and 7.0 in the B-frames no frame refers to (3 steps the encoder may follow its
     * neighbours' shared error, which STED does not see (drift_max), plus the dead zone: 0.6
     * step per tangent axis of the vertex's local frame and 0.75 along its normal, 2.5 times
     * that in B-frames and 3.5 times in those no frame refers to: 1.14, 2.84 and 3.97 steps),
     * and within a quarter step per coordinate in frame 0 and in random-access frames coded
     * on their own (on a grid twice as fine); errors never accumulate;
     * or a target: target_kg (percent) and/or target_sted (both set: the largest step that
     * meets both), or target_bpvf alone; the encoder then searches the step that meets it from
     * below (a search stops at a pass within 1.5 %; of its passes within 10 % the smallest
     * stream is kept, which may lie further below the target: the error is not quite
     * monotonic in the step; with both error targets, the binding one); for error targets it
     * then searches once more from the step found, with the local fits chosen afresh there. */
    double step;
    double target_kg;
    double target_sted;
    double target_bpvf;
    /* Predictive mode: frames per group (1..64; 0 = the default: the encoder chooses, 8 below
     * a step of 0.2 mean edge lengths and 16 from there, where the longer group costs up to 13 %
     * fewer bits at the same STED). Every gop-th frame is a P-frame (or an I-frame); the frames
     * between are B-frames, predicted from both sides. 1 gives the P-only structure of format
     * 1.0. sac_stream_info.gop says which the stream has. */
    unsigned gop;
    /* Predictive mode: how many local fits the encoder tries per inter-coded frame, keeping
     * the one that codes it smallest (1..4; 0 = the default, all 4). 1 is the rigid fit alone
     * (format 1.1's predictor) and encodes about 4 times faster; all 4 cost 34 to 48 % fewer
     * bits at the same STED on skinned characters (pjump, pdance, samba), 6 to 9 % on
     * horse_collapse and chickencrossing. */
    unsigned fits;
    /* Both modes. 0 (default): the stream keeps the input's vertex and face order exactly
     * (and each face's first corner). The predictive mode codes them as the triangle list in
     * its order, or (format 1.5) as the faces of 2 below followed by the input's face order,
     * whichever is smaller: the latter needs 4 to 11 fewer bits per vertex on the shared
     * animations whose vertex numbering does not follow the face order.
     * 1: the encoder renumbers the vertices and reorders (and rotates) the faces into a
     * traversal order whose connectivity costs far less, once per stream; the decoder, and
     * reconstruction, then give that order, and vertex_map (nverts entries, caller-owned, may
     * be NULL) receives the new index of each input vertex. The orientation of every face is
     * kept. The predictive mode then codes the faces with its traversal coder (format 1.3:
     * 0.65 to 3.0 bits per vertex on the shared animations, against 15 to 33 in the input's
     * order); the paper mode, whose format is unchanged, as a triangle list in a depth-first
     * order (6 to 10).
     * 2 (predictive mode, format 1.4): the vertex order is kept and only the faces are
     * reordered and rotated (orientation kept): the stream codes the faces as with 1 and then
     * each vertex's input index (4 to 9 bits per vertex on the shared animations); the decoder
     * and reconstruction give the input's vertex order, vertex_map receives the identity. */
    int reorder;
    uint32_t *vertex_map;
    /* Predictive mode: how far, in steps, the encoder may follow the error its decoded
     * neighbours share (STED hardly sees a shared error, and following it saves bits; KG sees
     * it). 0 = the default, 3 steps; with both error targets (target_kg and target_sted) the
     * encoder also searches with no cap and then, where KG binds in the smaller stream, with
     * 1.5 steps, and keeps the smallest (two or three searches; the stream does not record
     * which, and with no cap the bounds do not hold: set 3 to keep them);
     * INFINITY = no cap. The error bounds above grow with it:
     * drift_max + 1.14 steps in P-frames, drift_max + 3.97 in B-frames. At loose targets a
     * larger cap is cheaper: with no cap, STED 0.1 costs 2 to 15 % fewer bits on the shared
     * animations, KG growing by 0.1 to 1.2 points (to at most 3.3 %). */
    double drift_max;
    /* Predictive mode, format 1.6: up to how many past anchors (P-frames and the frame that
     * starts their chain) an inter-coded frame may mix into its prediction, each vertex's mix
     * fitted by the decoder to its decoded neighbourhood (no bits; the encoder keeps, per
     * frame, mixing or not, whichever codes smaller). 0 = the default, 8; 1..16; -1: none (the
     * predictor of format 1.5). A decoder holds that many past anchors (8 x 24 bytes per vertex
     * by default) and spends about 2.5 times as long on the frames that mix; on the shared
     * animations the default needs 3 to 36 % fewer bits at STED 0.02 and KG 0.5 % than none. */
    int mixed_refs;
    /* Predictive mode, format 1.7: 0 = the default, each connected component after the first
     * is predicted, where its own decoded surface is still too small (its first vertices),
     * from the surface of the earlier components nearest its first vertex in frame 0 (no
     * bits; the decoder finds the link itself); -1: not (the predictor of format 1.6). On
     * chickencrossing (41 components) the default needs 32 % fewer bits at step 0.035, and
     * the error is lower; with one component the stream is the same. */
    int component_links;
    /* Predictive mode, format 1.8: 0 = the default, the decoder filters each frame once its
     * group is decoded, in two passes, pulling it toward the group's nearby frames (up to 4
     * away) carried onto it by each vertex's 1-ring fit, as far as the encoder (which knows
     * the input) says per frame and pass (a byte each): the residual coder's noise changes
     * from frame to frame, a smoothly moving shape does not. Only the output is filtered:
     * predictions use the frames as decoded, so the frame sections are those of -1.
     * -1: not (the output of format 1.7). Measured under rate control at STED 0.02 and KG
     * 0.5 % (order-free): 1.2 to 12 % fewer bits on horse_collapse, pdance, pjump and samba,
     * 1.2 % more on chickencrossing (KG binds there, which the filter lowers little, and its
     * 3030 vertices make the filter's 4 bytes per frame weigh); decoding takes 1.1 to 1.7
     * times as long. */
    int temporal_filter;
    /* Predictive mode, format 1.9: 1 = each vertex's step in inter-coded frames is the step
     * times the square root of the harmonic mean of its edge lengths in decoded frame 0 over
     * that mean's mean over the vertices, clamped to [1/2, 2] (no bits: the decoder computes
     * it). STED measures each edge's length change relative to its length, so small
     * triangles get a finer step and large ones a coarser; KG, which sees absolute error,
     * grows. The error bounds above hold in each vertex's own steps. -1 = a uniform step.
     * 0 = the default, the encoder's choice: with target_sted, the rate control also
     * searches with 1 where STED binds and keeps the smaller stream (one more search);
     * otherwise uniform. Measured order-free at STED 0.02 and KG 0.5 %: horse_collapse
     * (edge lengths spread widely) 3.9 % fewer bits with 1; pdance and chickencrossing, where
     * KG binds, 3 to 4 % more (the default keeps them uniform). */
    int vertex_steps;
} sac_encode_options;

SAC_API void sac_encode_options_init(sac_encode_options *options);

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
    size_t bytes_basis;    /* BASIS section */
    size_t bytes_pframes;  /* all PFRAME (and predictive mode's BFRAME and, format 1.8, FILTER) sections */
    size_t bytes_iframes;  /* IFRAME sections after frame 0 */
    size_t bases;          /* l actually used */
    size_t flipped;        /* triangles with det J < 0, over all frames */
    size_t degenerate;     /* triangles degenerate in M'_{i-1}, over all frames */
    double step;           /* predictive mode: the grid step used, in units of the mean edge length */
    unsigned rate_iterations; /* predictive mode with a target: encodes the search needed */
    double kg, sted;       /* predictive mode with a target: the error reached */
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

typedef struct sac_stream_info {
    size_t struct_size;
    unsigned version_major, version_minor; /* the stream's format version (libsac 0.7.0 writes 1.6) */
    size_t nverts, ntris, nframes, ncomponents;
    sac_mode mode;
    unsigned bases, bases_requested, bits, frame0_bits, iframe_period;
    int polar, entropy_coding;
    size_t bytes_header, bytes_mesh, bytes_basis, bytes_pframes, bytes_iframes, bytes_total; /* bytes_pframes: as in sac_encode_stats */
    double grid_step;         /* predictive mode: the grid step (absolute units) */
    unsigned gop;             /* predictive mode: frames per group (1: P-frames only) */
    /* predictive mode, format 1.3: 1 if the faces are coded by the traversal coder, so the
     * decoded vertex and face order is the coder's (the encoder's reorder option); 2 (format
     * 1.4, reorder 2) the face order is the coder's and the vertex order the input's; else 0 */
    int order_free;
    unsigned intra_shift;     /* predictive mode, format 1.3: frame 0 and I-frames on grid_step / 2^intra_shift */
    /* predictive mode, format 1.4: the residual coder; 0 that of formats 1.0 to 1.3, 1 models
     * carried between frames and sign contexts (libsac 0.5.0 and later write 1) */
    unsigned residual_coder;
    /* predictive mode: how frame 0 holds the faces (doc/format.md, GRID): 0 the triangle
     * list in its order, 1 the traversal coder's order, 2 (format 1.4) that and the vertex
     * numbering, 3 (format 1.5) those and the input's face order; 0 in the paper mode */
    unsigned connectivity;
    /* predictive mode, format 1.6: the most further references (past anchors) an inter-coded
     * frame may mix into its prediction; 0 before 1.6 and in the paper mode (libsac 0.7.0
     * writes 8) */
    unsigned mixed_refs;
    /* predictive mode, format 1.7: 1 if each connected component after the first is
     * predicted, where its own decoded surface is too small, from the surface of the
     * components before it nearest its first vertex (libsac 0.8.0 writes 1); else 0 */
    unsigned component_links;
    /* predictive mode, format 1.7: the order inter-coded frames code the vertices in: 1, the
     * vertex with the most decoded neighbours first (libsac 0.8.0 writes 1); 0, breadth-first */
    unsigned coding_order;
    /* predictive mode, format 1.7: 1 if the local fits weigh a vertex's decoded neighbours
     * 2.5 times more than the rest of its decoded 2-ring (libsac 0.8.0 writes 1); else 0 */
    unsigned near_weight;
    /* predictive mode, format 1.7: 1 if the local fits' weights fall with each ring vertex's
     * distance from the vertex in the reference frame (libsac 0.8.0 writes 1); else 0 */
    unsigned distance_weight;
    /* predictive mode, format 1.8: the passes of the output's post-filter (FILTER sections;
     * libsac 0.9.0 writes 2 unless temporal_filter is -1); 0: none */
    unsigned temporal_filter;
    /* predictive mode, format 1.9: 1 if each vertex's step follows its edge lengths in frame
     * 0 (sac_encode_options.vertex_steps); else 0 */
    unsigned vertex_steps;
} sac_stream_info;

/* Reads the header and the section table of a stream without decoding it (cheap). */
SAC_API sac_error sac_stream_info_get(const void *data, size_t size, sac_stream_info *info,
                                      char *error_message, size_t error_message_size);

typedef struct sac_decoder sac_decoder;

/* Parses the stream, decodes frame 0 and rebuilds the basis. The decoder keeps its own
 * copy of data. On failure *out is NULL and the context holds the message. Predictive mode:
 * it holds gop + 1 decoded frames of the current group and max(1, mixed_refs) past anchors,
 * 24 bytes per vertex each (sac_stream_info says both), and with format 1.8's filter
 * (sac_stream_info.temporal_filter) 2 gop more: the group's output and the filter's scratch.
 * With the filter a frame's output needs its whole group decoded (a seek decodes it). */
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
/* The index of the frame the next sac_decoder_next_frame call returns. */
SAC_API size_t sac_decoder_position(const sac_decoder *dec);
/* Makes frame the next one returned: decoding restarts at the I-frame at or before it. */
SAC_API sac_error sac_decoder_seek(sac_decoder *dec, size_t frame);
SAC_API size_t sac_decoder_last_error(sac_decoder *dec, char *buf, size_t size);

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

#ifdef __cplusplus
}
#endif

#endif /* SAC_H */
