# C unit tests: one file per stage, each a plain main() returning non-zero on failure.
c_tests = {
  'api': 'c/test_api.c',
  'coding': 'c/test_coding.c',
  'codec': 'c/test_codec.c',
  'face_order': 'c/test_face_order.c',
  'opencl_stages': 'c/test_opencl_stages.c',
  'opencl_local_fit': 'c/test_opencl_local_fit.c',
  'opencl_predict': 'c/test_opencl_predict.c',
  'geometry': 'c/test_geometry.c',
  'golden': 'c/test_golden.c',
  'gop': 'c/test_gop.c',
  'pool': 'c/test_pool.c',
  'postfilter': 'c/test_postfilter.c',
  'rate_control': 'c/test_rate_control.c',
  'decode_threads': 'c/test_decode_threads.c',
  'encode_threads': 'c/test_encode_threads.c',
  'pred_order': 'c/test_pred_order.c',
  'input_checks': 'c/test_input_checks.c',
  'fuzz_decode_replay': '../fuzz/replay_decode.c',
  'fuzz_roundtrip_replay': '../fuzz/replay_roundtrip.c',
  'metrics': 'c/test_metrics.c',
  'solve': 'c/test_solve.c',
  'spectral': 'c/test_spectral.c',
  'traversal': 'c/test_traversal.c',
}
foreach name, src : c_tests
  exe = executable('test_' + name, src, dependencies: libsac_internal_dep)
  test(name, exe, timeout: 300)
endforeach
# the corpus again with the predictive decoder's pass 2 on the OpenCL device (skipped without one)
test('fuzz_decode_replay_device', executable('test_fuzz_decode_replay_device', '../fuzz/replay_decode.c',
  dependencies: libsac_internal_dep), env: ['SAC_FUZZ_BACKEND=opencl'], timeout: 300)
