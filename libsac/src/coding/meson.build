# coding: bit I/O on top of common/bytes, the range coder and its binarizations,
# quantizers, and the frame-0 mesh coder.
sac_sources += files(
  'rangecoder.c',
  'symbols.c',
  'bitpack.c',
  'quantize.c',
  'mesh_connectivity.c',
  'face_order.c',
  'mesh_traversal.c',
  'mesh_positions.c',
  'meshcoder.c',
)
