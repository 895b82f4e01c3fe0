"""``python3 -m sac.blender OUT.zip [--force] [--no-cffi]``: the Blender add-on's zip (see sac.blender)."""
import argparse
import sys

from . import build_zip


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m sac.blender", description="Write libsac's Blender add-on as a zip.")
    p.add_argument("output", help="the .zip to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument("--no-cffi", action="store_true", help="leave this interpreter's cffi out of the zip")
    a = p.parse_args(argv)
    try:
        names = build_zip(a.output, bundle_cffi=False if a.no_cffi else None, overwrite=a.force)
    except (OSError, ImportError) as exc:
        print("sac.blender: error: %s" % exc, file=sys.stderr)
        return 1
    print("%s: the add-on sac_libsac, %d files (install it from Blender's Preferences > Add-ons)"
          % (a.output, len(names)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
