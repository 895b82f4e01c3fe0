#!/usr/bin/env python3
"""The decoder's output post-filter switched off (sac_decoder_set_postfilter, Decoder(...,
postfilter=False)): decode time and quality of the same streams with the filter and without.

    python3 bench/decode_postfilter.py --clips pdance,pjump --repeat 5 [--cache DIR]

The streams are bench/decode_speed.py's (the default mode at the target, order-free, 48
frames, the same cache and keys; --decode-speed picks the level, default the library's).
Timed by decode_speed.py's player loop (libsac_calls: a Decoder created, then next_frame into
one buffer), the best of --repeat, 1 thread (CPU time) and all threads (wall clock). The filter is
out of the prediction loop, so without it the frames are the ones the predictions used: no
drift, rougher output. Prints a table (bench/README.md, "The post-filter off at decode")."""
import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import decode_speed as ds  # noqa: E402
import rd  # noqa: E402

import sac  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", default="chickencrossing,pdance,horse_collapse,samba,pjump")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--data", default=str(rd.DATA))
    ap.add_argument("--cache", default="")
    ap.add_argument("--decode-speed", type=int, default=None, help="the streams' level (default: the library's)")
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    a.fresh, a.backend, a.order = False, "cpu", "free"
    rows = []
    for name in a.clips.split(","):
        clip = ds.load_clip(name, a)
        if clip is None:
            continue
        faces, frames, options = clip
        if a.decode_speed is not None:
            options["decode_speed"] = a.decode_speed
        data, vmap, _ = ds.libsac_stream(name, faces, frames, options, a)
        t, n = frames.shape[0], frames.shape[1]
        row = {"clip": name, "bpvf": 8.0 * len(data) / (t * n), "filter": sac.info(data)["temporal_filter"]}
        for pf in (True, False):
            kg, st = ds.quality(faces, frames, sac.decode(data, backend="cpu", postfilter=pf)[1], vmap)
            loop = {th: ds.libsac_calls(data, n, t, {"backend": "cpu", "threads": th, "postfilter": pf})["player"]
                    for th in (1, 0)}
            one = ds.best_of(a.repeat, loop[1])["cpu"]
            both = ds.best_of(a.repeat, loop[0])["wall"]
            row["on" if pf else "off"] = {"kg": kg, "sted": st, "ms_1": 1e3 * one / t, "ms_all_wall": 1e3 * both / t}
        rows.append(row)
        print(json.dumps(row), flush=True)
    print()
    print("| clip | bpvf | filter on: KG %, STED | 1 thread | all threads, wall | filter off: KG %, STED | 1 thread | "
          "all threads, wall | off / on, 1 thread |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        on, off = r["on"], r["off"]
        print("| %s | %.4f | %.3f, %.4f | %.3f | %.3f | %.3f, %.4f | %.3f | %.3f | %.2f |" % (
            r["clip"], r["bpvf"], on["kg"], on["sted"], on["ms_1"], on["ms_all_wall"], off["kg"], off["sted"],
            off["ms_1"], off["ms_all_wall"], off["ms_1"] / on["ms_1"]))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"command": " ".join(sys.argv), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                       "sac_version": sac.__version__, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
