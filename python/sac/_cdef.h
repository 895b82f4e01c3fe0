/* The cffi view of libsac/include/sac.h: the same declarations without preprocessor
 * lines (cffi's cdef takes none). tests/python/test_binding.py checks that every SAC_API
 * function of sac.h is declared here with the same signature. */
typedef enum sac_error {
    SAC_OK = 0,
    SAC_ERROR_INVALID_ARGUMENT = 1,
    SAC_ERROR_OUT_OF_MEMORY = 2,
    SAC_ERROR_BUFFER_TOO_SMALL = 3,
    SAC_ERROR_BAD_MESH = 4,
    SAC_ERROR_CORRUPT_STREAM = 5,
    SAC_ERROR_TRUNCATED_STREAM = 6,
    SAC_ERROR_CHECKSUM_MISMATCH = 7,
    SAC_ERROR_UNSUPPORTED_VERSION = 8,
    SAC_ERROR_BASIS_MISMATCH = 9,
    SAC_ERROR_NUMERICAL = 10,
    SAC_ERROR_NO_DEVICE = 11,
    SAC_ERROR_OPENCL = 12,
    SAC_ERROR_KERNEL_BUILD = 13,
    SAC_ERROR_UNSUPPORTED = 14,
    SAC_ERROR_END_OF_STREAM = 15,
    SAC_ERROR_INTERNAL = 16,
    SAC_ERROR_CANCELLED = 17
} sac_error;

unsigned sac_version_number(void);
const char *sac_version_string(void);
const char *sac_error_name(sac_error err);

typedef struct sac_allocator {
    void *(*alloc)(void *user, size_t size);
    void (*free)(void *user, void *ptr);
    void *user;
} sac_allocator;

typedef struct sac_context sac_context;

typedef struct sac_context_options {
    size_t struct_size;
    const sac_allocator *allocator;
    const char *backend;
    char *error_message;
    size_t error_message_size;
    unsigned threads;
} sac_context_options;

void sac_context_options_init_sized(sac_context_options *options, size_t size);
sac_error sac_context_create(const sac_context_options *options, sac_context **out);
void sac_context_destroy(sac_context *ctx);
size_t sac_context_last_error(sac_context *ctx, char *buf, size_t size);
const char *sac_context_backend(const sac_context *ctx);
void sac_free(sac_context *ctx, void *ptr);
sac_error sac_list_backends(char *buf, size_t size, size_t *needed);

typedef enum sac_precision {
    SAC_PRECISION_DOUBLE = 0,
    SAC_PRECISION_FLOAT = 1
} sac_precision;

sac_error sac_deformation_gradients(sac_context *ctx, sac_precision precision,
                                    size_t nverts, size_t ntris, const uint32_t *faces,
                                    const double *src, const double *dst, double *out_J);
sac_error sac_polar_decompose(sac_context *ctx, sac_precision precision, size_t count,
                              const double *J, double *out_U, double *out_P);
sac_error sac_rotation_log(sac_context *ctx, sac_precision precision, size_t count,
                           const double *U, double *out_a);
sac_error sac_rotation_exp(sac_context *ctx, sac_precision precision, size_t count,
                           const double *a, double *out_U);

sac_error sac_kg_error(size_t nframes, size_t nverts, const double *orig,
                       const double *dec, double *out_kg);
sac_error sac_sted(size_t nframes, size_t nverts, size_t ntris, const uint32_t *faces,
                   const double *orig, const double *dec, double *out_sted,
                   double *out_spatial, double *out_temporal);

typedef enum sac_mode {
    SAC_MODE_PAPER = 0,
    SAC_MODE_PREDICTIVE = 1
} sac_mode;

typedef int (*sac_progress_fn)(void *user, size_t done, size_t total);

typedef struct sac_encode_options {
    size_t struct_size;
    sac_mode mode;
    unsigned iframe_period;
    int reorder;
    uint32_t *vertex_map;
    sac_progress_fn progress;
    void *progress_user;
    double step;
    double target_kg;
    double target_sted;
    double target_bpvf;
    unsigned gop;
    unsigned fits;
    double drift_max;
    unsigned mixed_refs;
    int component_links;
    int temporal_filter;
    int vertex_steps;
    unsigned decode_speed;
    unsigned bases;
    unsigned bits;
    unsigned frame0_bits;
    int polar;
    int entropy_coding;
    double error_bound;
    int error_iframes;
    const struct sac_tuning *tuning;
} sac_encode_options;

void sac_encode_options_init_sized(sac_encode_options *options, size_t size);

typedef struct sac_tuning {
    size_t struct_size;
    double dead_zone;
    double dead_zone_normal;
    double b_dead_zone_scale;
    double leaf_dead_zone_scale;
    double drift_follow;
    double drift_max;
    unsigned intra_shift;
    unsigned residual_coder;
    int most_decoded_order;
    int near_weight;
    int distance_weight;
    int keep_orders_traversal;
} sac_tuning;
void sac_tuning_init(sac_tuning *tuning);

typedef struct sac_encode_stats {
    size_t struct_size;
    double t_frame0;
    double t_basis;
    double t_gradient;
    double t_polar;
    double t_project;
    double t_code;
    double t_restore;
    double t_solve;
    size_t bytes_header;
    size_t bytes_mesh;
    size_t bytes_basis;
    size_t bytes_pframes;
    size_t bytes_iframes;
    size_t bases;
    size_t flipped;
    size_t degenerate;
    double step;
    unsigned rate_iterations;
    double kg, sted;
    size_t bytes_grid;
    double worst_frame_error;
    size_t worst_frame, frames_over_bound, iframes_added;
} sac_encode_stats;

sac_error sac_encode(sac_context *ctx, const sac_encode_options *options, size_t nverts,
                             size_t ntris, size_t nframes, const uint32_t *faces,
                             const float *frames, void **out_data, size_t *out_size,
                             float *reconstruction, sac_encode_stats *stats);

typedef struct sac_stream_info {
    size_t struct_size;
    unsigned version_major, version_minor;
    size_t nverts, ntris, nframes, ncomponents;
    sac_mode mode;
    unsigned bases, bases_requested, bits, frame0_bits, iframe_period;
    int polar, entropy_coding;
    size_t bytes_header, bytes_mesh, bytes_basis, bytes_pframes, bytes_iframes, bytes_total;
    double grid_step;
    unsigned gop;
    int order_free;
    unsigned intra_shift;
    unsigned residual_coder;
    unsigned connectivity;
    unsigned mixed_refs;
    unsigned component_links;
    unsigned coding_order;
    unsigned near_weight;
    unsigned distance_weight;
    unsigned temporal_filter;
    unsigned vertex_steps;
    size_t bytes_grid;
} sac_stream_info;

sac_error sac_stream_info_get(const void *data, size_t size, sac_stream_info *info,
                                      char *error_message, size_t error_message_size);

typedef struct sac_decoder sac_decoder;

sac_error sac_decoder_create(sac_context *ctx, const void *data, size_t size,
                                     sac_decoder **out);
void sac_decoder_destroy(sac_decoder *dec);
sac_error sac_decoder_info(const sac_decoder *dec, sac_stream_info *info);

sac_error sac_decoder_faces(sac_decoder *dec, uint32_t *faces, size_t capacity);

sac_error sac_decoder_next_frame(sac_decoder *dec, float *positions, size_t capacity);

size_t sac_decoder_position(const sac_decoder *dec);

sac_error sac_decoder_seek(sac_decoder *dec, size_t frame);
size_t sac_decoder_last_error(sac_decoder *dec, char *buf, size_t size);
const char *sac_decoder_backend(sac_decoder *dec);
sac_error sac_decoder_set_postfilter(sac_decoder *dec, int enabled);

sac_error sac_decoder_decode_range(sac_decoder *dec, size_t first, size_t count, float *positions,
                                   size_t capacity);
size_t sac_decoder_estimate_memory(const sac_stream_info *info, unsigned threads);

sac_error sac_decode(sac_context *ctx, const void *data, size_t size, float *frames,
                             size_t capacity, uint32_t *faces, size_t faces_capacity);
