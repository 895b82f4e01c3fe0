# Each stage is one .cl file; all are embedded into libsac at build time.
# fields.cl calls the device functions of polar.cl and rotation.cl, and OpenCL C 1.2 has no
# #include for embedded sources: the embedded program "fields" is the three files in a row
# (each file guards its shared prelude, so the concatenation compiles).
fields_program = custom_target('fields_program',
  input: files('polar.cl', 'rotation.cl', 'fields.cl'),
  output: 'fields.cl',
  command: [python3, '-c',
    'import sys; open(sys.argv[1], "wb").write(bytes([10]).join(open(p, "rb").read() for p in sys.argv[2:]))',
    '@OUTPUT@', '@INPUT@'])
# postfilter.cl calls local_fit.cl's lf_inverse3 (the one copy of sac__inverse3 on the
# device): the embedded program "postfilter" is the two files in a row, the same way.
postfilter_program = custom_target('postfilter_program',
  input: files('local_fit.cl', 'postfilter.cl'),
  output: 'postfilter.cl',
  command: [python3, '-c',
    'import sys; open(sys.argv[1], "wb").write(bytes([10]).join(open(p, "rb").read() for p in sys.argv[2:]))',
    '@OUTPUT@', '@INPUT@'])
# predict.cl calls local_fit.cl's fits, rotation and ridge solve: "predict" is the two in a row.
predict_program = custom_target('predict_program',
  input: files('local_fit.cl', 'predict.cl'),
  output: 'predict.cl',
  command: [python3, '-c',
    'import sys; open(sys.argv[1], "wb").write(bytes([10]).join(open(p, "rb").read() for p in sys.argv[2:]))',
    '@OUTPUT@', '@INPUT@'])
kernel_files = files(
  'gradient.cl',
  'polar.cl',
  'rotation.cl',
  'projection.cl',
  'local_fit.cl',
)
kernels_embedded = custom_target('kernels_embedded',
  input: [kernel_files, fields_program, postfilter_program, predict_program],
  output: ['kernels_embedded.c', 'kernels_embedded.h'],
  command: [python3, files('../tools/embed_cl.py'), '@OUTPUT0@', '@OUTPUT1@', '@INPUT@'])
