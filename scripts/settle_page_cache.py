"""Drop the page cache of a freshly installed venv's shared libraries (``make setup``).

pip writes every library through the page cache, and on recent Linux kernels (large folios)
those freshly written pages stay cached as large folios: a process that maps a library then
maps whole folios and counts them as resident, though it touched a fraction of them. Measured
on this project's machine kind (kernel 6.18): importing mujoco, pinocchio and numba from a
venv installed minutes before peaked at 202 MB, the same imports from the same venv after its
libraries were read back from disk at 157 MB, and a 10 s ``cpsim run hold`` 366 against 290
MB. The settled state is what any venv reaches after a reboot or memory pressure; this puts a
new one there at once: sync, then POSIX_FADV_DONTNEED on each shared library (clean pages
only: nothing is lost, the next process reads them from disk again).

Usage: python scripts/settle_page_cache.py VENV
"""

from __future__ import annotations

import os
import sys


def settle(root: str) -> int:
    """Drop the cached pages of every shared library under ``root``; return how many."""
    os.sync()  # DONTNEED leaves dirty pages cached
    n = 0
    for folder, _, files in os.walk(root):
        for name in files:
            if name.endswith(".so") or ".so." in name:
                try:
                    fd = os.open(os.path.join(folder, name), os.O_RDONLY)
                except OSError:
                    continue
                try:
                    os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
                    n += 1
                except OSError:
                    pass
                finally:
                    os.close(fd)
    return n


if __name__ == "__main__":
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        sys.stderr.write("usage: settle_page_cache.py VENV (an existing folder)\n")
        raise SystemExit(2)
    if hasattr(os, "posix_fadvise"):  # Linux; elsewhere nothing to do
        print(f"settled the page cache of {settle(sys.argv[1])} shared libraries")
