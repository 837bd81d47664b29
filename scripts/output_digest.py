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
that differ, so that a reader can judge them.
"""

from __future__ import annotations

import hashlib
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
    digests = {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
               for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "digest.json"}
    (folder / "digest.json").write_text(json.dumps(digests, indent=1), encoding="utf-8")


def compare(old: Path, new: Path) -> int:
    a = json.loads((old / "digest.json").read_text())
    b = json.loads((new / "digest.json").read_text())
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
            x = (old / name).read_text().splitlines()
            y = (new / name).read_text().splitlines()
        except UnicodeDecodeError:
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
