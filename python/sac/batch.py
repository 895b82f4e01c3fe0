"""Batch compression of a folder of clips, in parallel on a Dask cluster.

    results = sac.batch.compress_folder("clips/", "out/")                 # a local cluster
    results = sac.batch.compress_folder("clips/", "out/", address="tcp://scheduler:8786")

Every clip of the input folder is one task: ``sac.load``, ``sac.encode`` (the same API and
options as one clip), the stream written to ``OUT/<name>.sac``. Clips are the files that
``sac.load`` reads as animations (``.npz``, ``.pc2``, ``.mdd``, ``.glb``, ``.gltf``,
``.usd``, ``.usda``, ``.usdc``, ``.abc`` through bpy; point caches find their rest mesh beside them, see
sac.formats) and the subfolders that hold an OBJ or PLY frame sequence. Loose .obj/.ply
files at the top are not clips (they are rest meshes, or single frames). Hidden files are
skipped.

By default a ``distributed.LocalCluster`` of ``n_workers`` processes (one thread each) runs
the tasks and is shut down afterwards; with ``address`` the tasks go to the scheduler of an
existing cluster, whose workers must see the same paths (a shared file system) and have
``sac`` installed. A clip that fails does not stop the others: its result has ``error`` set.
Needs ``dask[distributed]`` (``pip install sac[batch]``).
"""
import os
import re
import time

__all__ = ["CLIP_EXTS", "find_clips", "compress_clip", "compress_folder"]

CLIP_EXTS = (".npz", ".pc2", ".mdd", ".glb", ".gltf", ".usd", ".usda", ".usdc", ".abc")
_FRAME_EXTS = (".obj", ".ply")


def _natural(s):
    return [int(x) if x.isdigit() else x for x in re.split(r"(\d+)", s)]


def find_clips(in_folder):
    """The clips of a folder: a list of (name, path), sorted by name (natural order).
    ValueError if two clips would give the same output name (e.g. a.npz and a.pc2)."""
    if not os.path.isdir(in_folder):
        raise FileNotFoundError(2, "no such folder", os.fspath(in_folder))
    clips = []
    for entry in sorted(os.listdir(in_folder), key=_natural):
        if entry.startswith("."):
            continue
        path = os.path.join(in_folder, entry)
        stem, ext = os.path.splitext(entry)
        if os.path.isfile(path) and ext.lower() in CLIP_EXTS:
            clips.append((stem, path))
        elif os.path.isdir(path) and any(os.path.splitext(f)[1].lower() in _FRAME_EXTS
                                         for f in os.listdir(path) if not f.startswith(".")):
            clips.append((entry, path))
    names = [n for n, _ in clips]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError("%s: several clips named %r (%s): their outputs would collide"
                         % (in_folder, dup[0], ", ".join(p for n, p in clips if n == dup[0])))
    return clips


def compress_clip(input_path, output_path, *, overwrite=False, load_options=None, **encode_options):
    """Loads, encodes and writes one clip; returns its result dict (``name``, ``input``,
    ``output``, ``nverts``, ``ntris``, ``nframes``, ``bytes``, ``bpvf``, ``kg`` (of the
    encoder's reconstruction, which is what a decoder outputs), ``seconds``, ``error``
    (None, or "ExceptionType: message" when the clip failed; the other numbers are then
    None)). Never raises for a bad clip: the error is in the result."""
    import sac
    name = os.path.splitext(os.path.basename(os.path.normpath(input_path)))[0]
    out = {"name": name, "input": os.fspath(input_path), "output": os.fspath(output_path),
           "nverts": None, "ntris": None, "nframes": None, "bytes": None, "bpvf": None, "kg": None,
           "seconds": None, "error": None}
    t0 = time.perf_counter()
    try:
        faces, frames = sac.load(input_path, **(load_options or {}))
        res = sac.encode_with_details(faces, frames, **encode_options)
        _write_new(output_path, res.data, overwrite)
        t, n = frames.shape[:2]
        out.update(nverts=int(n), ntris=int(len(faces)), nframes=int(t), bytes=len(res.data),
                   bpvf=8.0 * len(res.data) / (n * t), kg=float(sac.kg_error(frames, res.reconstruction)))
    except Exception as exc:    # reported per clip; the batch goes on
        out["error"] = "%s: %s" % (type(exc).__name__, exc)
    out["seconds"] = time.perf_counter() - t0
    return out


def _write_new(path, data, overwrite):
    import secrets
    tmp = os.path.join(os.path.dirname(path) or ".", ".%s.%s.tmp" % (os.path.basename(path), secrets.token_hex(4)))
    with open(tmp, "wb") as f:
        f.write(data)
    try:
        if overwrite:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)      # FileExistsError instead of clobbering
    finally:
        if os.path.lexists(tmp):
            os.remove(tmp)


def _task(job):
    inp, outp, overwrite, options = job
    return compress_clip(inp, outp, overwrite=overwrite, **options)


def _local_client(n_workers, threads_per_worker):
    import logging

    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=threads_per_worker, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def compress_folder(in_folder, out_folder, *, address=None, client=None, n_workers=2, threads_per_worker=1,
                    overwrite=False, progress=None, **encode_options):
    """Compresses every clip of ``in_folder`` into ``out_folder/<name>.sac`` in parallel;
    returns the result dicts of ``compress_clip``, in the order of ``find_clips``.

    ``address``: a Dask scheduler ("tcp://host:8786"); ``client``: an existing
    distributed.Client; neither: a LocalCluster of ``n_workers`` processes with
    ``threads_per_worker`` threads, closed at the end. ``overwrite``: replace existing
    outputs (otherwise FileExistsError before anything runs). ``progress``:
    callable(done, total) per finished clip, or True for a bar. ``encode_options``: as
    sac.encode (e.g. ``backend="cpu"``, ``iframe_period=30``)."""
    from . import progress as _progress
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise ImportError("sac.batch needs Dask: pip install 'dask[distributed]' (or sac[batch])") from exc
    clips = find_clips(in_folder)
    if not clips:
        raise ValueError("%s: no clips (files %s, or folders of .obj/.ply frames)"
                         % (in_folder, " ".join(CLIP_EXTS)))
    os.makedirs(out_folder, exist_ok=True)
    jobs = [(path, os.path.join(out_folder, name + ".sac"), overwrite, dict(encode_options))
            for name, path in clips]
    existing = [j[1] for j in jobs if os.path.exists(j[1])]
    if existing and not overwrite:
        raise FileExistsError("%s exists (and %d more); pass overwrite=True (--force)"
                              % (existing[0], len(existing) - 1))
    progress = _progress.make(progress, "batch")
    own = None
    if client is None:
        if address:
            client = Client(address)
            own = (client, None)
        else:
            client, cluster = _local_client(n_workers, threads_per_worker)
            own = (client, cluster)
    try:
        futures = client.map(_task, jobs, pure=False)
        done = 0
        for _ in as_completed(futures):
            done += 1
            if progress is not None:
                progress(done, len(futures))
        return client.gather(futures)
    finally:
        if own is not None:
            own[0].close()
            if own[1] is not None:
                own[1].close()
