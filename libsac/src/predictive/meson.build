# predictive: the default mode (bitstream mode 1).
sac_dec_sources += files('predictive.c', 'order.c', 'gop.c', 'postfilter.c')
sac_full_sources += files('encode.c')
