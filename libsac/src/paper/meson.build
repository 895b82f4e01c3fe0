# paper: the paper's mode (bitstream mode 0), composed of spectral/ and solve/; the
# decoder-only build has only its refusal.
if decoder_only
  sac_dec_sources += files('decode_refused.c')
else
  sac_full_sources += files('session.c', 'basis.c', 'pframe.c', 'iframe.c', 'decode.c', 'encode.c')
endif
