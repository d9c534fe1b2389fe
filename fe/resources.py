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
