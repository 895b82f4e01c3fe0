# coding: the range coder and its binarizations, and frame 0's connectivity and positions
# (decoder too); the paper mode's quantizers, bit packing and mesh coder.
sac_dec_sources += files(
  'rangecoder.c',
  'symbols.c',
  'mesh_connectivity.c',
  'face_order.c',
  'mesh_traversal.c',
  'mesh_positions.c',
  'intra.c',
)
sac_full_sources += files('bitpack.c', 'quantize.c', 'meshcoder.c')
