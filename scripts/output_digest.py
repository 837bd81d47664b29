"""Digest the outputs of gyroctl's main commands, to check that a refactor keeps them.

Issue 20 asks that ``design-check --json``, ``simulate``, ``compare`` and
``monte-carlo`` on both presets write byte-identical outputs before and after a
redesign, except for deliberate fixes. This script runs them (``GYROCTL_COMPILE=wait``:
the same engine whatever numba's cache holds; short horizons and few runs so that it
takes minutes) and writes one SHA-256 per output file, and the files themselves, to a
folder::

    python scripts/output_digest.py record OUT        # e.g. on the commit before
    python scripts/output_digest.py compare OUT NEW   # on the commit after

``compare`` prints every file whose bytes differ, with the first differing line of
text files, and exits 1 if any does. Lines that carry wall-clock times or versions
are not outputs of the computation; files holding them are listed with the lines
that differ, so that a reader can judge them. The run's wall time
(``wall_time_s``: a JSON key, a CSV or Markdown column) is not an output of the
computation and is left out of the digest; an ``.npz`` is digested by its arrays (the
archive records the time it was written).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

COMMANDS = {
    "design-check/{p}.json": ["design-check", "--preset", "{p}", "--json"],
    "simulate/{p}": ["simulate", "--preset", "{p}", "--controller", "all", "--t-final", "5",
                     "--out", "{out}", "--force"],
    "compare/{p}": ["compare", "--preset", "{p}", "--t-final", "3", "--no-plots",
                    "--out", "{out}", "--force"],
    "monte-carlo/{p}": ["monte-carlo", "--preset", "{p}", "--runs", "3", "--workers", "2",
                        "--t-final", "2", "--out", "{out}", "--force"],
}
PRESETS = ("fei2012", "benchmark")


#: Keys and columns that measure the machine, not the computation.
VOLATILE = ("wall_time_s",)


def _drop_volatile(value):
    if isinstance(value, dict):
        return {k: _drop_volatile(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [_drop_volatile(v) for v in value]
    return value


def normal(path: Path) -> bytes:
    """The bytes of an output file with the volatile fields left out."""
    data = path.read_bytes()
    if path.suffix == ".npz":  # the archive's member dates are the time of writing
        import numpy as np

        with np.load(path) as arrays:
            return b"".join(name.encode() + str(arrays[name].dtype).encode()
                            + arrays[name].tobytes() for name in sorted(arrays.files))
    if path.suffix == ".json":
        try:
            return json.dumps(_drop_volatile(json.loads(data)), indent=1).encode()
        except ValueError:
            return data
    if path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(data.decode())))
        if rows and any(v in rows[0] for v in VOLATILE):
            keep = [i for i, name in enumerate(rows[0]) if name not in VOLATILE]
            buf = io.StringIO()
            csv.writer(buf).writerows([[r[i] for i in keep if i < len(r)] for r in rows])
            return buf.getvalue().encode()
        return data
    if path.suffix == ".md":
        out, drop = [], None
        for line in data.decode().splitlines():
            cells = line.split("|")
            if line.startswith("|") and any(c.strip() in VOLATILE for c in cells):
                drop = [i for i, c in enumerate(cells) if c.strip() in VOLATILE]
            elif not line.startswith("|"):
                drop = None
            if drop and line.startswith("|"):
                cells = [c for i, c in enumerate(cells) if i not in drop]
            out.append("|".join(cells))
        return "\n".join(out).encode()
    return data


def digest(folder: Path) -> dict:
    """SHA-256 of every output file under ``folder``, volatile fields left out."""
    return {str(p.relative_to(folder)): hashlib.sha256(normal(p)).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "digest.json"}


def record(folder: Path) -> None:
    env = dict(os.environ, GYROCTL_COMPILE="wait")
    for preset in PRESETS:
        for key, argv in COMMANDS.items():
            name = key.format(p=preset)
            target = folder / name
            args = [a.format(p=preset, out=str(target)) for a in argv]
            done = subprocess.run([sys.executable, "-m", "gyroctl", *args], env=env,
                                  capture_output=True, text=True)
            if name.endswith(".json"):
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(done.stdout, encoding="utf-8")
            (folder / (name + ".exit")).write_text(f"{done.returncode}\n", encoding="utf-8")
            print(f"{name}: exit {done.returncode}", flush=True)
    (folder / "digest.json").write_text(json.dumps(digest(folder), indent=1),
                                        encoding="utf-8")


def compare(old: Path, new: Path) -> int:
    a, b = digest(old), digest(new)
    bad = 0
    for name in sorted(set(a) | set(b)):
        if a.get(name) == b.get(name):
            continue
        bad += 1
        if name not in a or name not in b:
            print(f"{name}: only in {'new' if name not in a else 'old'}")
            continue
        print(f"{name}: differs")
        try:
            x = normal(old / name).decode().splitlines()
            y = normal(new / name).decode().splitlines()
        except UnicodeDecodeError:  # binary: an array or a figure
            continue
        for i, (u, v) in enumerate(zip(x, y, strict=False)):
            if u != v:
                print(f"  line {i + 1}: {u.strip()[:100]!r} -> {v.strip()[:100]!r}")
                break
    print(f"{len(set(a) | set(b))} files, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "record":
        record(Path(sys.argv[2]))
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        raise SystemExit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    else:
        raise SystemExit(__doc__)
