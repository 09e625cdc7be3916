"""Start-up time of ``arakne sim`` to its first frame, cold and warm.

Cold: an empty numba cache (NUMBA_CACHE_DIR points at a fresh folder), so
every kernel is compiled.  Warm: the normal cache, as after a first run.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time



def _once(env: dict) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "arakne.game", "sim", "playground", "--frames", "1"],
                   env=env, check=True, capture_output=True)
    return time.perf_counter() - t


def run(repeats: int = 3) -> list[dict]:
    base = {**os.environ, "ARAKNE_NO_ENTRY_POINT_MODS": "1"}
    cold = []
    for _ in range(max(1, repeats // 2)):
        with tempfile.TemporaryDirectory() as tmp:
            cold.append(_once({**base, "NUMBA_CACHE_DIR": tmp}))
    _once(base)  # make sure the normal cache is filled
    warm = [_once(base) for _ in range(repeats)]
    return [{"name": "arakne sim first frame, cold (empty numba cache)", "value": statistics.median(cold), "unit": "s"},
            {"name": "arakne sim first frame, warm", "value": statistics.median(warm), "unit": "s"}]


if __name__ == "__main__":
    for r in run():
        print(f"{r['name']:52} {r['value']:.2f} {r['unit']}")
