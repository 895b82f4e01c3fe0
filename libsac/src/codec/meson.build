sac_sources += files('format.c', 'session.c', 'basis.c', 'pframe.c', 'iframe.c', 'predictive.c', 'pred_order.c', 'postfilter.c', 'gop.c', 'encode_predictive.c', 'encoder.c', 'decoder.c')
