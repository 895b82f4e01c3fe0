# codec: the framing both modes share, and the public encoder and decoder entry points.
sac_dec_sources += files('format.c', 'decoder.c', 'pred_segment.c')
sac_full_sources += files('encoder.c')
