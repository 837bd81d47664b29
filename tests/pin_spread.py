"""Measure how far the regression pins move between arithmetic paths (issue 19).

The pins of ``tests/test_regression_pins.py`` are the final values of short runs.
Bit for bit they hold only on the machine that recorded them: another CPU's SIMD
kernels (numpy's runtime dispatch), its BLAS kernels and thread count change the
last bits of a step, and LSODA's adaptive step control, the sliding law's switching
and the adaptation amplify them. This script produces those other paths on this
machine, runs every pinned case under each in a fresh process, and records for each
case and signal the largest deviation from the default path, scaled by the signal's
component: the largest absolute deviation from the default path (see
``test_regression_pins.deviations``). The values pinned before issue 19, recorded on
another machine (an AVX-512 CPU), count as one more path. The test's tolerances are
drawn from that spread.

Run from the repository root (about two minutes on 2 cores)::

    python tests/pin_spread.py          # print the spread per case
    python tests/pin_spread.py --write  # re-record pins and spread in tests/data

``--write`` re-records the pinned values too (on the default path of this machine)
together with this machine's fingerprint: regenerate only for a change meant to
change the numbers, and say why in the commit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import test_regression_pins as pins  # noqa: E402

# The arithmetic paths produced here: numpy without its AVX2/AVX-512 kernels (the
# x86-64-v2 baseline, as on an older CPU), OpenBLAS told it runs on older cores
# (other GEMM/GEMV kernels), one against two BLAS threads, and the combination.
VARIANTS: dict[str, dict[str, str]] = {
    "default": {},
    "numpy-no-avx2-avx512": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4"},
    "openblas-haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "openblas-sandybridge": {"OPENBLAS_CORETYPE": "SandyBridge"},
    "openblas-prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "blas-1-thread": {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    "blas-2-threads": {"OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"},
    "numpy-baseline+openblas-prescott": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
                                         "OPENBLAS_CORETYPE": "Prescott"},
}

# The pins as recorded before issue 19 on another machine (hex floats, bit for bit).
OTHER_MACHINE = HERE / "data" / "regression_pins_other_machine.json"

_CHILD = """
import json, sys
sys.path.insert(0, {here!r})
import test_regression_pins as pins
print(json.dumps({{"fingerprint": pins.fingerprint(),
                  "cases": {{pins._case_id(*c): pins.measure(*c) for c in pins.CASES}}}}))
"""


def run_variant(env_extra: dict[str, str]) -> dict:
    """Every pinned case measured in a fresh process with ``env_extra`` set."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE")}
    env.update(env_extra)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")  # two variants run side by side
    out = subprocess.run([sys.executable, "-c", _CHILD.format(here=str(HERE))], env=env,
                         capture_output=True, text=True, check=True, timeout=1200)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    write = argv == ["--write"]
    if argv and not write:
        print("usage: python tests/pin_spread.py [--write]", file=sys.stderr)
        return 2
    with ThreadPoolExecutor(2) as pool:
        runs = dict(zip(VARIANTS, pool.map(run_variant, VARIANTS.values()), strict=True))
    base = runs["default"]["cases"]
    paths = {name: run["cases"] for name, run in runs.items()}
    if OTHER_MACHINE.exists():
        paths["recorded-before-issue-19 (another CPU)"] = json.loads(
            OTHER_MACHINE.read_text())
    spread: dict[str, dict[str, list[float]]] = {}
    for case, values in base.items():
        spread[case] = {key: [max(column) for column in zip(
            *(pins.deviations(path[case][key], ref) for path in paths.values()),
            strict=True)] for key, ref in values.items()}
    for name, path in paths.items():
        worst = max(d / max(abs(float.fromhex(r)), 1e-300)
                    for case in base for k in base[case]
                    for d, r in zip(pins.deviations(path[case][k], base[case][k]),
                                    base[case][k], strict=True))
        print(f"{name:<40} largest relative deviation from default: {worst:.3g}")
    for case in sorted(spread):
        cells = ", ".join(f"{k} {max(v):.2g}" for k, v in sorted(spread[case].items()))
        print(f"  {case:<28} largest absolute spread: {cells}")
    if write:
        record = {"fingerprint": runs["default"]["fingerprint"],
                  "variants": VARIANTS, "spread": spread, "cases": base}
        pins.PINS.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(base)} cases and their spread to {pins.PINS}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
