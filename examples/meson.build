# The engine-integration example: built against the library target here, and against the
# installed library (pkg-config) by tools/check_install.sh. Not installed.
player = executable('player', 'player.c', dependencies: libsac_dep, c_args: sac_c_args)
# The same player with the decoding on a worker thread, a group of frames ahead (POSIX threads).
player_ahead = executable('player_ahead', 'player_ahead.c', dependencies: [libsac_dep, dependency('threads')],
  c_args: sac_c_args)
