"""The memory this process may use: the machine's physical memory, its cgroup's (container's)
limit and what ``ulimit -v`` leaves, for the estimates that refuse a request before the work
(:func:`memory_limit`; :mod:`reduction.factor` passes them on to the eigensolver and the CLI).
"""

from __future__ import annotations

import os
from pathlib import Path


def physical_memory() -> int | None:
    """This machine's physical memory in bytes, ``None`` where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


# a cgroup's "no limit" is the largest page-aligned 64-bit number (v1) or "max" (v2)
_NO_CGROUP_LIMIT = 2**60


def _cgroup_limit(root: Path = Path("/sys/fs/cgroup"), table: Path = Path("/proc/self/cgroup")
                  ) -> int | None:
    """The smallest memory limit of this process's cgroup and its ancestors (v2
    ``memory.max``, v1 ``memory.limit_in_bytes``), ``None`` without one: a container's
    limit, which the machine's physical memory does not show (a Kubernetes pod, a batch
    job's allocation)."""
    try:
        lines = table.read_text().splitlines()
    except OSError:
        return None
    found = []
    for line in lines:
        _, controllers, path = (line.split(":", 2) + ["", ""])[:3]
        if controllers == "":  # v2: one unified hierarchy
            base, name = root, "memory.max"
        elif "memory" in controllers.split(","):
            base, name = root / "memory", "memory.limit_in_bytes"
        else:
            continue
        d = base / path.strip("/")
        while True:  # (a parent's limit holds as well)
            try:
                text = (d / name).read_text().strip()
            except OSError:
                text = ""
            if text.isdigit() and int(text) < _NO_CGROUP_LIMIT:
                found.append(int(text))
            if d == base or base not in d.parents:
                break
            d = d.parent
    return min(found) if found else None


def _address_space_left() -> int | None:
    """What ``ulimit -v`` (``RLIMIT_AS``) leaves this process, ``None`` without a limit."""
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (ImportError, OSError, ValueError, AttributeError):
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    used = 0
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                used = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return max(soft - used, 0)


def memory_limit() -> tuple[int | None, str]:
    """The memory this process may use, in bytes, and what sets it, worded for an error
    message: the smallest of the machine's physical memory, its cgroup's (container's) limit
    and the address space ``ulimit -v`` leaves it. ``(None, "")`` where none is known.

    (Against physical memory alone a request under ``ulimit -v`` passed the check and ended
    in numpy's ``MemoryError``, fuzz round 8.)
    """
    limits = [(physical_memory(), "this machine has"),
              (_cgroup_limit(), "this process's cgroup (container) allows"),
              (_address_space_left(), "this process's address-space limit (ulimit -v) leaves")]
    limits = [(b, what) for b, what in limits if b is not None]
    if not limits:
        return None, ""
    return min(limits, key=lambda item: item[0])


# a full-order study's memory a DOF (the Galileo model at `large`: 1e6 DOFs, 14.5 GiB at its
# peak; the command line's estimates before the work)
STUDY_BYTES_PER_DOF = 15e3

# glibc's mallopt() parameters
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD, _M_ARENA_MAX = -1, -3, -8
# glibc's largest mmap threshold (HEAP_MAX_SIZE / 2 on 64 bits): blocks above it are mapped
# and unmapped as before
_MMAP_THRESHOLD_MAX = 32 * 2**20
_KEPT = []  # whether keep_freed_memory() has run: [] not yet, [True] or [False] after


def keep_freed_memory(need_bytes: float | None = None, share: float = 0.25) -> bool:
    """Keep the memory this process frees for its own next blocks (glibc only): one malloc
    arena for all threads, blocks up to 32 MiB from the heap, the heap's top never trimmed;
    only where the work's memory ``need_bytes`` is at most ``share`` of what this process may
    use (:func:`memory_limit`), and not with ``EPA_KEEP_MEMORY=0``. Returns whether the
    policy is in force (it stays for the process: a second call changes nothing).

    Why: numpy takes a fresh block for each product, and glibc gave a freed one back to the
    kernel (each thread's arena deletes a heap that empties, and the main heap's top is
    trimmed), so the next block faulted in fresh pages, which the kernel zeroes (on this
    virtual machine, whose balloon hands freed pages back to the host, at about 3-4 s a GiB).
    On the Galileo model at ``medium`` (93k DOFs, 24 configurations on two threads) that was
    10% of the run's CPU time; with the freed memory kept: 300,000 page faults instead of
    550,000, 6-8 s of system time instead of 8-9 s, the run 32.0 s instead of 34.6 (medians of
    three, alternated), the peak 2.5 GiB instead of 3.0 (the threads' arenas no longer hold
    memory apart). But a heap that never shrinks holds the largest mix of blocks the run ever
    had: at ``large`` (1e6 DOFs, a 17-21 GiB peak with glibc's defaults, the sweep's groups
    sized to the memory available) the process grew past the machine's 24 GiB and was
    killed. Hence the share: the policy for work that is small
    beside the memory, glibc's defaults above it. Blocks above 32 MiB are mapped on their own
    in either case. No result depends on it.
    """
    if _KEPT:
        return _KEPT[0]
    if os.environ.get("EPA_KEEP_MEMORY", "").strip() in ("0", "no", "false"):
        _KEPT.append(False)
        return False
    have = memory_limit()[0]
    if need_bytes is not None and (have is None or need_bytes > share * have):
        return False  # (not recorded: a smaller model in this process may still have it)
    ok = False
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
        mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
        ok = bool(mallopt(_M_ARENA_MAX, 1)) and bool(mallopt(
            _M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX)) and bool(mallopt(
                _M_TRIM_THRESHOLD, 2**31 - 1))
    except (OSError, AttributeError):  # (not glibc: musl, macOS, Windows)
        ok = False
    _KEPT.append(ok)
    return ok
