"""Training keeps freed memory for the next step: after ``keep_freed_memory()``, a step that
allocates four 8 MiB blocks at once and frees them costs no page faults, where glibc's default
trims the freed top of the heap back to the kernel and faults the pages in anew at every step
(about 2,000 faults)."""

from __future__ import annotations

import json
import platform
import subprocess
import sys

import pytest

PROBE = """
import json, resource, sys
import numpy as np
from mcgd_agent.base.allocator import keep_freed_memory
kept = keep_freed_memory() if sys.argv[1] == "keep" else False
def step():
    blocks = [np.ones(2**20) for _ in range(4)]  # four 8 MiB blocks, written, then freed
    del blocks
for _ in range(3):  # warm up: the first steps fault their pages in either way
    step()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    step()
faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20
print(json.dumps({"kept": kept, "faults": faults}))
"""


def page_faults(mode: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, mode], capture_output=True, text=True, timeout=120, check=True
    )
    return json.loads(done.stdout)


@pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="glibc's malloc"
)
def test_freed_memory_is_reused_without_page_faults():
    plain, kept = page_faults("plain"), page_faults("keep")
    assert kept["kept"] is True
    assert plain["faults"] > 1000  # most of 8,192 pages of 4 KiB faulted in again
    assert kept["faults"] < 10
