"""The five shared clips at the target (first 48 frames, a 2-thread cpu context): bpvf, the rate
control's passes, KG, STED, wall seconds.

    python3 bench/rate_probe.py free|kept    (reorder=True, or the order kept; writes /tmp/rate_probe_ORDER.json)
"""
import json
import pathlib
import sys
import time

import numpy as np

import sac

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"
order = sys.argv[1]
out = {}
for clip in ["chickencrossing","pdance","horse_collapse","samba","pjump"]:
    z = np.load(DATA / (clip + ".npz"))
    faces=z["faces"].astype(np.int32); fr=z["frames"][:48].astype(np.float32)
    t=time.time()
    with sac.Context("cpu", threads=2) as ctx:
        r=sac.encode_with_details(faces, fr, target_sted=0.02, target_kg=0.5, reorder=(order=="free"), context=ctx)
    dt=time.time()-t
    i=sac.info(r.data)
    out[clip]=dict(bpvf=i["bpvf"], passes=r.stats["rate_iterations"], kg=r.stats["kg"], sted=r.stats["sted"], wall=dt)
    print(clip, order, "bpvf %.4f passes %d kg %.3f sted %.4f wall %.1fs" % (i["bpvf"], r.stats["rate_iterations"], r.stats["kg"], r.stats["sted"], dt), flush=True)
json.dump(out, open("/tmp/rate_probe_%s.json"%order,"w"))
