# predictive: the default mode (bitstream mode 1).
sac_dec_sources += files('plan.c', 'predict.c', 'residual.c', 'order.c', 'gop.c', 'postfilter.c', 'batch.c')
sac_full_sources += files('encode_frame.c', 'encode.c')
