# predictive: the default mode (bitstream mode 1).
sac_dec_sources += files('grid.c', 'plan.c', 'predict.c', 'residual.c', 'order.c', 'gop.c', 'postfilter.c', 'batch.c')
sac_full_sources += files('tuning.c', 'speed.c', 'encode_frame.c', 'encode_frames.c', 'encode_pass.c', 'rate_control.c', 'encode.c')
