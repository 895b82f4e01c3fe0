/* basis.h - the codec's view of the spectral stage: the manifold harmonic basis of M'_0,
 * its cluster partition and fingerprint, and the dense projection operators. */
#ifndef SAC_CODEC_BASIS_H
#define SAC_CODEC_BASIS_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"

typedef struct sac_codec_basis {
    size_t nverts, ntris, l;
    size_t nclusters;
    uint16_t *cluster_sizes;  /* nclusters, summing to l */
    float *fp;                /* 2 l: (lambda_k, probe_k) per basis, as the stream stores it */
    void *impl;               /* the spectral stage's objects */
} sac_codec_basis;

/* Builds the basis on pos (M'_0) with at most requested bases. clusters: NULL to compute
 * the partition (encoder), else the stream's (decoder). */
sac_error sac__codec_basis_build(const sac_allocator *a, sac_message *msg, size_t nverts, size_t ntris,
                                 const uint32_t *faces, const double *pos, size_t requested,
                                 const uint16_t *clusters, size_t nclusters, sac_codec_basis *out);
void sac__codec_basis_free(const sac_allocator *a, sac_codec_basis *b);

/* fields: 9 x ntris (field-major) -> desc: 9 x l, and back. */
void sac__codec_project(const sac_codec_basis *b, const double *fields, double *desc);
void sac__codec_reconstruct(const sac_codec_basis *b, const double *desc, double *fields);

/* The dense operators as the spectral stage stores them (PmT: m x l row-major; Rt: l x m
 * row-major), for a backend that keeps its own copy on a device. */
void sac__codec_basis_operators(const sac_codec_basis *b, const double **PmT, const double **Rt);

/* The BASIS section payload, and the decoder's check of its own basis against it. */
void sac__codec_basis_write(const sac_codec_basis *b, sac_writer *w);
/* Reads the partition (for building) from a BASIS payload; *fp_out points into the payload. */
sac_error sac__codec_basis_read(sac_reader *r, sac_message *msg, size_t l, uint16_t *clusters, size_t *nclusters,
                                const uint8_t **fp_out);
sac_error sac__codec_basis_verify(const sac_codec_basis *b, sac_message *msg, const uint8_t *fp_bytes);

#endif
