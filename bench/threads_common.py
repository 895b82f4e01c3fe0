"""What bench/decode_threads.py and bench/encode_threads.py share: each thread's CPU time, and
the child process that runs another source tree's build in the same rounds."""
import os
import pathlib
import subprocess
import sys


def thread_cpu():
    """{thread id: CPU seconds} of this process's threads (Linux /proc; {} elsewhere)."""
    out = {}
    tick = os.sysconf("SC_CLK_TCK")
    for t in pathlib.Path("/proc/self/task").glob("*"):
        try:
            f = (t / "stat").read_text().rsplit(")", 1)[1].split()
            out[t.name] = (int(f[11]) + int(f[12])) / tick
        except (OSError, IndexError, ValueError):
            pass
    return out


def compare_child(script, tree):
    """`script --child` on the source tree `tree`'s binding and library (tree/python,
    tree/build/libsac/libsac.so), reading JSON jobs a line each on its stdin; None for no tree."""
    if not tree:
        return None
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(tree) / "python"),
               SAC_LIBRARY=str(pathlib.Path(tree) / "build" / "libsac" / "libsac.so"))
    return subprocess.Popen([sys.executable, script, "--child"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, env=env, cwd="/")
