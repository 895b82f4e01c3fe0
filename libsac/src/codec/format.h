/* format.h - the bitstream's framing (doc/format.md): preamble, header, checksummed sections. */
#ifndef SAC_CODEC_FORMAT_H
#define SAC_CODEC_FORMAT_H

#include <stddef.h>
#include <stdint.h>
#include "sac.h"
#include "common/bytes.h"
#include "common/error.h"

#define SAC_FORMAT_MAJOR 2 /* what the writer writes: 2.0, or 2.1 where a stream may use its fits */
#define SAC_FORMAT_MINOR 1
#define SAC_FORMAT_1_MINOR_MAX 9 /* the readers read 1.0 .. 1.9 and 2.0 .. 2.SAC_FORMAT_MINOR */
#define SAC_PREAMBLE_SIZE 12
#define SAC_HEADER_SIZE 48
#define SAC_SECTION_OVERHEAD 12 /* type + reserved + length + crc */
#define SAC_MAX_BASES 4096      /* paper mode: the most bases (header field bases) a stream holds */

#define SAC_FLAG_POLAR 1u
#define SAC_FLAG_ENTROPY 2u
#define SAC_FLAG_KNOWN (SAC_FLAG_POLAR | SAC_FLAG_ENTROPY)

enum {
    SAC_SECTION_MESH = 1,
    SAC_SECTION_BASIS = 2,
    SAC_SECTION_PFRAME = 3,
    SAC_SECTION_IFRAME = 4,
    SAC_SECTION_GRID = 5, /* predictive mode: the position grid, before MESH */
    SAC_SECTION_BFRAME = 6, /* predictive mode: a B-frame */
    SAC_SECTION_RFRAME = 7, /* predictive mode: a random-access frame predicted from frame 0 */
    SAC_SECTION_FILTER = 8, /* predictive mode: a segment's post-filter strengths */
    SAC_SECTION_END = 255
};

extern const uint8_t sac__magic[8];

typedef struct sac_header {
    uint32_t nverts, ntris, nframes;
    uint8_t mode, flags, bits, frame0_bits;
    uint16_t bases_requested, bases;
    uint32_t iframe_period;
    uint32_t ncomponents;
    uint16_t version_major, version_minor; /* read: the stream's; written: SAC_FORMAT_MAJOR and this minor */
} sac_header;

/* Writes preamble + header + crc. */
void sac__header_write(sac_writer *w, const sac_header *h);
/* Reads and validates preamble + header (magic, version, crc, reserved bytes, ranges). */
sac_error sac__header_read(sac_reader *r, sac_message *msg, sac_header *h);

/* Opens a section: writes its type and a length placeholder; returns the offset to close. */
size_t sac__section_begin(sac_writer *w, uint8_t type);
/* Patches the length and appends the crc. */
void sac__section_end(sac_writer *w, size_t begin);

/* Reads the next section's framing: checks length against the bytes left and the crc,
 * then gives its payload as a sub-reader. */
sac_error sac__section_read(sac_reader *r, sac_message *msg, uint8_t *type, sac_reader *payload);

#endif
